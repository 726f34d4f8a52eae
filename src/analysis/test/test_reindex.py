"""reindex: a truncated or footerless bag becomes one mcap's seeking reader and rosbags open."""
import io
import pathlib

from analysis.bags.bag_reader import scan_bag
from analysis.bags.reindex_cli import main, reindex
from mcap.reader import SeekingReader
from rosbags.highlevel import AnyReader
from test_bag_io import write_bag

from quad_sim import interface


def cut_directory_bag(tmp_path) -> tuple[pathlib.Path, int]:
    """A rosbag2 directory as a killed recorder leaves it: no metadata.yaml, no footer."""
    bag = tmp_path / 'killed'
    write_bag(bag, flights=(1, 2, 3), chunk_size=64 * 1024)
    (bag / 'metadata.yaml').unlink()
    mcap = bag / 'killed_0.mcap'
    data = mcap.read_bytes()
    mcap.write_bytes(data[:int(len(data) * 0.6)])
    return bag, len(scan_bag(bag).messages)


def seeking_count(path: pathlib.Path) -> int:
    with open(path, 'rb') as stream:
        reader = SeekingReader(io.BytesIO(stream.read()), validate_crcs=True)
        assert reader.get_summary() is not None
        return sum(1 for _ in reader.iter_messages())


def test_reindexed_directory_opens_in_seeking_reader_and_rosbags(tmp_path):
    bag, recovered = cut_directory_bag(tmp_path)
    assert recovered > 1000
    count, problems = reindex(bag)
    assert count == recovered and any('truncated' in p for p in problems)
    assert (bag / 'metadata.yaml').is_file() and (bag / 'killed_0.mcap.orig').is_file()
    assert seeking_count(bag / 'killed_0.mcap') == recovered
    with AnyReader([bag]) as reader:
        assert sum(c.msgcount for c in reader.connections) == recovered
        assert sum(1 for _ in reader.messages()) == recovered
        topics = {c.topic for c in reader.connections}
    assert interface.STATE_TOPIC in topics and interface.THRUST_TOPIC in topics
    again = scan_bag(bag)
    assert again.problems == [] and len(again.messages) == recovered


def test_reindexed_file_keeps_messages_and_times(tmp_path):
    bag = tmp_path / 'cut.mcap'
    write_bag(bag, flights=(1, 2), chunk_size=64 * 1024)
    before = scan_bag(bag).messages
    bag.write_bytes(bag.read_bytes()[:-5000])   # footer and summary gone
    recovered = scan_bag(bag).messages
    assert main([str(bag)]) == 0
    after = scan_bag(bag)
    assert after.problems == [] and not after.truncated
    assert [(m.topic, m.log_time, m.data) for m in after.messages] == \
        [(m.topic, m.log_time, m.data) for m in recovered]
    assert len(recovered) == len(before)   # only the summary was cut
    assert seeking_count(bag) == len(before)


def test_reindex_refuses_to_overwrite_a_backup(tmp_path, capsys):
    bag, _ = cut_directory_bag(tmp_path)
    (bag / 'killed_0.mcap.orig').write_bytes(b'an earlier backup')
    assert main([str(bag)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'already exists' in err[0]
    assert (bag / 'killed_0.mcap.orig').read_bytes() == b'an earlier backup'


def test_reindex_missing_bag(tmp_path, capsys):
    assert main([str(tmp_path / 'nothing')]) == 2
    assert 'no such bag' in capsys.readouterr().err
