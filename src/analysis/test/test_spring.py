"""Spring model, Eq. (34), against hand-worked values."""
import math

from analysis.paper.spring import spring_constant, spring_from_front
import pytest


def test_hand_worked_three_four_five():
    # a = 3, b = 4: (a/b)^2 = 9/16, sqrt(1 + 9/16) = 5/4, 1 - 4/5 = 1/5, k = 1/(4*3/5) = 5/12
    assert spring_constant(3.0, 4.0) == pytest.approx(5.0 / 12.0, rel=1e-15)


def test_hand_worked_equal_sides():
    # a = b = 1: k = 1 / (4 (1 - 1/sqrt 2)) = (2 + sqrt 2) / 4
    assert spring_constant(1.0, 1.0) == pytest.approx((2.0 + math.sqrt(2.0)) / 4.0, rel=1e-15)


def test_small_sag_keeps_precision():
    # 1 - (1 + r^2)^(-1/2) = r^2/2 - 3 r^4/8 + O(r^6): k = b^2 / (2 a^3 (1 - 3 r^2 / 4))
    a, b = 1e-5, 35.0
    r2 = (a / b) ** 2
    assert spring_constant(a, b) == pytest.approx(b * b / (2 * a ** 3 * (1 - 0.75 * r2)),
                                                  rel=1e-12)


def test_from_front_maps_head_and_least_cost():
    # head (mu = 0) actual cost 8 = 2b, least actual cost 5: a = 3, b = 4
    spring = spring_from_front(8.0, 5.0)
    assert (spring.a, spring.b) == (3.0, 4.0)
    assert spring.k == pytest.approx(5.0 / 12.0, rel=1e-15)


@pytest.mark.parametrize('a, b', [(0.0, 1.0), (-1.0, 1.0), (1.0, 0.0), (math.nan, 1.0),
                                  (1.0, math.inf)])
def test_bad_arguments_refused(a, b):
    with pytest.raises(ValueError, match='must be finite and > 0'):
        spring_constant(a, b)


def test_front_without_neck_refused():
    with pytest.raises(ValueError, match='no neck'):
        spring_from_front(70.0, 70.0)
