"""``experiment``: the paper's whole study through the live graph (or ``--offline``).

Graph mode starts the planner, controller, sim and recorder as separate processes (the
executables ``ros2 run`` starts) on a reserved ROS domain, and drives them with
:class:`analysis.study_driver.StudyDriver`: per pole pair the mu sweep, a bounded scalar
search of the least actual cost in log mu to ``--search-tol`` relative in mu (every
evaluation a real flight), then the closed-loop-optimal reference. It then analyses the
bag(s) (:func:`analysis.analyze_cli.analyse`) and prints where the report is.
``--offline`` computes the same study with the vectorised offline simulator.
"""
import argparse
import math
import os
import pathlib
import signal
import sys
import time

import numpy as np

from analysis import offline_study
from analysis.analyze_cli import add_analysis_options, analyse
from analysis.offline_study import StudySettings

DEFAULT_CONFIG = 'study.yaml'


def _config_path() -> pathlib.Path | None:
    try:
        from ament_index_python.packages import get_package_share_directory
        path = pathlib.Path(get_package_share_directory('analysis')) / 'config' / DEFAULT_CONFIG
    except (ImportError, LookupError, ValueError):
        return None
    return path if path.is_file() else None


def load_defaults(path: pathlib.Path | None) -> dict:
    """The experiment's defaults from the study.yaml ``experiment`` section (may be empty)."""
    if path is None:
        return {}
    import yaml
    data = yaml.safe_load(path.read_text()) or {}
    return dict((data.get('experiment') or {}).get('ros__parameters') or {})


def _poles(text: str) -> list[tuple[float, float]]:
    """Parse ``P1,P2[,P1,P2...]`` into pole pairs (each finite and negative)."""
    try:
        flat = [float(v) for v in text.replace(' ', ',').split(',') if v]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'pole pairs {text!r} are not "P1,P2[,P1,P2...]" (e.g. -20,-200)') from None
    if not flat or len(flat) % 2:
        raise argparse.ArgumentTypeError(f'pole pairs {text!r} need an even number of values')
    if not all(math.isfinite(p) and p < 0.0 for p in flat):
        raise argparse.ArgumentTypeError(f'poles {text!r} must all be finite and negative')
    return [(flat[i], flat[i + 1]) for i in range(0, len(flat), 2)]


def _mu(text: str) -> float:
    try:
        mu = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'mu {text!r} is not a number') from None
    if not (math.isfinite(mu) and mu >= 0.0):
        raise argparse.ArgumentTypeError(f'mu {text!r} must be finite and >= 0')
    return mu


def _positive(kind):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'{text!r} is not a {kind.__name__}') from None
        if not value > 0:
            raise argparse.ArgumentTypeError(f'{text!r} must be > 0')
        return value
    return parse


def build_parser(defaults: dict) -> argparse.ArgumentParser:
    """The experiment's command line (defaults from study.yaml)."""
    flat = defaults.get('poles', [-10.0, -100.0, -20.0, -200.0, -30.0, -300.0, -50.0, -500.0])
    pairs = [(float(flat[i]), float(flat[i + 1])) for i in range(0, len(flat) - 1, 2)]
    parser = argparse.ArgumentParser(
        prog='experiment', description='Run the Pareto-stiffness study (Shen & Tsuchiya): per '
        'pole pair the mu sweep, the best-mu search and the closed-loop-optimal reference, '
        'through the live ROS graph (default) or offline; then analyse and write the report.')
    parser.add_argument('--out', default='results',
                        help='output folder for bags, figures, CSVs, summary.json, report.md '
                        '(default: results)')
    parser.add_argument('--poles', type=_poles, default=pairs, metavar='P1,P2[,P1,P2...]',
                        help='pole pairs to study, written with "=" because they are '
                        'negative: --poles=-10,-100,-20,-200 (default: the paper\'s four)')
    group = parser.add_mutually_exclusive_group()
    group.add_argument('--mus', nargs='+', type=_mu, metavar='MU',
                       help='explicit mu values of the sweep (mu = 0 is always added)')
    group.add_argument('--sweep-points', type=_positive(int),
                       default=int(defaults.get('sweep_points', 41)),
                       help='log-spaced sweep points from 1e-2 to 1e6 incl. mu = 0 (default 41)')
    parser.add_argument('--search-tol', type=_positive(float),
                        default=float(defaults.get('search_tol', 1e-6)),
                        help='relative precision in mu of the best-mu search (default 1e-6)')
    parser.add_argument('--no-search', action='store_true', help='skip the best-mu search')
    parser.add_argument('--no-optimal', action='store_true',
                        help='skip the closed-loop-optimal reference')
    parser.add_argument('--offline', action='store_true',
                        help='compute the study with the offline batch simulator (no graph)')
    add_analysis_options(parser)
    parser.add_argument('--timeout', type=_positive(float), default=30.0,
                        help='seconds to wait for any one graph event (default 30)')
    return parser


