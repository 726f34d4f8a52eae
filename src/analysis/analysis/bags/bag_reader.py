"""Read MCAP bags back into flights (:class:`analysis.bags.flight_record.FlightRecord`).

The reader walks each MCAP file front to back (``mcap.stream_reader.StreamReader``, no summary
needed), so a truncated bag still yields every complete chunk. Every chunk is decompressed and
checked against its CRC on its own: a damaged chunk is skipped and named in the problems, the
rest of the file is used. When the record framing itself is damaged, the reader continues at
the next chunk the summary's chunk index names (if the summary passes its CRC), else at the
next chunk found by its record header that passes its CRC. Messages are deserialised with
``rclpy.serialization.deserialize_message`` (C, fast) into the class named by the channel's
schema (``pkg/msg/Type``). A bag is a ``.mcap`` file or a rosbag2 directory (its
``metadata.yaml`` and ``*.mcap`` files; the ``metadata.yaml`` path itself is accepted too).
:func:`read_bags` reads several bags and counts a bag or flight given twice once.

A flight is what the simulator flew between its ``flight_start`` and ``flight_end`` markers
(matched by ``flight_id``). Each topic keeps its publisher's order, but the order *across*
topics depends on the receiver, so states and thrusts are grouped per topic into runs (a run
restarts at stamp 0, as every flight does) and a run belongs to the flight whose markers frame
its receive times. The design metrics, controller status and reference are the latest ones
received before the flight_start. Problems are collected, never raised: a damaged bag yields
what is intact plus a list of one-line problems that name the file.
"""
from dataclasses import dataclass, field
import hashlib
import io
import os
import pathlib
from typing import Iterator
import zlib

from altitude_lqr.altitude_law import describe_law, law_from_status
from altitude_lqr.law_registry import law_from_spec, poles_spec
from mcap.exceptions import EndOfFile
from mcap.records import Channel, Chunk, ChunkIndex, DataEnd, Footer, Message, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
import numpy as np
from rclpy.serialization import deserialize_message
import yaml

from analysis.bags import message_types
from analysis.bags.flight_record import FlightRecord, rates_from_knots
from quad_sim import interface

#: Topics read_bag deserialises to build flights (the others are only counted).
_FLIGHT_TOPICS = frozenset(message_types.STUDY_TOPICS) - {interface.CLOCK_TOPIC}
#: Receive-time slack around a flight's markers when matching runs to flights [ns].
MATCH_SLACK_NS = 200_000_000
#: MCAP framing (spec): magic, record header (opcode u8, length u64), footer record.
_MAGIC = b'\x89MCAP0\r\n'
_RECORD_HEADER = 9
_FOOTER_RECORD = _RECORD_HEADER + 8 + 8 + 4
#: Largest uncompressed chunk the reader accepts (a damaged size field must not allocate).
MAX_CHUNK_BYTES = 1 << 30
#: Offset of a chunk record's compression name (u32 length, text) from its opcode byte (after
#: the record header, start and end time, uncompressed size and CRC); used to find chunks
#: after damaged framing.
_CHUNK_COMPRESSION_AT = _RECORD_HEADER + 8 + 8 + 8 + 4
_CHUNK_COMPRESSIONS = (b'\x04\x00\x00\x00zstd', b'\x03\x00\x00\x00lz4')

@dataclass
class BagContents:
    """What :func:`read_bag` found in a bag (``truncated``: data was lost, intact part used)."""

    path: str
    flights: list[FlightRecord]
    topic_counts: dict[str, int]
    problems: list[str] = field(default_factory=list)
    truncated: bool = False


@dataclass
class RawMessage:
    """One serialized message as stored: topic, schema name, CDR bytes, times [ns]."""

    topic: str
    type_name: str
    data: bytes
    log_time: int
    publish_time: int


@dataclass
class _Scan:
    """Channels and messages of one bag, what went wrong reading it, its files' SHA-256."""

    channels: dict[str, dict] = field(default_factory=dict)
    messages: list[RawMessage] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    truncated: bool = False
    digests: list[str] = field(default_factory=list)


