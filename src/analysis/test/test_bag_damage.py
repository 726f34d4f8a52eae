"""Bag reader on damaged files: CRCs checked, damaged chunks skipped and named, never raises."""
import io

from analysis.bags import message_types
from analysis.bags.bag_reader import read_bag, scan_bag
from analysis.bags.bag_writer import BagWriter
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd
from mcap.stream_reader import StreamReader
import numpy as np
from rclpy.serialization import serialize_message
from test_bag_io import T0, flight_data, flight_messages, write_bag

from quad_sim import interface

FLIGHTS = (1, 2, 3)


def chunk_offsets(data: bytes) -> list[int]:
    """Byte offsets of the chunk records, from the file's summary."""
    summary = make_reader(io.BytesIO(data)).get_summary()
    return sorted(c.chunk_start_offset for c in summary.chunk_indexes)


def assert_intact(flight) -> None:
    """A returned flight equals the flight that was written."""
    _, _, state, thrust = flight_data(1.0 + 0.1 * flight.flight_id)
    np.testing.assert_allclose(flight.state, state, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(flight.thrust, thrust)


def uncompressed_bag(path) -> None:
    """Three flights, uncompressed chunks of 64 KiB (payload bytes appear in the file)."""
    writer = BagWriter(path, chunk_size=64 * 1024, compression='none')
    for topic, (msg_class, qos) in message_types.STUDY_TOPICS.items():
        writer.add_topic(topic, message_types.type_name(msg_class), [qos])
    for i, flight_id in enumerate(FLIGHTS):
        for topic, msg, log_time in flight_messages(flight_id, 1.0 + 0.1 * flight_id,
                                                    T0 + i * 2_000_000_000):
            writer.write(topic, serialize_message(msg), log_time)
    writer.close()


def test_flipped_payload_bit_fails_the_chunk_crc(tmp_path):
    """A bit flipped in a state's altitude is caught by the chunk CRC, not decoded silently."""
    bag = tmp_path / 'flip.mcap'
    uncompressed_bag(bag)
    states = [m for m in scan_bag(bag, [interface.STATE_TOPIC]).messages]
    target = states[1001 + 500].data          # flight 2, step 500
    data = bytearray(bag.read_bytes())
    at = data.find(target)
    assert at > 0 and data.find(target, at + 1) < 0
    data[at + 100] ^= 0x10   # inside the pose
    bag.write_bytes(bytes(data))
    contents = read_bag(bag)
    assert 2 not in [f.flight_id for f in contents.flights]
    assert any('damaged (CRCValidationError): skipped' in p and str(bag) in p
               for p in contents.problems)
    assert contents.truncated
    assert [f.flight_id for f in contents.flights] == [1, 3]
    for flight in contents.flights:
        assert_intact(flight)


def test_single_bit_flips_never_raise_or_alter_a_flight(tmp_path):
    """Any one flipped bit: read_bag returns, and every flight it returns is the one written."""
    bag = tmp_path / 'zstd.mcap'
    write_bag(bag, flights=FLIGHTS, chunk_size=64 * 1024)
    original = bag.read_bytes()
    positions = list(range(8, len(original), len(original) // 23))
    start = chunk_offsets(original)[1]   # each field of a chunk record header
    positions += [start + i for i in (0, 1, 8, 9, 17, 25, 30, 33, 37, 41, 43, 49)]
    for at in positions:
        data = bytearray(original)
        data[at] ^= 1 << (at % 8)
        bag.write_bytes(bytes(data))
        contents = read_bag(bag)
        ids = [f.flight_id for f in contents.flights]
        assert ids == sorted(set(ids)) and set(ids) <= set(FLIGHTS), at
        for flight in contents.flights:
            assert_intact(flight)
        if len(ids) < len(FLIGHTS):
            assert contents.problems, at


def test_damaged_chunk_length_continues_at_the_next_chunk(tmp_path):
    """Record framing broken in the second chunk: the chunks after it are still read."""
    bag = tmp_path / 'framing.mcap'
    write_bag(bag, flights=FLIGHTS, chunk_size=64 * 1024)
    data = bytearray(bag.read_bytes())
    second = chunk_offsets(bytes(data))[1]
    data[second + 1 + 5] ^= 0x40   # a high byte of the chunk record's length
    bag.write_bytes(bytes(data))
    contents = read_bag(bag)
    assert any(f'damaged record at byte {second}' in p for p in contents.problems)
    assert 3 in [f.flight_id for f in contents.flights]
    for flight in contents.flights:
        assert_intact(flight)


def test_damaged_framing_without_summary_finds_the_next_chunk(tmp_path):
    """A footerless file (killed recorder) with broken framing: later chunks are found."""
    bag = tmp_path / 'killed.mcap'
    write_bag(bag, flights=FLIGHTS, chunk_size=64 * 1024)
    data = bytearray(bag.read_bytes())
    offsets = chunk_offsets(bytes(data))
    data = data[:offsets[-1]]       # no summary, no footer, the last chunk cut away
    data[offsets[1] + 1 + 5] ^= 0x40
    bag.write_bytes(bytes(data))
    scan = scan_bag(bag)
    assert scan.truncated
    assert any(f'damaged record at byte {offsets[1]}' in p and 'continued' in p
               for p in scan.problems)
    last_log = max(m.log_time for m in scan.messages)
    assert last_log > T0 + 2_000_000_000   # messages of flight 2 or later, after the damage


def test_damaged_summary_is_named_and_the_data_used(tmp_path):
    """A bit flipped in the summary section fails its CRC; the chunks are read regardless."""
    bag = tmp_path / 'summary.mcap'
    write_bag(bag, flights=FLIGHTS, chunk_size=64 * 1024)
    data = bytearray(bag.read_bytes())
    data[len(data) - 200] ^= 0x01   # inside the summary (indexes, offsets) before the footer
    bag.write_bytes(bytes(data))
    contents = read_bag(bag)
    assert any('summary section damaged' in p for p in contents.problems)
    assert [f.flight_id for f in contents.flights] == list(FLIGHTS)
    for flight in contents.flights:
        assert_intact(flight)


def test_rosbag2_directory_by_its_metadata_path(tmp_path):
    """The metadata.yaml of a rosbag2 directory stands for the bag."""
    bag = tmp_path / 'bag_dir'
    write_bag(bag, flights=(1,))
    contents = read_bag(bag / 'metadata.yaml')
    assert contents.problems == [] and [f.flight_id for f in contents.flights] == [1]


def test_rosbag2_directory_without_metadata(tmp_path):
    """A rosbag2 directory whose metadata.yaml is missing (killed recorder) is read by glob."""
    bag = tmp_path / 'bag_dir'
    write_bag(bag, flights=(1, 2))
    (bag / 'metadata.yaml').unlink()
    contents = read_bag(bag)
    assert contents.problems == [] and [f.flight_id for f in contents.flights] == [1, 2]


def test_one_file_twice_in_a_directory_is_read_once(tmp_path):
    """A copy of a directory's MCAP file beside it is named and its messages not doubled."""
    bag = tmp_path / 'bag_dir'
    write_bag(bag, flights=(1,))
    (bag / 'metadata.yaml').unlink()
    (bag / 'copy.mcap').write_bytes((bag / 'bag_dir_0.mcap').read_bytes())
    contents = read_bag(bag)
    assert [f.flight_id for f in contents.flights] == [1]
    assert contents.topic_counts[interface.STATE_TOPIC] == 1001
    assert any('the same bytes as an earlier file' in p for p in contents.problems)


def test_writer_writes_chunk_and_data_section_crcs(tmp_path):
    """Every chunk and the data section carry a CRC (what the reader checks)."""
    bag = tmp_path / 'crc.mcap'
    write_bag(bag, flights=(1,), chunk_size=64 * 1024)
    with open(bag, 'rb') as stream:
        records = list(StreamReader(stream, emit_chunks=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    assert len(chunks) > 1 and all(c.uncompressed_crc != 0 for c in chunks)
    assert [r.data_section_crc != 0 for r in records if isinstance(r, DataEnd)] == [True]
