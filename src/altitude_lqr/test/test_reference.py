"""Reference sampling of the controller: exact stamps, interpolation, hold after the end."""
from altitude_lqr.reference import ReferenceSamples
import numpy as np
import pytest


def samples():
    t_ns = np.array([0, 1_000_000, 2_000_000, 3_000_000], dtype=np.int64)
    return ReferenceSamples(t_ns, np.array([0.0, 0.1, 0.5, 0.4]))


def test_exact_stamp_returns_the_sample():
    ref = samples()
    assert ref.sample(2_000_000) == 0.5
    assert ref.sample(0) == 0.0
    assert len(ref) == 4


def test_between_samples_is_linear_and_after_the_end_holds():
    ref = samples()
    assert ref.sample(1_250_000) == pytest.approx(0.1 + 0.25 * 0.4, rel=1e-14)
    assert ref.sample(2_500_000) == pytest.approx(0.45, rel=1e-14)
    assert ref.sample(9_000_000_000) == 0.4
    assert ref.sample(-5) == 0.0


@pytest.mark.parametrize('t_ns, z, reason', [
    ([0, 0, 1], [0.0, 1.0, 2.0], 'strictly increasing'),
    ([0, 2, 1], [0.0, 1.0, 2.0], 'strictly increasing'),
    ([0, 1], [0.0, float('nan')], 'NaN'),
    ([0, 1, 2], [0.0, 1.0], 'matching'),
])
def test_bad_reference_is_refused(t_ns, z, reason):
    with pytest.raises(ValueError, match=reason):
        ReferenceSamples(np.array(t_ns), np.array(z))


def test_sample_many_equals_sample_per_stamp():
    ref = ReferenceSamples(np.array([0, 1_000_000, 2_000_000]), np.array([0.0, 1.0, 4.0]))
    exact, on_grid = ref.sample_many(np.array([0, 2_000_000, 1_000_000]))
    assert on_grid and exact.tolist() == [0.0, 4.0, 1.0]
    stamps = np.array([-5, 500_000, 1_250_000, 3_000_000])
    values, on_grid = ref.sample_many(stamps)
    assert not on_grid
    assert values.tolist() == [ref.sample(int(s)) for s in stamps]
    assert values.tolist() == [0.0, 0.5, 1.75, 4.0]
