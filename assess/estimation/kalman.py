"""The estimator's Kalman filter and Rauch-Tung-Striebel smoother, compiled (numba).

The same filter as filterpy's ``batch_filter(..., update_first=True)`` and
``rts_smoother`` on the model of :mod:`assess.estimation.statespace` (the tests hold the two
to 1e-9), at compiled speed and with the work the model's structure allows:

- the measurement noise is diagonal (independent gauges), so a step's update is one scalar
  update per gauge (the same posterior as the joint update, by the chain rule), each a
  sparse row times the covariance and a rank-one downdate;
- the transition is sparse (2 x 2 modal blocks, the axle forces' columns, diagonals), so
  the prediction F P F' + Q costs O(nnz(F) dim), not O(dim^3);
- the smoothed means need the predicted covariances only through one Cholesky factor per
  step and vector solves; the smoothed covariances (O(dim^3) a step) are computed only from
  the last step back to the earliest step they are asked for
  (:meth:`Smoothed.covariances_from`), since the estimate needs them at the instants of its
  maxima only.

The log-likelihood of a run, log p(z_0..z_n | model) up to a constant, is the sum over the
scalar updates of -(v^2 / s + log s) / 2: the same as the joint innovations' log-density.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["Smoothed", "filter_steps", "smooth"]


@numba.njit(cache=True, boundscheck=False)
def _nonzeros(F, idx, cnt, d, dd, rows):
    """The structure of F: each row's nonzero columns (idx, cnt); the rows that are
    diagonal (one nonzero, on the diagonal: d[i] = dd[i] is it) and the others (d[i] NaN,
    dd[i] 0), listed in ``rows`` (their number returned)."""
    n = F.shape[0]
    n_rows = 0
    for i in range(n):
        c = 0
        for j in range(n):
            if F[i, j] != 0.0:
                idx[i, c] = j
                c += 1
        cnt[i] = c
        if c == 1 and idx[i, 0] == i:
            d[i] = dd[i] = F[i, i]
        elif c == 0:
            d[i] = dd[i] = 0.0
        else:
            d[i], dd[i] = math.nan, 0.0
            rows[n_rows] = i
            n_rows += 1
    return n_rows


@numba.njit(cache=True, boundscheck=False)
def _predict(x, P, F, Q, idx, cnt, d, dd, rows, n_rows, A, xn):
    """x <- F x, P <- F P F' + Q, F sparse by rows (:func:`_nonzeros`): the diagonal rows
    scale, only the others (the modal rows, driven by the axle forces) are multiplied out.
    P symmetric stays exactly symmetric."""
    n = x.shape[0]
    for r in range(n_rows):  # A = F P on the general rows
        i = rows[r]
        s = 0.0
        for l in range(n):
            A[r, l] = 0.0
        for c in range(cnt[i]):
            j = idx[i, c]
            f = F[i, j]
            s += f * x[j]
            for l in range(n):
                A[r, l] += f * P[j, l]
        xn[r] = s
    for i in range(n):  # the diagonal rows: d_i d_l P[i, l] (general l: overwritten below)
        di = d[i]
        if di == di:
            x[i] *= di
            for l in range(n):
                P[i, l] *= di * dd[l]
    for r in range(n_rows):  # general row, diagonal column: A[i, l] d_l
        i = rows[r]
        x[i] = xn[r]
        for l in range(n):
            v = A[r, l] * dd[l]
            P[i, l] = v
            P[l, i] = v
    for r in range(n_rows):  # general with general: sum_j A[i, j] F[l, j]
        i = rows[r]
        for r2 in range(r, n_rows):
            l = rows[r2]
            s = 0.0
            for c in range(cnt[l]):
                j = idx[l, c]
                s += A[r, j] * F[l, j]
            P[i, l] = s
            P[l, i] = s
    for i in range(n):
        for l in range(n):
            P[i, l] += Q[i, l]


@numba.njit(cache=True, boundscheck=False)
def _update(x, P, z, H, r, ph, hidx):
    """Scalar updates, one per row of H (gauges independent: R diagonal); returns the
    log-likelihood of z given the prior (x, P), without its constant."""
    n = x.shape[0]
    ll = 0.0
    for g in range(H.shape[0]):
        k = 0
        for j in range(n):
            if H[g, j] != 0.0:
                hidx[k] = j
                k += 1
        for i in range(n):
            ph[i] = 0.0
        hx = 0.0
        for c in range(k):  # P h = sum_j h_j P[j, :] (P symmetric)
            j = hidx[c]
            h = H[g, j]
            hx += h * x[j]
            for i in range(n):
                ph[i] += h * P[j, i]
        s = r[g]
        for c in range(k):
            s += H[g, hidx[c]] * ph[hidx[c]]
        v = z[g] - hx
        a = v / s
        for i in range(n):
            x[i] += ph[i] * a
        q = 1.0 / math.sqrt(s)
        for i in range(n):  # P -= w w', w = P h / sqrt(s): exactly symmetric
            ph[i] *= q
        for i in range(n):
            b = ph[i]
            for j in range(n):
                P[i, j] -= b * ph[j]
        ll -= 0.5 * (v * v / s + math.log(s))
    return ll


@numba.njit(cache=True, boundscheck=False)
def _filter(x, P, zs, Fs, Q, Hs, rs, Xf, Pf, Pp):
    n_t, n = zs.shape[0], x.shape[0]
    idx = np.empty((n, n), np.int64)
    cnt = np.empty(n, np.int64)
    d = np.empty(n)
    dd = np.empty(n)
    rows = np.empty(n, np.int64)
    A = np.empty((n, n))
    xn = np.empty(n)
    ph = np.empty(n)
    hidx = np.empty(n, np.int64)
    ll = 0.0
    for k in range(n_t):
        ll += _update(x, P, zs[k], Hs[k], rs[k], ph, hidx)
        Xf[k] = x
        Pf[k] = P
        n_rows = _nonzeros(Fs[k], idx, cnt, d, dd, rows)
        _predict(x, P, Fs[k], Q, idx, cnt, d, dd, rows, n_rows, A, xn)
        Pp[k] = P
    return ll


def filter_steps(x, P, zs, Fs, Q, Hs, rs, out=None):
    """Run the filter over steps 0..n-1: at each, update with z_k (rows H_k, variances r_k),
    then predict through F_k with process noise Q.

    ``x`` (dim,) and ``P`` (dim, dim) are the prior of step 0 and are left as the prior of
    step n (so that a run can go on where it stopped). Returns (Xf (n, dim), Pf (n, dim,
    dim), Pp (n, dim, dim), log-likelihood): the filtered means and covariances and the
    predicted covariances (Pp[k] the prior of step k + 1), as filterpy's ``batch_filter``
    with ``update_first`` returns them (its ``covariances_p``). ``out`` (Xf, Pf, Pp) are
    arrays to write them to (contiguous, n steps long)."""
    zs = np.ascontiguousarray(zs, float)
    n_t, n = zs.shape[0], x.shape[0]
    if out is None:
        out = (np.empty((n_t, n)), np.empty((n_t, n, n)), np.empty((n_t, n, n)))
    Xf, Pf, Pp = out
    ll = _filter(x, P, zs, np.ascontiguousarray(Fs, float), np.ascontiguousarray(Q, float),
                 np.ascontiguousarray(Hs, float), np.ascontiguousarray(rs, float), Xf, Pf, Pp)
    return Xf, Pf, Pp, float(ll)


@numba.njit(cache=True, boundscheck=False)
def _cho_solve_vec(Lc, b, out):
    """out = (L L')^-1 b, L lower triangular."""
    n = b.shape[0]
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= Lc[i, j] * out[j]
        out[i] = s / Lc[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for j in range(i + 1, n):
            s -= Lc[j, i] * out[j]
        out[i] = s / Lc[i, i]


@numba.njit(cache=True, boundscheck=False)
def _equilibrated_cholesky(P, sc, E):
    """L of D P D = L L' with D = diag(sc), sc_i = 1 / sqrt(P_ii): the state's scales span
    many orders of magnitude (metres of modal coordinate, newtons, strain), and the unit
    diagonal keeps the factor as accurate as the correlations allow."""
    n = P.shape[0]
    for i in range(n):
        sc[i] = 1.0 / math.sqrt(P[i, i])
    for i in range(n):
        for j in range(n):
            E[i, j] = P[i, j] * sc[i] * sc[j]
    return np.linalg.cholesky(E)


@numba.njit(cache=True, boundscheck=False)
def _gain_times(Pf, F, Lc, v, w, tmp, out, sc):
    """out = K D^-1 v with K = Pf F' Pp^-1 (the smoother's gain), D Pp D = L L' and
    D = diag(sc) (:func:`_equilibrated_cholesky`): Pp^-1 = D (L L')^-1 D."""
    n = v.shape[0]
    _cho_solve_vec(Lc, v, w)
    for i in range(n):
        w[i] *= sc[i]
    for j in range(n):  # tmp = F' w
        tmp[j] = 0.0
    for i in range(n):
        wi = w[i]
        if wi != 0.0:
            for j in range(n):
                tmp[j] += F[i, j] * wi
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += Pf[i, j] * tmp[j]
        out[i] = s


@numba.njit(cache=True, boundscheck=False)
def _smooth_means(Xf, Pf, Pp, Fs, Xs):
    n_t, n = Xf.shape
    Xs[n_t - 1] = Xf[n_t - 1]
    d = np.empty(n)
    w = np.empty(n)
    tmp = np.empty(n)
    out = np.empty(n)
    sc = np.empty(n)
    E = np.empty((n, n))
    for k in range(n_t - 2, -1, -1):
        Lc = _equilibrated_cholesky(Pp[k], sc, E)
        F = Fs[k]
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += F[i, j] * Xf[k, j]
            d[i] = (Xs[k + 1, i] - s) * sc[i]
        _gain_times(Pf[k], F, Lc, d, w, tmp, out, sc)
        for i in range(n):
            Xs[k, i] = Xf[k, i] + out[i]


@numba.njit(cache=True, boundscheck=False)
def _gain(Pf, Pp, F, C, Y, sc, E):
    """Y = K' = Pp^-1 F Pf (the smoother's gain, transposed; both symmetric), with
    Pp^-1 = D (L L')^-1 D (:func:`_equilibrated_cholesky`)."""
    n = Pf.shape[0]
    Lc = _equilibrated_cholesky(Pp, sc, E)
    for i in range(n):  # C = D F Pf
        for l in range(n):
            C[i, l] = 0.0
        for j in range(n):
            f = F[i, j] * sc[i]
            if f != 0.0:
                for l in range(n):
                    C[i, l] += f * Pf[j, l]
    # forward and back substitution on the rows of C (all columns at once)
    for i in range(n):
        for l in range(n):
            Y[i, l] = C[i, l]
        for j in range(i):
            a = Lc[i, j]
            for l in range(n):
                Y[i, l] -= a * Y[j, l]
        a = 1.0 / Lc[i, i]
        for l in range(n):
            Y[i, l] *= a
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            a = Lc[j, i]
            for l in range(n):
                Y[i, l] -= a * Y[j, l]
        a = 1.0 / Lc[i, i]
        for l in range(n):
            Y[i, l] *= a
    for i in range(n):
        a = sc[i]
        for l in range(n):
            Y[i, l] *= a


@numba.njit(cache=True, boundscheck=False)
def _smooth_covariances(Pf, Pp, Fs, n1, n2, P1, P2, C12):
    """The RTS recursion Ps_k = Pf_k + K_k (Ps_k+1 - Pp_k) K_k', K_k = Pf_k F_k' Pp_k^-1,
    from the last step back to min(n1, n2) (n1 <= n2): Ps at n1 and n2, and the smoothed
    cross-covariance Cov(s_n1, s_n2) = K_n1 ... K_n2-1 Ps_n2."""
    n_t, n = Pf.shape[0], Pf.shape[1]
    Ps = Pf[n_t - 1].copy()
    C = np.empty((n, n))
    Y = np.empty((n, n))
    sc = np.empty(n)
    E = np.empty((n, n))
    if n2 == n_t - 1:
        P2[:] = Ps
        C12[:] = Ps
    for k in range(n_t - 2, n1 - 1, -1):
        _gain(Pf[k], Pp[k], Fs[k], C, Y, sc, E)
        K = Y.T.copy()
        Pn = Pf[k] + K @ (Ps - Pp[k]) @ Y
        Ps = 0.5 * (Pn + Pn.T)
        if k < n2:
            C12[:] = K @ C12
        if k == n2:
            P2[:] = Ps
            C12[:] = Ps
    P1[:] = Ps


class Smoothed:
    """The smoother's result: :attr:`X` (n, dim) the smoothed means at every step, and
    the smoothed covariances where they are asked for (:meth:`covariances`)."""

    def __init__(self, Xf, Pf, Pp, Fs):
        self._Pf, self._Pp = Pf, Pp
        self._Fs = np.ascontiguousarray(Fs, float)
        n_t, n = Xf.shape
        self.X = np.empty((n_t, n))
        if n_t > 1:
            _smooth_means(Xf, Pf, Pp, self._Fs, self.X)
        else:
            self.X[:] = Xf

    def covariances(self, n1: int, n2: int):
        """(Cov(s_n1), Cov(s_n2), Cov(s_n1, s_n2)) given all the data, steps n1 and n2
        (the recursion from the last step back to the earlier of them)."""
        n_t = self.X.shape[0]
        n1, n2 = (int(n) % n_t for n in (n1, n2))
        lo, hi = min(n1, n2), max(n1, n2)
        n = self.X.shape[1]
        P1, P2, C = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
        _smooth_covariances(self._Pf, self._Pp, self._Fs, lo, hi, P1, P2, C)
        return (P1, P2, C) if n1 <= n2 else (P2, P1, C.T)


def smooth(Xf, Pf, Pp, Fs) -> Smoothed:
    """RTS smoother of a :func:`filter_steps` run (filterpy's ``rts_smoother`` on
    ``Fs`` and the run's Q, whose predicted covariances are ``Pp``)."""
    return Smoothed(np.ascontiguousarray(Xf, float), np.ascontiguousarray(Pf, float),
                    np.ascontiguousarray(Pp, float), Fs)
