"""BagWriter: never overwrites, ros2-style default name, flush makes data durable."""
import datetime

from analysis.bags.bag_reader import scan_bag
from analysis.bags.bag_writer import BagWriter, default_output
import pytest
from test_bag_io import study_writer

from quad_sim import interface

EVENT = b'\x00\x01\x00\x00' + bytes(60)   # any payload: the writer stores bytes unchanged


def test_existing_file_is_refused_and_kept(tmp_path):
    bag = tmp_path / 'old.mcap'
    bag.write_bytes(b'previous recording')
    with pytest.raises(FileExistsError, match='already exists'):
        BagWriter(bag)
    assert bag.read_bytes() == b'previous recording'


def test_existing_empty_directory_is_refused(tmp_path):
    (tmp_path / 'bag').mkdir()
    with pytest.raises(FileExistsError, match='already exists'):
        BagWriter(tmp_path / 'bag')


def test_default_output_is_a_timestamped_rosbag2_folder():
    now = datetime.datetime(2026, 12, 15, 4, 5, 6)
    assert default_output('.', now) == 'rosbag2_2026_12_15-04_05_06'
    assert default_output('out', now) == 'out/rosbag2_2026_12_15-04_05_06'


def test_flush_writes_the_open_chunk(tmp_path):
    """After flush, the messages are in the file although the bag was never closed."""
    bag = tmp_path / 'open.mcap'
    writer = study_writer(bag)
    for i in range(5):
        writer.write(interface.FLIGHT_EVENTS_TOPIC, EVENT, 1000 + i)
    writer.flush()
    assert writer.unflushed == 0
    scan = scan_bag(bag)
    assert len(scan.messages) == 5 and scan.truncated
    writer.write(interface.FLIGHT_EVENTS_TOPIC, EVENT, 2000)
    writer.close()
    assert len(scan_bag(bag).messages) == 6
