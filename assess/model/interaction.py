"""The coupled vehicle-beam system and its Wilson-theta integration (sections 2.3, App. B).

Unknowns z = {u ; q}: the vehicle's coordinates u (Eq. 3) followed by the beam's modal
coordinates q_1..q_N (Eq. 11), all measured from static equilibrium on a rigid flat road.

Tyre i (Eq. 5, read with ERRATA.md) at x_i(t) = x_0 - d_i + c t carries the total force

    F_ti = max(0, P_i + k_ti (y_i - w_i + r_i)),   w_i = sum_j phi_ij q_j,
    phi_ij = eps_i sin(j pi x_i / L)                                  (Eqs. 11, 13)

so the compression is measured from the static state. While every tyre is in contact the
system is linear with a stiffness that moves with the axles. With the beam's modal equations
(Eq. 12) multiplied by the modal mass m_b = mu L / 2 the coupled matrices are symmetric:

    M_z = diag(M, m_b I),  C_z = diag(C, m_b 2 zeta omega_j),  K_z = diag(K, m_b omega_j^2)
    K_z(t) = K_z + sum_{i in contact} k_ti g_i g_i^T,   g_i = e_{dof(i)} - phi_i
    f(t)   = sum_{i in contact} (P_i phi_i - k_ti r_i g_i) + sum_{i lifted} P_i e_{dof(i)}

A lifted tyre transmits nothing: the beam loses its load and the axle its support (gravity
acts on it unopposed). Contact is found by an active-set iteration inside each step.

Wilson-theta (Appendix B, beta = 1/6, gamma = 1/2): Eq. B1 is imposed at
t_n + theta dt with the matrices and loads evaluated at the axle positions of that instant,
Eqs. B2-B3 give displacement and velocity there, B4 interpolates the acceleration back to
t_{n+1} and B5-B6 complete the step.

Two implementations of the same step live here: :func:`integrate_reference` assembles the
full matrices and solves them with numpy (the plain, readable one), and
:func:`integrate_fast` (numba) uses the structure - a constant block-diagonal matrix plus
one rank-one term per tyre - through the Sherman-Morrison-Woodbury identity. Tests hold them
to agree to 1e-9.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numba
import numpy as np

from assess.model.beam import Beam
from assess.model.vehicle import VehicleSystem

__all__ = ["CoupledSystem", "IntegrationResult", "coupled_system", "integrate_fast",
           "integrate_reference"]

MAX_CONTACT_ITERATIONS = 12


@dataclass(frozen=True, eq=False)
class CoupledSystem:
    """Constant parts of the coupled equations (module docstring)."""

    vehicle: VehicleSystem
    beam: Beam
    modes: int
    omega: np.ndarray  # (N,) rad/s
    modal_mass: float  # m_b, kg
    c_b: np.ndarray  # (N,) m_b 2 zeta omega_j
    k_b: np.ndarray  # (N,) m_b omega_j^2
    _cache: dict = field(default_factory=dict, repr=False)  # per-(dt, theta) constants

    @property
    def n(self) -> int:
        return self.vehicle.n_dof + self.modes


@lru_cache(maxsize=64)
def coupled_system_for(vehicle, beam: Beam, modes: int) -> CoupledSystem:
    """:func:`coupled_system` of a (hashable, frozen) vehicle model, cached."""
    return coupled_system(vehicle.system(), beam, modes)


def coupled_system(vehicle: VehicleSystem, beam: Beam, modes: int) -> CoupledSystem:
    omega = beam.natural_frequencies(modes)
    mb = beam.modal_mass
    return CoupledSystem(vehicle, beam, int(modes), omega, mb,
                         mb * 2.0 * beam.damping * omega, mb * omega**2)


@dataclass(frozen=True, eq=False)
class IntegrationResult:
    """State history on the time grid t_n = n dt, n = 0..n_steps."""

    z: np.ndarray  # (n_t, n) displacements
    zd: np.ndarray  # (n_t, n) velocities
    zdd: np.ndarray  # (n_t, n) accelerations
    tyre_forces: np.ndarray  # (n_t, n_axles) F_ti, N
    uplift_steps: int  # steps at whose theta-instant at least one tyre was off the road
    contact_iterations: int  # total active-set re-solves (0 when contact never changes)


def _shapes(x: np.ndarray, L: float, N: int) -> np.ndarray:
    """phi[i, j] = eps_i sin((j+1) pi x_i / L) (Eqs. 11, 13)."""
    on = (x >= 0.0) & (x <= L)
    j = np.arange(1, N + 1)
    return np.where(on[:, None], np.sin(np.outer(x, j) * math.pi / L), 0.0)


def initial_state(sys: CoupledSystem, r0: np.ndarray) -> np.ndarray:
    """Static equilibrium of the vehicle on the road under its axles at t = 0.

    No axle is inside the span at t = 0 (the front axle starts at -approach <= 0), so the
    beam is at rest and unloaded; the vehicle's coordinates solve
    (K + sum k_t e e^T) u = -sum k_t r e with every tyre in contact. The accelerations are
    then zero.
    """
    v = sys.vehicle
    z0 = np.zeros(sys.n)
    if v.n_dof == 0 or not np.any(r0):
        return z0
    Kt = v.stiffness.copy()
    f = np.zeros(v.n_dof)
    for i, dof in enumerate(v.axle_dof):
        if dof >= 0:
            Kt[dof, dof] += v.tyre_stiffness[i]
            f[dof] -= v.tyre_stiffness[i] * r0[i]
    z0[: v.n_dof] = np.linalg.solve(Kt, f)
    return z0


# ------------------------------------------------------------------------------------------
# The plain reference implementation: assemble, solve, repeat.
# ------------------------------------------------------------------------------------------
def _mass_damping(sys: CoupledSystem) -> tuple[np.ndarray, np.ndarray]:
    v, nv = sys.vehicle, sys.vehicle.n_dof
    M = np.zeros((sys.n, sys.n))
    C = np.zeros((sys.n, sys.n))
    M[:nv, :nv] = v.mass
    C[:nv, :nv] = v.damping
    M[nv:, nv:] = sys.modal_mass * np.eye(sys.modes)
    C[nv:, nv:] = np.diag(sys.c_b)
    return M, C


def _g(sys: CoupledSystem, phi: np.ndarray, i: int) -> np.ndarray:
    nv = sys.vehicle.n_dof
    g = np.zeros(sys.n)
    dof = sys.vehicle.axle_dof[i]
    if dof >= 0:
        g[dof] = 1.0
    g[nv:] = -phi[i]
    return g


def _stiffness(sys: CoupledSystem, phi: np.ndarray, contact: np.ndarray) -> np.ndarray:
    v, nv = sys.vehicle, sys.vehicle.n_dof
    K = np.zeros((sys.n, sys.n))
    K[:nv, :nv] = v.stiffness
    K[nv:, nv:] = np.diag(sys.k_b)
    for i in range(v.n_axles):
        if contact[i] and v.tyre_stiffness[i] > 0.0:
            g = _g(sys, phi, i)
            K += v.tyre_stiffness[i] * np.outer(g, g)
    return K


def _load(sys: CoupledSystem, phi: np.ndarray, r: np.ndarray, contact: np.ndarray) -> np.ndarray:
    v, nv = sys.vehicle, sys.vehicle.n_dof
    F = np.zeros(sys.n)
    for i in range(v.n_axles):
        dof = v.axle_dof[i]
        if contact[i]:
            F[nv:] += v.static_loads[i] * phi[i]
            F -= v.tyre_stiffness[i] * r[i] * _g(sys, phi, i)
        elif dof >= 0:
            F[dof] += v.static_loads[i]
    return F


def _tyre_forces(sys: CoupledSystem, z: np.ndarray, phi: np.ndarray, r: np.ndarray) -> np.ndarray:
    """P_i + k_ti (y_i - w_i + r_i), unclipped (Eq. 5)."""
    v, nv = sys.vehicle, sys.vehicle.n_dof
    w = phi @ z[nv:]
    y = np.array([z[d] if d >= 0 else 0.0 for d in v.axle_dof])
    return v.static_loads + v.tyre_stiffness * (y - w + r)


def integrate_reference(
    sys: CoupledSystem,
    x_front0: float,
    speed: float,
    dt: float,
    n_steps: int,
    r_n: np.ndarray,
    r_theta: np.ndarray,
    theta: float = 1.4,
    beam0: tuple | None = None,
) -> IntegrationResult:
    """Integrate the crossing with full matrices (numpy). See the module docstring.

    Parameters
    ----------
    x_front0 : float
        Front-axle position at t = 0, m.
    speed : float
        c, m/s.
    r_n : ndarray, shape (n_steps + 1, n_axles)
        Road elevation under each axle at t_n, m.
    r_theta : ndarray, shape (n_steps, n_axles)
        Road elevation under each axle at t_n + theta dt, m.
    beam0 : (q, q'), optional
        Modal displacements and velocities of the beam at the first step at which an axle is
        on the span (the free vibration left by earlier traffic); the beam is at rest by
        default. Rows before that step hold the beam at rest.
    """
    v, L, N = sys.vehicle, sys.beam.span, sys.modes
    M, C = _mass_damping(sys)
    tau = theta * dt
    offs = v.axle_offsets
    n_t = n_steps + 1
    Z = np.zeros((n_t, sys.n))
    Zd = np.zeros((n_t, sys.n))
    Zdd = np.zeros((n_t, sys.n))
    Ft = np.zeros((n_t, v.n_axles))

    x = x_front0 - offs
    phi = _shapes(x, L, N)
    contact = np.ones(v.n_axles, bool)
    if np.any((x > 0.0) & (x < L)):
        raise ValueError("a crossing starts with no axle inside the span")
    Z[0] = initial_state(sys, r_n[0])
    K = _stiffness(sys, phi, contact)
    Zdd[0] = np.linalg.solve(M, _load(sys, phi, r_n[0], contact) - K @ Z[0])
    entry = first_live_step(x_front0, speed, dt, theta) if beam0 is not None else -1
    if entry == 0:
        _set_beam(sys, Z, Zd, Zdd, 0, beam0)
    Ft[0] = np.maximum(_tyre_forces(sys, Z[0], phi, r_n[0]), 0.0)
    uplift = 0
    iterations = 0
    for n in range(n_steps):
        if n == entry and n > 0:
            _set_beam(sys, Z, Zd, Zdd, n, beam0)
        d, vel, a = Z[n], Zd[n], Zdd[n]
        x_th = x_front0 + speed * (n * dt + tau) - offs
        phi_th = _shapes(x_th, L, N)
        d_pred = d + tau * vel + tau**2 / 3.0 * a  # (B2) without its a_theta term
        v_pred = vel + 0.5 * tau * a  # (B3) without its a_theta term
        for _ in range(MAX_CONTACT_ITERATIONS):
            K = _stiffness(sys, phi_th, contact)
            S = M + 0.5 * tau * C + tau**2 / 6.0 * K  # (B1) with (B2)-(B3) substituted
            rhs = _load(sys, phi_th, r_theta[n], contact) - C @ v_pred - K @ d_pred
            a_th = np.linalg.solve(S, rhs)
            f = _tyre_forces(sys, d_pred + tau**2 / 6.0 * a_th, phi_th, r_theta[n])
            new = f > 0.0
            if np.array_equal(new, contact):
                break
            contact = new
            iterations += 1
        if not contact.all():
            uplift += 1
        a1 = (1.0 - 1.0 / theta) * a + a_th / theta  # (B4)
        Z[n + 1] = d + dt * vel + dt**2 / 3.0 * a + dt**2 / 6.0 * a1  # (B5), beta = 1/6
        Zd[n + 1] = vel + 0.5 * dt * (a + a1)  # (B6), gamma = 1/2
        Zdd[n + 1] = a1
        x1 = x_front0 + speed * (n + 1) * dt - offs
        f1 = _tyre_forces(sys, Z[n + 1], _shapes(x1, L, N), r_n[n + 1])
        Ft[n + 1] = np.where(contact, np.maximum(f1, 0.0), 0.0)
    return IntegrationResult(Z, Zd, Zdd, Ft, uplift, iterations)


# ------------------------------------------------------------------------------------------
# The fast implementation: the same step through Woodbury's identity, compiled.
# ------------------------------------------------------------------------------------------
@numba.njit(cache=True, fastmath=False, boundscheck=False)
def _modal_shapes(x, L, N, phi, ang, resync, s_prev, c_prev, sd, cd):
    """phi[i, :] = eps_i sin(j pi x_i / L). Angles advance by a fixed rotation each call
    (s_prev, c_prev hold sin/cos of the base angle); every call with ``resync`` recomputes
    them exactly so rounding cannot accumulate."""
    n_ax = x.shape[0]
    for i in range(n_ax):
        if resync:
            s1 = math.sin(ang[i])
            c1 = math.cos(ang[i])
        else:
            s1 = s_prev[i] * cd + c_prev[i] * sd
            c1 = c_prev[i] * cd - s_prev[i] * sd
        s_prev[i] = s1
        c_prev[i] = c1
        if x[i] < 0.0 or x[i] > L:
            for j in range(N):
                phi[i, j] = 0.0
        else:
            # Chebyshev recurrence: sin((j+1)a) = 2 cos(a) sin(j a) - sin((j-1)a)
            two_c = 2.0 * c1
            sm1 = 0.0
            s = s1
            for j in range(N):
                phi[i, j] = s
                s_next = two_c * s - sm1
                sm1 = s
                s = s_next


@numba.njit(cache=True, boundscheck=False, fastmath=True)
def _kernel(Cv, Kv, Sv_inv, cb, kb, sb_inv, dof, kt, P, offs, L, x_front0, speed, dt,
            step0, n_steps, r_n, r_theta, theta, Z, Zd, Zdd, Ft):
    """Steps step0..n_steps-1; rows step0 of Z, Zd, Zdd (and Ft) hold the starting state."""
    nv = Cv.shape[0]
    N = cb.shape[0]
    n = nv + N
    na = P.shape[0]
    tau = theta * dt
    s_fac = tau * tau / 6.0
    # per-tyre coupling scale in S_theta: s_i = tau^2/6 k_i
    phi_th = np.zeros((na, N))
    phi_1 = np.zeros((na, N))
    x_th = np.empty(na)
    x_1 = np.empty(na)
    ang_th = np.empty(na)
    ang_1 = np.empty(na)
    s_th = np.zeros(na)
    c_th = np.zeros(na)
    s_1 = np.zeros(na)
    c_1 = np.zeros(na)
    d_pred = np.empty(n)
    v_pred = np.empty(n)
    rhs = np.empty(n)
    zz = np.empty(n)
    a_th = np.empty(n)
    gtu = np.empty(na)
    gtz = np.empty(na)
    cap = np.empty((na, na))
    yv = np.empty(na)
    act = np.empty(na, np.int64)
    contact = np.ones(na, np.bool_)
    f = np.empty(na)
    # rotation per step of the angle pi x / L
    dang = math.pi * speed * dt / L
    sd = math.sin(dang)
    cd = math.cos(dang)
    uplift = 0
    iterations = 0
    # Until the first axle reaches the span the beam stays exactly at rest (no load on it),
    # so its modal equations are skipped: Nb = 0 modes are integrated on the approach.
    live = False
    for step in range(step0, n_steps):
        resync = ((step - step0) & 255) == 0
        t_th = step * dt + tau
        for i in range(na):
            x_th[i] = x_front0 + speed * t_th - offs[i]
            ang_th[i] = math.pi * x_th[i] / L
            if x_th[i] >= 0.0:
                if not live:
                    resync = True
                live = True
        Nb = N if live else 0
        nl = nv + Nb
        if live:
            _modal_shapes(x_th, L, N, phi_th, ang_th, resync, s_th, c_th, sd, cd)
        # predictors (B2)-(B3) without the a_theta terms
        for k in range(nl):
            d_pred[k] = Z[step, k] + tau * Zd[step, k] + tau * tau / 3.0 * Zdd[step, k]
            v_pred[k] = Zd[step, k] + 0.5 * tau * Zdd[step, k]
        for _ in range(12):
            # rhs = f - C v_pred - K0 d_pred - sum_i c_i k_i g_i (g_i . d_pred)
            for k in range(nv):
                acc = 0.0
                for m in range(nv):
                    acc += Cv[k, m] * v_pred[m] + Kv[k, m] * d_pred[m]
                rhs[k] = -acc
            for j in range(Nb):
                rhs[nv + j] = -cb[j] * v_pred[nv + j] - kb[j] * d_pred[nv + j]
            for i in range(na):
                # g_i . d_pred = y_i - w_i
                w = 0.0
                for j in range(Nb):
                    w += phi_th[i, j] * d_pred[nv + j]
                y = d_pred[dof[i]] if dof[i] >= 0 else 0.0
                gtu[i] = y - w
                if contact[i]:
                    # load: P_i phi_i - k_i r_i g_i; stiffness: - k_i g_i (g_i . d_pred)
                    coef = kt[i] * (r_theta[step, i] + gtu[i])
                    for j in range(Nb):
                        rhs[nv + j] += P[i] * phi_th[i, j] + coef * phi_th[i, j]
                    if dof[i] >= 0:
                        rhs[dof[i]] -= coef
                elif dof[i] >= 0:
                    rhs[dof[i]] += P[i]
            # z = S0^-1 rhs
            for k in range(nv):
                acc = 0.0
                for m in range(nv):
                    acc += Sv_inv[k, m] * rhs[m]
                zz[k] = acc
            for j in range(Nb):
                zz[nv + j] = sb_inv[j] * rhs[nv + j]
            # active coupling tyres
            m_act = 0
            for i in range(na):
                if contact[i] and kt[i] > 0.0:
                    act[m_act] = i
                    m_act += 1
            # capacitance: diag(1/s_i) + E^T Sv^-1 E + Phi^T Sb^-1 Phi, and G^T z
            for p in range(m_act):
                ip = act[p]
                dp = dof[ip]
                w = 0.0
                for j in range(Nb):
                    w += phi_th[ip, j] * zz[nv + j]
                gtz[p] = (zz[dp] if dp >= 0 else 0.0) - w
                for q in range(p, m_act):
                    iq = act[q]
                    dq = dof[iq]
                    acc = 0.0
                    for j in range(Nb):
                        acc += phi_th[ip, j] * sb_inv[j] * phi_th[iq, j]
                    if dp >= 0 and dq >= 0:
                        acc += Sv_inv[dp, dq]
                    if p == q:
                        acc += 1.0 / (s_fac * kt[ip])
                    cap[p, q] = acc
                    cap[q, p] = acc
            # Cholesky solve cap y = G^T z (cap is symmetric positive definite)
            for p in range(m_act):
                for q in range(p + 1):
                    acc = cap[p, q]
                    for r in range(q):
                        acc -= cap[p, r] * cap[q, r]
                    if p == q:
                        cap[p, p] = math.sqrt(acc)
                    else:
                        cap[p, q] = acc / cap[q, q]
            for p in range(m_act):
                acc = gtz[p]
                for r in range(p):
                    acc -= cap[p, r] * yv[r]
                yv[p] = acc / cap[p, p]
            for p in range(m_act - 1, -1, -1):
                acc = yv[p]
                for r in range(p + 1, m_act):
                    acc -= cap[r, p] * yv[r]
                yv[p] = acc / cap[p, p]
            # a_theta = z - S0^-1 G y
            for k in range(nl):
                a_th[k] = zz[k]
            for p in range(m_act):
                ip = act[p]
                dp = dof[ip]
                yp = yv[p]
                if dp >= 0:
                    for k in range(nv):
                        a_th[k] -= Sv_inv[k, dp] * yp
                for j in range(Nb):
                    a_th[nv + j] += sb_inv[j] * phi_th[ip, j] * yp
            # contact check at t_theta with d_theta = d_pred + tau^2/6 a_theta. For a tyre in
            # the active set, G^T a_theta = G^T z - (cap - D^-1) y = D^-1 y, so its compression
            # is g.d_pred + s y / (s k) = gtu + y / k; the others need the full product.
            for p in range(m_act):
                f[act[p]] = P[act[p]] + kt[act[p]] * (gtu[act[p]] + r_theta[step, act[p]]) \
                    + yv[p]
            changed = False
            for i in range(na):
                if not (contact[i] and kt[i] > 0.0):
                    w = 0.0
                    for j in range(Nb):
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
            if not contact[i]:
                uplift += 1
                break
        # (B4)-(B6)
        inv_th = 1.0 / theta
        for k in range(nl):
            a = Zdd[step, k]
            a1 = (1.0 - inv_th) * a + inv_th * a_th[k]
            Z[step + 1, k] = Z[step, k] + dt * Zd[step, k] + dt * dt / 3.0 * a + dt * dt / 6.0 * a1
            Zd[step + 1, k] = Zd[step, k] + 0.5 * dt * (a + a1)
            Zdd[step + 1, k] = a1
        # tyre forces at t_{n+1}
        for i in range(na):
            x_1[i] = x_front0 + speed * (step + 1) * dt - offs[i]
            ang_1[i] = math.pi * x_1[i] / L
        if live:
            _modal_shapes(x_1, L, N, phi_1, ang_1, resync, s_1, c_1, sd, cd)
        else:
            for k in range(nv, n):
                Z[step + 1, k] = 0.0
                Zd[step + 1, k] = 0.0
                Zdd[step + 1, k] = 0.0
        for i in range(na):
            if not contact[i]:
                Ft[step + 1, i] = 0.0
                continue
            w = 0.0
            for j in range(Nb):
                w += phi_1[i, j] * Z[step + 1, nv + j]
            y = Z[step + 1, dof[i]] if dof[i] >= 0 else 0.0
            fi = P[i] + kt[i] * (y - w + r_n[step + 1, i])
            Ft[step + 1, i] = fi if fi > 0.0 else 0.0
    return uplift, iterations


def wilson_step_matrices(M, C, K, E, dt: float, theta: float):
    """One Wilson-theta step (Appendix B) of M u'' + C u' + K u = E w as the linear map
    s_{n+1} = A s_n + B w_{theta,n} with s = (u, u', u''), the load taken at t_n + theta dt.
    """
    nv = M.shape[0]
    tau = theta * dt
    Si = np.linalg.inv(M + 0.5 * tau * C + tau**2 / 6.0 * K)
    I = np.eye(nv)
    # a_theta = Ad d + Av v + Aa a + Ar w   (B1 with B2-B3 substituted)
    Ad = -Si @ K
    Av = -Si @ C - tau * Si @ K
    Aa = -0.5 * tau * Si @ C - tau**2 / 3.0 * Si @ K
    Ar = Si @ E
    # a1 = (1 - 1/theta) a + a_theta / theta                                     (B4)
    a_d, a_v, a_a, a_r = Ad / theta, Av / theta, (1 - 1 / theta) * I + Aa / theta, Ar / theta
    A = np.zeros((3 * nv, 3 * nv))
    Bm = np.zeros((3 * nv, E.shape[1]))
    # d1 = d + dt v + dt^2/3 a + dt^2/6 a1 (B5); v1 = v + dt/2 (a + a1) (B6)
    A[:nv, :nv] = I + dt**2 / 6 * a_d
    A[:nv, nv:2 * nv] = dt * I + dt**2 / 6 * a_v
    A[:nv, 2 * nv:] = dt**2 / 3 * I + dt**2 / 6 * a_a
    Bm[:nv] = dt**2 / 6 * a_r
    A[nv:2 * nv, :nv] = 0.5 * dt * a_d
    A[nv:2 * nv, nv:2 * nv] = I + 0.5 * dt * a_v
    A[nv:2 * nv, 2 * nv:] = 0.5 * dt * I + 0.5 * dt * a_a
    Bm[nv:2 * nv] = 0.5 * dt * a_r
    A[2 * nv:, :nv] = a_d
    A[2 * nv:, nv:2 * nv] = a_v
    A[2 * nv:, 2 * nv:] = a_a
    Bm[2 * nv:] = a_r
    return A, Bm


def approach_transition(sys: CoupledSystem, dt: float, theta: float):
    """One Wilson-theta step of the vehicle alone on a rigid road, every tyre in contact, as
    the linear map s_{n+1} = A s_n + B r_theta,n with s = (u, u', u'') (Appendix B);
    returns (A, B, A^T, B^T).

    On the approach the beam is unloaded and, while no wheel lifts, the vehicle is a linear
    time-invariant system: the step is this fixed matrix, cheaper than the general step.
    """
    key = ("approach", dt, theta)
    cache = sys._cache
    if key in cache:
        return cache[key]
    v = sys.vehicle
    Kt = v.stiffness.copy()
    Er = np.zeros((v.n_dof, v.n_axles))  # load per unit road elevation: -k_t on the axle dof
    for i, dof in enumerate(v.axle_dof):
        if dof >= 0:
            Kt[dof, dof] += v.tyre_stiffness[i]
            Er[dof, i] = -v.tyre_stiffness[i]
    A, Bm = wilson_step_matrices(v.mass, v.damping, Kt, Er, dt, theta)
    cache[key] = (A, Bm, np.ascontiguousarray(A.T), np.ascontiguousarray(Bm.T))
    return cache[key]


def _set_beam(sys: CoupledSystem, Z, Zd, Zdd, row: int, beam0) -> None:
    """Put the beam's free-vibration state (q, q') into ``row`` (and 0 in the rows before)."""
    nv = sys.vehicle.n_dof
    q, qd = (np.asarray(a, dtype=float) for a in beam0)
    Z[:row, nv:] = Zd[:row, nv:] = Zdd[:row, nv:] = 0.0
    Z[row, nv:], Zd[row, nv:] = q, qd
    Zdd[row, nv:] = -(sys.c_b * qd + sys.k_b * q) / sys.modal_mass


def free_beam_rows(sys: CoupledSystem, dt: float, theta: float, q0, qd0, n_rows: int,
                   qdd0=None):
    """The unloaded beam's free vibration from (q0, q0') by the same Wilson-theta step:
    (q, q', q'') at n_rows steps t_0..t_{n_rows-1}, each of shape (n_rows, N).

    ``qdd0`` (default: from the equation of motion) continues a Wilson-theta history with its
    own acceleration. Each mode is a 3x3 step matrix (the modes are uncoupled without load)."""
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
def _approach_steps(AT, BT, r_theta, r_n, n_h, dof, kt, P, margin, Z, Zd, Zdd, Ft, store):
    """Rows 1..n_h of Z, Zd, Zdd, Ft from row 0 by s <- A s + B r_theta (s = (u, u', u''));
    the beam rows stay 0 (only row n_h is written unless ``store``). Takes A^T and B^T so
    that the inner loops run along contiguous columns. Returns False as soon as a tyre force
    drops below ``margin`` of its static load.
    """
    nv = AT.shape[0] // 3
    m = 3 * nv
    na = BT.shape[0]
    cur = np.empty(m)
    nxt = np.empty(m)
    for p in range(nv):
        cur[p] = Z[0, p]
        cur[nv + p] = Zd[0, p]
        cur[2 * nv + p] = Zdd[0, p]
    for k in range(n_h):
        for p in range(m):
            nxt[p] = 0.0
        for q in range(m):
            c = cur[q]
            col = AT[q]
            for p in range(m):
                nxt[p] += c * col[p]
        for i in range(na):
            c = r_theta[k, i]
            col = BT[i]
            for p in range(m):
                nxt[p] += c * col[p]
        for p in range(m):
            cur[p] = nxt[p]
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


# A wheel closer than this fraction of its static load to lifting off on the approach sends
# the crossing through the general step from the start (which finds contact exactly).
APPROACH_CONTACT_MARGIN = 0.05


def first_live_step(x_front0: float, speed: float, dt: float, theta: float) -> int:
    """The first step whose theta-instant has the front axle on the span (or at x = 0)."""
    return max(0, int(math.ceil((-x_front0 / speed - theta * dt) / dt - 1e-12)))


def approach(sys, x_front0, speed, dt, n_steps, r_n, r_theta, theta, Z, Zd, Zdd, Ft) -> int:
    """Fill rows 0..step0 of the state and tyre forces for the approach; return step0, the
    first step at which an axle reaches the span (0 if the recurrence was not used)."""
    step0 = min(first_live_step(x_front0, speed, dt, theta), n_steps)
    return approach_rows(sys, x_front0, speed, dt, step0, r_n, r_theta, theta, Z, Zd, Zdd, Ft)


def approach_rows(sys, x_front0, speed, dt, step0, r_n, r_theta, theta, Z, Zd, Zdd, Ft,
                  store: bool = True) -> int:
    """Rows 0..step0 by the linear recurrence of :func:`approach_transition` when no wheel
    comes near lifting (returns step0); otherwise only row 0, static equilibrium (returns 0).
    With ``store`` False only rows 0 and step0 are written.
    """
    v = sys.vehicle
    nv = v.n_dof
    z0 = initial_state(sys, r_n[0])
    Z[0], Zd[0], Zdd[0] = z0, 0.0, 0.0
    Ft[0] = np.maximum(v.static_loads + v.tyre_stiffness * (_axle_y(v, z0[None, :nv])[0]
                                                              + r_n[0]), 0.0)
    if step0 == 0:
        return 0
    if nv == 0:  # nothing moves before the span: the forces are the static loads
        Z[: step0 + 1], Zd[: step0 + 1], Zdd[: step0 + 1] = 0.0, 0.0, 0.0
        Ft[: step0 + 1] = v.static_loads
        return step0
    _, _, AT, BT = approach_transition(sys, float(dt), float(theta))
    ok = _approach_steps(AT, BT, np.ascontiguousarray(r_theta), np.ascontiguousarray(r_n),
                         step0, v.axle_dof, v.tyre_stiffness, v.static_loads,
                         APPROACH_CONTACT_MARGIN, Z, Zd, Zdd, Ft, store)
    return step0 if ok else 0


def _axle_y(v: VehicleSystem, u: np.ndarray) -> np.ndarray:
    """Axle displacements y_i from vehicle coordinates u, shape (n, n_axles)."""
    y = np.zeros((u.shape[0], v.n_axles))
    has = v.axle_dof >= 0
    y[:, has] = u[:, v.axle_dof[has]]
    return y


def _step_constants(sys: CoupledSystem, dt: float, theta: float):
    """S_0^-1 of the vehicle block and of the (diagonal) beam block, for this dt and theta."""
    key = (dt, theta)
    cache = sys._cache
    if key not in cache:
        v, tau = sys.vehicle, theta * dt
        Sv = v.mass + 0.5 * tau * v.damping + tau**2 / 6.0 * v.stiffness
        Sv_inv = np.linalg.inv(Sv) if v.n_dof else np.zeros((0, 0))
        sb = sys.modal_mass + 0.5 * tau * sys.c_b + tau**2 / 6.0 * sys.k_b
        cache[key] = (Sv_inv, 1.0 / sb)
    return cache[key]


def integrate_fast(
    sys: CoupledSystem,
    x_front0: float,
    speed: float,
    dt: float,
    n_steps: int,
    r_n: np.ndarray,
    r_theta: np.ndarray,
    theta: float = 1.4,
    beam0: tuple | None = None,
) -> IntegrationResult:
    """Integrate the crossing with the compiled Woodbury kernel; same arguments and result as
    :func:`integrate_reference`."""
    v = sys.vehicle
    x0 = x_front0 - v.axle_offsets
    if np.any((x0 > 0.0) & (x0 < sys.beam.span)):
        raise ValueError("a crossing starts with no axle inside the span")
    Sv_inv, sb_inv = _step_constants(sys, float(dt), float(theta))
    n_t = n_steps + 1
    Z = np.empty((n_t, sys.n))
    Zd = np.empty((n_t, sys.n))
    Zdd = np.empty((n_t, sys.n))
    Ft = np.empty((n_t, v.n_axles))
    step0 = approach(sys, x_front0, speed, dt, n_steps, r_n, r_theta, theta, Z, Zd, Zdd, Ft)
    up0 = it0 = 0
    if beam0 is not None:
        if step0 == 0:  # the recurrence was not used: step to the entry in the kernel
            step0 = min(first_live_step(x_front0, speed, dt, theta), n_steps)
            if step0 > 0:
                up0, it0 = _kernel(
                    v.damping, v.stiffness, Sv_inv, sys.c_b, sys.k_b, sb_inv, v.axle_dof,
                    v.tyre_stiffness, v.static_loads, v.axle_offsets, sys.beam.span,
                    float(x_front0), float(speed), float(dt), 0, int(step0),
                    np.ascontiguousarray(r_n), np.ascontiguousarray(r_theta), float(theta),
                    Z, Zd, Zdd, Ft)
        _set_beam(sys, Z, Zd, Zdd, step0, beam0)
    uplift, iterations = _kernel(
        v.damping, v.stiffness, Sv_inv, sys.c_b, sys.k_b, sb_inv,
        v.axle_dof, v.tyre_stiffness, v.static_loads, v.axle_offsets, sys.beam.span,
        float(x_front0), float(speed), float(dt), int(step0), int(n_steps),
        np.ascontiguousarray(r_n, dtype=float), np.ascontiguousarray(r_theta, dtype=float),
        float(theta), Z, Zd, Zdd, Ft,
    )
    return IntegrationResult(Z, Zd, Zdd, Ft, int(uplift + up0), int(iterations + it0))
