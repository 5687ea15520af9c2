"""Characteristic values over many crossings: mean and upper quantiles with their sampling
uncertainty (pure).

A bridge engineer wants more than one crossing's safety coefficient: the value that a
mid-span assessment should be multiplied by for the traffic the bridge carries. Over the
crossings seen so far this module gives the mean and the 95 % and 99 % quantiles of a
quantity (FDAF, the safety coefficient), each with a bootstrap confidence interval (the
percentile bootstrap, as scipy.stats.bootstrap computes it) that says how well so few
crossings pin it down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from assess.errors import ConfigError

__all__ = ["Characteristic", "characteristic_values"]


@dataclass(frozen=True)
class Characteristic:
    """One statistic of one quantity: its value and the (low, high) confidence interval."""

    name: str
    value: float
    low: float
    high: float

    def __str__(self) -> str:
        return f"{self.name} {self.value:.4f} [{self.low:.4f}, {self.high:.4f}]"


@numba.njit(cache=True, boundscheck=False)
def _order_statistics(idx, ranks, out):
    """out[r, k] = the ranks[k]-th smallest of the positions in row r of idx (0-based):
    with idx the positions of a resample's values in the sorted sample xs, xs[that] is the
    resample's order statistic. By counting, O(n) a row (a sort of each is O(n log n))."""
    R, n = idx.shape
    counts = np.empty(n, np.int64)
    for r in range(R):
        counts[:] = 0
        for j in range(n):
            counts[idx[r, j]] += 1
        k, seen = 0, 0
        for v in range(n):
            seen += counts[v]
            while k < ranks.size and ranks[k] < seen:
                out[r, k] = v
                k += 1
            if k == ranks.size:
                break


def _bootstrap_interval(x, q, confidence: float, resamples: int, rng) -> tuple[float, float]:
    """The percentile bootstrap interval of the mean (``q`` None) or the ``q`` quantile
    (linear interpolation) of ``x``: what ``scipy.stats.bootstrap(..., method="percentile",
    vectorized=True)`` gives (the same resamples from ``rng``, drawn as it draws them; the
    tests hold the two together), without its overhead, and the quantile of each resample
    from two order statistics found by counting."""
    n = x.size
    i = rng.integers(0, n, (resamples, n))
    if q is None:
        theta = x[i].mean(axis=-1)
    else:
        order = np.argsort(x, kind="stable")
        xs = x[order]
        pos = np.empty(n, np.int64)
        pos[order] = np.arange(n)  # where each value stands in xs
        v = (n - 1) * q
        lo = math.floor(v)
        ranks = np.array(sorted({lo, min(lo + 1, n - 1)}), np.int64)
        o = np.empty((resamples, ranks.size), np.int64)
        _order_statistics(pos[i], ranks, o)
        a, b = xs[o[:, 0]], xs[o[:, -1]]
        theta = a + (b - a) * (v - lo)
    alpha = (1 - confidence) / 2
    lo_, hi_ = np.quantile(theta, [alpha, 1 - alpha])
    return float(lo_), float(hi_)


def characteristic_values(values, quantiles=(0.95, 0.99), confidence: float = 0.90,
                          resamples: int = 2000, rng: np.random.Generator | None = None
                          ) -> dict[str, Characteristic]:
    """Mean and ``quantiles`` of ``values`` with bootstrap ``confidence`` intervals.

    With fewer than 2 finite values the intervals are NaN (nothing to resample). A quantile
    beyond what n crossings can resolve (q > 1 - 1/n) gets the sample maximum as its upper
    bound, which the bootstrap cannot exceed: read it as "at least".

    Returns
    -------
    dict: 'mean', 'q95', 'q99' (for the default quantiles) -> :class:`Characteristic`
    """
    if not 0 < confidence < 1:
        raise ConfigError(f"confidence = {confidence!r}: must be between 0 and 1")
    for q in quantiles:
        if not 0 < q < 1:
            raise ConfigError(f"quantile = {q!r}: must be between 0 and 1")
    x = np.asarray(values, float)
    x = x[np.isfinite(x)]
    rng = rng if rng is not None else np.random.default_rng(0)
    stats_ = {"mean": None} | {f"q{round(100 * q):d}": q for q in quantiles}
    out = {}
    for name, q in stats_.items():
        if x.size == 0:
            out[name] = Characteristic(name, math.nan, math.nan, math.nan)
            continue
        v = float(np.mean(x) if q is None else np.quantile(x, q))
        if x.size < 2 or np.ptp(x) == 0:
            out[name] = Characteristic(name, v, math.nan if x.size < 2 else v,
                                       math.nan if x.size < 2 else v)
            continue
        out[name] = Characteristic(name, v, *_bootstrap_interval(x, q, confidence,
                                                                 resamples, rng))
    return out
