"""Figures: files exist and the plotted data are the analysis' numbers, non-trivial."""
from analysis.outputs import figures
from analysis.paper import offline_flights
from analysis.paper.frontier import analyse_controller, flight_metrics, group_by_controller
from analysis.study import offline_study
from analysis.study.sequence import pole_specs
import numpy as np
import pytest

POLES = ((-10.0, -100.0), (-20.0, -200.0), (-50.0, -500.0))


@pytest.fixture(scope='module')
def drawn(tmp_path_factory):
    out = tmp_path_factory.mktemp('figures')
    settings = offline_study.StudySettings(controllers=pole_specs(POLES),
                                           mus=tuple(np.geomspace(1e-2, 1e6, 13)))
    run = offline_study.run_offline_study(settings)
    controllers = [analyse_controller(g)
                   for g in group_by_controller([flight_metrics(r) for r in run.records])]
    law = settings.laws()[1]
    comparison = offline_flights.estimator_comparison(law, settings.problem(law),
                                                      settings.sweep_mus())
    records = {(r.bag, r.flight_id): r for r in run.records}
    return controllers, figures.all_figures(controllers, records, out, comparison)


def test_every_paper_figure_written(drawn):
    _, figs = drawn
    names = {pathlib_name for fig in figs.values() for pathlib_name in fig['files']}
    for stem in ('fig04_designed_trajectories', 'fig05_actual_trajectories',
                 'fig06_fronts_p20_200', 'fig07_pseudo_front_neck', 'fig08_best_p20_200',
                 'fig09_fronts_p10_100', 'fig11_fronts_p50_500', 'fig12_best_p10_100',
                 'fig14_best_p50_500', 'fig17_spring_geometry', 'fig18_spring_constants',
                 'beyond_closed_loop_optimal', 'beyond_estimators'):
        for ext in ('png', 'svg'):
            match = [n for n in names if n.endswith(f'/{stem}.{ext}')]
            assert match, f'{stem}.{ext} missing'
            with open(match[0], 'rb') as fh:
                assert len(fh.read()) > 5000


def test_trajectories_start_at_rest_and_designs_reach_the_target(drawn):
    _, figs = drawn
    designed, actual = figs['fig04']['data'], figs['fig05']['data']
    assert len(designed['z']) >= 4 and designed['mu'] == actual['mu']
    assert 0.0 in designed['mu']
    for z_d, z_a in zip(designed['z'], actual['z'], strict=True):
        assert abs(z_d[0]) < 1e-12 and z_d[-1] == pytest.approx(5.0, abs=1e-9)
        assert z_a[0] == 0.0 and 4.0 < z_a[-1] < 5.0    # no feed-forward: it lags
        assert np.max(np.abs(np.subtract(z_d, z_a))) > 0.05


def test_fronts_plot_the_analysis_numbers(drawn):
    controllers, figs = drawn
    for c in controllers:
        data = figs[f'fronts_{c.tag}']['data']
        assert np.array_equal(data['design'], c.design_front)
        assert np.array_equal(data['pseudo'], c.pseudo_front)
        assert len(data['mu']) == 15
        d = np.array(data['design'])
        assert d[-1, 0] > 2 * d[0, 0] and d[-1, 1] < 0.9 * d[0, 1]   # spans the trade-off
        best = figs[f'best_{c.tag}']['data']
        assert best['best'] == [c.best.J_design, c.best.E_design]


def test_neck_spring_and_k(drawn):
    controllers, figs = drawn
    neck = figs['fig07']['data']
    pseudo = np.array(neck['pseudo'])
    assert neck['best'][0] < pseudo[0, 0]          # the atypical neck: cost falls first
    spring = figs['fig17']['data']
    demo = figures.demo_controller(controllers)
    assert spring['two_b'] == pytest.approx(demo.head.actual_J)
    assert spring['a'] == pytest.approx(demo.head.actual_J - demo.best.actual_J)
    k = figs['fig18']['data']
    assert k['abs_lambda'] == [10.0, 20.0, 50.0]
    assert np.all(np.diff(k['k']) > 0)


def test_beyond_paper_figures(drawn):
    _, figs = drawn
    for entry in figs['optimal']['data']:
        assert entry['optimal'][0] < entry['best'][0]
    est = figs['estimators']['data']
    assert set(est) >= {'eq24', 'eq29', 'eq30'}
    e24, e29 = np.array(est['eq24']['E_design']), np.array(est['eq29']['E_design'])
    assert not np.allclose(e24[1:], e29[1:])        # the estimators differ...
    assert np.allclose(e24[1:], e29[1:], rtol=0.5)  # ...but not wildly at N = 60
