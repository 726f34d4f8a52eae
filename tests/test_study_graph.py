"""A reduced study through the live graph, checked against rosbags and the offline engine.

``experiment`` starts planner, controller, sim and recorder as separate processes; the bag is
checked with the independent reader ``rosbags``, and ``analyze``'s numbers equal the offline
engine's for the same flights to 1e-9.
"""
import json
import pathlib
import re
import subprocess

from analysis.bags.bag_reader import read_bag
from analysis.graph.graph_launch import executable
from analysis.paper.frontier import (
    CLOSED_LOOP_OPTIMAL,
    analyse_controller,
    flight_metrics,
    group_by_controller,
)
from analysis.study import offline_study
from analysis.study.sequence import StudySettings
from pareto_planner.closed_loop_optimal import closed_loop_optimal
from pareto_planner.collocation import TrajectoryDesigner
import pytest
from rosbags.highlevel import AnyReader

from quad_sim import interface

MUS = ['100', '3000', '100000']
STEPS = 1000
#: the paper's law at two pairs, and the issue's PID and feed-forward controllers
STUDIES = {
    'paper': (['--poles=-20,-200,-50,-500'], ['front_p20_200.csv', 'front_p50_500.csv',
                                              'fig06_fronts_p20_200.png',
                                              'fig11_fronts_p50_500.svg']),
    'laws': (['--controller', 'pid:kp=2160,ki=500,kd=118.8',
              '--controller', 'lqr_feedforward:p1=-20,p2=-200'], []),
}


@pytest.fixture(scope='module', params=sorted(STUDIES))
def study(request, tmp_path_factory):
    out = tmp_path_factory.mktemp('study')
    cmd = [executable('analysis', 'experiment'), '--out', str(out), *STUDIES[request.param][0],
           '--mus', *MUS, '--search-tol', '0.05', '--no-estimators']
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    flown = int(re.search(r'(\d+) flights through the graph', proc.stdout).group(1))
    return out, flown, proc.stdout, request.param


def test_progress_and_report(study):
    out, flown, stdout, _ = study
    assert re.search(r'\[1/\d+, \d+ left, [\d.]+ s\]', stdout)
    assert f'[{flown}/{flown}, 0 left' in stdout
    assert f'report: {out / "report.md"}' in stdout
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['complete'] is True, summary['problems']
    assert summary['flights_flown'] == flown
    assert summary['driver_vs_bag_max_cost_diff'] == 0.0


def test_bag_opens_with_rosbags(study):
    out, flown, _, _ = study
    bag = out / 'bags' / 'study.mcap'
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types[interface.STATE_TOPIC] == 'nav_msgs/msg/Odometry'
        assert types[interface.THRUST_TOPIC] == 'sensor_msgs/msg/JointState'
        assert types[interface.REFERENCE_TOPIC] == 'nav_msgs/msg/Path'
        assert types[interface.FLIGHT_EVENTS_TOPIC] == 'diagnostic_msgs/msg/DiagnosticStatus'
        assert types[interface.DESIGN_METRICS_TOPIC] == 'diagnostic_msgs/msg/DiagnosticStatus'
        events = [c for c in reader.connections if c.topic == interface.FLIGHT_EVENTS_TOPIC]
        names = [reader.deserialize(raw, c.msgtype).name
                 for c, _, raw in reader.messages(connections=events)]
        assert names.count(interface.FLIGHT_START) == flown
        assert names.count(interface.FLIGHT_END) == flown
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts[interface.STATE_TOPIC] == flown * (STEPS + 1)
        thrust = [c for c in reader.connections if c.topic == interface.THRUST_TOPIC]
        stamps = [reader.deserialize(raw, c.msgtype).header.stamp
                  for c, _, raw in reader.messages(connections=thrust)]
    # per flight: one command per step t_0 .. t_999 (the controller's reply to the final
    # state t_1000 is never applied)
    applied = [s for s in stamps if s.sec == 0]
    assert len(applied) == flown * STEPS
    assert len(stamps) in (flown * STEPS, flown * (STEPS + 1))


