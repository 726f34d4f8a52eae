"""``analyze`` on MCAP bags: equal to the offline analysis of the same flights; bad input."""
import json
import pathlib

from altitude_lqr.altitude_law import status_values
from analysis.bags import message_types
from analysis.bags.bag_writer import BagWriter
from analysis.outputs import analyze_cli
from analysis.paper.frontier import analyse_controller, flight_metrics, group_by_controller
from analysis.study import offline_study
from analysis.study.sequence import pole_specs
import pytest
from rclpy.serialization import serialize_message

from quad_sim import interface

POLES = ((-20.0, -200.0), (-50.0, -500.0))
MUS = (1.0, 1000.0, 1e5)


def write_bag(path: pathlib.Path, records, drop_end: set = frozenset(),
              skip_topics: tuple = ()) -> pathlib.Path:
    """A study bag as the recorder writes it, from offline flights."""
    writer = BagWriter(path)
    for topic, (cls, qos) in message_types.STUDY_TOPICS.items():
        if topic not in skip_topics:
            writer.add_topic(topic, message_types.type_name(cls), [qos])
    t = 1_000_000_000

    def put(topic, msg):
        nonlocal t
        t += 1000
        if topic not in skip_topics:
            writer.write(topic, serialize_message(msg), t)
    for rec in records:
        path_msg = interface.reference_to_path(rec.reference_t_ns * 1e-9, rec.reference_z)
        digest = interface.path_digest(path_msg)
        put(interface.CONTROLLER_STATUS_TOPIC, interface.status_message('controller_status', {
            **status_values(rec.law()), 'reference_digest': digest,
            'reference_poses': len(path_msg.poses)}))
        put(interface.DESIGN_METRICS_TOPIC, interface.status_message(
            'design_metrics', {**rec.design, 'reference_digest': digest}))
        put(interface.REFERENCE_TOPIC, path_msg)
        steps = rec.thrust.shape[0]
        put(interface.FLIGHT_EVENTS_TOPIC, interface.status_message(
            interface.FLIGHT_START, {'flight_id': rec.flight_id, 'steps': steps}))
        for k in range(steps + 1):
            put(interface.STATE_TOPIC, interface.state_to_odometry(rec.state[k], rec.t_ns[k]))
            if k < steps:
                put(interface.THRUST_TOPIC, interface.thrust_to_joint_state(
                    rec.thrust[k, 0], rec.thrust[k, 1], rec.t_ns[k]))
        if rec.flight_id not in drop_end:
            put(interface.FLIGHT_EVENTS_TOPIC, interface.status_message(interface.FLIGHT_END, {
                'flight_id': rec.flight_id, 'steps': steps, 'commands_used': steps,
                'stale_commands': 0, 'rejected_commands': 0, 'status': 'ok'}))
    writer.close()
    return path


@pytest.fixture(scope='module')
def flights():
    settings = offline_study.StudySettings(controllers=pole_specs(POLES), mus=MUS)
    return offline_study.run_offline_study(settings).records


@pytest.fixture(scope='module')
def good_bag(flights, tmp_path_factory):
    return write_bag(tmp_path_factory.mktemp('bags') / 'study.mcap', flights)


def _summary(out: pathlib.Path) -> dict:
    return json.loads((out / 'summary.json').read_text())


