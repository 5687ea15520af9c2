"""The state-space model behind the moment reconstruction (pure numpy).

The estimator knows the beam (Eqs. 8-12), the gauge sections and depth, and - from the axle
detectors - where every axle is at every instant. Its state at time t is

    s = [q_1..q_N, q'_1..q'_N, P_1..P_n, f_1..f_n]

the first N modal coordinates of the beam and their rates (Eq. 11), the static load P_i of
each axle (constant) and its dynamic part f_i (a mean-reverting, first-order Gauss-Markov
process), so that the tyre force is F_i = P_i + f_i. The modes follow their own dynamics,
Eq. 12, driven by these forces. The strain a gauge reads follows from Eqs. 14-16:

    M(x, t) = sum_i F_i [G(x, x_i) - G_N(x, x_i)]
              + sum_j kappa_j sin(j pi x / L) (omega_j^2 q_j + 2 zeta omega_j q'_j)

where G_N(x, xi) = sum_{j<=N} (2 L / (pi^2 j^2)) sin(j pi x/L) sin(j pi xi/L) is the part of the
influence line G that the N modes carry (the Fourier series of G), kappa_j = mu L^2/(pi^2 j^2):
the total moment is the modes' elastic and damping forces plus the quasi-static moment of
the modes the model leaves out. With eps = M z / (E J) the measurement is linear in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from assess.model.beam import Beam
from assess.model.moment import influence_line

__all__ = ["EstimatorModel", "measurement_matrix", "transition"]


@dataclass(frozen=True)
class EstimatorModel:
    """What the estimator assumes.

    Parameters
    ----------
    beam : Beam
    gauge_x : tuple of float
        Gauge sections, m.
    depth : float
        Gauges' distance below the neutral axis, m.
    modes : int
        N, modes in the state.
    force_tau : float
        Correlation time of the dynamic axle forces, s.
    force_sd : float
        Standard deviation of a dynamic axle force, N.
    load_prior : (mean, sd)
        Prior of each static axle load, N.
    mode_q : float
        Process noise on the modal rates (model error), m/s per sqrt(s).
    """

    beam: Beam
    gauge_x: tuple[float, ...]
    depth: float
    modes: int = 4
    force_tau: float = 0.1
    force_sd: float = 15e3
    load_prior: tuple[float, float] = (80e3, 60e3)
    mode_q: float = 1e-4

    @property
    def omega(self) -> np.ndarray:
        return self.beam.natural_frequencies(self.modes)

    @property
    def kappa(self) -> np.ndarray:
        j = np.arange(1, self.modes + 1)
        return self.beam.mass_per_length * self.beam.span**2 / (math.pi**2 * j**2)

    def modal_block(self, dt: float):
        """Exact discrete modal dynamics over dt: (Phi (N,2,2), Gamma (N,2)) per mode, Gamma
        the response to a unit modal force held over the step."""
        b = self.beam
        out_phi = np.empty((self.modes, 2, 2))
        out_gam = np.empty((self.modes, 2))
        for j, w in enumerate(self.omega):
            A = np.array([[0.0, 1.0, 0.0], [-w * w, -2 * b.damping * w, 1.0], [0.0, 0.0, 0.0]])
            E = expm(A * dt)
            out_phi[j] = E[:2, :2]
            out_gam[j] = E[:2, 2]
        return out_phi, out_gam


def _shapes(x: np.ndarray, L: float, N: int) -> np.ndarray:
    """phi[i, j] = eps_i sin((j+1) pi x_i / L) for axle positions x (n,)."""
    on = (x >= 0.0) & (x <= L)
    return np.where(on[:, None], np.sin(np.outer(x, np.arange(1, N + 1)) * math.pi / L), 0.0)


def measurement_matrix(m: EstimatorModel, axle_x: np.ndarray) -> np.ndarray:
    """H (n_gauges, 2N + 2n): strain at the gauges from the state, axles at ``axle_x``."""
    b, N = m.beam, m.modes
    L = b.span
    xg = np.asarray(m.gauge_x)
    na = axle_x.size
    scale = m.depth / b.flexural_rigidity
    S = np.sin(np.outer(xg, np.arange(1, N + 1)) * math.pi / L)  # (g, N)
    w = m.omega
    H = np.zeros((xg.size, 2 * N + 2 * na))
    H[:, :N] = scale * S * m.kappa * w**2
    H[:, N:2 * N] = scale * S * m.kappa * 2 * b.damping * w
    G = influence_line(xg, axle_x, L)  # (na, g)
    j = np.arange(1, N + 1)
    GN = (S * (2 * L / (math.pi**2 * j**2))) @ _shapes(axle_x, L, N).T  # (g, na)
    C = scale * (G.T - GN)
    H[:, 2 * N:2 * N + na] = C
    H[:, 2 * N + na:] = C
    return H


def transition(m: EstimatorModel, dt: float, axle_x_mid: np.ndarray, phi_gam=None):
    """(F, Q) of one step of dt with the axles at ``axle_x_mid`` in the middle of the step."""
    N, na = m.modes, axle_x_mid.size
    Phi, Gam = phi_gam if phi_gam is not None else m.modal_block(dt)
    n = 2 * N + 2 * na
    F = np.zeros((n, n))
    for j in range(N):
        F[[j, j, N + j, N + j], [j, N + j, j, N + j]] = Phi[j].ravel()
    # modal force per unit axle force: 2/(mu L) phi_ij (Eq. 12)
    B = (2.0 / (m.beam.mass_per_length * m.beam.span)) * _shapes(axle_x_mid, m.beam.span, N).T
    F[:N, 2 * N:2 * N + na] = Gam[:, :1] * B
    F[N:2 * N, 2 * N:2 * N + na] = Gam[:, 1:] * B
    F[:N, 2 * N + na:] = Gam[:, :1] * B
    F[N:2 * N, 2 * N + na:] = Gam[:, 1:] * B
    F[2 * N:2 * N + na, 2 * N:2 * N + na] = np.eye(na)
    a = math.exp(-dt / m.force_tau)
    F[2 * N + na:, 2 * N + na:] = a * np.eye(na)
    Q = np.zeros((n, n))
    Q[N:2 * N, N:2 * N] = np.eye(N) * m.mode_q**2 * dt
    Q[2 * N + na:, 2 * N + na:] = np.eye(na) * m.force_sd**2 * (1 - a * a)
    return F, Q
