"""``experiment``: the paper's whole study through the live graph (or ``--offline``).

Graph mode starts the planner, controller, sim and recorder as separate processes (the
executables ``ros2 run`` starts) on a reserved ROS domain and runs the study
(:func:`analysis.study.sequence.run_study`) on the live backend
(:mod:`analysis.study.graph_backend`): per
controller the mu sweep, a bounded scalar search of the least actual cost in log mu to
``--search-tol`` relative in mu (every evaluation a real flight), then the closed-loop-optimal
reference. It then analyses the bag(s) (:func:`analysis.outputs.analyze_cli.analyse`) and prints
where the report is. ``--offline`` runs the same study on the offline batch simulator.
Controllers are ``--controller law:name=value,...`` (repeatable) or ``--poles`` pairs of the
paper's law; default the paper's four.
"""
import argparse
import math
import os
import pathlib
import signal
import sys
import time

from altitude_lqr.law_registry import available_laws, law_from_spec, parse_pole_pairs
from pareto_planner.sweep import default_mus
from quad_sim.cli import OneLineParser

from analysis.outputs.analyze_cli import add_analysis_options, analyse
from analysis.study import offline_study
from analysis.study.sequence import PAPER_CONTROLLERS, StudySettings, pole_specs, run_study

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
    """Parse ``P1,P2[,P1,P2...]`` into pole pairs (the workspace's one pole-pair syntax)."""
    try:
        return parse_pole_pairs(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _controller(text: str) -> str:
    """Validate a controller SPEC ``law:name=value,...`` (the law is built and checked)."""
    try:
        return law_from_spec(text).spec
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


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
    parser = OneLineParser(
        prog='experiment', description='Run the Pareto-stiffness study (Shen & Tsuchiya): per '
        'controller the mu sweep, the best-mu search and the closed-loop-optimal reference, '
        'through the live ROS graph (default) or offline; then analyse and write the report.')
    parser.add_argument('--out', default='results',
                        help='output folder for bags, figures, CSVs, summary.json, report.md '
                        '(default: results)')
    parser.add_argument('--controller', type=_controller, action='append', metavar='SPEC',
                        dest='controllers',
                        help='a controller law:name=value,... (repeatable), e.g. '
                        'pid:kp=2160,ki=500,kd=118.8 or lqr_poles:p1=-20,p2=-200; laws: '
                        + ', '.join(available_laws()))
    parser.add_argument('--poles', type=_poles, metavar='P1,P2[,P1,P2...]',
                        help='shorthand for --controller lqr_poles:p1=P1,p2=P2 per pair, '
                        'written with "=" because they are negative: --poles=-10,-100')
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
    parser.set_defaults(default_controllers=tuple(
        defaults.get('controllers', PAPER_CONTROLLERS)))
    return parser


def controllers_of(args) -> tuple[str, ...]:
    """The SPECs to study: --controller and --poles in that order, else the defaults."""
    specs = list(args.controllers or [])
    specs += pole_specs(args.poles or [])
    return tuple(specs) if specs else tuple(args.default_controllers)


def settings_of(args) -> StudySettings:
    """The study settings of the command line (the mu list: --mus or --sweep-points)."""
    mus = tuple(args.mus) if args.mus else tuple(default_mus(args.sweep_points))
    return StudySettings(controllers=controllers_of(args), mus=mus,
                         search_tol=math.inf if args.no_search else args.search_tol,
                         optimal=not args.no_optimal)


def run_offline(args, out: pathlib.Path) -> dict:
    """The offline study and its analysis."""
    run = offline_study.run_offline_study(settings_of(args))
    print(f'experiment --offline: {len(run.records)} flights in {run.seconds:.3f} s')
    meta = {'source': 'offline', 'seconds': run.seconds,
            'best_mu_search': {cid: mu for cid, mu in run.best_mu.items()}}
    return analyse(run.records, out, meta, compare_estimators=not args.no_estimators,
                   graph_check=False)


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
            driver.spin_until(matched, match_timeout, 'the recorder to match the study streams')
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


def run_graph(args, out: pathlib.Path) -> dict:
    """Start the graph, fly the study, stop the graph, analyse the bag."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from analysis.bags.bag_reader import read_bag
    from analysis.graph.graph_launch import GraphProcesses, reserve_domain
    from analysis.study.graph_backend import GraphBackend, Progress
    from analysis.study.study_driver import StudyDriver
    config = _config_path()
    params = ['--params-file', str(config)] if config else []
    bag = out / 'bags' / 'study.mcap'
    bag.parent.mkdir(parents=True, exist_ok=True)
    if bag.exists():
        bag.unlink()
    start = time.monotonic()
    flying = 0.0
    flown_all = []
    settings = settings_of(args)
    laws = settings.laws()
    mus = settings.sweep_mus()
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
            driver.watchdog = graph.check_alive     # a dead process is named within 0.5 s
            try:
                driver.wait_for_graph()
                # one unrecorded warm-up flight: every DDS endpoint between sim and controller
                # is matched and every first call is paid before the recorder starts
                driver.configure(laws[0], mu=0.0)
                driver.fly()
                start_recorder(graph, driver, params, bag)
                driver.start_recording()
                per = len(mus) + (0 if args.no_optimal else 1)
                progress = Progress(per * len(laws))
                backend = GraphBackend(driver, progress)
                run = run_study(backend, settings, laws, log=lambda text: print(text,
                                                                                  flush=True))
                flown_all = backend.live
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
            'flights_per_second': len(flown_all) / flying if flying > 0 else None,
            'best_mu_search': dict(run.best_mu)}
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
    from analysis.paper.frontier import flight_metrics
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
        summary = run_offline(args, out) if args.offline else run_graph(args, out)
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
