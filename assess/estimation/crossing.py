"""One crossing from gauge strains and axle passages: moment field, DAF, FDAF, COP, weight.

The axle detectors at the span's ends give each axle's entry and exit times, hence the speed
and the axle spacing, hence every axle's position at every instant. A Kalman filter
(filterpy) on the model of :mod:`assess.estimation.statespace` runs over the crossing's
samples, a Rauch-Tung-Striebel smoother uses the whole record, and the smoothed axle forces
and modal states give M(x, t) along the whole span (Eqs. 14-16), its maximum and where it
occurs, and - from the identified static loads (bridge weigh-in-motion) - the static
reference of the DAF and FDAF. Missing samples (NaN) are handled by the filter: their
measurement rows carry no information (an infinite variance), not interpolated values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from assess.errors import ConfigError
from assess.estimation.statespace import EstimatorModel, _shapes, measurement_matrix, transition
from assess.model.moment import field_maximum, section_grid, static_envelope

__all__ = ["CrossingEstimate", "axle_geometry", "estimate_crossing", "group_axles"]


@dataclass(frozen=True)
class CrossingEstimate:
    daf: float
    fdaf: float
    cop: float  # m
    static_loads: np.ndarray  # N
    gross_weight: float  # N
    gross_weight_sd: float  # N, from the smoother's covariance
    speed: float  # m/s
    max_total: float  # N m
    max_total_mid: float  # N m
    static_max_mid: float  # N m
    static_cop: float  # m

    @property
    def safety_coefficient(self) -> float:
        return self.fdaf / self.daf


def group_axles(entry_s: np.ndarray, exit_s: np.ndarray, max_gap_s: float = 1.0):
    """Vehicles from axle-detector times: [(entry times, exit times)] per vehicle.

    Consecutive entry passages closer than ``max_gap_s`` belong to one vehicle; its exits are
    the same number of exit passages that follow its first entry, in order (one vehicle on
    the span at a time).
    """
    entry_s = np.sort(np.asarray(entry_s, float))
    exit_s = np.sort(np.asarray(exit_s, float))
    groups, start = [], 0
    for k in range(1, entry_s.size + 1):
        if k == entry_s.size or entry_s[k] - entry_s[k - 1] > max_gap_s:
            ent = entry_s[start:k]
            after = exit_s[exit_s > ent[0]]
            if after.size >= ent.size:
                groups.append((ent, after[: ent.size]))
            start = k
    return groups


def axle_geometry(entry_s: np.ndarray, exit_s: np.ndarray, span: float):
    """(speed m/s, offsets m behind the first axle) from detector times at x = 0 and x = L."""
    entry_s, exit_s = np.asarray(entry_s, float), np.asarray(exit_s, float)
    if entry_s.shape != exit_s.shape or entry_s.size == 0:
        raise ConfigError("axle times: entry and exit need the same number (>= 1) of axles")
    dt = exit_s - entry_s
    if np.any(dt <= 0):
        raise ConfigError("axle times: every axle must leave after it enters")
    speed = float(np.mean(span / dt))
    return speed, speed * (entry_s - entry_s[0])


def estimate_crossing(model: EstimatorModel, t_s: np.ndarray, strain: np.ndarray,
                      entry_s: np.ndarray, exit_s: np.ndarray, noise_sd: float,
                      decimate: int = 4, section_spacing: float = 0.05) -> CrossingEstimate:
    """Estimate one crossing.

    Parameters
    ----------
    model : EstimatorModel
    t_s : ndarray (n,)
        Sample times, s (uniform).
    strain : ndarray (n, n_gauges)
        Gauge strains (plain ratio), NaN where missing.
    entry_s, exit_s : ndarray (n_axles,)
        Times at which each axle passes x = 0 and x = L, s.
    noise_sd : float
        Standard deviation of the strain noise per sample (plain ratio).
    decimate : int
        Samples averaged per filter step (NaN-aware).
    """
    b = model.beam
    L = b.span
    speed, offs = axle_geometry(entry_s, exit_s, L)
    k = max(1, int(decimate))
    n = (strain.shape[0] // k) * k
    y = strain[:n].reshape(n // k, k, -1)
    fin = np.isfinite(y)
    cnt = fin.sum(axis=1)
    ym = np.where(fin, y, 0.0).sum(axis=1) / np.maximum(cnt, 1)  # NaN-aware block mean
    tm = t_s[:n].reshape(n // k, k).mean(axis=1)
    dt = float(tm[1] - tm[0])
    na, N = offs.size, model.modes
    dim = 2 * N + 2 * na
    kf = KalmanFilter(dim_x=dim, dim_z=ym.shape[1])
    kf.x = np.zeros((dim, 1))
    kf.x[2 * N:2 * N + na, 0] = model.load_prior[0]
    P0 = np.zeros(dim)
    P0[:N] = (1e-3) ** 2
    P0[N:2 * N] = (1e-2) ** 2
    P0[2 * N:2 * N + na] = model.load_prior[1] ** 2
    P0[2 * N + na:] = model.force_sd ** 2
    kf.P = np.diag(P0)
    pg = model.modal_block(dt)
    x_first = entry_s[0]
    Xs, Ps, Fs, Qs = [], [], [], []
    big = 1e12
    for step in range(ym.shape[0]):
        pos_mid = speed * (tm[step] - 0.5 * dt - x_first) - offs
        F, Q = transition(model, dt, pos_mid, pg)
        kf.F, kf.Q = F, Q
        if step:
            kf.predict()
        pos = speed * (tm[step] - x_first) - offs
        H = measurement_matrix(model, pos)
        ok = cnt[step] > 0
        r = np.where(ok, noise_sd**2 / np.maximum(cnt[step], 1), big * noise_sd**2)
        z = np.where(ok, ym[step], 0.0)
        kf.update(z[:, None], R=np.diag(r), H=H)
        Xs.append(kf.x.copy())
        Ps.append(kf.P.copy())
        Fs.append(F)
        Qs.append(Q)
    Xs, Ps, Fs, Qs = map(np.array, (Xs, Ps, Fs, Qs))
    # the transition stored with step k leads from k-1 to k; the smoother wants k to k+1
    Fs = np.concatenate([Fs[1:], Fs[-1:]])
    Qs = np.concatenate([Qs[1:], Qs[-1:]])
    xs_, Ps_, _, _ = kf.rts_smoother(Xs, Ps, Fs, Qs)
    X = xs_[:, :, 0]
    q, qd = X[:, :N], X[:, N:2 * N]
    P_hat = X[-1, 2 * N:2 * N + na]
    forces = X[:, 2 * N:2 * N + na] + X[:, 2 * N + na:]
    w = model.omega
    pos0 = speed * (tm[0] - x_first) - offs
    phi = np.array([_shapes(pos0 + speed * dt * s, L, N) for s in range(X.shape[0])])
    qdd = (-2 * b.damping * w * qd - w**2 * q
           + (2.0 / (b.mass_per_length * L)) * np.einsum("tij,ti->tj", phi, forces))
    xs = section_grid(L, section_spacing)
    best, g, _, mid, _ = field_maximum(xs, L, model.kappa, pos0, speed, dt,
                                       np.maximum(forces, 0.0), qdd)
    env, _ = static_envelope(xs, P_hat, offs, L)
    ref = float(env[(len(xs) - 1) // 2])
    kmax = int(np.argmax(env))
    cov = Ps_[-1][2 * N:2 * N + na, 2 * N:2 * N + na]
    return CrossingEstimate(
        daf=mid / ref, fdaf=best / ref, cop=float(xs[g]), static_loads=P_hat,
        gross_weight=float(P_hat.sum()), gross_weight_sd=float(math.sqrt(max(cov.sum(), 0.0))),
        speed=speed, max_total=best, max_total_mid=mid, static_max_mid=ref,
        static_cop=float(xs[kmax]))
