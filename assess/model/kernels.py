"""The compiled Wilson-theta step of the coupled system (numba), one crossing or many.

Both kernels take the step of :mod:`assess.model.coupled` (Eq. B1 imposed at t_n + theta dt,
B2-B6 around it) and solve S_theta = S_0 + sum_contact s_i g_i g_i^T (s_i = tau^2/6 k_ti)
through the Sherman-Morrison-Woodbury identity: S_0 is block diagonal and constant
(:func:`assess.model.coupled.step_constants`), so each step costs one small capacitance
matrix (one row and column per tyre in contact) and its L D L^T factors.

:func:`crossing_steps` integrates one crossing (used by :mod:`assess.model.fast`);
:func:`batch_steps` integrates many crossings side by side in the vector lanes, every array
carrying the lane as its last, fastest index (used by :mod:`assess.model.batch`).

Arguments come in groups (tuples, which numba unpacks at compile time at no cost):

- ``vehicle`` = (Cv, Kv, Sv_inv, dof, kt, P, ...): vehicle damping and stiffness, S_0^-1
  of the vehicle block, each axle's degree of freedom (-1 for none), tyre stiffness k_ti and
  static load P_i; then, for one crossing, the block bounds of each coordinate (the vehicles
  of an event are uncoupled blocks), in the batch the offset d_i behind the front axle;
- ``beam`` = (cb, kb, sb_inv, L) (+ (two_zeta_omega, damp_moment) in the batch): the modal
  damping and stiffness times m_b, S_0^-1 of the beam block and the span;
- ``motion`` (one crossing) = (front, offset, velocity, accel, accel_from) per axle
  (:class:`assess.model.motion.Motion`), ``steps`` = (dt, theta, step0, n_steps); in the batch
  ``steps`` = (x_front0, speed, dt, theta, n_steps, lane_steps): where the front axle is at
  t = 0, the step and the steps to take;
- ``road`` = (r_n, r_theta): the road under each axle at t_n and at t_n + theta dt;
- the state rows or outputs, written in place.

Mode shapes phi_ij = eps_i sin(j pi x_i / L) (Eqs. 11, 13) are not tabulated: the angle
pi x_i / L of an axle at constant speed advances by a fixed rotation per step (recomputed
exactly every 256 steps so that rounding cannot accumulate; every step for an axle that
accelerates) and sin(j a) follows from the Chebyshev recurrence
sin((j+1)a) = 2 cos(a) sin(j a) - sin((j-1)a).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from assess.model.coupled import MAX_CONTACT_ITERATIONS

__all__ = ["LIFTED_CAPACITANCE", "axle_position", "batch_steps", "chebyshev_next",
           "crossing_steps", "rotate", "rotating_mode_shapes"]

# A lifted tyre keeps its place in the batch's capacitance matrix with this diagonal, so its
# coupling vanishes to round-off without a branch per lane.
LIFTED_CAPACITANCE = 1e30


# The two recurrences both kernels use, inlined into each caller (so each keeps its own
# floating-point flags).
@numba.njit(inline="always")
def rotate(s, c, sin_d, cos_d):
    """(sin, cos) of a + d from (sin a, cos a) and (sin d, cos d): the fixed rotation by which
    the angle pi x_i / L of an axle at constant speed advances each step."""
    return s * cos_d + c * sin_d, c * cos_d - s * sin_d


@numba.njit(inline="always")
def chebyshev_next(two_cos_a, s_j, s_jm1):
    """sin((j+1)a) = 2 cos(a) sin(j a) - sin((j-1)a): the next mode's shape at one point."""
    return two_cos_a * s_j - s_jm1


