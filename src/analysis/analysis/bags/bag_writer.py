"""Write serialized ROS 2 messages to an MCAP bag the way rosbag2 (storage ``mcap``) does.

Layout: a rosbag2 bag directory ``<path>/`` holding ``<name>_0.mcap`` and ``metadata.yaml``
(version 9, Jazzy), or a single file when ``path`` ends in ``.mcap``. The MCAP file has
profile ``ros2``, one ``ros2msg`` schema per type (full definition, see
:mod:`analysis.bags.message_types`), ``cdr`` channels with rosbag2's channel metadata
(``offered_qos_profiles``, ``topic_type_hash``), zstd- or lz4-compressed chunks, the message
and chunk indexes and a summary, plus a ``rosbag2`` metadata record at the end.

``write`` is a buffered append into the open chunk; a chunk is compressed and written when it
reaches ``chunk_size`` bytes or at :meth:`BagWriter.flush` (the recorder flushes on time, so a
killed process loses at most what arrived since the last flush). Chunks carry CRCs and the
data section a CRC too. ``close`` writes the open chunk, the summary and metadata.yaml. An
existing output is never overwritten. No rclpy import: the caller hands over bytes.
"""
import datetime
import io
import os
import pathlib

from mcap.writer import CompressionType, Writer
from rclpy.qos import QoSProfile
import yaml

from analysis.bags import message_types

METADATA_VERSION = 9
COMPRESSION = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
               'none': CompressionType.NONE}


def default_output(directory: str = '.', now: datetime.datetime | None = None) -> str:
    """``rosbag2_YYYY_MM_DD-HH_MM_SS`` (local time) in ``directory``, as ``ros2 bag record``."""
    stamp = (now or datetime.datetime.now()).strftime('%Y_%m_%d-%H_%M_%S')
    return str(pathlib.Path(directory) / f'rosbag2_{stamp}')


class BagWriter:
    """An open MCAP bag; register topics with :meth:`add_topic`, then :meth:`write`."""

    def __init__(self, path: str | os.PathLike, chunk_size: int = 1 << 20,
                 compression: str = 'zstd') -> None:
        if compression not in COMPRESSION:
            raise ValueError(f'compression must be one of {sorted(COMPRESSION)}, '
                             f'got {compression!r}')
        if chunk_size < 1024:
            raise ValueError(f'chunk_size must be at least 1024 bytes, got {chunk_size}')
        path = pathlib.Path(path)
        if path.exists() or path.is_symlink():
            full = ' and is not empty' if path.is_dir() and any(path.iterdir()) else ''
            raise FileExistsError(f'output {path} already exists{full} (never overwritten)')
        if path.suffix == '.mcap':
            self.directory = None
            self.mcap_path = path
            path.parent.mkdir(parents=True, exist_ok=True)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.mkdir()   # raises FileExistsError if another writer just created it
            self.directory = path
            self.mcap_path = path / f'{path.name}_0.mcap'
        self.path = str(path)
        self.compression = compression
        self._stream = open(self.mcap_path, 'xb')
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=COMPRESSION[compression], enable_data_crcs=True)
        self._writer.start(profile=message_types.PROFILE, library='pareto_stiffness analysis')
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._topics: dict[str, dict] = {}
        self.counts: dict[str, int] = {}
        self.unflushed = 0
        self.flushed = 0
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self.closed = False

    def add_topic(self, topic: str, type_name: str,
                  offered_qos: list[QoSProfile] | str) -> None:
        """Register ``topic`` of ``pkg/msg/Type`` with the QoS its publishers offer."""
        if topic in self._channels:
            raise ValueError(f'topic {topic} is already registered')
        message_types.message_class(type_name)  # refuse unknown types early
        if type_name not in self._schemas:
            definition = message_types.message_definition(type_name)
            self._schemas[type_name] = self._writer.register_schema(
                type_name, message_types.SCHEMA_ENCODING, definition.encode())
        qos_text = offered_qos if isinstance(offered_qos, str) else \
            message_types.qos_to_yaml(list(offered_qos))
        type_hash = message_types.type_hash(type_name)
        self._channels[topic] = self._writer.register_channel(
            topic, message_types.MESSAGE_ENCODING, self._schemas[type_name],
            {'offered_qos_profiles': qos_text, 'topic_type_hash': type_hash})
        self._topics[topic] = {'type': type_name, 'qos': qos_text, 'hash': type_hash}
        self.counts[topic] = 0

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message of a registered topic."""
        self._writer.add_message(self._channels[topic], log_time_ns, data,
                                 log_time_ns if publish_time_ns is None else publish_time_ns,
                                 self.counts[topic])
        self.counts[topic] += 1
        self.unflushed += 1
        if self.first_ns is None:
            self.first_ns = log_time_ns
        self.first_ns = min(self.first_ns, log_time_ns)
        self.last_ns = log_time_ns if self.last_ns is None else max(self.last_ns, log_time_ns)

    def flush(self) -> None:
        """Close the open chunk (if it holds a message) and hand it to the OS.

        After this, everything written so far survives the process being killed (not a power
        loss: no fsync); a file without footer is readable by :mod:`analysis.bags.bag_reader` and
        rewritten into a complete bag by ``reindex``.
        """
        if self.unflushed and not self.closed:
            self._writer.flush()
            self.flushed += self.unflushed
            self.unflushed = 0

    def metadata(self) -> dict:
        """rosbag2's ``metadata.yaml`` content (``rosbag2_bagfile_information``) for this bag."""
        start = self.first_ns or 0
        duration = (self.last_ns or 0) - start
        total = sum(self.counts.values())
        name = self.mcap_path.name
        return {'rosbag2_bagfile_information': {
            'version': METADATA_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': total,
            'topics_with_message_count': [
                {'topic_metadata': {
                    'name': topic, 'type': info['type'], 'serialization_format': 'cdr',
                    'offered_qos_profiles': yaml.safe_load(info['qos']) or [],
                    'type_description_hash': info['hash']},
                 'message_count': self.counts[topic]}
                for topic, info in self._topics.items()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [name],
            'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': total}],
            'custom_data': {},
            'ros_distro': 'jazzy',
        }}

    def close(self) -> None:
        """Write the open chunk, indexes, summary and metadata.yaml; safe to call twice."""
        if self.closed:
            return
        self.closed = True
        meta = self.metadata()
        stream = io.StringIO()
        yaml.safe_dump(meta['rosbag2_bagfile_information'], stream, sort_keys=False)
        self._writer.add_metadata('rosbag2', {'serialized_metadata': stream.getvalue()})
        self._writer.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self._stream.close()
        if self.directory is not None:
            tmp = self.directory / 'metadata.yaml.tmp'
            tmp.write_text(yaml.safe_dump(meta, sort_keys=False))
            tmp.replace(self.directory / 'metadata.yaml')

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc) -> None:
        self.close()