def test_analyze_equals_offline_engine(good_bag, flights, tmp_path, capsys):
    assert analyze_cli.main([str(good_bag), '--out', str(tmp_path), '--no-estimators']) == 0
    assert 'report:' in capsys.readouterr().out
    summary = _summary(tmp_path)
    assert summary['complete'] is True and summary['problems'] == []
    offline = {c.poles: c for c in (analyse_controller(g) for g in
                                    group_by_controller([flight_metrics(r) for r in flights]))}
    assert len(summary['controllers']) == 2
    for c in summary['controllers']:
        ref = offline[tuple(c['poles'])]
        assert c['flights'] == ref.flights == len(MUS) + 3
        for key, value in (('actual_J0', ref.head.actual_J), ('actual_E0', ref.head.actual_E),
                           ('actual_J_best', ref.best.actual_J), ('mu_best', ref.best.mu),
                           ('design_J_best', ref.best.J_design), ('spring_k', ref.spring.k),
                           ('spring_a', ref.spring.a)):
            assert c[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
        assert c['optimal_reference']['actual_J'] == pytest.approx(ref.optimal.actual_J,
                                                                   rel=1e-9)
    gvo = summary['graph_vs_offline']
    assert gvo['flights'] == len(flights) and gvo['max_cost_diff'] < 1e-9
    assert gvo['max_state_diff'] < 1e-12
    for name in ('report.md', 'front_p20_200.csv', 'front_p50_500.csv',
                 'fig06_fronts_p20_200.png', 'fig18_spring_constants.svg'):
        assert (tmp_path / name).is_file(), name


def test_not_mcap_named_and_nothing_written(tmp_path, capsys):
    bad = tmp_path / 'notes.mcap'
    bad.write_text('this is not an MCAP file\n' * 20)
    out = tmp_path / 'out'
    assert analyze_cli.main([str(bad), '--out', str(out)]) != 0
    err = capsys.readouterr().err
    assert str(bad) in err
    assert not (out / 'summary.json').exists()


def test_missing_file_named(tmp_path, capsys):
    assert analyze_cli.main([str(tmp_path / 'nope.mcap'), '--out', str(tmp_path)]) == 2
    assert 'nope.mcap: no such file' in capsys.readouterr().err


def test_bad_bag_skipped_good_bag_used(good_bag, tmp_path, capsys):
    bad = tmp_path / 'garbage.mcap'
    bad.write_bytes(b'\x89MCAP0\r\n' + b'\x00' * 100)
    code = analyze_cli.main([str(good_bag), str(bad), '--out', str(tmp_path / 'o'),
                             '--no-estimators', '--no-graph-check', '--no-figures'])
    assert code == 1
    summary = _summary(tmp_path / 'o')
    assert summary['complete'] is False
    assert any('garbage.mcap' in p for p in summary['problems'] + summary['skipped'])
    assert len(summary['controllers']) == 2
    assert 'garbage.mcap' in capsys.readouterr().err
    assert 'incomplete' in (tmp_path / 'o' / 'report.md').read_text()


def test_truncated_bag_uses_intact_flights(good_bag, tmp_path, capsys):
    data = good_bag.read_bytes()
    used_intact = 0
    for fraction in (0.3, 0.5, 0.55, 0.6):
        cut = tmp_path / f'cut_{fraction}.mcap'
        cut.write_bytes(data[:int(len(data) * fraction)])
        out = tmp_path / f'o_{fraction}'
        code = analyze_cli.main([str(cut), '--out', str(out), '--no-estimators',
                                 '--no-graph-check', '--no-figures'])
        assert code != 0
        if (out / 'summary.json').exists():
            summary = _summary(out)
            assert summary['complete'] is False
            assert any('truncated' in p for p in summary['problems'])
            flown = sum(c['flights'] for c in summary['controllers'])
            assert 0 < flown < 2 * (len(MUS) + 3)
            used_intact += 1
        else:   # the reader gave up on this cut: the file is named, nothing is written
            assert str(cut) in capsys.readouterr().err
    assert used_intact >= 1


def test_flight_without_end_marker_skipped(flights, tmp_path):
    last = flights[-1].flight_id
    bag = write_bag(tmp_path / 'noend.mcap', flights, drop_end={last})
    code = analyze_cli.main([str(bag), '--out', str(tmp_path / 'o'), '--no-estimators',
                             '--no-graph-check', '--no-figures'])
    summary = _summary(tmp_path / 'o')
    assert code == 1 and summary['complete'] is False
    assert any(f'flight {last}' in p and 'flight_end' in p for p in summary['problems'])
    assert sum(c['flights'] for c in summary['controllers']) == len(flights) - 1


def test_missing_topic_named(flights, tmp_path):
    bag = write_bag(tmp_path / 'nometrics.mcap', flights[:4],
                    skip_topics=(interface.DESIGN_METRICS_TOPIC,))
    code = analyze_cli.main([str(bag), '--out', str(tmp_path / 'o'), '--no-estimators',
                             '--no-graph-check', '--no-figures'])
    assert code != 0
    summary_path = tmp_path / 'o' / 'summary.json'
    if summary_path.exists():
        summary = _summary(tmp_path / 'o')
        assert summary['complete'] is False
        assert any(interface.DESIGN_METRICS_TOPIC in p for p in summary['problems'])


def test_help_exits_zero(capsys):
    with pytest.raises(SystemExit) as exc:
        analyze_cli.main(['--help'])
    assert exc.value.code == 0
    assert '--out' in capsys.readouterr().out


def test_rosbag2_folder_accepted_and_a_bag_given_twice_counted_once(flights, tmp_path):
    folder = write_bag(tmp_path / 'rosbag2_study', flights)      # the recorder's layout
    assert (folder / 'metadata.yaml').is_file()
    out = tmp_path / 'out'
    code = analyze_cli.main([str(folder), str(folder), '--out', str(out), '--no-estimators',
                             '--no-figures'])
    summary = _summary(out)
    assert sum(c['flights'] for c in summary['controllers']) == len(flights)
    assert any('duplicate' in p for p in summary['problems'])
    assert code == 1 and summary['complete'] is False        # it says what it dropped
