"""Before and between crossings: the vehicle's approach and the beam's free vibration.

On the approach no axle is on the span: the beam is exactly at rest and unloaded and, while no
wheel lifts, the vehicle on its rigid road is a linear time-invariant system, so its
Wilson-theta step (Appendix B) is one fixed matrix (:func:`approach_transition`), cheaper than
the general step. It is used up to the first step at which an axle reaches the span
(:meth:`assess.model.motion.Motion.first_live_step`), unless a tyre force comes within
:data:`APPROACH_CONTACT_MARGIN` of zero (then the general step runs from t = 0 and finds
contact exactly).

Between vehicles the unloaded beam vibrates freely: its modes are uncoupled, each a 3x3 step
matrix of the same Wilson-theta step (:func:`free_beam_rows`), and the state it reaches is
put into the next crossing's rows with :func:`set_beam_state`.
"""

from __future__ import annotations

import numba
import numpy as np

from assess.model.coupled import (
    CoupledSystem,
    axle_displacements,
    initial_state,
    wilson_step_matrices,
)

__all__ = ["APPROACH_CONTACT_MARGIN", "approach_rows", "rigid_road_rows", "approach_transition",
           "free_beam_rows", "set_beam_state"]

# A wheel closer than this fraction of its static load to lifting off on the approach sends
# the crossing through the general step from the start (which finds contact exactly).
APPROACH_CONTACT_MARGIN = 0.05


def approach_transition(sys: CoupledSystem, dt: float, theta: float):
    """One Wilson-theta step of the vehicle alone on a rigid road, every tyre in contact.

    Parameters
    ----------
    sys : CoupledSystem
    dt, theta : float

    Returns
    -------
    (A, B, A_a, B_a)
        s_{n+1} = A s_n + B r_theta,n with s = (u, u', u'') (Appendix B), and its acceleration
        rows A_a = A[2n:], B_a = B[2n:] contiguous, for the compiled recurrence
        (:func:`_approach_steps`). Cached on the system.
    """
    def make():
        v = sys.vehicle
        Kt = v.stiffness.copy()
        Er = np.zeros((v.n_dof, v.n_axles))  # load per unit road elevation: -k_t on the axle
        for i, dof in enumerate(v.axle_dof):
            if dof >= 0:
                Kt[dof, dof] += v.tyre_stiffness[i]
                Er[dof, i] = -v.tyre_stiffness[i]
        A, Bm = wilson_step_matrices(v.mass, v.damping, Kt, Er, dt, theta)
        nv = v.n_dof
        return A, Bm, np.ascontiguousarray(A[2 * nv:]), np.ascontiguousarray(Bm[2 * nv:])
    return sys.cached(("approach", dt, theta), make)


def set_beam_state(sys: CoupledSystem, Z, Zd, Zdd, row: int, beam0) -> None:
    """Put the beam's free-vibration state (q, q') into ``row`` of the state history (and 0
    in the rows before), its acceleration from the unloaded modal equation (Eq. 12)."""
    nv = sys.vehicle.n_dof
    q, qd = (np.asarray(a, dtype=float) for a in beam0)
    Z[:row, nv:] = Zd[:row, nv:] = Zdd[:row, nv:] = 0.0
    Z[row, nv:], Zd[row, nv:] = q, qd
    Zdd[row, nv:] = -(sys.c_b * qd + sys.k_b * q) / sys.modal_mass


def free_beam_rows(sys: CoupledSystem, dt: float, theta: float, q0, qd0, n_rows: int,
                   qdd0=None):
    """The unloaded beam's free vibration from (q0, q0') by the same Wilson-theta step.

    Parameters
    ----------
    sys : CoupledSystem
    dt, theta : float
    q0, qd0 : ndarray, shape (N,)
        Modal displacements and velocities at t_0.
    n_rows : int
    qdd0 : ndarray, shape (N,), optional
        Continues a Wilson-theta history with its own acceleration (default: from the
        equation of motion).

    Returns
    -------
    (q, q', q'') : ndarray, each (n_rows, N)
        At the steps t_0..t_{n_rows-1}. Each mode is a 3x3 step matrix (the modes are
        uncoupled without load).
    """
    N = sys.modes
    out = np.zeros((3, n_rows, N))
    mb = np.array([[sys.modal_mass]])
    for j in range(N):
        A, _ = wilson_step_matrices(mb, np.array([[sys.c_b[j]]]), np.array([[sys.k_b[j]]]),
                                    np.zeros((1, 1)), dt, theta)
        a0 = (-(sys.c_b[j] * qd0[j] + sys.k_b[j] * q0[j]) / sys.modal_mass if qdd0 is None
              else qdd0[j])
        st = np.array([q0[j], qd0[j], a0])
        _free_mode(A, st, out[:, :, j])
    return out[0], out[1], out[2]


@numba.njit(cache=True)
def _free_mode(A, s, out):
    d, v, a = s[0], s[1], s[2]
    for k in range(out.shape[1]):
        out[0, k], out[1, k], out[2, k] = d, v, a
        d, v, a = (A[0, 0] * d + A[0, 1] * v + A[0, 2] * a,
                   A[1, 0] * d + A[1, 1] * v + A[1, 2] * a,
                   A[2, 0] * d + A[2, 1] * v + A[2, 2] * a)


