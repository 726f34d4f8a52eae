"""The built-in altitude laws: identities between them, PID behaviour, refusals, batching."""
import numpy as np
import pytest

from altitude_lqr import control_laws, gains, law_batch, law_registry
from quad_sim import closed_loop, plant

M = plant.MASS
T = np.arange(1001) * 1e-3
SMOOTH = 5.0 * T ** 2 * (3.0 - 2.0 * T)          # a smooth 5 m climb in 1 s


def fly(laws, reference=SMOOTH, model=plant.PlantParams(), truth=plant.PlantParams()):
    """Fly one reference (altitude only: v_ref = a_ref = 0) with each law, one batch."""
    ref = np.zeros((len(laws), reference.size, 3))
    ref[..., 0] = reference
    return closed_loop.simulate(ref, law_batch.ControllerBatch(laws, model=model),
                                params=truth)


def test_lqr_poles_flies_exactly_the_paper_law():
    law = law_registry.law_from_spec('lqr_poles:p1=-30,p2=-300')
    g = gains.gains_from_poles(-30.0, -300.0)
    paper = closed_loop.simulate(SMOOTH, lambda s, r: control_laws.rotor_thrusts(s, r, g))
    assert np.array_equal(fly([law, law]).state[0], paper.state[0])


def test_lqr_weights_closed_loop_poles_are_eig_a_minus_bk():
    law = law_registry.law_from_spec('lqr_weights:q_y=1000,q_v=10,r=0.01')
    a, b = gains.altitude_state_space(M)
    k = gains.lqr_gain(np.diag([1000.0, 10.0]), np.array([[0.01]]), M)
    expected = np.sort_complex(np.linalg.eigvals(a - b @ k))
    assert np.allclose(np.sort_complex(law.closed_loop_poles()), expected, rtol=1e-12)
    assert law.equivalent_eigenvalue == pytest.approx(np.max(expected.real), rel=1e-12)


@pytest.mark.parametrize('p1,p2', [(-10.0, -100.0), (-20.0, -200.0), (-50.0, -500.0)])
def test_lqr_weights_from_the_pole_formula_is_lqr_poles(p1, p2):
    r = 2.5
    weights = law_registry.law_from_spec(
        f'lqr_weights:q_y={r * M**2 * p1**2 * p2**2!r},q_v={r * M**2 * (p1**2 + p2**2)!r},'
        f'r={r!r}')
    poles = law_registry.law_from_spec(law_registry.poles_spec(p1, p2))
    assert weights.k1 == pytest.approx(M * p1 * p2, rel=1e-9)
    assert weights.k2 == pytest.approx(-M * (p1 + p2), rel=1e-9)
    assert weights.equivalent_eigenvalue == pytest.approx(max(p1, p2), rel=1e-9)
    flown = fly([weights, poles])
    assert np.max(np.abs(flown.state[0] - flown.state[1])) < 1e-9


def test_pid_without_integral_is_lqr_poles_to_1e12():
    pid = law_registry.law_from_spec('pid:kp=2160,ki=0,kd=118.8')
    poles = law_registry.law_from_spec('lqr_poles:p1=-20,p2=-200')
    single_pid, single_lqr = fly([pid]), fly([poles])
    assert np.max(np.abs(single_pid.state - single_lqr.state)) < 1e-12
    assert abs(single_pid.cost[0] - single_lqr.cost[0]) < 1e-12 * single_lqr.cost[0]
    assert pid.equivalent_eigenvalue == pytest.approx(-20.0, rel=1e-12)


def test_pid_removes_the_steady_error_of_a_mass_mismatch_where_lqr_keeps_one():
    truth = plant.PlantParams(mass=1.1 * M)           # the plant 10 % heavier than the model
    hold = np.full(6001, 1.0)                          # hold 1 m for 6 s
    pid = law_registry.law_from_spec('pid:kp=2160,ki=5000,kd=118.8')
    lqr = law_registry.law_from_spec('lqr_poles:p1=-20,p2=-200')
    flown = fly([pid, lqr], hold, truth=truth)
    final = flown.state[:, -1, plant.Y]
    # LQR: k1 (r - y) = 0.1 M g at rest -> y = r - 0.1 M g / k1
    assert final[1] == pytest.approx(1.0 - 0.1 * M * plant.GRAVITY / lqr.k1, rel=1e-6)
    assert abs(final[0] - 1.0) < 1e-3 * abs(final[1] - 1.0)