@numba.njit(cache=True, fastmath=False, boundscheck=False)
def rotating_mode_shapes(x, L, N, phi, ang, resync, exact, s_prev, c_prev, sd, cd, on, use,
                         stale):
    """phi[i, :] = eps_i sin(j pi x_i / L) for the axles with ``use[i]``. The angle of axle
    i advances by its fixed rotation (sd[i], cd[i]) each call (s_prev, c_prev hold sin/cos of
    the base angle); every call with ``resync``, and every call for an axle with ``exact[i]``
    (one that accelerates) or ``stale[i]`` (not used in the last call), computes it exactly,
    so rounding cannot accumulate. ``on[i]``: axle i is used and on the span."""
    n_ax = x.shape[0]
    for i in range(n_ax):
        if not use[i]:
            on[i] = False
            stale[i] = True
            continue
        if resync or exact[i] or stale[i]:
            s1 = math.sin(ang[i])
            c1 = math.cos(ang[i])
            stale[i] = False
        else:
            s1, c1 = rotate(s_prev[i], c_prev[i], sd[i], cd[i])
        s_prev[i] = s1
        c_prev[i] = c1
        if x[i] < 0.0 or x[i] > L:
            on[i] = False
            for j in range(N):
                phi[i, j] = 0.0
        else:
            on[i] = True
            # Chebyshev recurrence: sin((j+1)a) = 2 cos(a) sin(j a) - sin((j-1)a)
            two_c = 2.0 * c1
            sm1 = 0.0
            s = s1
            for j in range(N):
                phi[i, j] = s
                s_next = chebyshev_next(two_c, s, sm1)
                sm1 = s
                s = s_next


@numba.njit(inline="always")
def axle_position(front, offset, velocity, accel, accel_from, i, t):
    """x_i(t) (assess.model.motion): front + v t + a max(t - t_a, 0)^2 / 2 - d."""
    s = max(t - accel_from[i], 0.0)
    return front[i] + velocity[i] * t + 0.5 * accel[i] * s * s - offset[i]