def mcap_files(path: str | os.PathLike) -> list[pathlib.Path]:
    """The MCAP files of a bag: the file itself, or a rosbag2 directory's files in order.

    A directory's files are those its ``metadata.yaml`` lists (each once) when they all exist,
    else its ``*.mcap`` files (a recorder killed before writing metadata.yaml); a path to a
    ``metadata.yaml`` stands for its directory. Raises FileNotFoundError if ``path`` does not
    exist.
    """
    path = pathlib.Path(path)
    if not path.exists():
        raise FileNotFoundError(f'{path}: no such bag')
    if path.is_file() and path.name == 'metadata.yaml':
        path = path.parent
    if path.is_file():
        return [path]
    meta = path / 'metadata.yaml'
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
            files = list(dict.fromkeys(path / name for name in info['relative_file_paths']))
            if files and all(f.is_file() for f in files):
                return files
        except (yaml.YAMLError, KeyError, TypeError, ValueError, OSError):
            pass
    return sorted(f for f in path.glob('*.mcap') if f.is_file())


def _summary(data: bytes, name: str, problems: list[str]) -> tuple[dict, dict, list[int]]:
    """Schemas, channels and chunk offsets of a file's summary, if its CRC holds.

    Returns empty results for a file without footer or summary; a summary whose CRC fails is
    reported and not used.
    """
    empty: tuple[dict, dict, list[int]] = ({}, {}, [])
    footer_at = len(data) - len(_MAGIC) - _FOOTER_RECORD
    if footer_at < len(_MAGIC) or data[-len(_MAGIC):] != _MAGIC:
        return empty
    try:
        footer = next(StreamReader(io.BytesIO(data[footer_at:-len(_MAGIC)]), skip_magic=True,
                                   record_size_limit=_FOOTER_RECORD).records)
        if not isinstance(footer, Footer) or footer.summary_start == 0:
            return empty
        if not len(_MAGIC) <= footer.summary_start <= footer_at:
            raise ValueError(f'summary start {footer.summary_start} outside the file')
        if footer.summary_crc != 0 and footer.summary_crc != zlib.crc32(
                data[footer.summary_start:len(data) - len(_MAGIC) - 4]):
            raise CRCValidationError(footer.summary_crc, 0, footer)
        schemas, channels, chunks = {}, {}, []
        reader = StreamReader(io.BytesIO(data[footer.summary_start:]),
                              skip_magic=True, record_size_limit=len(data))
        for record in reader.records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, ChunkIndex):
                chunks.append(record.chunk_start_offset)
    except StopIteration:
        return empty
    except Exception as exc:  # noqa: BLE001 - a damaged summary is reported, never raised
        problems.append(f'{name}: summary section damaged ({type(exc).__name__}): not used')
        return empty
    return schemas, channels, sorted(chunks)


def _resync(data: bytes, start: int, chunk_offsets: list[int]) -> int | None:
    """Offset of the next chunk record at or after ``start``: from the summary, else searched.

    The search looks for a chunk record header naming zstd or lz4 compression; a false match
    fails the chunk's CRC and is skipped by the caller like any damaged chunk.
    """
    later = [o for o in chunk_offsets if o >= start]
    if later or chunk_offsets:
        return later[0] if later else None
    found = []
    for name in _CHUNK_COMPRESSIONS:
        at = data.find(name, start + _CHUNK_COMPRESSION_AT)
        while at >= 0 and data[at - _CHUNK_COMPRESSION_AT] != 0x06:   # not a chunk opcode
            at = data.find(name, at + 1)
        if at >= 0:
            found.append(at - _CHUNK_COMPRESSION_AT)
    return min(found) if found else None


def _chunk_records(chunk: Chunk) -> list:
    """The records of a chunk after decompression and its CRC check (raises if damaged).

    A CRC of 0 means the writer computed none (MCAP spec): such a chunk is not checked.
    """
    if chunk.uncompressed_size > MAX_CHUNK_BYTES:
        raise ValueError(f'uncompressed size {chunk.uncompressed_size} implausible')
    return breakup_chunk(chunk, validate_crc=True)


