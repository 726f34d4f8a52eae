"""summary.json keys (issue 4), the front CSVs and report.md, from an offline analysis."""
import csv
import json

from analysis.outputs import report
from analysis.outputs.analyze_cli import analyse
from analysis.study import offline_study
from analysis.study.sequence import pole_specs
import pytest

POLES = ((-10.0, -100.0), (-30.0, -300.0))
CONTROLLER_KEYS = {'poles', 'lambda', 'k1', 'k2', 'design_J0', 'design_E0', 'actual_J0',
                   'actual_E0', 'mu_best', 'actual_J_best', 'actual_E_best', 'design_J_best',
                   'design_E_best', 'spring_a', 'spring_b', 'spring_k', 'optimal_reference',
                   'flights', 'results'}


@pytest.fixture(scope='module')
def analysed(tmp_path_factory):
    out = tmp_path_factory.mktemp('report')
    settings = offline_study.StudySettings(controllers=pole_specs(POLES),
                                           mus=(1.0, 10.0, 100.0, 1e3, 1e4, 1e5))
    run = offline_study.run_offline_study(settings)
    summary = analyse(run.records, out, {'source': 'offline'}, compare_estimators=False)
    return out, run, summary


def test_summary_keys_exactly_as_issue_4(analysed):
    out, run, summary = analysed
    on_disk = json.loads((out / 'summary.json').read_text())
    assert on_disk == summary
    assert {'estimator', 'knots', 'rate_hz', 'controllers', 'complete', 'problems'} <= set(
        on_disk)
    assert (on_disk['estimator'], on_disk['knots'], on_disk['rate_hz']) == ('eq29', 60, 1000.0)
    assert on_disk['complete'] is True and on_disk['problems'] == []
    for c in on_disk['controllers']:
        assert CONTROLLER_KEYS <= set(c)
        assert set(c['optimal_reference']) >= {'actual_J', 'actual_E'}
        assert set(c['results']) == {'result1', 'result2', 'result3'}
        assert all('holds' in r for r in c['results'].values())
        assert c['flights'] == 9   # mu = 0, six sweep values, the refined best, the optimum
        assert c['spring_b'] == pytest.approx(c['actual_J0'] / 2)
        assert c['spring_a'] == pytest.approx(c['actual_J0'] - c['actual_J_best'])
        assert c['mu_best'] == pytest.approx(run.best_mu[c['controller_id']], rel=1e-12)


def test_front_csv_per_controller(analysed):
    out, _, summary = analysed
    for c in summary['controllers']:
        with open(out / c['csv']) as fh:
            rows = list(csv.DictReader(fh))
        assert tuple(rows[0]) == report.CSV_COLUMNS
        assert len(rows) == c['sweep_points'] == 8
        mus = [float(r['mu']) for r in rows]
        assert mus == sorted(mus) and mus[0] == 0.0
        head = rows[0]
        assert float(head['actual_J']) == c['actual_J0']
        assert float(head['J_design']) == c['design_J0']


def test_report_shows_numbers_and_figures(analysed):
    out, _, summary = analysed
    text = (out / 'report.md').read_text()
    assert 'incomplete' not in text
    assert f'{summary["controllers"][0]["spring_k"]:.6g}' in text
    for key in ('result1', 'result2', 'result3'):
        assert f'**{key}**' in text
    for line in text.splitlines():
        if line.startswith('!['):
            assert (out / line.split('(')[1].rstrip(')')).is_file()


def test_incomplete_summary_says_so(analysed, tmp_path):
    _, run, _ = analysed
    summary = analyse(run.records[:5], tmp_path, {'source': 'offline'},
                      problems=['x.mcap: truncated'], skipped=['y.mcap: unreadable'],
                      compare_estimators=False, graph_check=False)
    assert summary['complete'] is False
    assert 'x.mcap: truncated' in summary['problems']
    assert summary['skipped'] == ['y.mcap: unreadable']
    assert 'incomplete' in (tmp_path / 'report.md').read_text()
    # strict JSON even where numbers are missing (no optimal flight: NaN -> null)
    loaded = json.loads((tmp_path / 'summary.json').read_text())
    assert loaded['controllers'][0]['optimal_reference']['actual_J'] is None