@numba.njit(cache=True, boundscheck=False, fastmath=True)
def crossing_steps(vehicle, beam, motion, steps, road, state, active):
    """Steps step0..n_steps-1 of one crossing or event; row step0 of the state holds the
    start.

    ``vehicle`` = (Cv, Kv, Sv_inv, dof, kt, P, blo, bhi): the vehicle arrays of the module
    docstring, block diagonal over the vehicles of an event: the coordinates coupled to
    coordinate k are blo[k]..bhi[k]-1 (one block of all of them for a single vehicle).
    ``motion`` = (front, offset, velocity, accel, accel_from) per axle
    (:class:`assess.model.motion.Motion`); ``steps`` = (dt, theta, step0, n_steps).
    ``state`` = (Z, Zd, Zdd, Ft): z, z', z'' (n_t, n) and the tyre forces (n_t, n_axles),
    filled in place from row step0 + 1. ``active`` = (dof_on, dof_off, axle_on, axle_off):
    each coordinate and each axle is integrated in the steps on <= step < off only (a
    vehicle of an event while it can touch the span); its other rows are left as they are
    (filled by the caller: the vehicle alone on its rigid road). Returns (steps with a tyre
    lifted, active-set re-solves).
    """
    Cv, Kv, Sv_inv, dof, kt, P, blo, bhi = vehicle
    cb, kb, sb_inv, L = beam
    front, offs, vel, accel, accel_from = motion
    dt, theta, step0, n_steps = steps
    r_n, r_theta = road
    Z, Zd, Zdd, Ft = state
    dof_on, dof_off, ax_on, ax_off = active
    nv = Cv.shape[0]
    N = cb.shape[0]
    n = nv + N
    na = P.shape[0]
    tau = theta * dt
    s_fac = tau * tau / 6.0
    # per-tyre coupling scale in S_theta: s_i = tau^2/6 k_i
    phi_th = np.zeros((na, N))
    phis = np.zeros((na, N))  # phi_th scaled by the beam block's S0^-1: phi_ij sb_j
    phi_1 = np.zeros((na, N))
    x_th = np.empty(na)
    x_1 = np.empty(na)
    ang_th = np.empty(na)
    ang_1 = np.empty(na)
    s_th = np.zeros(na)
    c_th = np.zeros(na)
    s_1 = np.zeros(na)
    c_1 = np.zeros(na)
    on_th = np.zeros(na, np.bool_)
    on_1 = np.zeros(na, np.bool_)
    stale_th = np.ones(na, np.bool_)
    stale_1 = np.ones(na, np.bool_)
    d_pred = np.empty(n)
    v_pred = np.empty(n)
    rhs = np.empty(n)
    zz = np.empty(n)
    a_th = np.empty(n)
    gtu = np.empty(na)
    gtz = np.empty(na)
    cap = np.empty((na, na))
    yv = np.empty(na)
    dg = np.empty(na)  # D and 1/D of cap = L D L^T
    inv_d = np.empty(na)
    act = np.empty(na, np.int64)
    contact = np.ones(na, np.bool_)
    dact = np.ones(nv, np.bool_)
    aact = np.ones(na, np.bool_)
    f = np.empty(na)
    # rotation per step of the angle pi x / L of each axle (exact every step if it
    # accelerates)
    sd = np.empty(na)
    cd = np.empty(na)
    exact = np.zeros(na, np.bool_)
    for i in range(na):
        dang = math.pi * vel[i] * dt / L
        sd[i] = math.sin(dang)
        cd[i] = math.cos(dang)
        exact[i] = accel[i] != 0.0
    whole = nv == 0 or bhi[0] == nv  # one vehicle: one block
    uplift = 0
    iterations = 0
    # Until the first axle reaches the span the beam stays exactly at rest (no load on it),
    # so its modal equations are skipped: Nb = 0 modes are integrated on the approach.
    live = False
    for step in range(step0, n_steps):
        resync = ((step - step0) & 255) == 0
        for k in range(nv):
            dact[k] = dof_on[k] <= step and step < dof_off[k]
        for i in range(na):
            aact[i] = ax_on[i] <= step and step < ax_off[i]
        t_th = step * dt + tau
        for i in range(na):
            if not aact[i]:
                continue
            x_th[i] = axle_position(front, offs, vel, accel, accel_from, i, t_th)
            ang_th[i] = math.pi * x_th[i] / L
            if x_th[i] >= 0.0 and x_th[i] <= L:
                if not live:
                    resync = True
                live = True
        Nb = N if live else 0
        nl = nv + Nb
        # mode shapes under the axles at t_n + theta dt (Eqs. 11, 13)
        if live:
            rotating_mode_shapes(x_th, L, N, phi_th, ang_th, resync, exact, s_th, c_th, sd, cd,
                                 on_th, aact, stale_th)
            for i in range(na):
                if on_th[i]:
                    for j in range(N):
                        phis[i, j] = phi_th[i, j] * sb_inv[j]
        # predictors (B2)-(B3) without the a_theta terms
        for k in range(nl):
            if k < nv and not dact[k]:
                continue
            d_pred[k] = Z[step, k] + tau * Zd[step, k] + tau * tau / 3.0 * Zdd[step, k]
            v_pred[k] = Zd[step, k] + 0.5 * tau * Zdd[step, k]
        for _ in range(MAX_CONTACT_ITERATIONS):
            # (B1) with (B2)-(B3) substituted, S_theta a_theta = rhs: the vehicle's (Eq. 3)
            # and the modes' (Eq. 12 times m_b) equations, coupled by the tyres (Eq. 5):
            # rhs = f - C v_pred - K0 d_pred - sum_i c_i k_i g_i (g_i . d_pred)
            if whole:
                for k in range(nv):
                    acc = 0.0
                    for m in range(nv):
                        acc += Cv[k, m] * v_pred[m] + Kv[k, m] * d_pred[m]
                    rhs[k] = -acc
            else:
                for k in range(nv):
                    if not dact[k]:
                        continue
                    acc = 0.0
                    for m in range(blo[k], bhi[k]):
                        acc += Cv[k, m] * v_pred[m] + Kv[k, m] * d_pred[m]
                    rhs[k] = -acc
            for j in range(Nb):
                rhs[nv + j] = -cb[j] * v_pred[nv + j] - kb[j] * d_pred[nv + j]
            for i in range(na):
                if not aact[i]:
                    continue
                nbi = Nb if on_th[i] else 0  # an axle off the span has phi_i = 0
                # g_i . d_pred = y_i - w_i
                w = 0.0
                for j in range(nbi):
                    w += phi_th[i, j] * d_pred[nv + j]
                y = d_pred[dof[i]] if dof[i] >= 0 else 0.0
                gtu[i] = y - w
                if contact[i]:
                    # load: P_i phi_i - k_i r_i g_i; stiffness: - k_i g_i (g_i . d_pred)
                    coef = kt[i] * (r_theta[step, i] + gtu[i])
                    for j in range(nbi):
                        rhs[nv + j] += P[i] * phi_th[i, j] + coef * phi_th[i, j]
                    if dof[i] >= 0:
                        rhs[dof[i]] -= coef
                elif dof[i] >= 0:
                    rhs[dof[i]] += P[i]
            # Woodbury: S_theta^-1 = S0^-1 - S0^-1 G cap^-1 G^T S0^-1; first z = S0^-1 rhs
            if whole:
                for k in range(nv):
                    acc = 0.0
                    for m in range(nv):
                        acc += Sv_inv[k, m] * rhs[m]
                    zz[k] = acc
            else:
                for k in range(nv):
                    if not dact[k]:
                        continue
                    acc = 0.0
                    for m in range(blo[k], bhi[k]):
                        acc += Sv_inv[k, m] * rhs[m]
                    zz[k] = acc
            for j in range(Nb):
                zz[nv + j] = sb_inv[j] * rhs[nv + j]
            # active coupling tyres
            m_act = 0
            for i in range(na):
                if aact[i] and contact[i] and kt[i] > 0.0:
                    act[m_act] = i
                    m_act += 1
            # capacitance: diag(1/s_i) + E^T Sv^-1 E + Phi^T Sb^-1 Phi, and G^T z
            for p in range(m_act):
                ip = act[p]
                dp = dof[ip]
                nbp = Nb if on_th[ip] else 0
                w = 0.0
                for j in range(nbp):
                    w += phi_th[ip, j] * zz[nv + j]
                gtz[p] = (zz[dp] if dp >= 0 else 0.0) - w
                for q in range(p, m_act):
                    iq = act[q]
                    dq = dof[iq]
                    acc = 0.0
                    for j in range(nbp if on_th[iq] else 0):
                        acc += phis[ip, j] * phi_th[iq, j]
                    if dp >= 0 and dq >= 0:
                        acc += Sv_inv[dp, dq]
                    if p == q:
                        acc += 1.0 / (s_fac * kt[ip])
                    cap[p, q] = acc
                    cap[q, p] = acc
            # solve cap y = G^T z by cap = L D L^T (cap is symmetric positive definite; L unit
            # lower triangular in cap's lower triangle, 1/D in inv_d): one division per tyre
            # and no square root on the step's critical path
            for p in range(m_act):
                acc = cap[p, p]
                for r in range(p):
                    acc -= cap[p, r] * cap[p, r] * dg[r]
                dg[p] = acc
                inv_d[p] = 1.0 / acc
                for q in range(p + 1, m_act):
                    acc = cap[q, p]
                    for r in range(p):
                        acc -= cap[q, r] * cap[p, r] * dg[r]
                    cap[q, p] = acc * inv_d[p]
            for p in range(m_act):
                acc = gtz[p]
                for r in range(p):
                    acc -= cap[p, r] * yv[r]
                yv[p] = acc
            for p in range(m_act - 1, -1, -1):
                acc = yv[p] * inv_d[p]
                for r in range(p + 1, m_act):
                    acc -= cap[r, p] * yv[r]
                yv[p] = acc
            # a_theta = z - S0^-1 G y
            for k in range(nl):
                a_th[k] = zz[k]
            for p in range(m_act):
                ip = act[p]
                dp = dof[ip]
                yp = yv[p]
                if dp >= 0:
                    if whole:
                        for k in range(nv):
                            a_th[k] -= Sv_inv[k, dp] * yp
                    else:
                        for k in range(blo[dp], bhi[dp]):
                            a_th[k] -= Sv_inv[k, dp] * yp
                for j in range(Nb if on_th[ip] else 0):
                    a_th[nv + j] += phis[ip, j] * yp
            # contact (Eq. 5) at t_theta with d_theta = d_pred + tau^2/6 a_theta. For a tyre in
            # the active set, G^T a_theta = G^T z - (cap - D^-1) y = D^-1 y, so its compression
            # is g.d_pred + s y / (s k) = gtu + y / k; the others need the full product.
            for p in range(m_act):
                f[act[p]] = P[act[p]] + kt[act[p]] * (gtu[act[p]] + r_theta[step, act[p]]) \
                    + yv[p]
            changed = False
            for i in range(na):
                if not aact[i]:
                    continue
                if not (contact[i] and kt[i] > 0.0):
                    w = 0.0
                    for j in range(Nb if on_th[i] else 0):
                        w += phi_th[i, j] * (d_pred[nv + j] + s_fac * a_th[nv + j])
                    y = (d_pred[dof[i]] + s_fac * a_th[dof[i]]) if dof[i] >= 0 else 0.0
                    f[i] = P[i] + kt[i] * (y - w + r_theta[step, i])
                new = f[i] > 0.0
                if new != contact[i]:
                    changed = True
                    contact[i] = new
            if not changed:
                break
            iterations += 1
        for i in range(na):
            if aact[i] and not contact[i]:
                uplift += 1
                break
        # back to t_{n+1}: (B4) a1, (B5) d1 (beta = 1/6), (B6) v1 (gamma = 1/2)
        inv_th = 1.0 / theta
        for k in range(nl):
            if k < nv and not dact[k]:
                continue
            a = Zdd[step, k]
            a1 = (1.0 - inv_th) * a + inv_th * a_th[k]
            Z[step + 1, k] = Z[step, k] + dt * Zd[step, k] + dt * dt / 3.0 * a + dt * dt / 6.0 * a1
            Zd[step + 1, k] = Zd[step, k] + 0.5 * dt * (a + a1)
            Zdd[step + 1, k] = a1
        # tyre forces at t_{n+1} (Eq. 5; 0 for a lifted tyre), the mode shapes there
        # (Eqs. 11, 13)
        for i in range(na):
            if not aact[i]:
                continue
            x_1[i] = axle_position(front, offs, vel, accel, accel_from, i, (step + 1) * dt)
            ang_1[i] = math.pi * x_1[i] / L
        if live:
            rotating_mode_shapes(x_1, L, N, phi_1, ang_1, resync, exact, s_1, c_1, sd, cd,
                                 on_1, aact, stale_1)
        else:
            for k in range(nv, n):
                Z[step + 1, k] = 0.0
                Zd[step + 1, k] = 0.0
                Zdd[step + 1, k] = 0.0
        for i in range(na):
            if not aact[i]:
                continue
            if not contact[i]:
                Ft[step + 1, i] = 0.0
                continue
            w = 0.0
            for j in range(Nb if on_1[i] else 0):
                w += phi_1[i, j] * Z[step + 1, nv + j]
            y = Z[step + 1, dof[i]] if dof[i] >= 0 else 0.0
            fi = P[i] + kt[i] * (y - w + r_n[step + 1, i])
            Ft[step + 1, i] = fi if fi > 0.0 else 0.0
    return uplift, iterations


