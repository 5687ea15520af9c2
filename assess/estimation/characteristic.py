"""Characteristic values over many crossings: mean and upper quantiles with their sampling
uncertainty (pure).

A bridge engineer wants more than one crossing's safety coefficient: the value that a
mid-span assessment should be multiplied by for the traffic the bridge carries. Over the
crossings seen so far this module gives the mean and the 95 % and 99 % quantiles of a
quantity (FDAF, the safety coefficient), each with a bootstrap confidence interval
(scipy.stats.bootstrap, percentile method) that says how well so few crossings pin it down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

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


def _quantile(q):
    def f(x, axis=-1):
        return np.quantile(x, q, axis=axis)
    return f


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
    stats_ = {"mean": np.mean} | {f"q{round(100 * q):d}": _quantile(q) for q in quantiles}
    out = {}
    for name, f in stats_.items():
        if x.size == 0:
            out[name] = Characteristic(name, math.nan, math.nan, math.nan)
            continue
        v = float(f(x))
        if x.size < 2 or np.ptp(x) == 0:
            out[name] = Characteristic(name, v, math.nan if x.size < 2 else v,
                                       math.nan if x.size < 2 else v)
            continue
        ci = stats.bootstrap((x,), f, confidence_level=confidence, n_resamples=resamples,
                             method="percentile", vectorized=True, rng=rng).confidence_interval
        out[name] = Characteristic(name, v, float(ci.low), float(ci.high))
    return out
