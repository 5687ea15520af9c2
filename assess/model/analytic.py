"""Closed-form solutions used to check the numerical model.

Fryba (1972), the moving-force problem: a constant force P entering a simply supported,
viscously damped beam at x = 0, t = 0 and moving at constant speed c. While the force is on
the span (0 <= t <= L/c) each modal equation (Eq. 12 with one force) is a damped oscillator
driven harmonically,

    q_j'' + 2 zeta omega_j q_j' + omega_j^2 q_j = (2 P / (mu L)) sin(Omega_j t),
    Omega_j = j pi c / L,

from rest, whose solution is the steady harmonic part plus the free decay that cancels the
initial displacement and velocity.
"""

from __future__ import annotations

import math

import numpy as np

from assess.model.beam import Beam

__all__ = ["moving_force_modal_response"]


def moving_force_modal_response(beam: Beam, load: float, speed: float, t: np.ndarray,
                                modes: int):
    """q_j, q_j', q_j'' (shape (n_t, modes)) of the moving-force problem, 0 <= t <= L/c.

    Parameters
    ----------
    beam : Beam
    load : float
        P, N.
    speed : float
        c, m/s.
    t : ndarray
        Times, s.
    modes : int
    """
    t = np.asarray(t, dtype=float)[:, None]
    w = beam.natural_frequencies(modes)[None, :]
    z = beam.damping
    W = (np.arange(1, modes + 1) * math.pi * speed / beam.span)[None, :]
    f0 = 2.0 * load / (beam.mass_per_length * beam.span)
    den = (w**2 - W**2) ** 2 + (2 * z * w * W) ** 2
    A = f0 * (w**2 - W**2) / den  # coefficient of sin(W t)
    B = -f0 * 2 * z * w * W / den  # coefficient of cos(W t)
    wd = w * math.sqrt(1.0 - z**2)
    Cc = -B  # q(0) = 0
    Dd = (z * w * Cc - A * W) / wd  # q'(0) = 0
    e = np.exp(-z * w * t)
    cs, sn = np.cos(wd * t), np.sin(wd * t)
    q = A * np.sin(W * t) + B * np.cos(W * t) + e * (Cc * cs + Dd * sn)
    # derivatives of e (C cos + D sin): e [(-zw C + wd D) cos + (-zw D - wd C) sin]
    c1 = -z * w * Cc + wd * Dd
    d1 = -z * w * Dd - wd * Cc
    qd = A * W * np.cos(W * t) - B * W * np.sin(W * t) + e * (c1 * cs + d1 * sn)
    c2 = -z * w * c1 + wd * d1
    d2 = -z * w * d1 - wd * c1
    qdd = -A * W**2 * np.sin(W * t) - B * W**2 * np.cos(W * t) + e * (c2 * cs + d2 * sn)
    return q, qd, qdd