@numba.njit(cache=True, boundscheck=False, fastmath=True)
def _lane_angles(st, ct, of, x_front0, speed, t, L, resync, cd, sd, on, two_c, sm1, sj):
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
            # the rotation of rotate(), written out: through the inlined call LLVM fuses
            # the products differently here and the batch's last bits would change
            s0 = st[l]
            st[l] = s0 * cd[l] + ct[l] * sd[l]
            ct[l] = ct[l] * cd[l] - s0 * sd[l]
        two_c[l] = 2.0 * ct[l]
        sm1[l] = 0.0
        sj[l] = st[l] * on[l]


@numba.njit(cache=True, boundscheck=False, fastmath=True, error_model="numpy")
def batch_steps(vehicle, beam, steps, road, start, out):
    """Steps 0..n_steps-1 of B crossings at once (lane l = crossing l).

    Every vehicle array has the lane as its last index ((nv, nv, B), (na, B)); ``road`` is
    ((B, n_steps + 1, na), (B, n_steps, na)); ``start`` = (d0, v0, a0), each (n, B), the state
    at step 0. ``out`` = (Ft (B, n_t, na), ML (B, n_t, N), uplift (B,)): the tyre forces, the
    modal load of Eq. 16 (q_j'' (+ 2 zeta omega_j q_j' with the damping moment)) and the steps
    with a tyre lifted, counted only within each lane's own ``lane_steps``.
    """
    Cv, Kv, Sv_inv, dof, kt, P, offs = vehicle
    cb, kb, sb_inv, L, two_zeta_omega, damp_moment = beam
    x_front0, speed, dt, theta, n_steps, lane_steps = steps
    r_n, r_theta = road
    d0, v0, a0 = start
    Ft, ML, uplift = out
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
    dg = np.zeros((na, B))  # D and 1/D of cap = L D L^T
    inv_d = np.zeros((na, B))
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
            inv_s[i, l] = 1.0 / (s_fac * kt[i, l]) if kt[i, l] > 0.0 else LIFTED_CAPACITANCE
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
        # mode shapes under the axles at t_n + theta dt (Eqs. 11, 13); angles rotate by a
        # fixed step
        if live:
            for i in range(na):
                on_any[i] = False
                _lane_angles(s_th[i], c_th[i], offs[i], x_front0, speed, step * dt + tau, L,
                             resync, cd, sd, on, two_c, sm1, sj)
                for l in range(B):
                    if on[l] > 0.5:
                        on_any[i] = True
                for j in range(N):
                    pr = phi[i, j]
                    for l in range(B):
                        pr[l] = sj[l]
                        s_next = chebyshev_next(two_c[l], sj[l], sm1[l])
                        sm1[l] = sj[l]
                        sj[l] = s_next
        # predictors (B2)-(B3) without their a_theta terms
        for k in range(nv + Nm):
            dk, vk, ak, dpk, vpk = d[k], v[k], a[k], dp[k], vp[k]
            for l in range(B):
                dpk[l] = dk[l] + tau * vk[l] + tau * tau / 3.0 * ak[l]
                vpk[l] = vk[l] + 0.5 * tau * ak[l]
        for _ in range(MAX_CONTACT_ITERATIONS):
            # (B1) with (B2)-(B3) substituted, S_theta a_theta = rhs: the vehicle's (Eq. 3)
            # and the modes' (Eq. 12 times m_b) equations, coupled by the tyres in contact
            # (Eq. 5): rhs = f - C vp - K_theta dp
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
            # Woodbury: S_theta^-1 = S0^-1 - S0^-1 G cap^-1 G^T S0^-1; first zz = S0^-1 rhs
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
                            tmp[l] += isp[l] if cfp[l] > 0.5 else LIFTED_CAPACITANCE
                    cpq, cqp = cap[p, q], cap[q, p]
                    for l in range(B):
                        cpq[l] = tmp[l]
                        cqp[l] = tmp[l]
            # cap = L D L^T in every lane at once (L unit lower triangular in cap's lower
            # triangle, 1/D in inv_d), then the two triangular solves
            for p in range(na):
                cpp, dgp, idp = cap[p, p], dg[p], inv_d[p]
                for l in range(B):
                    tmp[l] = cpp[l]
                for r in range(p):
                    cpr, dgr = cap[p, r], dg[r]
                    for l in range(B):
                        tmp[l] -= cpr[l] * cpr[l] * dgr[l]
                for l in range(B):
                    dgp[l] = tmp[l]
                    idp[l] = 1.0 / tmp[l]
                for q in range(p + 1, na):
                    cqp = cap[q, p]
                    for l in range(B):
                        tmp[l] = cqp[l]
                    for r in range(p):
                        cqr, cpr, dgr = cap[q, r], cap[p, r], dg[r]
                        for l in range(B):
                            tmp[l] -= cqr[l] * cpr[l] * dgr[l]
                    for l in range(B):
                        cqp[l] = tmp[l] * idp[l]
            for p in range(na):
                yp, g = y[p], gtz[p]
                for l in range(B):
                    tmp[l] = g[l]
                for r in range(p):
                    cpr, yr = cap[p, r], y[r]
                    for l in range(B):
                        tmp[l] -= cpr[l] * yr[l]
                for l in range(B):
                    yp[l] = tmp[l]
            for p in range(na - 1, -1, -1):
                yp, idp = y[p], inv_d[p]
                for l in range(B):
                    tmp[l] = yp[l] * idp[l]
                for r in range(p + 1, na):
                    crp, yr = cap[r, p], y[r]
                    for l in range(B):
                        tmp[l] -= crp[l] * yr[l]
                for l in range(B):
                    yp[l] = tmp[l]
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
        # back to t_{n+1}: (B4) a1, (B5) d1 (beta = 1/6), (B6) v1 (gamma = 1/2)
        for k in range(nv + Nm):
            dk, vk, ak, atk = d[k], v[k], a[k], ath[k]
            for l in range(B):
                a1 = (1.0 - inv_th) * ak[l] + inv_th * atk[l]
                dk[l] += dt * vk[l] + dt * dt / 3.0 * ak[l] + dt * dt / 6.0 * a1
                vk[l] += 0.5 * dt * (ak[l] + a1)
                ak[l] = a1
        # tyre forces at t_n+1 (Eq. 5, with the mode shapes there, Eqs. 11, 13), and the
        # modal load q_j'' (+ 2 zeta omega_j q_j') that the moment of Eq. 16 multiplies
        # (Eqs. 14-16 are evaluated from these outside, by assess.model.moment)
        for i in range(na):
            di = dof[i]
            src = d[di] if di >= 0 else zero
            for l in range(B):
                tmp[l] = src[l]
            if live:
                _lane_angles(s_1[i], c_1[i], offs[i], x_front0, speed, (step + 1) * dt, L,
                             resync, cd, sd, on, two_c, sm1, sj)
                for j in range(N):
                    dj = d[nv + j]
                    for l in range(B):
                        tmp[l] -= sj[l] * dj[l]
                        s_next = chebyshev_next(two_c[l], sj[l], sm1[l])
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
