"""What a bag needs to know about a ROS message type: class, full definition, hash, QoS.

rosbag2 conventions (rosbag2_storage_mcap, metadata version 9, as Jazzy writes them):

- schema name ``pkg/msg/Type``, schema encoding ``ros2msg``, message encoding ``cdr``;
- schema data: the type's ``.msg`` text followed by every nested type's text, each after a
  line of 80 ``=`` and a line ``MSG: pkg/Type`` (the layout rosbag2 and Foxglove parse);
- channel metadata ``offered_qos_profiles``: a YAML list of QoS profiles with the policies as
  lower-case names (``keep_last``, ``reliable``, ``transient_local``, ...), and
  ``topic_type_hash`` (the RIHS01 type hash shipped next to the ``.msg`` file).

The ``.msg``/``.json`` files come from ``<prefix>/share/<pkg>/msg/`` (ament index). This module
imports message packages and rclpy's QoS only; it holds no node.
"""
from functools import lru_cache
import importlib
import io
import json
import pathlib
import sys

from ament_index_python.packages import get_package_share_directory
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry, Path
from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
import yaml

from quad_sim import interface

SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
PROFILE = 'ros2'
SEPARATOR = '=' * 80

#: The study's topics: message class and the QoS their publishers offer (interface.py).
STUDY_TOPICS: dict[str, tuple[type, QoSProfile]] = {
    interface.STATE_TOPIC: (Odometry, interface.STREAM_QOS),
    interface.THRUST_TOPIC: (JointState, interface.STREAM_QOS),
    interface.CLOCK_TOPIC: (Clock, interface.CLOCK_QOS),
    interface.REFERENCE_TOPIC: (Path, interface.LATCHED_QOS),
    interface.DESIGN_METRICS_TOPIC: (DiagnosticStatus, interface.LATCHED_QOS),
    interface.CONTROLLER_STATUS_TOPIC: (DiagnosticStatus, interface.LATCHED_QOS),
    interface.FLIGHT_EVENTS_TOPIC: (DiagnosticStatus, interface.EVENTS_QOS),
    interface.REFERENCE_KNOTS_TOPIC: (JointTrajectory, interface.LATCHED_QOS),
}
#: Study topics a bag may lack (recorded by newer graphs only, or only used by some laws).
OPTIONAL_TOPICS = frozenset({interface.REFERENCE_KNOTS_TOPIC})

_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}


def type_name(msg_class: type) -> str:
    """Return the ``pkg/msg/Type`` name of a generated message class."""
    package = msg_class.__module__.split('.')[0]
    return f'{package}/msg/{msg_class.__name__}'


@lru_cache(maxsize=None)
def message_class(name: str) -> type:
    """Return the message class of ``pkg/msg/Type`` (or ``pkg/Type``); ValueError if unknown."""
    parts = name.split('/')
    if len(parts) not in (2, 3) or (len(parts) == 3 and parts[1] != 'msg'):
        raise ValueError(f'not a ROS 2 message type name: {name!r}')
    try:
        return getattr(importlib.import_module(f'{parts[0]}.msg'), parts[-1])
    except (ImportError, AttributeError) as exc:
        raise ValueError(f'message type {name!r} is not installed: {exc}') from None


@lru_cache(maxsize=None)
def _msg_dir(package: str) -> pathlib.Path:
    """``share/<package>/msg``: from the ament index, else next to the installed module."""
    candidates = []
    try:
        candidates.append(pathlib.Path(get_package_share_directory(package)))
    except (LookupError, ValueError):
        pass
    candidates.append(pathlib.Path(sys.prefix) / 'share' / package)
    module = importlib.import_module(package)
    for parent in pathlib.Path(module.__file__).resolve().parents:
        candidates.append(parent / 'share' / package)
    for candidate in candidates:
        if (candidate / 'msg').is_dir():
            return candidate / 'msg'
    raise FileNotFoundError(f'no share/{package}/msg directory with the .msg files found')


def _nested_types(package: str, text: str) -> list[str]:
    """Return ``pkg/Type`` of the non-primitive field types in a .msg text, in order."""
    found = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        tokens = line.split()
        field_type = tokens[0]
        if len(tokens) > 1 and ('=' in tokens[1] or tokens[2:3] == ['=']):
            continue  # constant: always a primitive
        base = field_type.split('[', 1)[0].split('<=', 1)[0]
        if base in _PRIMITIVES:
            continue
        if '/' not in base:
            base = f'{package}/{base}'
        pkg, _, name = base.rpartition('/')
        found.append(f'{pkg.split("/")[0]}/{name}')
    return found


