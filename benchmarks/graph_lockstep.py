#!/usr/bin/env python3
"""Benchmark of the sim + controller graph against a bare rclpy ping-pong, in one run.

(a) lockstep steps/s of the installed ``sim`` + ``controller`` executables (two processes),
    several 1 s flights (1000 steps), driven by a non-recording FlightClient; the time is the
    sim's own wall time of each flight (FLIGHT_END ``duration``);
(b) bare rclpy ping-pong of the same message types between two processes
    (benchmarks/pingpong_peer.py), 1000 round trips per round;
(a) and (b) alternate round by round so that both see the same machine load; the ratio of the
medians is printed (target >= 0.8);
(c) realtime mode over 10 s: period p50/p99/max, period error p50/p99/max and the count of
    steps without a fresh command, from the sim's FLIGHT_END marker;
(d) the offline core: one plant step and one closed-loop step (control law + plant step) for
    batch 1 and batch 400, level fast path against the general quadrature path (forced by
    q = 1e-300 in one flight), and one whole 1000-step flight.

Run after ``source install/setup.bash``:  python benchmarks/graph_lockstep.py
"""
import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

HERE = pathlib.Path(__file__).resolve().parent


def cpu_seconds(pids: list[int]) -> float:
    """User + system CPU seconds used so far by the processes ``pids`` (Linux /proc)."""
    total = 0
    for pid in pids:
        fields = pathlib.Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        total += int(fields[11]) + int(fields[12])
    return total / os.sysconf('SC_CLK_TCK')


def offline_core() -> None:
    """(d): cost of the offline core per step, fast level path vs general path."""
    import timeit

    import numpy as np

    from altitude_lqr import control_laws, gains
    from quad_sim import closed_loop, plant

    law = gains.gains_from_poles(-20.0, -200.0)

    def control(state, ref):
        return control_laws.rotor_thrusts(state, ref, law)

    print('offline core (per step; median of 5 repeats)')
    for batch in (1, 400):
        level = np.zeros((batch, 6))
        level[:, plant.Y] = 1.0
        general = level.copy()
        general[0, plant.Q] = 1e-300
        u = np.full(batch, 0.5 * plant.MASS * plant.GRAVITY + 0.1)
        rows = []
        for label, st in (('level fast path', level), ('general path', general)):
            n = 2000
            step = statistics.median(timeit.repeat(lambda st=st, u=u: plant.step(st, u, u),
                                                   number=n, repeat=5)) / n
            ref = np.full(batch, 1.5)
            both = statistics.median(timeit.repeat(
                lambda st=st, ref=ref: plant.step(st, *control(st, ref)), number=n,
                repeat=5)) / n
            rows.append((label, step, both))
        for label, step, both in rows:
            print(f'  batch {batch:3d} ({batch}, 6) array, {label:16s}: '
                  f'plant.step {1e6 * step:6.1f} us, '
                  f'control + step {1e6 * both:6.1f} us')
        refs = np.repeat((5.0 * np.arange(1001) * 1e-3)[None], batch, 0)
        flight = statistics.median(timeit.repeat(lambda refs=refs: closed_loop.simulate(
            refs, control), number=1, repeat=5))
        print(f'  batch {batch:3d} closed_loop.simulate, one 1000-step flight each: '
              f'{1e3 * flight:.1f} ms '
              f'({1e6 * flight / 1000:.1f} us per step, {1e9 * flight / 1000 / batch:.0f} ns '
              'per flight-step)')
    single = np.array([0.0, 1.0, 0.0, 0.0, 0.5, 0.0])
    n = 20000
    t_single = statistics.median(timeit.repeat(lambda: plant.step(single, 2.7, 2.7),
                                               number=n, repeat=5)) / n
    print(f'  one state, float thrusts (the sim node): plant.step {1e6 * t_single:.1f} us')


