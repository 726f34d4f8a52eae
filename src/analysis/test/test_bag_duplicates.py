"""read_bags: a bag or a flight given twice is counted once, with a problem line."""
import shutil

from analysis.bags.bag_reader import read_bags
from test_bag_io import write_bag


def test_same_file_twice_counted_once(tmp_path):
    bag = tmp_path / 'a.mcap'
    write_bag(bag, flights=(1, 2))
    first, second = read_bags([bag, bag])
    assert [f.flight_id for f in first.flights] == [1, 2] and first.problems == []
    assert second.flights == []
    assert second.problems == [f'{bag}: the same bag as {bag} (duplicate): its flights are '
                               f'counted once']


def test_copy_of_a_bag_counted_once(tmp_path):
    bag = tmp_path / 'a.mcap'
    write_bag(bag, flights=(1, 2))
    copy = tmp_path / 'copy.mcap'
    shutil.copy(bag, copy)
    contents = read_bags([bag, copy])
    assert sum(len(c.flights) for c in contents) == 2
    assert 'duplicate' in contents[1].problems[0] and str(copy) in contents[1].problems[0]


def test_directory_and_its_file_counted_once(tmp_path):
    bag = tmp_path / 'bag_d'
    write_bag(bag, flights=(1,))
    contents = read_bags([bag, bag / 'bag_d_0.mcap'])
    assert [len(c.flights) for c in contents] == [1, 0]


def test_flight_in_two_different_bags_counted_once(tmp_path):
    """Bags that differ as files but share a flight (e.g. a reindexed copy of part of it)."""
    write_bag(tmp_path / 'a.mcap', flights=(1, 2))
    write_bag(tmp_path / 'b.mcap', flights=(1,), chunk_size=4096)
    first, second = read_bags([tmp_path / 'a.mcap', tmp_path / 'b.mcap'])
    assert len(first.flights) == 2 and second.flights == []
    assert second.problems == [f'{tmp_path / "b.mcap"}: flight 1 duplicates a flight of '
                               f'{tmp_path / "a.mcap"}: counted once']


def test_different_bags_all_counted(tmp_path):
    write_bag(tmp_path / 'a.mcap', flights=(1,))
    write_bag(tmp_path / 'b.mcap', flights=(2,))
    contents = read_bags([tmp_path / 'a.mcap', tmp_path / 'b.mcap'])
    assert [[f.flight_id for f in c.flights] for c in contents] == [[1], [2]]
    assert all(c.problems == [] for c in contents)