def _scan_file(path: pathlib.Path, topics: set[str] | None, scan: _Scan) -> None:
    """Read one MCAP file into ``scan``: skip and name damaged chunks, never raise."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        scan.problems.append(f'{path}: unreadable ({exc})')
        return
    scan.digests.append(hashlib.sha256(data).hexdigest())
    if not data.startswith(_MAGIC):
        scan.problems.append(f'{path}: not an MCAP file (no MCAP magic at its start)')
        return
    summary_schemas, summary_channels, chunk_offsets = _summary(data, str(path), scan.problems)
    schemas = {i: s.name for i, s in summary_schemas.items()}
    channel_ids: dict[int, str] = {}
    unknown = [0]

    def channel(record: Channel) -> None:
        channel_ids[record.id] = record.topic
        if record.topic not in scan.channels:
            scan.channels[record.topic] = {
                'type': schemas.get(record.schema_id, ''),
                'encoding': record.message_encoding, 'metadata': dict(record.metadata)}

    for record in summary_channels.values():
        channel(record)

    def take(record) -> None:
        if isinstance(record, Schema):
            schemas[record.id] = record.name
        elif isinstance(record, Channel):
            channel(record)
        elif isinstance(record, Message):
            topic = channel_ids.get(record.channel_id)
            if topic is None:
                unknown[0] += 1
            elif topics is None or topic in topics:
                scan.messages.append(RawMessage(topic, scan.channels[topic]['type'],
                                                record.data, record.log_time,
                                                record.publish_time))

    stream = io.BytesIO(data)
    position, seen_end, damaged, chunk_number = len(_MAGIC), False, 0, 0
    while not seen_end:
        stream.seek(position)
        reader = StreamReader(stream, skip_magic=True, emit_chunks=True,
                              record_size_limit=len(data))
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    chunk_number += 1
                    try:
                        records = _chunk_records(record)
                    except Exception as exc:  # noqa: BLE001 - any damage skips the chunk only
                        damaged += 1
                        scan.problems.append(
                            f'{path}: chunk {chunk_number} at byte {position} (log time '
                            f'{record.message_start_time}..{record.message_end_time}) damaged '
                            f'({type(exc).__name__}): skipped')
                        records = []
                    for inner in records:
                        take(inner)
                else:
                    take(record)
                if isinstance(record, DataEnd) and record.data_section_crc not in (
                        0, zlib.crc32(data[:position])):
                    damaged += 1
                    scan.problems.append(f'{path}: data section CRC mismatch (damage outside '
                                         f'the message chunks or in a skipped record)')
                position = stream.tell()
                if isinstance(record, (DataEnd, Footer)):
                    seen_end = True
                    break
            else:
                break
        except Exception as exc:  # noqa: BLE001 - damaged framing: continue at the next chunk
            following = _resync(data, position + 1, chunk_offsets)
            if following is None and isinstance(exc, EndOfFile):
                break   # truncated: reported below
            damaged += 1
            scan.problems.append(
                f'{path}: damaged record at byte {position} ({type(exc).__name__}); '
                + ('continued at the next chunk' if following is not None else
                   'nothing after it is readable'))
            if following is None:
                break
            position = following
    if unknown[0]:
        scan.problems.append(f'{path}: {unknown[0]} messages of a channel whose record was lost '
                             f'(damaged chunk, no usable summary): dropped')
    if damaged:
        scan.truncated = True
    if not seen_end:
        scan.truncated = True
        scan.problems.append(f'{path}: truncated (no data end / footer); read what is intact')
    elif data[-len(_MAGIC):] != _MAGIC:
        scan.truncated = True
        scan.problems.append(f'{path}: truncated after its data section (no footer); every '
                             f'chunk read')


def scan_bag(path: str | os.PathLike, topics=None) -> _Scan:
    """Channels and raw messages of every MCAP file of a bag, in file order.

    Raises FileNotFoundError for a missing path, nothing else. A file whose bytes equal an
    earlier file's of the same bag is named and skipped.
    """
    files = mcap_files(path)
    scan = _Scan()
    if not files:
        scan.problems.append(f'{path}: no .mcap file in the bag directory')
    wanted = None if topics is None else set(topics)
    for file in files:
        before = list(scan.digests)
        sub = _Scan(channels=scan.channels, digests=scan.digests)
        _scan_file(file, wanted, sub)
        if sub.digests[len(before):] and sub.digests[-1] in before:
            scan.problems.append(f'{file}: the same bytes as an earlier file of the bag: '
                                 f'skipped')
            continue
        scan.messages += sub.messages
        scan.problems += sub.problems
        scan.truncated = scan.truncated or sub.truncated
    return scan


def iter_raw(path: str | os.PathLike, topics=None) -> Iterator[RawMessage]:
    """Yield the bag's serialized messages in file order (see :func:`scan_bag`)."""
    yield from scan_bag(path, topics).messages


def iter_messages(path: str | os.PathLike, topics=None) -> Iterator[tuple[str, object, int]]:
    """Yield ``(topic, message, log_time_ns)`` deserialised, in file order."""
    for raw in iter_raw(path, topics):
        yield raw.topic, deserialize_message(raw.data, message_types.message_class(
            raw.type_name)), raw.log_time