class PingPong:
    """The ping-pong driver process; run() flies one round of ``steps`` round trips."""

    def __init__(self, env: dict, steps: int) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, str(HERE / 'pingpong_peer.py'), 'drive', '--steps', str(steps),
             '--rounds', '0'], env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
            text=True)
        if self.proc.stdout.readline().strip() != 'ready':
            raise RuntimeError('ping-pong driver did not start')

    def run(self) -> float:
        """Steps per second of one round."""
        self.proc.stdin.write('go\n')
        self.proc.stdin.flush()
        result = json.loads(self.proc.stdout.readline())
        return result['steps'] / result['seconds']

    def close(self) -> None:
        """Stop the driver."""
        self.proc.stdin.close()
        self.proc.wait(10)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--rounds', type=int, default=20,
                        help='pairs of one 1 s graph flight (1000 steps) and one ping-pong '
                             'round of 1000 round trips, alternating (default 20)')
    parser.add_argument('--realtime-seconds', type=float, default=10.0,
                        help='duration of the realtime flight (default 10; 0 skips it)')
    parser.add_argument('--offline-only', action='store_true',
                        help='run only (d), the offline core timings (no graph)')
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.realtime_seconds < 0:
        parser.error('--rounds must be >= 1, --realtime-seconds >= 0')
    offline_core()
    if args.offline_only:
        return 0

    from analysis.graph.flight_client import FlightClient
    from analysis.graph.graph_launch import GraphProcesses, reserve_domain
    import numpy as np
    import rclpy

    t = np.arange(1001) * 1e-3
    ramp = 5.0 * t
    graph_rates, pp_rates = [], []
    cpu = {'sim': 0.0, 'controller': 0.0, 'echo': 0.0, 'drive': 0.0}
    with reserve_domain() as domain:
        os.environ.update({k: v for k, v in domain.env({}).items() if k.startswith('ROS_')})
        env = domain.env()
        logs = tempfile.mkdtemp(prefix='graph_bench_')
        rclpy.init()
        client = FlightClient('bench_client', record=False)
        echo = subprocess.Popen([sys.executable, str(HERE / 'pingpong_peer.py'), 'echo'],
                                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        pingpong = PingPong(env, 1000)
        try:
            with GraphProcesses(env, logs) as graph:
                graph.start('sim', 'quad_sim', 'sim')
                graph.start('controller', 'altitude_lqr', 'controller')
                client.wait_for_graph()
                digest = client.publish_reference(t, ramp)
                client.wait_controller(digest)
                client.fly()  # warm-up
                pingpong.run()
                pids = {'sim': graph.procs['sim'].pid,
                        'controller': graph.procs['controller'].pid,
                        'echo': echo.pid, 'drive': pingpong.proc.pid}
                for _ in range(args.rounds):
                    # alternate flight by flight: both see the same machine load
                    before = {k: cpu_seconds([pid]) for k, pid in pids.items()}
                    end = client.fly().end
                    assert end['status'] == 'ok' and end['stale_commands'] == '0', end
                    graph_rates.append(int(end['steps']) / float(end['duration']))
                    middle = {k: cpu_seconds([pid]) for k, pid in pids.items()}
                    pp_rates.append(pingpong.run())
                    after = {k: cpu_seconds([pid]) for k, pid in pids.items()}
                    for k in ('sim', 'controller'):
                        cpu[k] += middle[k] - before[k]
                    for k in ('echo', 'drive'):
                        cpu[k] += after[k] - middle[k]
                graph.check_alive()
            pingpong.close()
            rt = None
            if args.realtime_seconds > 0:
                with GraphProcesses(env, logs + '/rt') as graph:
                    graph.start('sim', 'quad_sim', 'sim', ros_args=[
                        '-p', 'mode:=realtime', '-p', f'flight_duration:={args.realtime_seconds}'])
                    graph.start('controller', 'altitude_lqr', 'controller')
                    client.wait_for_graph()
                    time.sleep(0.5)
                    rt = client.fly(timeout=args.realtime_seconds * 3 + 30).end
        finally:
            echo.terminate()
            echo.wait(10)
            client.close()
            rclpy.try_shutdown()

    g, p = statistics.median(graph_rates), statistics.median(pp_rates)
    print('lockstep round trips (state out, command back), two processes, EventsExecutor')
    print(f'  graph sim+controller : median {g:8.0f} steps/s  '
          f'(min {min(graph_rates):.0f}, max {max(graph_rates):.0f}, n={len(graph_rates)})')
    print(f'  bare rclpy ping-pong : median {p:8.0f} steps/s  '
          f'(min {min(pp_rates):.0f}, max {max(pp_rates):.0f}, n={len(pp_rates)})')
    steps = 1000 * args.rounds
    per = {k: 1e6 * v / steps for k, v in cpu.items()}
    print(f'  CPU per step [us]: sim {per["sim"]:.0f} + controller {per["controller"]:.0f} = '
          f'{per["sim"] + per["controller"]:.0f};  ping-pong drive {per["drive"]:.0f} + echo '
          f'{per["echo"]:.0f} = {per["drive"] + per["echo"]:.0f}')
    pairs = sorted(a / b for a, b in zip(graph_rates, pp_rates, strict=True))
    print(f'  ratio graph / ping-pong: {g / p:.2f} (medians; target >= 0.8), paired flight by '
          f'flight: median {statistics.median(pairs):.2f}, quartiles '
          f'{pairs[len(pairs) // 4]:.2f} .. {pairs[(3 * len(pairs)) // 4]:.2f}')
    if rt is not None:
        steps = int(rt['steps'])
        stale = int(rt['stale_commands'])
        print(f'realtime mode, {args.realtime_seconds:g} s ({steps} steps, status {rt["status"]})')
        print(f'  period p50/p99/max       : {float(rt["period_p50_ms"]):.3f} / '
              f'{float(rt["period_p99_ms"]):.3f} / {float(rt["period_max_ms"]):.3f} ms')
        print(f'  period error p50/p99/max : {float(rt["period_error_p50_ms"]):.3f} / '
              f'{float(rt["period_error_p99_ms"]):.3f} / '
              f'{float(rt["period_error_max_ms"]):.3f} ms')
        print(f'  steps without a fresh command: {stale} ({100.0 * stale / steps:.2f} %)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
