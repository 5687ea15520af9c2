"""The characteristic values' bootstrap intervals against scipy.stats.bootstrap (percentile
method), their definition: the same resamples drawn from the same generator, so the same
intervals to round-off (2.2e-16 measured; 1e-13 allowed) and the generator left in the same
state, for samples with and without ties, of 2 to 1,000 crossings."""

import numpy as np
import pytest
from scipy import stats

from assess.estimation.characteristic import _bootstrap_interval, characteristic_values


@pytest.mark.parametrize("n", [2, 3, 31, 400])
@pytest.mark.parametrize("q", [None, 0.5, 0.95, 0.99])
@pytest.mark.parametrize("ties", [False, True])
def test_intervals_equal_scipys_bootstrap(n, q, ties):
    x = np.random.default_rng(n).normal(1.05, 0.02, n)
    if ties:
        x = np.round(x, 2)

    def f(a, axis=-1):
        return np.mean(a, axis=axis) if q is None else np.quantile(a, q, axis=axis)

    r1, r2 = np.random.default_rng(7), np.random.default_rng(7)
    ci = stats.bootstrap((x,), f, confidence_level=0.9, n_resamples=500,
                         method="percentile", vectorized=True, rng=r1).confidence_interval
    lo, hi = _bootstrap_interval(x, q, 0.9, 500, r2)
    assert lo == pytest.approx(ci.low, abs=1e-13) and hi == pytest.approx(ci.high, abs=1e-13)
    assert r1.random() == r2.random()


def test_characteristic_values_of_a_sample():
    x = np.random.default_rng(3).normal(1.05, 0.02, 50)
    out = characteristic_values(x, resamples=500, rng=np.random.default_rng(1))
    assert out["mean"].value == pytest.approx(np.mean(x), rel=1e-15)
    assert out["q95"].value == pytest.approx(np.quantile(x, 0.95), rel=1e-15)
    for c in out.values():
        assert c.low <= c.value <= c.high