def bag_digest(path: str | os.PathLike) -> str:
    """SHA-256 over the bytes of a bag's MCAP files (equal for a copy of the bag)."""
    digest = hashlib.sha256()
    for file in mcap_files(path):
        with open(file, 'rb') as stream:
            while block := stream.read(1 << 20):
                digest.update(block)
    return digest.hexdigest()


def _flight_key(flight: FlightRecord) -> tuple:
    return (flight.flight_id, repr(flight.markers), flight.t_ns.tobytes(),
            flight.state.tobytes(), flight.thrust.tobytes())


def read_bags(paths: list[str | os.PathLike]) -> list[BagContents]:
    """:func:`read_bag` for each path; a bag or a flight given twice is counted once.

    A bag whose MCAP bytes equal an earlier one's (the same path twice, a copy, a directory
    and its file) is not read again: its contents have no flights and one problem naming the
    first. A flight equal to one of an earlier bag (same id, markers, stamps, states and
    thrusts; e.g. a reindexed copy) is dropped from the later bag with a problem line. Raises
    FileNotFoundError for a missing path, like read_bag.
    """
    out: list[BagContents] = []
    seen_bags: dict[str, str] = {}
    seen_flights: dict[tuple, str] = {}
    for path in paths:
        name = str(path)
        digest = bag_digest(path)
        if digest in seen_bags:
            out.append(BagContents(path=name, flights=[], topic_counts={}, problems=[
                f'{name}: the same bag as {seen_bags[digest]} (duplicate): its flights are '
                f'counted once']))
            continue
        seen_bags[digest] = name
        contents = read_bag(path)
        kept = []
        for flight in contents.flights:
            key = _flight_key(flight)
            if key in seen_flights:
                contents.problems.append(f'{name}: flight {flight.flight_id} duplicates a '
                                         f'flight of {seen_flights[key]}: counted once')
            else:
                seen_flights[key] = name
                kept.append(flight)
        contents.flights = kept
        out.append(contents)
    return out


def controller_of_status(values: dict) -> dict | None:
    """The controller a controller_status names (bags before the law plug-ins: p1, p2)."""
    controller = law_from_status(values)
    if controller is not None:
        return controller
    p1, p2 = values.get('p1'), values.get('p2')
    if isinstance(p1, (int, float)) and isinstance(p2, (int, float)):
        try:
            return describe_law(law_from_spec(poles_spec(p1, p2)))
        except ValueError:
            return None
    return None


def _runs(stamped: list[tuple[int, int, object]]) -> list[list[tuple[int, int, object]]]:
    """Split ``(log_time, stamp_ns, value)`` (topic order) into runs restarting at stamp 0."""
    runs: list[list] = []
    for item in stamped:
        if runs and item[1] == runs[-1][-1][1] and item[2] == runs[-1][-1][2]:
            continue   # the same message again (the sim resends the state t_0 until answered)
        if not runs or item[1] == 0 or item[1] <= runs[-1][-1][1]:
            runs.append([])
        runs[-1].append(item)
    return runs


@dataclass
class _Marker:
    log_time: int
    values: dict


def _assign(runs: list[list], windows: list[tuple[int, int]]) -> list[list]:
    """Give every run to the flight whose window [start - slack, end + slack] holds it."""
    assigned: list[list] = [[] for _ in windows]
    for run in runs:
        first, last = run[0][0], run[-1][0]
        best, best_overlap = None, -1
        for i, (lo, hi) in enumerate(windows):
            overlap = min(last, hi) - max(first, lo)
            if first >= lo - MATCH_SLACK_NS and overlap > best_overlap:
                best, best_overlap = i, overlap
        if best is not None and first <= windows[best][1] + MATCH_SLACK_NS:
            assigned[best].extend(run)
    return assigned


def _flight_windows(starts: list[_Marker], ends: list[_Marker]) -> list[tuple[int, int]]:
    """Receive-time window of each flight: its start marker to its end (or the next start)."""
    windows = []
    for i, start in enumerate(starts):
        end = ends[i].log_time if ends[i] is not None else (
            starts[i + 1].log_time - 1 if i + 1 < len(starts) else np.iinfo(np.int64).max)
        windows.append((start.log_time, end))
    return windows


def _pair_runs(runs: list[list], starts: list[_Marker], ends: list, problems: list[str],
               name: str, topic: str) -> list[list]:
    """States or thrusts of each flight: in order when counts agree, else by receive time."""
    if len(runs) == len(starts):
        return runs
    if runs:
        problems.append(f'{name}: {len(runs)} {topic} runs for {len(starts)} flight_start '
                        f'markers: matched by receive time')
    windows = _flight_windows(starts, ends)
    return _assign(runs, windows)


