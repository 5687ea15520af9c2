"""Bending moments of the beam: static, quasi-static, inertial and total (Eqs. 14-16).

Symbols (SI units): x section, m; x_i axle position, m; F_ti tyre force, N; q_j'' modal
acceleration, m/s^2; M moment, N m, sagging positive.

    M(x, t)   = M_R(x, t) + M_mu(x, t)                                          (Eq. 14)
    M_R(x, t) = sum_i eps_i F_ti G(x, x_i)                                       (Eq. 15)
    G(x, xi)  = min(x, xi) (L - max(x, xi)) / L     (moment influence line of a unit load)
    M_mu(x,t) = -(mu L^2 / pi^2) sum_j q_j'' / j^2 sin(j pi x / L)   (Eq. 16, docs/PAPER.md)

The static moment M_s uses the static axle loads P_i in place of F_ti and has no inertial
part. The section maxima over a crossing are found by :func:`field_maximum`, exact on the
section grid: time steps are visited in decreasing order of a rigorous upper bound and the
search stops when no remaining step can beat the best value, and the instants at which an
axle passes a section (where M(x, t) has a kink in t) are evaluated by linear interpolation of
the step's forces and accelerations, so the maximum does not depend on how the axle positions
happen to fall on the time grid.
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np

from assess.model.beam import mode_shapes

__all__ = [
    "field_maximum",
    "field_maximum_reference",
    "influence_line",
    "inertial_coefficients",
    "moment_field",
    "section_grid",
    "static_envelope",
    "static_moment",
]


def section_grid(span: float, spacing: float) -> np.ndarray:
    """Sections 0..L at about ``spacing`` m, an even number of intervals (mid-span included)."""
    n = max(2, int(round(span / spacing)))
    n += n % 2
    return np.linspace(0.0, span, n + 1)


def influence_line(x: np.ndarray, xi: np.ndarray, span: float) -> np.ndarray:
    """G(x, xi): moment at sections x (shape (n_x,)) of unit loads at xi (shape (..., n_axles)).

    Loads off the span (xi < 0 or xi > L) contribute nothing (Eq. 13). Returns shape
    (..., n_axles, n_x).
    """
    x = np.asarray(x, dtype=float)
    xi = np.asarray(xi, dtype=float)[..., None]
    G = np.minimum(x, xi) * (span - np.maximum(x, xi)) / span
    return np.where((xi >= 0.0) & (xi <= span), G, 0.0)


def static_moment(x: np.ndarray, loads: np.ndarray, positions: np.ndarray, span: float):
    """sum_i F_i G(x, x_i) (Eq. 15): positions shape (n_t, n_axles) -> (n_t, n_x), N m."""
    G = influence_line(x, positions, span)
    return np.einsum("...i,...ix->...x", np.broadcast_to(loads, positions.shape), G)


def inertial_coefficients(mass_per_length: float, span: float, modes: int) -> np.ndarray:
    """kappa_j = mu L^2 / (pi^2 j^2), so that M_mu = -sum_j kappa_j q_j'' sin(j pi x/L)."""
    j = np.arange(1, modes + 1, dtype=float)
    return mass_per_length * span**2 / (math.pi**2 * j**2)


def static_envelope(x: np.ndarray, loads: np.ndarray, offsets: np.ndarray, span: float):
    """Maximum static moment at each section over every vehicle position, N m (Figs. 3-4).

    For point loads the maximum at a section occurs with one of the axles over it, so the
    envelope is exact: for each axle k put it at x and sum the loads of all axles.

    Returns
    -------
    envelope : ndarray, shape (n_x,)
    governing_axle : ndarray of int, shape (n_x,)
        Index of the axle over the section when its maximum occurs.
    """
    x = np.asarray(x, dtype=float)
    # axle k over section x puts axle i at xi = x + d_k - d_i
    xi = x[:, None, None] + offsets[None, :, None] - offsets[None, None, :]  # (n_x, k, i)
    xx = x[:, None, None]
    G = np.minimum(xx, xi) * (span - np.maximum(xx, xi)) / span
    G = np.where((xi >= 0.0) & (xi <= span), G, 0.0)
    M = G @ loads  # (n_x, k)
    k = np.argmax(M, axis=1)
    idx = np.arange(x.size)
    return M[idx, k], k


# ------------------------------------------------------------------------------------------
@numba.njit(cache=True, boundscheck=False)
def _moment_at(x, pos, F, bk, S_row, L, na, N):
    m = 0.0
    for i in range(na):
        xi = pos[i]
        if xi >= 0.0 and xi <= L:
            lo = x if x < xi else xi
            hi = xi if x < xi else x
            m += F[i] * lo * (L - hi) / L
    for j in range(N):
        m -= bk[j] * S_row[j]
    return m


@numba.njit(cache=True, boundscheck=False)
def _moment_between(x, s, n, X, F, b, kappa, S_row, L, pos, F_s, bk):
    """M(x) at the instant t_n + s dt (0 <= s <= 1): the axles, forces and modal loads
    interpolated linearly between the steps (exact positions at constant speed; Wilson-theta's
    linear acceleration for the rest)."""
    na = F.shape[1]
    N = b.shape[1]
    for k in range(na):
        pos[k] = X[n, k] + s * (X[n + 1, k] - X[n, k])
        F_s[k] = (1.0 - s) * F[n, k] + s * F[n + 1, k]
    for j in range(N):
        bk[j] = kappa[j] * ((1.0 - s) * b[n, j] + s * b[n + 1, j])
    return _moment_at(x, pos, F_s, bk, S_row, L, na, N)


@numba.njit(cache=True, boundscheck=False)
def _mr_at(x, pos, F, L):
    m = 0.0
    for i in range(pos.shape[0]):
        xi = pos[i]
        if xi >= 0.0 and xi <= L:
            m += F[i] * min(x, xi) * (L - max(x, xi)) / L
    return m


@numba.njit(cache=True, boundscheck=False)
def _grid_max_above(xs, ST, bk, pos, F, L, best, stride, curv):
    """max of M(x_g) at one instant over the sections where it can exceed ``best``.

    The grid is cut into cells of ``stride`` intervals. M_R is linear between axles and M_mu
    bends at most ``curv`` = sum_j |kappa_j b_j| (j pi/L)^2 (= mu sum |b_j|), so on a cell
    M <= max(M_R at its ends and the axles inside) + max(M_mu at its ends) + curv H^2/8;
    only cells whose bound beats ``best`` are evaluated section by section. Returns
    (value, g) of the largest value found above ``best``, or (best, -1).
    """
    nx = xs.shape[0]
    N = ST.shape[0]
    g_best = -1
    ga = 0
    mra = _mr_at(xs[0], pos, F, L)
    mua = 0.0
    for j in range(N):
        mua -= bk[j] * ST[j, 0]
    if mra + mua > best:
        best = mra + mua
        g_best = 0
    while ga < nx - 1:
        gb = min(ga + stride, nx - 1)
        mrb = _mr_at(xs[gb], pos, F, L)
        mub = 0.0
        for j in range(N):
            mub -= bk[j] * ST[j, gb]
        h = xs[gb] - xs[ga]
        top = max(mra, mrb)
        for i in range(pos.shape[0]):
            if pos[i] > xs[ga] and pos[i] < xs[gb]:
                v = _mr_at(pos[i], pos, F, L)
                if v > top:
                    top = v
        ub = top + max(mua, mub) + curv * h * h / 8.0
        if ub > best:
            for g in range(ga + 1, gb):
                m = _mr_at(xs[g], pos, F, L)
                for j in range(N):
                    m -= bk[j] * ST[j, g]
                if m > best:
                    best = m
                    g_best = g
        if mrb + mub > best:
            best = mrb + mub
            g_best = gb
        ga, mra, mua = gb, mrb, mub
    return best, g_best


@numba.njit(cache=True, boundscheck=False)
def _passes(p0, p1, x):
    """The fraction s of a step at which an axle going from p0 to p1 passes section x, or -1:
    p0 < x <= p1 moving forward, p1 <= x < p0 backward (each passage in one step only)."""
    if p1 > p0:
        if p0 < x and x <= p1:
            return (x - p0) / (p1 - p0)
    elif p1 < p0:
        if p1 <= x and x < p0:
            return (x - p0) / (p1 - p0)
    return -1.0


@numba.njit(cache=True, boundscheck=False)
def _passing_step(X, i, x):
    """The step n at whose end axle i (moving one way) has passed x, i.e. x between
    X[n, i] and X[n+1, i] as :func:`_passes` counts it; -1 if it does not pass x."""
    n_t = X.shape[0]
    if n_t < 2:
        return -1
    fwd = X[n_t - 1, i] > X[0, i]
    # forward: X[lo] < x <= X[hi]; backward: X[lo] > x >= X[hi] (as _passes counts)
    if (X[0, i] >= x) if fwd else (X[0, i] <= x):
        return -1
    lo, hi = 0, n_t - 1
    if (X[hi, i] < x) if fwd else (X[hi, i] > x):
        return -1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if (X[mid, i] < x) if fwd else (X[mid, i] > x):
            lo = mid
        else:
            hi = mid
    return lo


@numba.njit(cache=True, boundscheck=False)
def _field_maximum(xs, ST, kappa, X, dt, F, b, L, i_mid):
    """See :func:`field_maximum`. Returns (best, g_best, t_best, mid_best, t_mid)."""
    n_t, na = F.shape
    N = b.shape[1]
    nx = xs.shape[0]
    h = xs[1] - xs[0]
    pos = np.empty(na)
    bk = np.empty(N)
    F_s = np.empty(na)
    S_row = np.empty(N)
    ub = np.empty(n_t)  # bound of max_x M(x, t_n)
    ubk = np.empty(n_t)  # bound of M at the kink instants in (t_n, t_n+1]
    mr = np.empty(n_t)
    mb = np.empty(n_t)
    fs = np.empty(n_t)
    ds = np.empty(n_t)  # the largest distance an axle moves in (t_n, t_n+1]
    mid_best = -np.inf
    t_mid = 0.0
    x_mid = xs[i_mid]
    for j in range(N):
        S_row[j] = ST[j, i_mid]
    # Before the first axle reaches the span nothing loads the beam (at rest): M = 0 exactly.
    n_first = n_t
    for n in range(n_t):
        for i in range(na):
            if X[n, i] >= 0.0 and X[n, i] <= L:
                n_first = n
                break
        if n_first < n_t:
            break
    n_first = n_first - 1 if n_first > 0 else 0
    for n in range(n_first):
        mr[n] = 0.0
        mb[n] = 0.0
        fs[n] = 0.0
        ub[n] = 0.0
        ds[n] = 0.0
    if n_first > 0:
        mid_best = 0.0
    # pass 1: mid-span at every step, and bounds. M_R is concave and piecewise linear in x
    # for non-negative forces, so on any set of sections it is at most its largest value at
    # an axle; with the axles in order (front first: x decreasing), those values come from
    # prefix sums in O(n_axles):
    # M_R(x_k) = x_k/L sum_{i<k} F_i (L - x_i) + (L - x_k)/L sum_{i>=k} F_i x_i.
    # The order is kept by insertion from the step before (it changes only when vehicles
    # pass each other). |M_mu| <= sum_j |kappa_j b_j|.
    order = np.arange(na)
    for n in range(n_first, n_t):
        fsum = 0.0
        for i in range(na):
            pos[i] = X[n, i]
            fsum += F[n, i]
        for a in range(1, na):
            o = order[a]
            c = a - 1
            while c >= 0 and pos[order[c]] < pos[o]:
                order[c + 1] = order[c]
                c -= 1
            order[c + 1] = o
        tot_front = 0.0  # sum_{i<k} F_i (L - x_i) over axles on the span
        tot_back = 0.0  # sum_{i>=k} F_i x_i
        for i in range(na):
            if pos[i] >= 0.0 and pos[i] <= L:
                tot_back += F[n, i] * pos[i]
        m_r = 0.0
        for a in range(na):
            k = order[a]
            xk = pos[k]
            if xk >= 0.0 and xk <= L:
                v = (xk * tot_front + (L - xk) * tot_back) / L
                if v > m_r:
                    m_r = v
                tot_front += F[n, k] * (L - xk)
                tot_back -= F[n, k] * xk
        m_b = 0.0
        for j in range(N):
            bk[j] = kappa[j] * b[n, j]
            m_b += abs(bk[j])
        step = 0.0
        if n + 1 < n_t:
            for i in range(na):
                d = abs(X[n + 1, i] - X[n, i])
                if d > step:
                    step = d
        mr[n] = m_r
        mb[n] = m_b
        fs[n] = fsum
        ub[n] = m_r + m_b
        ds[n] = step
        m = _moment_at(x_mid, pos, F[n], bk, S_row, L, na, N)
        if m > mid_best:
            mid_best = m
            t_mid = n * dt
    # Between t_n and t_n+1 the interpolated forces are a convex combination, and moving
    # the axles by at most ds changes sum F_i G(x, x_i) by at most sum F_i ds
    # (|dG/dxi| <= 1), so the kink instants in that interval are bounded by:
    for n in range(n_t - 1):
        a = mr[n] + fs[n] * ds[n]
        c = mr[n + 1] + fs[n + 1] * ds[n]
        ubk[n] = (a if a > c else c) + (mb[n] if mb[n] > mb[n + 1] else mb[n + 1])
    ubk[n_t - 1] = -np.inf
    best = -np.inf
    g_best = 0
    t_best = 0.0
    # the kink instants at mid-span, for the DAF: each axle moves one way, so the step in
    # which it passes mid-span is found by bisection
    for i in range(na):
        n = _passing_step(X, i, x_mid)
        if n < 0:
            continue
        s = _passes(X[n, i], X[n + 1, i], x_mid)
        if s < 0.0:
            continue
        m = _moment_between(x_mid, s, n, X, F, b, kappa, S_row, L, pos, F_s, bk)
        if m > mid_best:
            mid_best = m
            t_mid = (n + s) * dt
    # visit steps and intervals in decreasing order of their bounds, from the most promising,
    # until no bound can beat the best value found
    key = np.maximum(ub, ubk)
    first = int(np.argmax(ub))
    order = np.empty(0, np.int64)  # the rest, in decreasing order of their bounds
    for r in range(n_t + 1):
        if r == 1:
            # once the most promising step is visited, only the bounds above its value can
            # matter: those few are sorted (not every step of the crossing)
            cand = np.flatnonzero((key > 0.0) & (key > best))
            order = cand[np.argsort(-key[cand])]
        if r > order.shape[0]:
            break
        n = first if r == 0 else order[r - 1]
        if r > 0 and key[n] <= best:
            break
        if ub[n] > best and (r == 0 or n != first):
            for i in range(na):
                pos[i] = X[n, i]
            curv = 0.0
            for j in range(N):
                bk[j] = kappa[j] * b[n, j]
                curv += abs(bk[j]) * ((j + 1) * math.pi / L) ** 2
            m, g = _grid_max_above(xs, ST, bk, pos, F[n], L, best, 10, curv)
            if g >= 0:
                best = m
                g_best = g
                t_best = n * dt
        if r == 0 or ubk[n] <= best:
            continue
        # axle i passes the sections between x_i(t_n) and x_i(t_n+1)
        for i in range(na):
            p0 = X[n, i]
            p1 = X[n + 1, i]
            lo = p0 if p0 < p1 else p1
            hi = p1 if p0 < p1 else p0
            g_lo = int(math.floor(lo / h))
            g_hi = int(math.floor(hi / h)) + 1
            if g_lo < 1:
                g_lo = 1
            if g_hi > nx - 2:
                g_hi = nx - 2
            for g in range(g_lo, g_hi + 1):
                s = _passes(p0, p1, xs[g])
                if s < 0.0:
                    continue
                for j in range(N):
                    S_row[j] = ST[j, g]
                m = _moment_between(xs[g], s, n, X, F, b, kappa, S_row, L, pos, F_s, bk)
                if m > best:
                    best = m
                    g_best = g
                    t_best = (n + s) * dt
    return best, g_best, t_best, mid_best, t_mid


@functools.lru_cache(maxsize=32)
def _modal_table_T_cached(n: int, x_first: float, x_last: float, span: float, modes: int):
    xs = np.linspace(x_first, x_last, n)
    return np.ascontiguousarray(mode_shapes(xs, span, modes).T)


def _modal_table_T(xs: np.ndarray, span: float, modes: int) -> np.ndarray:
    """S transposed, (modes, n_x), cached for uniform grids (the section grid is one)."""
    # (|diff - h| <= 1e-12 everywhere, as np.allclose(rtol=0) says, without its overhead)
    if xs.size > 2 and bool(np.abs(np.diff(xs) - (xs[1] - xs[0])).max() <= 1e-12):
        return _modal_table_T_cached(xs.size, float(xs[0]), float(xs[-1]), float(span), modes)
    return np.ascontiguousarray(mode_shapes(xs, span, modes).T)


def field_maximum(xs, span, kappa, positions, dt, tyre_forces, modal_load):
    """Maximum of M(x, t) over sections ``xs`` and the crossing, and at mid-span.

    Parameters
    ----------
    xs : ndarray, shape (n_x,)
        Section grid including both supports and mid-span (:func:`section_grid`).
    kappa : ndarray, shape (N,)
        :func:`inertial_coefficients`.
    positions : ndarray, shape (n_t, n_axles)
        Axle positions x_i(t_n), m (each axle moving one way; any order, any vehicles).
    dt : float
        Time step, s.
    tyre_forces : ndarray, shape (n_t, n_axles)
    modal_load : ndarray, shape (n_t, N)
        q_j'' (plus 2 zeta omega_j q_j' with the damping moment) at t_n.

    Returns
    -------
    (max_total, section_index, time_of_max, max_total_mid, time_of_mid_max)
    """
    ST = _modal_table_T(xs, span, len(kappa))
    i_mid = (len(xs) - 1) // 2
    best, g, t, mid, t_mid = _field_maximum(
        np.ascontiguousarray(xs), ST, np.ascontiguousarray(kappa),
        np.ascontiguousarray(positions, dtype=float), float(dt),
        np.ascontiguousarray(tyre_forces), np.ascontiguousarray(modal_load), float(span),
        int(i_mid))
    return float(best), int(g), float(t), float(mid), float(t_mid)


@numba.njit(cache=True, boundscheck=False)
def _moment_field(xs, ST, kappa, X, F, b, L, out):
    n_t, na = F.shape
    N = b.shape[1]
    bk = np.empty(N)
    S_row = np.empty(N)
    for n in range(n_t):
        for j in range(N):
            bk[j] = kappa[j] * b[n, j]
        for g in range(xs.shape[0]):
            for j in range(N):
                S_row[j] = ST[j, g]
            out[n, g] = _moment_at(xs[g], X[n], F[n], bk, S_row, L, na, N)


def moment_field(xs, span, kappa, positions, tyre_forces, modal_load) -> np.ndarray:
    """M(x, t_n) (n_t, n_x) at sections ``xs`` and every step, N m (Eqs. 14-16): the tyre
    forces on the influence line and the modes' inertial moment (arguments as for
    :func:`field_maximum`). The same as ``static_moment(xs, tyre_forces, positions, span)
    - (modal_load * kappa) @ mode_shapes(xs, span, N).T``, compiled."""
    xs = np.ascontiguousarray(xs, dtype=float)
    F = np.ascontiguousarray(tyre_forces, dtype=float)
    out = np.empty((F.shape[0], xs.size))
    _moment_field(xs, _modal_table_T(xs, span, len(kappa)), np.ascontiguousarray(kappa),
                  np.ascontiguousarray(positions, dtype=float), F,
                  np.ascontiguousarray(modal_load, dtype=float), float(span), out)
    return out


def field_maximum_reference(xs, span, kappa, positions, dt, tyre_forces, modal_load):
    """The same as :func:`field_maximum` by brute force (every section at every step and
    every kink instant), in numpy; for tests."""
    n_t = tyre_forces.shape[0]
    t = dt * np.arange(n_t)
    pos = np.asarray(positions, dtype=float)
    S = mode_shapes(xs, span, len(kappa))
    M = static_moment(xs, tyre_forces, pos, span) - (modal_load * kappa) @ S.T
    candidates = [(M.max(), *np.unravel_index(np.argmax(M), M.shape))]
    g_all, t_all, m_all = [], [], []
    inner = np.arange(1, len(xs) - 1)
    for i in range(pos.shape[1]):
        p0, p1 = pos[:-1, i], pos[1:, i]
        # the step n and fraction s at which axle i passes each inner section
        x = xs[inner][None, :]
        fwd = (p1 > p0)[:, None]
        hit = np.where(fwd, (p0[:, None] < x) & (x <= p1[:, None]),
                       (p1[:, None] <= x) & (x < p0[:, None]))
        n, gi = np.nonzero(hit)
        g = inner[gi]
        s = ((xs[g] - p0[n]) / (p1[n] - p0[n]))[:, None]
        F = (1 - s) * tyre_forces[n] + s * tyre_forces[n + 1]
        b = (1 - s) * modal_load[n] + s * modal_load[n + 1]
        p = pos[n] + s * (pos[n + 1] - pos[n])
        G = influence_line(xs[g], p, span)  # (m, i, m)
        idx = np.arange(len(g))
        m = np.einsum("mi,mi->m", F, G[idx, :, idx]) - np.einsum("mj,mj->m", b * kappa, S[g])
        g_all.append(g)
        t_all.append((n + s[:, 0]) * dt)
        m_all.append(m)
    g_all, t_all, m_all = map(np.concatenate, (g_all, t_all, m_all))
    i_mid = (len(xs) - 1) // 2
    best = float(M.max())
    gb, tb = int(candidates[0][2]), float(t[candidates[0][1]])
    if m_all.size and m_all.max() > best:
        k = int(np.argmax(m_all))
        best, gb, tb = float(m_all[k]), int(g_all[k]), float(t_all[k])
    mid = float(M[:, i_mid].max())
    t_mid = float(t[np.argmax(M[:, i_mid])])
    sel = g_all == i_mid
    if sel.any() and m_all[sel].max() > mid:
        k = int(np.argmax(np.where(sel, m_all, -np.inf)))
        mid, t_mid = float(m_all[k]), float(t_all[k])
    return best, gb, tb, mid, t_mid
