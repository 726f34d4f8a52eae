"""The offline study: batched flights, refined best mu, closed-loop-optimal, Results 1-3."""
import math

from altitude_lqr.control_laws import rotor_thrusts
from altitude_lqr.gains import gains_from_poles
from altitude_lqr.law_registry import law_from_spec, poles_spec
from analysis.paper.frontier import analyse_controller, flight_metrics, group_by_controller
from analysis.paper.paper_results import evaluate_results
from analysis.study import offline_study
from analysis.study.sequence import bracket_around_best, search_best_mu
import numpy as np
from pareto_planner.reference import reference_samples
from pareto_planner.sweep import default_mus
import pytest

from quad_sim import closed_loop

POLES = ((-20.0, -200.0), (-50.0, -500.0))
SPECS = tuple(poles_spec(*p) for p in POLES)


def cid(poles):
    return law_from_spec(poles_spec(*poles)).controller_id


@pytest.fixture(scope='module')
def study():
    settings = offline_study.StudySettings(controllers=SPECS, mus=tuple(default_mus(21)))
    return settings, offline_study.run_offline_study(settings)


def _cost(poles, settings, mu):
    designer = offline_study.designer_for(settings.problem(law_from_spec(poles_spec(*poles))))
    _, z = reference_samples(designer.solve(mu))
    gains = gains_from_poles(*poles)
    return float(closed_loop.simulate(z, lambda s, r: rotor_thrusts(s, r, gains)).cost[0])


def test_batch_rows_fly_exactly_like_single_flights(study):
    settings, run = study
    rec = run.records[3]
    gains = gains_from_poles(*rec.poles)
    single = closed_loop.simulate(rec.reference_z, lambda s, r: rotor_thrusts(s, r, gains))
    assert np.array_equal(single.state[0], rec.state)
    assert np.array_equal(single.thrust[0], rec.thrust)


def test_every_flight_is_counted(study):
    settings, run = study
    sweep = settings.sweep_mus().size
    # sweep + refined best (off the sweep grid) + closed-loop optimal, per pole pair
    assert len(run.records) == len(POLES) * (sweep + 2)
    assert all(r.thrust.shape == (1000, 2) and r.state.shape == (1001, 6) for r in run.records)


def test_best_mu_is_a_refined_local_minimum(study):
    settings, run = study
    grid = settings.sweep_mus()
    for poles in POLES:
        mu = run.best_mu[cid(poles)]
        assert not np.any(np.isclose(grid, mu, rtol=1e-3)), 'best mu not refined off the grid'
        best = _cost(poles, settings, mu)
        # an independent check of the minimum: a relative step of 1e-3 either way costs more
        assert _cost(poles, settings, mu * (1 + 1e-3)) > best
        assert _cost(poles, settings, mu * (1 - 1e-3)) > best
        assert run.evaluations[cid(poles)] > 0


def test_search_precision_in_mu_on_flown_costs():
    # the search on directly flown costs: from a bracket of 1.4 in log mu, tol 1e-6 and 1e-8
    # agree on the best mu to better than 2e-6 relative
    settings = offline_study.StudySettings(controllers=SPECS[:1])
    bracket = (math.log(1000.0), math.log(4000.0))
    found = []
    for tol in (1e-6, 1e-8):
        costs = search_best_mu(lambda mu: _cost(POLES[0], settings, mu),
                                             bracket, tol)
        found.append(min(costs, key=costs.get))
    assert abs(found[0] / found[1] - 1.0) < 2e-6
    assert all(1000.0 < mu < 4000.0 for mu in found)


def test_search_locates_a_known_minimum_and_evaluates_each_mu_once():
    calls = []

    def cost(mu):
        calls.append(mu)
        return (math.log(mu) - 2.0) ** 2
    costs = search_best_mu(cost, (0.0, 5.0), 1e-7)
    best = min(costs, key=costs.get)
    assert abs(math.log(best) - 2.0) < 1e-6
    assert len(calls) == len(set(calls)) == len(costs)
    assert search_best_mu(cost, (1.0, 1.0 + 1e-9), 1e-6) == {}


def test_offline_search_matches_a_search_on_flown_costs(study):
    # the study's search costs candidates by superposition around the sweep's best flight;
    # the same search on flights straight through the simulator finds the same best mu. At
    # this (flattest) pair the cost changes by ~4e-13 over 1e-6 in mu, the round-off of one
    # flight, so the two searches may part in the last steps: they agree to a few 1e-6.
    settings, run = study
    poles = POLES[1]
    grid = settings.sweep_mus()
    sweep = [r for r in run.records if r.poles == poles][:grid.size]
    costs = np.array([flight_metrics(r).actual_J for r in sweep])
    flown = search_best_mu(lambda mu: _cost(poles, settings, mu),
                                         bracket_around_best(grid, costs),
                                         settings.search_tol)
    assert abs(min(flown, key=flown.get) / run.best_mu[cid(poles)] - 1.0) < 3e-6


def test_results_and_optimal_reference(study):
    _, run = study
    controllers = [analyse_controller(g)
                   for g in group_by_controller([flight_metrics(r) for r in run.records])]
    assert [c.poles for c in controllers] == list(POLES)
    results = evaluate_results(controllers)
    for key in ('result1', 'result2', 'result3'):
        assert results[key]['holds'], results[key]
        assert results[key]['min_neighbour_ratio'] > 1.0
    for c in controllers:
        assert c.best.mu == pytest.approx(run.best_mu[c.controller_id])
        assert c.optimal.actual_J < c.best.actual_J < c.head.actual_J


def test_a_sweep_of_mu_0_alone_has_nothing_to_search():
    settings = offline_study.StudySettings(controllers=SPECS[:1], mus=(0.0,), optimal=False)
    assert bracket_around_best(np.array([0.0]), np.array([1.0])) == (0.0, 0.0)
    run = offline_study.run_offline_study(settings)
    assert run.evaluations[cid(POLES[0])] == 0 and run.best_mu[cid(POLES[0])] == 0.0
    assert [r.design['mu'] for r in run.records] == [0.0]   # the sweep's flight is the best


def test_bad_mus_refused():
    with pytest.raises(ValueError, match='finite and >= 0'):
        offline_study.StudySettings(mus=(1.0, -2.0)).sweep_mus()
