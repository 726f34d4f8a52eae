"""Closed-loop behaviour of the control laws through the offline simulator (Eqs. 7-16)."""
import numpy as np
import pytest

from altitude_lqr import control_laws, gains
from quad_sim import closed_loop, plant

STUDY_PAIRS = [(-10.0, -100.0), (-20.0, -200.0), (-30.0, -300.0), (-50.0, -500.0)]
PD = control_laws.PDGains()


def law(pair):
    g = gains.gains_from_poles(*pair)
    return lambda s, r: control_laws.rotor_thrusts(s, r, g)


@pytest.mark.parametrize('pair', STUDY_PAIRS)
def test_zero_steady_state_error_on_a_step(pair):
    """Eq. (14) theorem: with N1 = k1 the altitude settles exactly on a step reference."""
    steps = 4000
    reference = np.full((1, steps + 1), 1.5)
    res = closed_loop.simulate(reference, law(pair))
    y, ydot = res.state[0, :, plant.Y], res.state[0, :, plant.YDOT]
    assert abs(y[-1] - 1.5) < 1e-9 and abs(ydot[-1]) < 1e-9
    # and it really moved: the step response starts at rest and overshoots nowhere (real poles)
    assert y[0] == 0.0 and y.max() <= 1.5 + 1e-9
    # with a wrong offset N1 != k1 the error would not vanish: check the theorem's condition
    g = gains.gains_from_poles(*pair)
    wrong = gains.AltitudeGains(p1=g.p1, p2=g.p2, k1=g.k1 * 1.1, k2=g.k2)
    res_wrong = closed_loop.simulate(
        reference, lambda s, r: control_laws.split_thrust(
            -wrong.k1 * s[..., plant.Y] - wrong.k2 * s[..., plant.YDOT] + g.k1 * r
            + plant.PlantParams().hover_thrust, 0.0 * r))
    assert abs(res_wrong.state[0, -1, plant.Y] - 1.5 / 1.1) < 1e-9


def test_disturbance_on_x_and_q_is_rejected():
    """Eqs. (15)-(16): x0 = 0.1 m, q0 = 0.05 rad return to zero; altitude stays held."""
    steps = 12000
    x0 = plant.initial_state((1,))
    x0[0, plant.X], x0[0, plant.Q] = 0.1, 0.05
    res = closed_loop.simulate(np.zeros((1, steps + 1)), law((-20.0, -200.0)), x0=x0)
    s = res.state[0]
    assert np.max(np.abs(s[:, plant.X])) >= 0.1  # it was disturbed
    late = s[-1000:]
    for i in (plant.X, plant.Q, plant.XDOT, plant.QDOT, plant.Y, plant.YDOT):
        assert np.max(np.abs(late[:, i])) < 1e-6, (i, np.max(np.abs(late[:, i])))
    # and the deviation decays: the last second is far below the first
    assert np.max(np.abs(s[-1000:, plant.Q])) < 1e-4 * np.max(np.abs(s[:1000, plant.Q]))


def closed_loop_rhs(s, pair=(-20.0, -200.0)):
    g = gains.gains_from_poles(*pair)
    u1, u2 = control_laws.rotor_thrusts(s, 0.0, g)
    acc = plant.accelerations(s, u1, u2)
    return np.concatenate([s[3:], acc])


@pytest.mark.parametrize('pair', STUDY_PAIRS)
def test_linearised_cascade_poles_are_the_union_of_the_loops(pair):
    """Finite-difference Jacobian of the closed loop at hover: altitude pair + both PD pairs."""
    h = 1e-6
    jac = np.empty((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        jac[:, j] = (closed_loop_rhs(e, pair) - closed_loop_rhs(-e, pair)) / (2 * h)
    eig = np.sort_complex(np.linalg.eigvals(jac))
    want = np.concatenate([np.array(pair, dtype=complex),
                           np.roots([1.0, PD.kd_x, PD.kp_x]),
                           np.roots([1.0, PD.kd_q, PD.kp_q])])
    want = np.sort_complex(want)
    np.testing.assert_allclose(eig, want, rtol=1e-6)
    assert np.all(eig.real < 0)


def test_thrust_split_inverts_eq9():
    rng = np.random.default_rng(4)
    total = rng.uniform(2.0, 8.0, 50)
    qdd = rng.uniform(-30.0, 30.0, 50)
    u1, u2 = control_laws.split_thrust(total, qdd)
    np.testing.assert_allclose(u1 + u2, total, rtol=1e-14)
    np.testing.assert_allclose(u2 - u1, plant.MASS * plant.ARM * qdd, rtol=1e-12, atol=1e-14)
    state = np.zeros((50, 6))
    state[:, plant.Q] = rng.uniform(-0.2, 0.2, 50)
    acc = plant.accelerations(state, u1, u2)
    np.testing.assert_allclose(acc[:, 2], qdd, rtol=1e-12, atol=1e-12)  # Eq. (9)
    np.testing.assert_allclose(acc[:, 1], np.cos(state[:, plant.Q]) * total / plant.MASS
                               - plant.GRAVITY, rtol=1e-12)  # Eq. (8)


def test_nominal_command_is_hover_plus_altitude_law():
    g = gains.gains_from_poles(-20.0, -200.0)
    state = np.array([0.0, 0.3, 0.0, 0.0, 1.2, 0.0])
    u1, u2 = control_laws.rotor_thrusts(state, 0.5, g)
    total = -g.k1 * 0.3 - g.k2 * 1.2 + g.k1 * 0.5 + plant.MASS * plant.GRAVITY
    assert u1 == pytest.approx(total / 2, rel=1e-14) and u2 == pytest.approx(total / 2, rel=1e-14)
    assert control_laws.attitude_acceleration_command(state) == 0.0


def test_single_state_float_path_equals_the_batch_path():
    g = gains.gains_from_poles(-30.0, -300.0)
    rng = np.random.default_rng(5)
    states = rng.normal(size=(20, 6))
    refs = rng.uniform(0, 5, 20)
    u1b, u2b = control_laws.rotor_thrusts(states, refs, g)
    for i in range(20):
        u1, u2 = control_laws.rotor_thrusts(states[i], float(refs[i]), g)
        assert type(u1) is float and type(u2) is float
        assert u1 == pytest.approx(u1b[i], rel=1e-13, abs=1e-12)
        assert u2 == pytest.approx(u2b[i], rel=1e-13, abs=1e-12)


def test_single_flight_path_of_simulate_equals_the_batch_path():
    """closed_loop.simulate flies a batch of one with the float paths: same numbers."""
    x0 = plant.initial_state()
    x0[plant.X], x0[plant.Q] = 0.1, 0.05
    ref = 5.0 * np.arange(1001) * plant.DT
    refs = np.vstack([ref, 0.5 * ref])
    one = closed_loop.simulate(ref, law((-20.0, -200.0)), x0=x0)
    two = closed_loop.simulate(refs, law((-20.0, -200.0)), x0=x0)
    np.testing.assert_allclose(one.state[0], two.state[0], rtol=0, atol=1e-13)
    np.testing.assert_allclose(one.thrust[0], two.thrust[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(one.cost, two.cost[:1], rtol=1e-13)
    np.testing.assert_allclose(one.error, two.error[:1], rtol=1e-12)