@lru_cache(maxsize=None)
def message_definition(name: str) -> str:
    """Full ``ros2msg`` definition of ``pkg/msg/Type`` with its dependencies (rosbag2 layout)."""
    package, _, short = name.replace('/msg/', '/').partition('/')
    root = (_msg_dir(package) / f'{short}.msg').read_text()
    parts = [root.rstrip('\n')]
    seen = {f'{package}/{short}'}
    pending = _nested_types(package, root)
    while pending:
        dep = pending.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        dep_pkg, dep_name = dep.split('/')
        text = (_msg_dir(dep_pkg) / f'{dep_name}.msg').read_text()
        parts.append(f'{SEPARATOR}\nMSG: {dep}\n{text.rstrip(chr(10))}')
        pending.extend(_nested_types(dep_pkg, text))
    return '\n'.join(parts) + '\n'


@lru_cache(maxsize=None)
def type_hash(name: str) -> str:
    """RIHS01 type hash of ``pkg/msg/Type`` from its installed .json description ('' if none)."""
    package, _, short = name.replace('/msg/', '/').partition('/')
    try:
        data = json.loads((_msg_dir(package) / f'{short}.json').read_text())
    except (OSError, ValueError):
        return ''
    full = f'{package}/msg/{short}'
    for entry in data.get('type_hashes', []):
        if entry.get('type_name') == full:
            return str(entry.get('hash_string', ''))
    return ''


def _duration(value: Duration) -> dict:
    ns = int(value.nanoseconds)
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def qos_to_dict(qos: QoSProfile) -> dict:
    """One QoS profile as rosbag2 (metadata v9) writes it in ``offered_qos_profiles``."""
    return {
        'history': qos.history.name.lower(),
        'depth': int(qos.depth),
        'reliability': qos.reliability.name.lower(),
        'durability': qos.durability.name.lower(),
        'deadline': _duration(qos.deadline),
        'lifespan': _duration(qos.lifespan),
        'liveliness': qos.liveliness.name.lower(),
        'liveliness_lease_duration': _duration(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }


def qos_to_yaml(profiles: list[QoSProfile]) -> str:
    """The ``offered_qos_profiles`` string of a channel (a YAML list)."""
    stream = io.StringIO()
    yaml.safe_dump([qos_to_dict(p) for p in profiles], stream, default_flow_style=False,
                   sort_keys=False)
    return stream.getvalue().strip()


def _policy(enum, value):
    if isinstance(value, int):
        return enum(value)
    return enum[str(value).upper()]


def _parse_duration(value) -> Duration:
    if not isinstance(value, dict):
        return Duration()
    ns = int(value.get('sec', 0)) * 1_000_000_000 + int(value.get('nsec', 0))
    # rmw's "infinite" (2^63-1 ns or the older 2147483647 s / 4294967295 ns) means unset here
    return Duration() if ns >= 2**63 - 1 or value.get('sec', 0) >= 2147483647 else \
        Duration(nanoseconds=ns)


def qos_from_yaml(text: str) -> list[QoSProfile]:
    """Parse ``offered_qos_profiles`` (v9 names or older integer enums); ValueError if bad."""
    try:
        items = yaml.safe_load(text) if text else []
    except yaml.YAMLError as exc:
        raise ValueError(f'offered_qos_profiles is not YAML: {exc}') from None
    if not isinstance(items, list):
        raise ValueError('offered_qos_profiles is not a list of profiles')
    profiles = []
    for item in items:
        try:
            profiles.append(QoSProfile(
                history=_policy(HistoryPolicy, item['history']),
                depth=max(1, int(item['depth'])),
                reliability=_policy(ReliabilityPolicy, item['reliability']),
                durability=_policy(DurabilityPolicy, item['durability']),
                deadline=_parse_duration(item.get('deadline')),
                lifespan=_parse_duration(item.get('lifespan')),
                liveliness=_policy(LivelinessPolicy, item.get('liveliness', 0)),
                liveliness_lease_duration=_parse_duration(
                    item.get('liveliness_lease_duration')),
                avoid_ros_namespace_conventions=bool(
                    item.get('avoid_ros_namespace_conventions', False))))
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f'bad QoS profile in offered_qos_profiles: {exc!r}') from None
    return profiles