def _offline_flights(records):
    """The same flights flown by the offline engine: designed again from mu and the law."""
    designs, laws = [], []
    designers = {}
    for rec in records:
        law = rec.law()
        if rec.controller_id not in designers:
            designers[rec.controller_id] = TrajectoryDesigner(StudySettings().problem(law))
        designer = designers[rec.controller_id]
        if rec.design['design'] == CLOSED_LOOP_OPTIMAL:
            designs.append(closed_loop_optimal(designer.problem, law, designer=designer))
        else:
            designs.append(designer.solve(float(rec.design['mu'])))
        laws.append(law)
    return offline_study.fly_designs(designs, laws)


def test_analyze_equals_offline_engine(study):
    out, flown, _, name = study
    contents = read_bag(out / 'bags' / 'study.mcap')
    assert len(contents.flights) == flown and contents.problems == []
    summary = json.loads((out / 'summary.json').read_text())
    groups = group_by_controller([flight_metrics(r) for r in _offline_flights(contents.flights)])
    offline = {c.controller_id: c for c in (analyse_controller(g) for g in groups)}
    expected = {'paper': [('lqr_poles', (-20.0, -200.0)), ('lqr_poles', (-50.0, -500.0))],
                'laws': [('lqr_feedforward', (-20.0, -200.0)), ('pid', None)]}[name]
    assert [(c['law'], c['poles'] and tuple(c['poles'])) for c in summary['controllers']] \
        == expected
    for c in summary['controllers']:
        ref = offline[c['controller_id']]
        assert c['flights'] == ref.flights
        for key, value in (('actual_J0', ref.head.actual_J), ('actual_E0', ref.head.actual_E),
                           ('design_J0', ref.head.J_design), ('mu_best', ref.best.mu),
                           ('actual_J_best', ref.best.actual_J),
                           ('actual_E_best', ref.best.actual_E),
                           ('design_J_best', ref.best.J_design), ('spring_k', ref.spring.k)):
            assert c[key] == pytest.approx(value, rel=1e-9), key
        assert c['optimal_reference']['actual_J'] == pytest.approx(ref.optimal.actual_J,
                                                                   rel=1e-9)
        # a refined best, not a sweep value
        assert c['mu_best'] not in [0.0] + [float(m) for m in MUS]
    gvo = summary['graph_vs_offline']
    assert gvo['flights'] == flown and gvo['max_cost_diff'] < 1e-9
    assert gvo['max_state_diff'] < 1e-9
    for file in ['report.md'] + STUDIES[name][1]:
        assert (out / file).is_file(), file


def test_experiment_help_and_bad_poles():
    exe = executable('analysis', 'experiment')
    ok = subprocess.run([exe, '--help'], capture_output=True, text=True, timeout=60)
    assert ok.returncode == 0 and '--search-tol' in ok.stdout and '--offline' in ok.stdout
    bad = subprocess.run([exe, '--poles=-20,5'], capture_output=True, text=True, timeout=60)
    assert bad.returncode != 0 and 'negative' in bad.stderr


@pytest.mark.parametrize('spec, reason', [
    ('nolaw:x=1', "unknown law 'nolaw'"),
    ('pid:kp=2160,kd=118.8', "missing parameter 'ki'"),
    ('pid:kp=2160,ki=500,kd=-1', 'kd=-1 is out of range'),
    ('pid:kp=2160;ki=5', 'is not a number'),
    ('pid:kp=1,ki=100,kd=0.01', 'closed loop unstable, poles [2.78959+5.02997j'),
])
def test_experiment_refuses_a_bad_controller_in_one_line(spec, reason):
    bad = subprocess.run([executable('analysis', 'experiment'), '--offline', '--controller',
                          spec], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2, bad.stderr
    assert bad.stderr.count('\n') == 1 and reason in bad.stderr, bad.stderr


def test_launch_file_parses():
    import ast
    share = pathlib.Path(executable('analysis', 'experiment')).parents[2] / 'share' / 'analysis'
    tree = ast.parse((share / 'launch' / 'study.launch.py').read_text())
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)
             and getattr(n.func, 'id', '') == 'Node']
    executables = sorted(kw.value.value for n in calls for kw in n.keywords
                         if kw.arg == 'executable')
    assert executables == ['controller', 'planner', 'recorder', 'sim']
