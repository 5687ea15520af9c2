"""Many crossings at once: the same Wilson-theta step as :mod:`assess.model.interaction`,
with independent crossings side by side in the vector lanes of the processor.

Each lane is one crossing (its own vehicle parameters, speed, approach and road), all on the
same beam with the same numerical settings. Every array carries the lane as its last, fastest
index, so each arithmetic statement of the step works on all lanes at once. Contact is made
branch-free: a lifted tyre keeps its place in the Woodbury capacitance matrix with a diagonal
of 1e30 (so its coupling vanishes to round-off) and its loads are multiplied by 0. Lanes that
finish early keep stepping (their vehicle rolls on past the span) until the longest lane is
done; only each lane's own steps are used.

Only what the indicators need leaves the kernel: tyre forces and the modal load of Eq. 16 at
every step. :func:`simulate_batch` returns the per-crossing metrics; tests hold them to the
single-crossing path to 1e-9.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np

from assess.errors import ConfigError, check_positive
from assess.model.beam import Beam
from assess.model.crossing import MAX_SPEED, CrossingMetrics, _static_reference, approach_for
from assess.model.interaction import (
    _step_constants,
    approach_rows,
    coupled_system_for,
    first_live_step,
)
from assess.model.moment import field_maximum, inertial_coefficients, section_grid
from assess.model.road import RoadProfile
from assess.model.settings import DEFAULT_SETTINGS, Settings, check_time_step

__all__ = ["LANES", "CrossingCase", "simulate_batch"]

LANES = 16  # crossings per kernel call: two AVX-512 (or four AVX2) vectors of float64
_LIFTED = 1e30


@dataclass(frozen=True)
class CrossingCase:
    """One crossing of a batch: a vehicle model, a speed (m/s), a road and an approach (m)."""

    vehicle: object
    speed: float
    road: RoadProfile | None = None
    approach: float | None = None


@numba.njit(cache=True, boundscheck=False, fastmath=True)
def _lane_shapes(st, ct, of, x_front0, speed, t, L, resync, cd, sd, on, two_c, sm1, sj):
    """For one axle in every lane at time t: sin/cos of pi x / L (exact on ``resync``, else
    advanced by the lane's fixed rotation), whether it is on the span, and the seeds of the
    Chebyshev recurrence sin((j+1)a) = 2 cos(a) sin(j a) - sin((j-1)a)."""
    for l in range(st.shape[0]):
        x = x_front0[l] + speed[l] * t - of[l]
        on[l] = 1.0 if (x >= 0.0 and x <= L) else 0.0
        if resync:
            st[l] = math.sin(math.pi * x / L)
            ct[l] = math.cos(math.pi * x / L)
        else:
            s0 = st[l]
            st[l] = s0 * cd[l] + ct[l] * sd[l]
            ct[l] = ct[l] * cd[l] - s0 * sd[l]
        two_c[l] = 2.0 * ct[l]
        sm1[l] = 0.0
        sj[l] = st[l] * on[l]


@numba.njit(cache=True, boundscheck=False, fastmath=True, error_model="numpy")
def _batch_kernel(Cv, Kv, Sv_inv, cb, kb, sb_inv, two_zeta_omega, dof, kt, P, offs, L,
                  x_front0, speed, dt, n_steps, lane_steps, r_n, r_theta, theta,
                  d0, v0, a0, damp_moment, Ft, ML, uplift):
    # Every lane vector is a contiguous row (the lane index last); the inner loops run over
    # 1-D views of those rows, which LLVM vectorises.
    nv = Cv.shape[0]
    N = cb.shape[0]
    n = nv + N
    na = dof.shape[0]
    B = speed.shape[0]
    tau = theta * dt
    s_fac = tau * tau / 6.0
    inv_th = 1.0 / theta
    phi = np.zeros((na, N, B))
    s_th = np.zeros((na, B))
    c_th = np.zeros((na, B))
    s_1 = np.zeros((na, B))
    c_1 = np.zeros((na, B))
    sd = np.empty(B)
    cd = np.empty(B)
    d = d0.copy()
    v = v0.copy()
    a = a0.copy()
    dp = np.zeros((n, B))
    vp = np.zeros((n, B))
    rhs = np.zeros((n, B))  # the beam rows stay 0 until a lane is live
    zz = np.zeros((n, B))
    ath = np.zeros((n, B))
    gtz = np.zeros((na, B))
    cap = np.zeros((na, na, B))
    y = np.zeros((na, B))
    cf = np.ones((na, B))  # 1.0 in contact, 0.0 lifted
    inv_s = np.empty((na, B))
    rth = np.empty((na, B))
    rn1 = np.empty((na, B))
    tmp = np.empty(B)
    tmp2 = np.empty(B)
    on = np.empty(B)
    two_c = np.empty(B)
    sm1 = np.empty(B)
    sj = np.empty(B)
    zero = np.zeros(B)
    on_any = np.zeros(na, np.bool_)  # axle i on the span in some lane (theta instant)
    for l in range(B):
        ang = math.pi * speed[l] * dt / L
        sd[l] = math.sin(ang)
        cd[l] = math.cos(ang)
    for i in range(na):
        for l in range(B):
            inv_s[i, l] = 1.0 / (s_fac * kt[i, l]) if kt[i, l] > 0.0 else _LIFTED
    # every lane starts at step 0 (the caller shifts lanes in time to align their entries)
    live = False  # True once any lane has an axle on the span
    for step in range(n_steps):
        resync = (step & 255) == 0
        if not live:
            for i in range(na):
                for l in range(B):
                    if x_front0[l] + speed[l] * (step * dt + tau) - offs[i, l] >= 0.0:
                        live = True
            resync = resync or live
        # Until then every beam is exactly at rest and unloaded: its modes are skipped.
        Nm = N if live else 0
        for i in range(na):
            for l in range(B):
                rth[i, l] = r_theta[l, step, i]
                rn1[i, l] = r_n[l, step + 1, i]
        # mode shapes at t_n + theta dt (Eqs. 11, 13); angles rotate by a fixed step
        if live:
            for i in range(na):
                on_any[i] = False
                _lane_shapes(s_th[i], c_th[i], offs[i], x_front0, speed, step * dt + tau, L,
                             resync, cd, sd, on, two_c, sm1, sj)
                for l in range(B):
                    if on[l] > 0.5:
                        on_any[i] = True
                for j in range(N):
                    pr = phi[i, j]
                    for l in range(B):
                        pr[l] = sj[l]
                        s_next = two_c[l] * sj[l] - sm1[l]
                        sm1[l] = sj[l]
                        sj[l] = s_next
        # predictors (B2)-(B3) without their a_theta terms
        for k in range(nv + Nm):
            dk, vk, ak, dpk, vpk = d[k], v[k], a[k], dp[k], vp[k]
            for l in range(B):
                dpk[l] = dk[l] + tau * vk[l] + tau * tau / 3.0 * ak[l]
                vpk[l] = vk[l] + 0.5 * tau * ak[l]
        for _ in range(12):
            # rhs = f - C vp - K_theta dp
            for k in range(nv):
                rk = rhs[k]
                for l in range(B):
                    rk[l] = 0.0
                for m in range(nv):
                    ck, kk, vpm, dpm = Cv[k, m], Kv[k, m], vp[m], dp[m]
                    for l in range(B):
                        rk[l] -= ck[l] * vpm[l] + kk[l] * dpm[l]
            for j in range(Nm):
                rk, vpj, dpj = rhs[nv + j], vp[nv + j], dp[nv + j]
                c1, k1 = cb[j], kb[j]
                for l in range(B):
                    rk[l] = -c1 * vpj[l] - k1 * dpj[l]
            for i in range(na):
                di = dof[i]
                src = dp[di] if di >= 0 else zero
                for l in range(B):
                    tmp[l] = src[l]
                for j in range(Nm if on_any[i] else 0):
                    pr, dpj = phi[i, j], dp[nv + j]
                    for l in range(B):
                        tmp[l] -= pr[l] * dpj[l]
                cfi, kti, Pi, ri = cf[i], kt[i], P[i], rth[i]
                for l in range(B):
                    # tmp2: the tyre's load on the beam, c_i (P_i + k_i (r_i + g_i . dp))
                    coef = cfi[l] * kti[l] * (ri[l] + tmp[l])
                    tmp2[l] = cfi[l] * Pi[l] + coef
                    tmp[l] = (1.0 - cfi[l]) * Pi[l] - coef
                if di >= 0:
                    rk = rhs[di]
                    for l in range(B):
                        rk[l] += tmp[l]
                for j in range(Nm if on_any[i] else 0):
                    pr, rk = phi[i, j], rhs[nv + j]
                    for l in range(B):
                        rk[l] += tmp2[l] * pr[l]
            # zz = S0^-1 rhs
            for k in range(nv):
                zk = zz[k]
                for l in range(B):
                    zk[l] = 0.0
                for m in range(nv):
                    sk, rm = Sv_inv[k, m], rhs[m]
                    for l in range(B):
                        zk[l] += sk[l] * rm[l]
            for j in range(Nm):
                zk, rk = zz[nv + j], rhs[nv + j]
                sbj = sb_inv[j]
                for l in range(B):
                    zk[l] = sbj * rk[l]
            # capacitance diag(1/s_i) + E^T Sv^-1 E + Phi^T Sb^-1 Phi, and G^T zz
            for p in range(na):
                dpp = dof[p]
                g = gtz[p]
                src = zz[dpp] if dpp >= 0 else zero
                for l in range(B):
                    g[l] = src[l]
                for j in range(Nm if on_any[p] else 0):
                    pr, zj = phi[p, j], zz[nv + j]
                    for l in range(B):
                        g[l] -= pr[l] * zj[l]
                for q in range(p, na):
                    dq = dof[q]
                    src = Sv_inv[dpp, dq] if (dpp >= 0 and dq >= 0) else zero
                    for l in range(B):
                        tmp[l] = src[l]
                    for j in range(Nm if (on_any[p] and on_any[q]) else 0):
                        pp, pq = phi[p, j], phi[q, j]
                        sbj = sb_inv[j]
                        for l in range(B):
                            tmp[l] += sbj * pp[l] * pq[l]
                    if p == q:
                        isp, cfp = inv_s[p], cf[p]
                        for l in range(B):
                            tmp[l] += isp[l] if cfp[l] > 0.5 else _LIFTED
                    cpq, cqp = cap[p, q], cap[q, p]
                    for l in range(B):
                        cpq[l] = tmp[l]
                        cqp[l] = tmp[l]
            # Cholesky of cap in every lane at once, then the two triangular solves
            for p in range(na):
                for q in range(p + 1):
                    cpq = cap[p, q]
                    for l in range(B):
                        tmp[l] = cpq[l]
                    for r in range(q):
                        cpr, cqr = cap[p, r], cap[q, r]
                        for l in range(B):
                            tmp[l] -= cpr[l] * cqr[l]
                    if p == q:
                        for l in range(B):
                            cpq[l] = math.sqrt(tmp[l])
                    else:
                        cqq = cap[q, q]
                        for l in range(B):
                            cpq[l] = tmp[l] / cqq[l]
            for p in range(na):
                yp, g = y[p], gtz[p]
                for l in range(B):
                    tmp[l] = g[l]
                for r in range(p):
                    cpr, yr = cap[p, r], y[r]
                    for l in range(B):
                        tmp[l] -= cpr[l] * yr[l]
                cpp = cap[p, p]
                for l in range(B):
                    yp[l] = tmp[l] / cpp[l]
            for p in range(na - 1, -1, -1):
                yp = y[p]
                for l in range(B):
                    tmp[l] = yp[l]
                for r in range(p + 1, na):
                    crp, yr = cap[r, p], y[r]
                    for l in range(B):
                        tmp[l] -= crp[l] * yr[l]
                cpp = cap[p, p]
                for l in range(B):
                    yp[l] = tmp[l] / cpp[l]
            # a_theta = zz - S0^-1 G y
            for k in range(nv + Nm):
                ak, zk = ath[k], zz[k]
                for l in range(B):
                    ak[l] = zk[l]
            for p in range(na):
                dpp = dof[p]
                yp = y[p]
                if dpp >= 0:
                    for k in range(nv):
                        ak, sk = ath[k], Sv_inv[k, dpp]
                        for l in range(B):
                            ak[l] -= sk[l] * yp[l]
                for j in range(Nm if on_any[p] else 0):
                    ak, pr = ath[nv + j], phi[p, j]
                    sbj = sb_inv[j]
                    for l in range(B):
                        ak[l] += sbj * pr[l] * yp[l]
            # contact at t_theta with d_theta = dp + tau^2/6 a_theta (Eq. 5)
            changed = False
            for i in range(na):
                di = dof[i]
                if di >= 0:
                    dpi, ai = dp[di], ath[di]
                    for l in range(B):
                        tmp[l] = dpi[l] + s_fac * ai[l]
                else:
                    for l in range(B):
                        tmp[l] = 0.0
                for j in range(Nm if on_any[i] else 0):
                    pr, dpj, aj = phi[i, j], dp[nv + j], ath[nv + j]
                    for l in range(B):
                        tmp[l] -= pr[l] * (dpj[l] + s_fac * aj[l])
                cfi, kti, Pi, ri = cf[i], kt[i], P[i], rth[i]
                for l in range(B):
                    f = Pi[l] + kti[l] * (tmp[l] + ri[l])
                    new = 1.0 if f > 0.0 else 0.0
                    if new != cfi[l]:
                        changed = True
                        cfi[l] = new
            if not changed:
                break
        for l in range(B):
            lifted = False
            for i in range(na):
                if cf[i, l] < 0.5:
                    lifted = True
            if lifted and step < lane_steps[l]:
                uplift[l] += 1
        # (B4)-(B6)
        for k in range(nv + Nm):
            dk, vk, ak, atk = d[k], v[k], a[k], ath[k]
            for l in range(B):
                a1 = (1.0 - inv_th) * ak[l] + inv_th * atk[l]
                dk[l] += dt * vk[l] + dt * dt / 3.0 * ak[l] + dt * dt / 6.0 * a1
                vk[l] += 0.5 * dt * (ak[l] + a1)
                ak[l] = a1
        # tyre forces and modal load at t_n+1
        for i in range(na):
            di = dof[i]
            src = d[di] if di >= 0 else zero
            for l in range(B):
                tmp[l] = src[l]
            if live:
                _lane_shapes(s_1[i], c_1[i], offs[i], x_front0, speed, (step + 1) * dt, L,
                             resync, cd, sd, on, two_c, sm1, sj)
                for j in range(N):
                    dj = d[nv + j]
                    for l in range(B):
                        tmp[l] -= sj[l] * dj[l]
                        s_next = two_c[l] * sj[l] - sm1[l]
                        sm1[l] = sj[l]
                        sj[l] = s_next
            cfi, kti, Pi, ri = cf[i], kt[i], P[i], rn1[i]
            for l in range(B):
                f = Pi[l] + kti[l] * (tmp[l] + ri[l])
                Ft[l, step + 1, i] = cfi[l] * f if f > 0.0 else 0.0
        for j in range(N):
            w2 = damp_moment * two_zeta_omega[j]
            aj, vj = a[nv + j], v[nv + j]
            for l in range(B):
                ML[l, step + 1, j] = aj[l] + w2 * vj[l]


def _lane_constants(vehicle, beam: Beam, settings: Settings):
    sys = coupled_system_for(vehicle, beam, settings.modes)
    Sv_inv, sb_inv = _step_constants(sys, settings.dt, settings.theta)
    return sys, Sv_inv, sb_inv


def simulate_batch(
    cases: Sequence[CrossingCase],
    beam: Beam,
    settings: Settings = DEFAULT_SETTINGS,
) -> list[CrossingMetrics]:
    """Per-crossing metrics of many crossings on one beam, :data:`LANES` at a time.

    Every vehicle of a batch must have the same structure (degrees of freedom and axles);
    their parameters may differ (a fleet). Results equal those of
    :func:`assess.model.simulate` followed by ``metrics()``, crossing by crossing.
    """
    out: list[CrossingMetrics] = []
    # balanced chunks: 101 cases run as 7 chunks of 14-15 lanes, not 6 of 16 and one of 5
    n_chunks = max(1, math.ceil(len(cases) / LANES))
    size = math.ceil(len(cases) / n_chunks) if cases else 0
    for start in range(0, len(cases), max(size, 1)):
        out.extend(_run_chunk(list(cases[start:start + size]), beam, settings))
    return out


def _run_chunk(cases: list[CrossingCase], beam: Beam, settings: Settings):
    B = len(cases)
    dt, theta, L = settings.dt, settings.theta, beam.span
    prepared = [_lane_constants(c.vehicle, beam, settings) for c in cases]
    sys0 = prepared[0][0]
    check_time_step(dt, float(sys0.omega[-1]), settings.modes)
    v0 = sys0.vehicle
    for sys, _, _ in prepared[1:]:
        if sys.vehicle.n_dof != v0.n_dof or not np.array_equal(sys.vehicle.axle_dof,
                                                                v0.axle_dof):
            raise ConfigError("a batch needs vehicles of one structure (same dofs and axles)")
    nv, na, N = v0.n_dof, v0.n_axles, settings.modes
    speeds = np.empty(B)
    approach = np.empty(B)
    steps = np.empty(B, np.int64)
    for l, c in enumerate(cases):
        sp = check_positive("speed", c.speed, "m/s")
        if sp > MAX_SPEED:
            raise ConfigError(f"speed = {sp:g} m/s: must be at most {MAX_SPEED:g} m/s")
        speeds[l] = sp
        approach[l] = approach_for(c.road, c.approach)
        length = prepared[l][0].vehicle.length
        steps[l] = int(math.ceil((approach[l] + L + length) / sp / dt - 1e-9))
    # Each lane's approach runs by the linear recurrence up to its own first step on the span
    # (s_l); the kernel then starts every lane at its s_l, so lanes of different speeds enter
    # the span together and the chunk is as long as its longest time on the span.
    n = nv + N
    d0, vel0, a0 = np.zeros((n, B)), np.zeros((n, B)), np.zeros((n, B))
    start = np.zeros(B, np.int64)
    first_rows = []
    for l, c in enumerate(cases):
        sys = prepared[l][0]
        x0 = -approach[l] - sys.vehicle.axle_offsets
        rough = c.road is not None and not c.road.is_smooth
        if rough:
            c.road.check_covers(float(x0[-1]), float(x0[0] + speeds[l] * steps[l] * dt))
        s0 = min(first_live_step(-approach[l], speeds[l], dt, theta), int(steps[l]))
        if rough:
            ra = c.road.elevation_along(x0, speeds[l], dt, s0 + 1)
            rt = c.road.elevation_along(x0, speeds[l], dt, s0, theta * dt)
        else:
            ra, rt = np.zeros((s0 + 1, na)), np.zeros((s0, na))
        Z, Zd, Zdd = (np.empty((s0 + 1, n)) for _ in range(3))
        Fa = np.empty((s0 + 1, na))
        s0 = approach_rows(sys, -approach[l], speeds[l], dt, s0, ra, rt, theta, Z, Zd, Zdd, Fa,
                           store=False)
        start[l] = s0
        d0[:, l], vel0[:, l], a0[:, l] = Z[s0], Zd[s0], Zdd[s0]
        first_rows.append(Fa[s0].copy())
    live = steps - start
    n_live = int(live.max())
    Cv = np.empty((nv, nv, B))
    Kv = np.empty((nv, nv, B))
    Sv = np.empty((nv, nv, B))
    kt = np.empty((na, B))
    P = np.empty((na, B))
    offs = np.empty((na, B))
    r_n = np.zeros((B, n_live + 1, na))
    r_th = np.zeros((B, n_live, na))
    x_start = np.empty(B)  # front-axle position at each lane's first kernel step
    for l, (c, (sys, Sv_inv, _)) in enumerate(zip(cases, prepared, strict=True)):
        v = sys.vehicle
        Cv[:, :, l], Kv[:, :, l], Sv[:, :, l] = v.damping, v.stiffness, Sv_inv
        kt[:, l], P[:, l], offs[:, l] = v.tyre_stiffness, v.static_loads, v.axle_offsets
        x_start[l] = -approach[l] + speeds[l] * start[l] * dt
        if c.road is not None and not c.road.is_smooth:
            xl = x_start[l] - v.axle_offsets
            c.road.elevation_along(xl, speeds[l], dt, n_live + 1, out=r_n[l])
            c.road.elevation_along(xl, speeds[l], dt, n_live, theta * dt, out=r_th[l])
    Ft = np.empty((B, n_live + 1, na))
    ML = np.zeros((B, n_live + 1, N))
    for l in range(B):
        Ft[l, 0] = first_rows[l]
    _, _, sb_inv = prepared[0]
    uplift = np.zeros(B, np.int64)
    two_zeta_omega = 2.0 * beam.damping * sys0.omega
    _batch_kernel(Cv, Kv, Sv, sys0.c_b, sys0.k_b, sb_inv, two_zeta_omega, v0.axle_dof, kt, P,
                  offs, float(L), x_start, speeds, float(dt), n_live, live,
                  r_n, r_th, float(theta), d0, vel0, a0,
                  1.0 if settings.damping_moment else 0.0, Ft, ML, uplift)
    xs = section_grid(L, settings.section_spacing)
    kappa = inertial_coefficients(beam.mass_per_length, L, N)
    out = []
    for l in range(B):
        sys = prepared[l][0]
        n_t = int(live[l]) + 1
        # before its first kernel step a lane has no axle on the span: M = 0 there
        best, g, t_best, mid, _ = field_maximum(
            xs, L, kappa, x_start[l] - sys.vehicle.axle_offsets, speeds[l], dt,
            Ft[l, :n_t], ML[l, :n_t])
        t_best += start[l] * dt
        static_cop, static_max, ref = _static_reference(sys, settings.section_spacing)
        out.append(CrossingMetrics(
            daf=mid / ref, fdaf=best / ref, cop=float(xs[g]), time_of_max=t_best,
            front_axle_at_max=float(-approach[l] + speeds[l] * t_best), static_cop=static_cop,
            static_max=static_max, static_max_mid=ref, max_total=best, max_total_mid=mid,
            uplift_steps=int(uplift[l])))
    return out