def sweep_mus(args) -> np.ndarray:
    """The sweep's mu values: --mus, or default_mus(--sweep-points); mu = 0 first."""
    from pareto_planner.sweep import default_mus
    mus = np.asarray(args.mus if args.mus else default_mus(args.sweep_points), dtype=float)
    return np.unique(np.concatenate([[0.0], mus]))


def run_offline(args, mus: np.ndarray, out: pathlib.Path) -> dict:
    """The offline study and its analysis."""
    settings = StudySettings(poles=tuple(args.poles), mus=tuple(mus), search_tol=args.search_tol,
                             optimal=not args.no_optimal)
    if args.no_search:
        settings.search_tol = math.inf
    run = offline_study.run_offline_study(settings)
    print(f'experiment --offline: {len(run.records)} flights in {run.seconds:.3f} s')
    return analyse(run.records, out, {'source': 'offline', 'seconds': run.seconds},
                   compare_estimators=not args.no_estimators, graph_check=False)


class Progress:
    """Runs done/left and elapsed time, one line per flight."""

    def __init__(self, total: int) -> None:
        self.total = total
        self.done = 0
        self.start = time.monotonic()

    def step(self, text: str, more: int = 0) -> None:
        """Count one run (``more`` adds to the expected total) and print a line."""
        self.done += 1
        self.total = max(self.total + more, self.done)
        print(f'[{self.done}/{self.total}, {self.total - self.done} left, '
              f'{time.monotonic() - self.start:.1f} s] {text}', flush=True)


def fly_controller(driver, poles, mus, args, progress: Progress) -> list:
    """Sweep, best-mu search and closed-loop-optimal flight of one pole pair (graph)."""
    flown = []
    costs = []
    for mu in mus:
        driver.configure(poles, mu=float(mu))
        f = driver.fly()
        flown.append(f)
        costs.append(f.metrics.actual_J)
        progress.step(f'poles {poles} mu {mu:.6g}: actual cost {f.metrics.actual_J:.9g}, '
                      f'error {f.metrics.actual_E:.6g}')
    if not args.no_search and len(mus) > 1:
        def cost(mu: float) -> float:
            driver.configure(poles, mu=mu)
            f = driver.fly()
            flown.append(f)
            progress.step(f'poles {poles} search mu {mu:.9g}: actual cost '
                          f'{f.metrics.actual_J:.12g}', more=1)
            return f.metrics.actual_J
        searched = offline_study.search_best_mu(
            cost, offline_study.bracket_around_best(np.asarray(mus), np.asarray(costs)),
            args.search_tol)
        best = min(searched, key=searched.get) if searched else math.nan
        print(f'poles {poles}: best mu {best:.9g} after {len(searched)} search flights',
              flush=True)
    if not args.no_optimal:
        driver.configure(poles, design='closed_loop_optimal')
        f = driver.fly()
        flown.append(f)
        progress.step(f'poles {poles} closed-loop-optimal: actual cost {f.metrics.actual_J:.9g}')
    return flown


def start_recorder(graph, driver, params: list[str], bag: pathlib.Path,
                   attempts: int = 3, match_timeout: float = 15.0) -> None:
    """Start the recorder and wait until its subscriptions are matched with the publishers.

    The recorder's own status names the publishers matched per topic; a graph-level
    subscriber count is not enough (seen once: the sim never matched a new recorder and the
    flight went unrecorded). An attempt whose streams do not match in ``match_timeout`` is
    stopped (nothing was flown yet, its bag holds only latched data) and started again.
    """
    from quad_sim import interface
    streams = (interface.STATE_TOPIC, interface.THRUST_TOPIC, interface.CLOCK_TOPIC,
               interface.FLIGHT_EVENTS_TOPIC)
    for attempt in range(1, attempts + 1):
        driver.recorder_status = None
        graph.start('recorder', 'analysis', 'recorder',
                    ros_args=params + ['-p', f'output:={bag}', '-p', 'status_period:=0.05'])

        def matched():
            st = driver.recorder_status
            return st is not None and all(
                int(st.get(f'publishers {topic}', 0)) >= 1 for topic in streams)
        try:
            driver.spin_until(matched, 'the recorder to match the study streams',
                              timeout=match_timeout)
            return
        except TimeoutError:
            graph.check_alive()
            status = driver.recorder_status
            graph.stop(labels=['recorder'])
            del graph.procs['recorder']
            if bag.exists():
                bag.unlink()   # latched messages only: no flight was flown while recording
            print(f'experiment: recorder attempt {attempt}: streams not matched within '
                  f'{match_timeout:g} s ({status}); restarting it', file=sys.stderr)
    raise TimeoutError(f'the recorder did not match the study streams in {attempts} attempts')