def test_pid_anti_windup_bounds_the_integral():
    law = law_registry.law_from_spec('pid:kp=2160,ki=5000,kd=118.8,i_limit=0.01')
    law.reset(None, 1e-3)
    for _ in range(2000):                              # 1 m error held for 2 s
        law.thrust_sum(0.0, 0.0, 1.0, 0.0, 0.0)
    assert law.integral == 0.01
    assert not law.linear_in_reference


def test_pid_integral_restarts_each_flight():
    law = law_registry.law_from_spec('pid:kp=2160,ki=500,kd=118.8')
    first = [law.thrust_sum(0.0, 0.0, 1.0, 0.0, 0.0) for _ in range(3)]
    law.reset(None, 1e-3)
    again = [law.thrust_sum(0.0, 0.0, 1.0, 0.0, 0.0) for _ in range(3)]
    assert first == again
    assert first[1] - first[0] == pytest.approx(500.0 * 1e-3, rel=1e-9)


def test_feedforward_with_full_share_tracks_a_model_reference_closer():
    t = T
    a_ref = np.where(t < 0.5, 20.0, -20.0)             # bang-bang 5 m climb
    v_ref = np.where(t < 0.5, 20.0 * t, 20.0 * (1.0 - t))
    y_ref = np.where(t < 0.5, 10.0 * t ** 2, 5.0 - 10.0 * (1.0 - t) ** 2)
    ref = np.stack([y_ref, v_ref, a_ref], axis=-1)
    ff = law_registry.law_from_spec('lqr_feedforward:p1=-20,p2=-200,ff=1')
    none = law_registry.law_from_spec('lqr_feedforward:p1=-20,p2=-200,ff=0')
    flown = closed_loop.simulate(np.stack([ref, ref]), law_batch.ControllerBatch([ff, none]))
    assert flown.error[0] < 1e-3 * flown.error[1]


def test_feedforward_share_zero_is_lqr_poles_on_a_resting_velocity_reference():
    ff0 = law_registry.law_from_spec('lqr_feedforward:p1=-20,p2=-200,ff=0')
    poles = law_registry.law_from_spec('lqr_poles:p1=-20,p2=-200')
    flown = fly([ff0, poles])                          # v_ref = a_ref = 0 in fly()
    assert np.max(np.abs(flown.state[0] - flown.state[1])) < 1e-12


@pytest.mark.parametrize('spec,reason', [
    ('nosuchlaw:x=1', 'unknown law'),
    ('pid:kp=2160', "missing parameter 'ki'"),
    ('lqr_poles:p1=-20,p2=-200,p3=1', "unknown parameter 'p3'"),
    ('lqr_poles:p1=-20,p2=x', 'is not a number'),
    ('lqr_poles p1=-20', 'does not parse'),
    ('lqr_poles:p1=-20,p1=-30', 'given twice'),
    ('lqr_feedforward:p1=-20,p2=-200,ff=2', 'out of range'),
    ('pid:kp=1,ki=100,kd=0.01', 'closed loop unstable, poles'),
    ('lqr_poles:p1=-5000,p2=-20000', 'unstable when sampled at 1000 Hz'),
])
def test_bad_controller_specs_are_refused_with_the_reason(spec, reason):
    with pytest.raises(ValueError, match=reason):
        law_registry.law_from_spec(spec)


def test_controller_id_names_the_law_and_changes_with_a_parameter():
    a = law_registry.law_from_spec('pid:kp=2160,ki=500,kd=118.8')
    b = law_registry.law_from_spec('pid:kp=2160,ki=501,kd=118.8')
    assert a.controller_id.startswith('pid-') and a.controller_id != b.controller_id
    assert law_registry.law_from_spec(a.spec).controller_id == a.controller_id


def test_batch_of_mixed_laws_flies_each_row_as_alone():
    specs = ['pid:kp=2160,ki=500,kd=118.8', 'lqr_poles:p1=-10,p2=-100',
             'pid:kp=4860,ki=0,kd=178.2', 'lqr_weights:q_y=1e6,q_v=1e3,r=1']
    laws = [law_registry.law_from_spec(s) for s in specs]
    together = fly(laws)
    for i, law in enumerate(laws):
        alone = fly([law])
        assert np.max(np.abs(together.state[i] - alone.state[0])) < 1e-12