def _flight_context(path_items: list, design_items: list, controller_items: list,
                    knot_items: list, start_ns: int) -> dict:
    """Reference, its knots, design metrics and controller in force at a flight's start.

    The reference is the newest-issued Path received before the start (a latched Path that
    DDS delivers again late has an older issue stamp and loses); design metrics and controller
    status are the latest received before the start that name that Path's digest (else the
    latest at all).
    """
    paths = [m for t, m in path_items if t <= start_ns]
    reference = max(paths, key=interface.path_issued_ns) if paths else None
    try:
        digest = interface.path_digest(reference) if reference is not None else None
    except ValueError:
        digest = None

    def latest(items, matches):
        before = [v for t, v in items if t <= start_ns]
        chosen = [v for v in before if matches(v)]
        return chosen[-1] if chosen else (before[-1] if before else None)

    design = latest(design_items, lambda d: str(d.get('reference_digest')) == digest)
    status = latest(controller_items, lambda p: p[1] == digest)
    issued = interface.path_issued_ns(reference) if reference is not None else None
    knots = [k for t, (stamp, k) in knot_items if t <= start_ns and stamp == issued]
    return {'reference': reference, 'design': design,
            'controller': None if status is None else status[0],
            'knots': knots[-1] if knots else None}


def _unique_stamps(items: list) -> list:
    """Drop repeated stamps (a resent state t_0 or a redelivered command), keeping the first."""
    out = []
    for item in items:
        if not out or item[1] != out[-1][1]:
            out.append(item)
    return out


def _build_flight(path: str, start: _Marker, end: _Marker | None, states: list, thrusts: list,
                  context: dict, problems: list[str]) -> FlightRecord | None:
    flight_id = start.values.get('flight_id')
    label = f'{path}: flight {flight_id}'
    if end is None:
        problems.append(f'{label} has no flight_end marker: skipped')
        return None
    status = str(end.values.get('status', 'ok'))
    if status != 'ok':
        problems.append(f'{label} ended with status {status!r}: skipped')
        return None
    reference, design, controller = (context['reference'], context['design'],
                                     context['controller'])
    if reference is None:
        problems.append(f'{label} has no reference Path before its flight_start: skipped')
        return None
    if controller is None:
        problems.append(f'{label} has no controller status (law) before its flight_start: '
                        f'skipped')
        return None
    if design is None:
        problems.append(f'{label} has no design metrics before its flight_start: design empty')
        design = {}
    steps = end.values.get('steps', start.values.get('steps'))
    if not isinstance(steps, int) or steps < 1:
        problems.append(f'{label}: markers give no valid steps count ({steps!r}): skipped')
        return None
    states = _unique_stamps(sorted(states, key=lambda item: item[1]))
    thrusts = _unique_stamps(sorted(thrusts, key=lambda item: item[1]))
    if states and len(thrusts) == steps + 1 and thrusts[-1][1] == states[-1][1]:
        thrusts = thrusts[:-1]   # the controller's reply to the final state: never applied
    if len(states) != steps + 1 or len(thrusts) != steps:
        problems.append(f'{label}: {len(states)} states and {len(thrusts)} thrusts for '
                        f'{steps} steps (expected {steps + 1} and {steps}): skipped')
        return None
    t_ns = np.array([s[1] for s in states], dtype=np.int64)
    thrust_t = np.array([u[1] for u in thrusts], dtype=np.int64)
    if np.any(np.diff(t_ns) <= 0) or not np.array_equal(thrust_t, t_ns[:-1]):
        problems.append(f'{label}: state stamps not increasing or thrust stamps differ from '
                        f'the state stamps: skipped')
        return None
    try:
        ref_t, ref_z = interface.path_to_reference(reference)
        state = np.array([interface.odometry_to_state(s[2]) for s in states])
        thrust = np.array([interface.joint_state_to_thrust(u[2]) for u in thrusts])
        rates = rates_from_knots(ref_t, ref_z, context['knots'])
    except ValueError as exc:
        problems.append(f'{label}: {exc}: skipped')
        return None
    return FlightRecord(flight_id=int(flight_id), bag=path, design=dict(design),
                        controller=dict(controller), reference_t_ns=ref_t,
                        reference_z=ref_z, t_ns=t_ns, state=state, thrust=thrust,
                        end_status=status, markers={'start': dict(start.values),
                                                    'end': dict(end.values)},
                        reference_rates=rates)