def run_graph(args, mus: np.ndarray, out: pathlib.Path) -> dict:
    """Start the graph, fly the study, stop the graph, analyse the bag."""
    from quad_sim.graph_launch import GraphProcesses, reserve_domain
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from analysis.bag_reader import read_bag
    from analysis.study_driver import StudyDriver
    config = _config_path()
    params = ['--params-file', str(config)] if config else []
    bag = out / 'bags' / 'study.mcap'
    bag.parent.mkdir(parents=True, exist_ok=True)
    if bag.exists():
        bag.unlink()
    start = time.monotonic()
    flying = 0.0
    flown_all = []
    with reserve_domain() as domain:
        os.environ.update({k: v for k, v in domain.env({}).items() if k.startswith('ROS_')})
        graph = GraphProcesses(domain.env(), out / 'logs')
        try:
            graph.start('planner', 'pareto_planner', 'planner', ros_args=params)
            graph.start('controller', 'altitude_lqr', 'controller', ros_args=params)
            graph.start('sim', 'quad_sim', 'sim', ros_args=params)
            # no rclpy signal handlers: Ctrl-C / SIGTERM raise KeyboardInterrupt here, so the
            # graph processes are always stopped by the finally clauses below
            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
            driver = StudyDriver(timeout=args.timeout, recorder=False)
            try:
                driver.wait_for_graph()
                # one unrecorded warm-up flight: every DDS endpoint between sim and controller
                # is matched and every first call is paid before the recorder starts
                driver.configure(tuple(args.poles[0]), mu=0.0)
                driver.fly()
                start_recorder(graph, driver, params, bag)
                driver.start_recording()
                per = len(mus) + (0 if args.no_optimal else 1)
                progress = Progress(per * len(args.poles))
                for poles in args.poles:
                    flown_all += fly_controller(driver, tuple(poles), mus, args, progress)
                flying = time.monotonic() - progress.start
            except TimeoutError:
                graph.check_alive()   # a dead process explains the timeout best
                raise
            finally:
                driver.close()
                rclpy.try_shutdown()
            graph.check_alive()
        finally:
            codes = graph.stop(timeout=20.0)
    if codes.get('recorder') != 0:
        raise RuntimeError(f'recorder exited with {codes.get("recorder")}: bag may be '
                           f'incomplete (log {out / "logs" / "recorder.log"})')
    seconds = time.monotonic() - start
    contents = read_bag(str(bag))
    problems = [f'{bag}: {p}' for p in contents.problems]
    meta = {'source': 'graph', 'bags': [str(bag)], 'seconds': seconds,
            'flying_seconds': flying, 'flights_flown': len(flown_all),
            'flights_per_second': len(flown_all) / flying if flying > 0 else None}
    live = {f.record.flight_id: f.metrics for f in flown_all}
    meta['driver_vs_bag_max_cost_diff'] = _driver_vs_bag(live, contents.flights)
    print(f'experiment: {len(flown_all)} flights through the graph in {flying:.1f} s '
          f'({meta["flights_per_second"]:.2f} flights/s; graph up to down {seconds:.1f} s); '
          f'analysing {bag}', flush=True)
    return analyse(contents.flights, out, meta, problems,
                   compare_estimators=not args.no_estimators,
                   graph_check=not args.no_graph_check)


def _driver_vs_bag(live: dict, records: list) -> float | None:
    """Largest |actual cost (driver, live) - actual cost (bag)| over the common flights."""
    from analysis.frontier import flight_metrics
    diffs = [abs(live[r.flight_id].actual_J - flight_metrics(r).actual_J)
             for r in records if r.flight_id in live]
    return max(diffs) if diffs else None


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``experiment``."""
    signal.signal(signal.SIGTERM, _terminate)
    defaults = load_defaults(_config_path())
    args = build_parser(defaults).parse_args(argv)
    out = pathlib.Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        mus = sweep_mus(args)
        summary = run_offline(args, mus, out) if args.offline else run_graph(args, mus, out)
    except KeyboardInterrupt:
        print('experiment: interrupted', file=sys.stderr)
        return 130
    except (RuntimeError, TimeoutError, ValueError, OSError) as exc:
        print(f'experiment: {exc}', file=sys.stderr)
        return 1
    state = 'complete' if summary['complete'] else 'INCOMPLETE (see summary.json problems)'
    print(f'experiment: analysis {state}; report: {out / "report.md"}')
    return 0 if summary['complete'] else 1


if __name__ == '__main__':
    sys.exit(main())