@numba.njit(cache=True, boundscheck=False, fastmath=True)
def _approach_steps(Aa, Ba, dt, r_theta, r_n, n_h, dof, kt, P, margin, Z, Zd, Zdd, Ft, store):
    """Rows 1..n_h of Z, Zd, Zdd, Ft from row 0 by the Wilson-theta step of the vehicle on its
    rigid road; the beam rows stay 0 (only row n_h is written unless ``store``). Only the
    acceleration rows of s <- A s + B r_theta are a dense product (a1 = A_a s + B_a r_theta,
    B1-B4); the displacement and velocity follow from a1 by B5-B6, which is what the other
    rows of A say.
    Returns False as soon as a tyre force (Eq. 5 on the rigid road) drops below ``margin`` of
    its static load.
    """
    nv = Aa.shape[0]
    m = 3 * nv
    na = Ba.shape[1]
    cur = np.empty(m)  # s = (u, u', u'')
    a1 = np.empty(nv)
    h2_3 = dt * dt / 3.0
    h2_6 = dt * dt / 6.0
    h_2 = 0.5 * dt
    for p in range(nv):
        cur[p] = Z[0, p]
        cur[nv + p] = Zd[0, p]
        cur[2 * nv + p] = Zdd[0, p]
    for k in range(n_h):
        # (B1)-(B4): a1 = A_a s + B_a r_theta
        # (each a dot product into a scalar: no store in the inner loops)
        for p in range(nv):
            acc = 0.0
            row_a = Aa[p]
            for q in range(m):
                acc += row_a[q] * cur[q]
            row_b = Ba[p]
            for i in range(na):
                acc += row_b[i] * r_theta[k, i]
            a1[p] = acc
        # (B5) d1 = d + dt v + dt^2/3 a + dt^2/6 a1, (B6) v1 = v + dt/2 (a + a1)
        for p in range(nv):
            a0 = cur[2 * nv + p]
            cur[p] += dt * cur[nv + p] + h2_3 * a0 + h2_6 * a1[p]
            cur[nv + p] += h_2 * (a0 + a1[p])
            cur[2 * nv + p] = a1[p]
        row = k + 1
        for i in range(na):
            y = cur[dof[i]] if dof[i] >= 0 else 0.0
            f = P[i] + kt[i] * (y + r_n[row, i])
            if f < margin * P[i]:
                return False
            if store or row == n_h:
                Ft[row, i] = f
        if not (store or row == n_h):
            continue
        for p in range(nv):
            Z[row, p] = cur[p]
            Zd[row, p] = cur[nv + p]
            Zdd[row, p] = cur[2 * nv + p]
        for p in range(nv, Z.shape[1]):
            Z[row, p] = 0.0
            Zd[row, p] = 0.0
            Zdd[row, p] = 0.0
    return True


def rigid_road_rows(sys, start: int, stop: int, r_n, r_theta, dt, theta, Z, Zd, Zdd,
                    Ft) -> bool:
    """Rows start+1..stop from row ``start`` by the linear recurrence of
    :func:`approach_transition`: a vehicle off the span (after it has left, in an event).

    Returns
    -------
    bool
        False (rows not all written) if a wheel came near lifting: the caller then takes the
        general step from row ``start``.
    """
    v = sys.vehicle
    if stop <= start:
        return True
    if v.n_dof == 0:
        Ft[start + 1: stop + 1] = v.static_loads
        Z[start + 1: stop + 1] = Zd[start + 1: stop + 1] = Zdd[start + 1: stop + 1] = 0.0
        return True
    _, _, Aa, Ba = approach_transition(sys, float(dt), float(theta))
    return bool(_approach_steps(Aa, Ba, float(dt), np.ascontiguousarray(r_theta[start:]),
                                np.ascontiguousarray(r_n[start:]), stop - start, v.axle_dof,
                                v.tyre_stiffness, v.static_loads, APPROACH_CONTACT_MARGIN,
                                Z[start:], Zd[start:], Zdd[start:], Ft[start:], True))


def approach_rows(sys, step0, r_n, r_theta, dt, theta, Z, Zd, Zdd, Ft,
                  store: bool = True) -> int:
    """Rows 0..step0 by the linear recurrence of :func:`approach_transition`.

    Parameters
    ----------
    sys : CoupledSystem
    step0 : int
        The crossing's first step on the span
        (:meth:`assess.model.motion.Motion.first_live_step`, at most the crossing's steps).
    r_n, r_theta : ndarray
        Road under each axle at t_n and at t_n + theta dt, m.
    dt, theta : float
    Z, Zd, Zdd, Ft : ndarray
        State and tyre-force rows, written in place.
    store : bool
        False to write only rows 0 and step0.

    Returns
    -------
    int
        step0 when no wheel comes near lifting; otherwise 0 (only row 0 is written, static
        equilibrium).
    """
    v = sys.vehicle
    nv = v.n_dof
    z0 = initial_state(sys, r_n[0])
    Z[0], Zd[0], Zdd[0] = z0, 0.0, 0.0
    # Eq. 5 with the beam at rest
    Ft[0] = np.maximum(v.static_loads + v.tyre_stiffness
                       * (axle_displacements(v, z0[None, :nv])[0] + r_n[0]), 0.0)
    if step0 == 0:
        return 0
    if nv == 0:  # nothing moves before the span: the forces are the static loads
        Z[: step0 + 1], Zd[: step0 + 1], Zdd[: step0 + 1] = 0.0, 0.0, 0.0
        Ft[: step0 + 1] = v.static_loads
        return step0
    _, _, Aa, Ba = approach_transition(sys, float(dt), float(theta))
    ok = _approach_steps(Aa, Ba, float(dt), np.ascontiguousarray(r_theta),
                         np.ascontiguousarray(r_n), step0, v.axle_dof, v.tyre_stiffness,
                         v.static_loads, APPROACH_CONTACT_MARGIN, Z, Zd, Zdd, Ft, store)
    return step0 if ok else 0
