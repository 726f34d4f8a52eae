"""Plant step of Eqs. (7)-(9) with zero-order-hold thrust: exactness and batch consistency."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from quad_sim import closed_loop, plant

DT = plant.DT
M, D, G = plant.MASS, plant.ARM, plant.GRAVITY


def test_altitude_channel_is_the_exact_discretisation_over_1000_steps():
    rng = np.random.default_rng(1)
    totals = M * G + rng.uniform(-2.0, 2.0, 1000)
    state = plant.initial_state()
    y, v = 0.0, 0.0
    for total in totals:
        state, acc = plant.step(state, 0.5 * total, 0.5 * total)
        a = total / M - G
        y, v = y + v * DT + a * DT * DT / 2, v + a * DT
        assert acc[1] == pytest.approx(a, rel=1e-14, abs=1e-14)
        assert acc[0] == 0.0 and acc[2] == 0.0
    assert state[plant.Y] == pytest.approx(y, rel=1e-12, abs=1e-14)
    assert state[plant.YDOT] == pytest.approx(v, rel=1e-12, abs=1e-14)
    assert abs(y) > 1e-3  # a real trajectory, not zero
    for i in (plant.X, plant.Q, plant.XDOT, plant.QDOT):
        assert state[i] == 0.0


def test_attitude_channel_is_exact_quadratic_under_constant_thrust_difference():
    u1, u2 = 2.5, 2.7
    qdd = (u2 - u1) / (M * D)
    state = plant.initial_state()
    state[plant.Q], state[plant.QDOT] = 0.01, -0.2
    for _ in range(200):
        state, acc = plant.step(state, u1, u2)
        assert acc[2] == pytest.approx(qdd, rel=1e-14)
    t = 200 * DT
    assert state[plant.Q] == pytest.approx(0.01 - 0.2 * t + 0.5 * qdd * t * t, rel=1e-12)
    assert state[plant.QDOT] == pytest.approx(-0.2 + qdd * t, rel=1e-12)


def test_tilted_step_agrees_with_a_fine_solve_ivp_reference():
    start = np.array([0.1, 0.2, 0.3, -0.4, 0.5, 2.0])
    u1, u2 = 2.0, 3.5

    def rhs(_t, s):
        total = u1 + u2
        return [s[3], s[4], s[5], -np.sin(s[2]) * total / M,
                np.cos(s[2]) * total / M - G, (u2 - u1) / (M * D)]

    ref = solve_ivp(rhs, (0.0, DT), start, method='DOP853', rtol=1e-13, atol=1e-16).y[:, -1]
    nxt, acc = plant.step(start, u1, u2)
    np.testing.assert_allclose(nxt, ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(acc, plant.accelerations(start, u1, u2), rtol=0, atol=1e-13)


def test_level_fast_path_equals_the_general_path_to_round_off():
    rng = np.random.default_rng(2)
    state = np.zeros((400, 6))
    state[:, plant.Y] = rng.uniform(0, 5, 400)
    state[:, plant.YDOT] = rng.uniform(-3, 3, 400)
    state[:, plant.XDOT] = rng.uniform(-1, 1, 400)
    u = 0.5 * M * G + rng.uniform(-1, 1, 400)
    fast, acc_fast = plant.step(state, u, u)
    tilted = state.copy()
    tilted[0, plant.Q] = 1e-300  # forces the general quadrature path for the whole batch
    general, acc_general = plant.step(tilted, u, u)
    np.testing.assert_allclose(fast, general, rtol=1e-14, atol=1e-17)
    np.testing.assert_allclose(acc_fast, acc_general, rtol=1e-14, atol=1e-17)


def test_batch_closed_loop_equals_single_flights():
    rng = np.random.default_rng(3)
    refs = np.cumsum(rng.uniform(0, 0.01, (5, 301)), axis=1)
    kp, kd = 10.8, 118.8

    def law(s, r):
        total = -kp * s[..., plant.Y] - kd * s[..., plant.YDOT] + kp * r + M * G
        return 0.5 * total, 0.5 * total

    batch = closed_loop.simulate(refs, law)
    for i in range(5):
        single = closed_loop.simulate(refs[i], law)
        np.testing.assert_array_equal(batch.state[i], single.state[0])
        np.testing.assert_array_equal(batch.acc[i], single.acc[0])
    assert batch.cost.shape == (5,) and np.all(batch.cost > 0)
    assert batch.error.shape == (5,) and np.all(batch.error > 0)


def test_bad_parameters_and_references_are_refused():
    with pytest.raises(ValueError, match='mass'):
        plant.PlantParams(mass=-1.0)
    with pytest.raises(ValueError, match='NaN'):
        closed_loop.simulate(np.array([0.0, np.nan]), lambda s, r: (r, r))
    with pytest.raises(ValueError, match='two samples'):
        closed_loop.simulate(np.array([0.0]), lambda s, r: (r, r))


@pytest.mark.parametrize('q, qd', [(0.0, 0.0), (0.2, -1.0), (1e-3, 0.0)])
def test_single_state_float_path_equals_the_batch_path(q, qd):
    rng = np.random.default_rng(6)
    states = rng.normal(size=(10, 6))
    states[:, plant.Q], states[:, plant.QDOT] = q, qd
    u1 = rng.uniform(1, 4, 10)
    u2 = u1 if q == 0.0 else rng.uniform(1, 4, 10)
    nxt_b, acc_b = plant.step(states, u1, u2)
    for i in range(10):
        nxt, acc = plant.step(states[i], float(u1[i]), float(u2[i]))
        np.testing.assert_allclose(nxt, nxt_b[i], rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(acc, acc_b[i], rtol=1e-14, atol=1e-14)
        if q == 0.0 and qd == 0.0:
            np.testing.assert_array_equal(nxt, nxt_b[i])  # level path: bit-identical
