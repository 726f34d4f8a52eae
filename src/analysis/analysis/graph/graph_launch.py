"""Start the graph's executables as separate processes on a private ROS domain.

Used by the system tests, the benchmarks, the scripts and the study driver, so that every
process that starts rclpy runs with its own ``ROS_DOMAIN_ID`` and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``. Domain ids are reserved with an exclusive file
lock, so concurrent runs on one machine never share a domain. No rclpy import here.
"""
import fcntl
import os
import pathlib
import signal
import subprocess
import tempfile
import time

_LOCK_DIR = pathlib.Path(tempfile.gettempdir()) / 'pareto_stiffness_domains'
#: Domain ids handed out (Fast DDS on Linux supports 0..232; stay in the conventional range).
DOMAIN_RANGE = range(11, 101)
_reservations = 0
#: Locks of the ids this process used: kept until it exits (see :func:`reserve_domain`).
_spent: list = []


class DomainReservation:
    """An exclusively locked ROS domain id; release() or process exit frees it."""

    def __init__(self, domain_id: int, handle) -> None:
        self.domain_id = domain_id
        self._handle = handle

    def env(self, base: dict | None = None) -> dict:
        """Return a copy of ``base`` (default os.environ) set up for this domain."""
        env = dict(os.environ if base is None else base)
        env['ROS_DOMAIN_ID'] = str(self.domain_id)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        env.setdefault('PYTHONUNBUFFERED', '1')
        return env

    def release(self) -> None:
        """Done with the domain id; it stays locked until this process exits.

        rclpy keeps a shut-down context's DDS participant (its latched samples, and endpoints
        a destroyed node leaves on the graph) alive until garbage collection, so a later
        graph on the same id, in this process or another, could hear them (seen: a leaked
        thrust publisher ended another graph's flights with command_conflict).
        """
        if self._handle is not None:
            _spent.append(self._handle)
            self._handle = None

    def __enter__(self) -> 'DomainReservation':
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def reserve_domain() -> DomainReservation:
    """Lock and return a ROS domain id no process on this machine holds or has used.

    An id stays locked until the process that reserved it exits (:meth:`release`), so no
    graph ever shares a domain with what an earlier one left behind.
    """
    _LOCK_DIR.mkdir(parents=True, exist_ok=True)
    global _reservations
    start = (os.getpid() + _reservations) % len(DOMAIN_RANGE)
    _reservations += 1
    ids = list(DOMAIN_RANGE)[start:] + list(DOMAIN_RANGE)[:start]
    for domain_id in ids:
        handle = open(_LOCK_DIR / f'{domain_id}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return DomainReservation(domain_id, handle)
    raise RuntimeError(f'no free ROS domain id in {DOMAIN_RANGE} (ids stay locked until the '
                       f'process that used them exits; this one holds {len(_spent)})')


def executable(package: str, name: str) -> str:
    """Path of an installed executable, ``<prefix>/lib/<package>/<name>`` (as ros2 run)."""
    from ament_index_python.packages import get_package_prefix
    path = pathlib.Path(get_package_prefix(package)) / 'lib' / package / name
    if not path.exists():
        raise FileNotFoundError(f'executable {name!r} of package {package!r} not found at {path}')
    return str(path)


class GraphProcesses:
    """A set of graph processes started with one environment; stopped with SIGINT on exit."""

    def __init__(self, env: dict, log_dir: str | os.PathLike | None = None) -> None:
        self.env = env
        self.log_dir = pathlib.Path(log_dir or tempfile.mkdtemp(prefix='graph_logs_'))
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, label: str, package: str, name: str, args: list[str] | None = None,
              ros_args: list[str] | None = None) -> subprocess.Popen:
        """Start ``package``'s executable ``name`` (ros2 run equivalent) as process ``label``."""
        cmd = [executable(package, name)] + list(args or [])
        if ros_args:
            cmd += ['--ros-args'] + list(ros_args)
        log = open(self.log_dir / f'{label}.log', 'w')
        proc = subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        self.procs[label] = proc
        return proc

    def log(self, label: str) -> str:
        """Return what process ``label`` printed so far."""
        path = self.log_dir / f'{label}.log'
        return path.read_text() if path.exists() else ''

    def check_alive(self) -> None:
        """Raise RuntimeError naming any process that already exited."""
        for label, proc in self.procs.items():
            if proc.poll() is not None:
                raise RuntimeError(f'process {label} exited with {proc.returncode}:\n'
                                   f'{self.log(label)[-3000:]}')

    def stop(self, timeout: float = 10.0, labels: list[str] | None = None) -> dict[str, int]:
        """SIGINT the processes (all, or ``labels``), then SIGKILL stragglers; exit codes."""
        chosen = {k: v for k, v in self.procs.items() if labels is None or k in labels}
        for proc in chosen.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout
        codes = {}
        for label, proc in chosen.items():
            try:
                codes[label] = proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                codes[label] = proc.wait()
        return codes

    def __enter__(self) -> 'GraphProcesses':
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
