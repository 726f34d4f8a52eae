"""Altitude LQR gains from the eigenvalue pair (Eqs. 12-14) and the equivalent LQR weights."""
import math

import numpy as np
import pytest

from altitude_lqr import gains

STUDY_PAIRS = [(-10.0, -100.0), (-20.0, -200.0), (-30.0, -300.0), (-50.0, -500.0)]


@pytest.mark.parametrize('pair', STUDY_PAIRS)
def test_closed_loop_eigenvalues_equal_requested_pair(pair):
    law = gains.gains_from_poles(*pair)
    eig = np.sort(np.linalg.eigvals(gains.closed_loop_matrix(law)).real)
    want = np.sort(np.array(pair))
    np.testing.assert_allclose(eig, want, rtol=1e-9, atol=0)
    assert np.all(np.linalg.eigvals(gains.closed_loop_matrix(law)).imag == 0)
    # the spec's formulas, k1 = M p1 p2, k2 = -M (p1 + p2), and N1 = k1 (Eq. 14)
    assert law.k1 == pytest.approx(0.54 * pair[0] * pair[1], rel=1e-15)
    assert law.k2 == pytest.approx(-0.54 * (pair[0] + pair[1]), rel=1e-15)
    assert law.n1 == law.k1
    assert law.equivalent_eigenvalue == pair[0]


@pytest.mark.parametrize('pair, reason', [
    ((complex(-20, 5), -200.0), 'not a real number'),
    ((-20.0, complex(-200, 0)), 'not a real number'),
    ((math.nan, -200.0), 'not finite'),
    ((-20.0, -math.inf), 'not finite'),
    ((0.0, -200.0), 'not negative'),
    ((-20.0, 3.0), 'not negative'),
    (('-20', -200.0), 'not a real number'),
])
def test_invalid_pairs_are_refused_with_reason(pair, reason):
    with pytest.raises(ValueError, match=reason):
        gains.gains_from_poles(*pair)


def test_invalid_mass_is_refused():
    with pytest.raises(ValueError, match='mass'):
        gains.gains_from_poles(-20.0, -200.0, mass=0.0)


@pytest.mark.parametrize('pair', STUDY_PAIRS + [(-7.0, -7.0), (-1.0, -1000.0)])
def test_equivalent_lqr_weights_give_the_same_gain(pair):
    law = gains.gains_from_poles(*pair)
    q, r = gains.equivalent_lqr_weights(law)
    assert np.all(np.linalg.eigvalsh(q) >= 0) and r[0, 0] > 0
    k = gains.lqr_gain(q, r)
    np.testing.assert_allclose(k, [[law.k1, law.k2]], rtol=1e-9)