def read_bag(path: str | os.PathLike) -> BagContents:
    """Read every complete flight of a bag; never raises for a damaged bag.

    Raises FileNotFoundError if ``path`` does not exist. Everything else that is wrong (not
    MCAP, truncated, missing topics, markers without partner, inconsistent data) is a line in
    ``problems`` naming the file, and the intact flights are still returned.
    """
    name = str(path)
    scan = scan_bag(path)
    problems = list(scan.problems)
    contents = BagContents(path=name, flights=[], topic_counts={}, problems=problems,
                           truncated=scan.truncated)
    by_topic: dict[str, list[tuple[int, object]]] = {}
    counts: dict[str, int] = {}
    for raw in sorted(scan.messages, key=lambda m: m.log_time):
        if raw.topic not in _FLIGHT_TOPICS:
            counts[raw.topic] = counts.get(raw.topic, 0) + 1
            continue   # e.g. /clock: counted, not needed for the flights
        try:
            msg = deserialize_message(raw.data, message_types.message_class(raw.type_name))
        except Exception as exc:  # a damaged payload must not stop the read
            problems.append(f'{name}: a {raw.topic} message does not deserialise as '
                            f'{raw.type_name} ({exc}): dropped')
            continue
        by_topic.setdefault(raw.topic, []).append((raw.log_time, msg))
        counts[raw.topic] = counts.get(raw.topic, 0) + 1
    contents.topic_counts = counts
    if not scan.messages and not scan.channels:
        return contents
    for topic in [t for t in message_types.STUDY_TOPICS
                  if t in _FLIGHT_TOPICS and t not in message_types.OPTIONAL_TOPICS]:
        if not by_topic.get(topic):
            problems.append(f'{name}: no messages on {topic}')

    starts, ends_by_id = [], {}
    for log_time, msg in by_topic.get(interface.FLIGHT_EVENTS_TOPIC, []):
        marker = _Marker(log_time, interface.parse_status(msg))
        if msg.name == interface.FLIGHT_START:
            starts.append(marker)
        elif msg.name == interface.FLIGHT_END:
            ends_by_id.setdefault(marker.values.get('flight_id'), []).append(marker)
    ends = []
    for i, start in enumerate(starts):
        limit = starts[i + 1].log_time if i + 1 < len(starts) else None
        candidates = [e for e in ends_by_id.get(start.values.get('flight_id'), [])
                      if e.log_time >= start.log_time - MATCH_SLACK_NS
                      and (limit is None or e.log_time <= limit + MATCH_SLACK_NS)]
        ends.append(candidates[0] if candidates else None)
    if not starts and (by_topic.get(interface.STATE_TOPIC) or by_topic.get(
            interface.THRUST_TOPIC)):
        problems.append(f'{name}: states or thrusts but no flight_start marker')

    def stamped(topic):
        return [(t, interface.ns_from_time(m.header.stamp), m) for t, m in
                by_topic.get(topic, [])]

    state_runs = _pair_runs(_runs(stamped(interface.STATE_TOPIC)), starts, ends, problems,
                            name, interface.STATE_TOPIC)
    thrust_runs = _pair_runs(_runs(stamped(interface.THRUST_TOPIC)), starts, ends, problems,
                             name, interface.THRUST_TOPIC)
    design_items = [(t, interface.parse_status(m)) for t, m in
                    by_topic.get(interface.DESIGN_METRICS_TOPIC, [])]
    controller_items = []
    for t, m in by_topic.get(interface.CONTROLLER_STATUS_TOPIC, []):
        values = interface.parse_status(m)
        controller = controller_of_status(values)
        if controller is not None:
            controller_items.append((t, (controller, str(values.get('reference_digest', '')))))
    knot_items = []
    for t, m in by_topic.get(interface.REFERENCE_KNOTS_TOPIC, []):
        try:
            knot_items.append((t, (interface.ns_from_time(m.header.stamp),
                                   interface.trajectory_to_knots(m))))
        except ValueError as exc:
            problems.append(f'{name}: reference knots unusable ({exc}): dropped')
    path_items = by_topic.get(interface.REFERENCE_TOPIC, [])
    for i, start in enumerate(starts):
        context = _flight_context(path_items, design_items, controller_items, knot_items,
                                  start.log_time)
        flight = _build_flight(name, start, ends[i], state_runs[i] if i < len(state_runs)
                               else [], thrust_runs[i] if i < len(thrust_runs) else [],
                               context, problems)
        if flight is not None:
            contents.flights.append(flight)
    return contents
