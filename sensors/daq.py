"""The measurement chain of a strain-gauge logger: what a real installation adds to strain.

:class:`Acquisition` turns the true strain, sampled on the simulation's time grid, into the
samples a data-acquisition system delivers: anti-alias filtering, sampling at its own rate
with clock jitter, a fixed bias per gauge, a slow random-walk drift, white noise, ADC
quantisation and dropouts (runs of missing samples, NaN). Each effect is off unless its
parameter is set. It is stateful (filter memory, drift, sampling phase), so a continuous
record can be pushed through it in pieces and comes out as one continuous signal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from assess.errors import ConfigError, check_positive
from assess.units import MICROSTRAIN

__all__ = ["Acquisition", "MeasurementModel"]


@dataclass(frozen=True)
class MeasurementModel:
    """Parameters of the measurement chain (strain in microstrain at this interface).

    Parameters
    ----------
    noise_ue : float
        White noise, microstrain RMS.
    bias_ue : float
        Standard deviation of the fixed per-gauge bias, microstrain (drawn once per gauge).
    drift_ue_per_sqrt_h : float
        Random-walk drift, microstrain per square root of an hour.
    quantization_ue : float
        ADC step, microstrain (0 = none).
    anti_alias : bool
        4th-order Butterworth low-pass at 0.4 x the sample rate before sampling.
    dropout_rate : float
        Probability per sample that a dropout starts on a gauge.
    dropout_mean_samples : float
        Mean length of a dropout, samples (geometric).
    jitter_ns : float
        Sampling-clock jitter, ns RMS (the instants sampled; timestamps stay nominal).
    """

    noise_ue: float = 0.0
    bias_ue: float = 0.0
    drift_ue_per_sqrt_h: float = 0.0
    quantization_ue: float = 0.0
    anti_alias: bool = True
    dropout_rate: float = 0.0
    dropout_mean_samples: float = 20.0
    jitter_ns: float = 0.0

    def __post_init__(self) -> None:
        for f in ("noise_ue", "bias_ue", "drift_ue_per_sqrt_h", "quantization_ue", "jitter_ns"):
            unit = "ns" if f == "jitter_ns" else "microstrain"
            check_positive(f"measurement {f}", getattr(self, f), unit, allow_zero=True)
        if not 0.0 <= self.dropout_rate < 1.0:
            raise ConfigError(f"dropout rate = {self.dropout_rate:g}: must be in [0, 1)")
        check_positive("dropout mean length", self.dropout_mean_samples, "samples")


class Acquisition:
    """A logger of ``n_gauges`` channels at ``rate`` Hz fed with the simulation's signal.

    ``push(t0, dt, x)`` takes the true strain x (shape (n, n_gauges)) at t0 + k dt (s) and
    returns the samples whose nominal instants fall in that stretch: (times_ns, samples),
    samples float32 with NaN for dropped ones. Sample instants are t_k = k / rate (s) from
    the start of the run.
    """

    def __init__(self, model: MeasurementModel, n_gauges: int, rate: float, sim_dt: float,
                 rng: np.random.Generator):
        check_positive("sample rate", rate, "Hz")
        if rate > 0.5 / sim_dt + 1e-9:
            raise ConfigError(f"sample rate = {rate:g} Hz is above half the simulation rate "
                              f"({0.5 / sim_dt:g} Hz): lower it or the simulation time step")
        self.m, self.n, self.rate, self.rng = model, int(n_gauges), float(rate), rng
        self.bias = rng.normal(0.0, model.bias_ue * MICROSTRAIN, self.n)
        self.drift = np.zeros(self.n)
        self.k = 0  # next sample index
        self.dropout_left = np.zeros(self.n, dtype=np.int64)
        self.sos = signal.butter(4, 0.4 * rate, fs=1.0 / sim_dt, output="sos") \
            if model.anti_alias else None
        self.zi = None
        self.prev_t = None  # last input instant and value, to interpolate across pieces
        self.prev_x = None

    def push(self, t0: float, dt: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[1] != self.n:
            raise ConfigError(f"acquisition: signal shape {x.shape}, expected (n, {self.n})")
        if self.sos is not None:
            if self.zi is None:  # start in the steady state of the first value
                self.zi = signal.sosfilt_zi(self.sos)[:, :, None] * x[0][None, None, :]
            x, self.zi = signal.sosfilt(self.sos, x, axis=0, zi=self.zi)
        t = t0 + dt * np.arange(x.shape[0])
        if self.prev_t is not None:
            t = np.concatenate([[self.prev_t], t])
            x = np.vstack([self.prev_x, x])
        self.prev_t, self.prev_x = t[-1], x[-1].copy()
        k_end = int(math.floor(t[-1] * self.rate + 1e-9))
        ks = np.arange(self.k, k_end + 1)
        ks = ks[ks / self.rate >= t[0] - 1e-12]
        if ks.size == 0:
            return np.zeros(0, np.int64), np.zeros((0, self.n), np.float32)
        self.k = int(ks[-1]) + 1
        ts = ks / self.rate
        m = self.m
        tj = ts + (self.rng.normal(0.0, m.jitter_ns * 1e-9, ts.size) if m.jitter_ns else 0.0)
        y = np.column_stack([np.interp(tj, t, x[:, g]) for g in range(self.n)])
        y += self.bias
        if m.drift_ue_per_sqrt_h:
            step = m.drift_ue_per_sqrt_h * MICROSTRAIN * math.sqrt(1.0 / self.rate / 3600.0)
            walk = np.cumsum(self.rng.normal(0.0, step, y.shape), axis=0) + self.drift
            self.drift = walk[-1]
            y += walk
        if m.noise_ue:
            y += self.rng.normal(0.0, m.noise_ue * MICROSTRAIN, y.shape)
        if m.quantization_ue:
            q = m.quantization_ue * MICROSTRAIN
            y = np.round(y / q) * q
        if m.dropout_rate:
            y = self._dropouts(y)
        return np.round(ts * 1e9).astype(np.int64), y.astype(np.float32)

    def _dropouts(self, y: np.ndarray) -> np.ndarray:
        p_end = 1.0 / self.m.dropout_mean_samples
        starts = self.rng.random(y.shape) < self.m.dropout_rate
        ends = self.rng.random(y.shape) < p_end
        out = y.copy()
        for g in range(self.n):
            left = self.dropout_left[g]
            for k in range(y.shape[0]):
                if left == 0 and starts[k, g]:
                    left = 1
                if left:
                    out[k, g] = np.nan
                    if ends[k, g]:
                        left = 0
            self.dropout_left[g] = left
        return out
