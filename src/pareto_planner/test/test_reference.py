"""The reference handed on: consistent with the collocation, sampled at t_k = k*dt."""
import numpy as np
from pareto_planner.collocation import DesignProblem, TrajectoryDesigner
from pareto_planner.reference import reference_samples, sample_times
import pytest

from quad_sim import closed_loop, plant


@pytest.fixture(scope='module')
def design():
    return TrajectoryDesigner(DesignProblem()).solve(100.0)


def test_1khz_samples_are_the_simulators_sample_times(design):
    t, z = reference_samples(design)
    assert t.size == z.size == 1001
    # quad_sim's offline simulator stamps its samples k*dt
    flown = closed_loop.simulate(np.zeros((1, 3)), lambda s, r: (s[..., 0] * 0, s[..., 0] * 0))
    assert np.array_equal(t[:3], flown.t)
    assert np.array_equal(t, np.arange(1001) * plant.DT)
    assert t[-1] == 1.0 and z[0] == 0.0 and z[-1] == 5.0


def test_samples_follow_the_collocation_between_knots(design):
    t, z = reference_samples(design)
    # knots that fall on the 1 ms grid: t = k/60 with k a multiple of 3 (every 50 ms)
    for k in range(0, 61, 3):
        assert z[50 * k // 3] == pytest.approx(design.y[k], abs=1e-12)
    # velocity is linear between knots: the mid-step differences equal that interpolation
    # (steps that straddle a knot average a kinked velocity and are left out)
    mid = 0.5 * (t[1:] + t[:-1])
    seg = np.floor(t * 60 + 1e-9)
    inside = seg[1:] - seg[:-1] == 0
    inside[np.isclose(t[1:] * 60, np.round(t[1:] * 60))] = True
    assert inside.sum() > 900
    slope = np.diff(z) / np.diff(t)
    np.testing.assert_allclose(slope[inside], np.interp(mid, design.t, design.v)[inside],
                               rtol=0, atol=1e-9)


def test_other_rates_agree_on_shared_times(design):
    t4, z4 = reference_samples(design, 250.0)
    t1, z1 = reference_samples(design, 1000.0)
    assert t4.size == 251
    np.testing.assert_allclose(z4, z1[::4], rtol=0, atol=1e-12)


@pytest.mark.parametrize('rate', [0.0, -5.0, float('nan'), 0.5])
def test_bad_rates_are_refused(rate):
    with pytest.raises(ValueError, match='sample rate'):
        sample_times(1.0, rate)
