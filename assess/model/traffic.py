"""Traffic: the Table 8 fleet of five-axle trucks, the vehicles that cross in sequence, and
the arrivals of mixed two-lane traffic.

Section 4 of the paper draws trucks from normal distributions fitted to weigh-in-motion data
(Table 8): gross weight, the shares of it carried by axle 1, axle 2 and the tridem, and
speed. The same sampler feeds the fleet study (:mod:`assess.studies.campaigns`) and the
traffic of a simulated bridge (:mod:`sensors.simulator`); each sampled truck is crossed as the
Table 1 truck with its gross weight (:meth:`ArticulatedTruck.with_gross_weight`).

Mixed traffic (the simulated bridge's ``mixed`` kind, docs/SENSORS.md) draws vehicles of
:data:`DEFAULT_MIX` in each lane with the time headways of :func:`mixed_headways` and places
them with :func:`lane_arrivals` so that a follower never overlaps its leader.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from assess.model.moment import influence_line
from assess.model.vehicle import ArticulatedTruck
from assess.units import KN

__all__ = ["DEFAULT_FLOW_VPH", "DEFAULT_FOLLOWING_SHARE", "DEFAULT_MIX", "FREE_HEADWAY_MIN_S",
           "HEADWAY", "MIN_CLEAR_GAP", "MIXED_HEADWAY", "TABLE8", "TABLE8_NAME", "FleetSample",
           "fleet_sample", "fleet_vehicles", "following_headways", "free_headway_mean",
           "headway_moments", "lane_arrivals", "mixed_headways", "select_heaviest"]

# Table 8: normal distributions fitted to WIM data at Auxerre (mean, standard deviation)
TABLE8 = {
    "gvw_kN": (604.3, 56.4),
    "share_axle1": (0.134, 0.016),
    "share_axle2": (0.288, 0.028),
    "share_tridem": (0.578, 0.036),
    "speed_ms": (19.5, 2.7),
}

# Time headway (front axle to front axle) of a vehicle following a truck in the same lane,
# s: a shifted lognormal, h = shift + exp(N(mu, sigma)), truncated to [low, high]. The form is
# the one commonly used for car-following headways; these parameters are an assumption of
# the traffic study (docs/STUDIES.md, "Beyond the paper"), not fitted to any data set: the
# median of the untruncated law is shift + exp(mu) = 1.5 s, and the truncation keeps
# platoon-like traffic (at least 1 s, the usual "one second" of closely following vehicles)
# up to 3 s, beyond which two trucks are rarely on a short span together.
HEADWAY = {"shift_s": 0.5, "mu": 0.0, "sigma": 0.5, "low_s": 1.0, "high_s": 3.0}

# The name, in a vehicle mix, of a Table 8 truck (the Table 1 truck at a sampled GVW)
TABLE8_NAME = "table8"

# A vehicle mix: each vehicle type (``table8`` or a vehicle preset of assess.io.config) and its
# share. An assumption of the traffic study and of the simulated bridge's mixed traffic
# (docs/STUDIES.md, docs/SENSORS.md), not data: trucks of Table 8 make up the traffic the
# paper's WIM site recorded; lighter trucks and cars share the road with them in proportions
# that vary by site.
DEFAULT_MIX = ((TABLE8_NAME, 0.40), ("truck2", 0.15), ("truck3", 0.15), ("truck4", 0.10),
               ("car", 0.20))

# m, least distance from a leader's last axle to its follower's front axle in one lane
MIN_CLEAR_GAP = 4.0

# Mixed traffic (docs/SENSORS.md, "Mixed traffic"): in each lane a share of the vehicles
# follow their leader closely, at its speed, with a time headway (front axle to front axle)
# from a lognormal of median exp(mu) = 1 s truncated to 0.5-2 s (the form of HEADWAY with no
# shift); the others arrive freely, FREE_HEADWAY_MIN_S plus an exponential gap whose mean
# makes the lane's flow the one asked for (:func:`free_headway_mean`). Assumptions, not fitted
# to any data set: the 0.5-2 s range is the usual span of "closely following" headways, 2 s the
# common threshold beyond which drivers are taken to drive freely.
MIXED_HEADWAY = {"shift_s": 0.0, "mu": 0.0, "sigma": 0.4, "low_s": 0.5, "high_s": 2.0}
FREE_HEADWAY_MIN_S = 2.0
DEFAULT_FOLLOWING_SHARE = 0.2  # an assumption (docs/SENSORS.md)
DEFAULT_FLOW_VPH = 600.0  # vehicles an hour in each lane: an assumption (a busy two-lane road)


@dataclass(frozen=True)
class FleetSample:
    """Sampled trucks: gross weight (N), axle loads (N, shape (n, 5)) and speeds (m/s)."""

    gvw: np.ndarray
    axle_loads: np.ndarray
    speed: np.ndarray


def fleet_sample(n: int, rng: np.random.Generator) -> FleetSample:
    """Draw ``n`` five-axle trucks from the Table 8 normal distributions.

    The three load shares are drawn independently and divided by their sum, so that the axle
    loads add up to the GVW (their means add up to 100 %); the tridem's share is split
    equally over its three axles (section 2.1). Draws are truncated to physical values: GVW
    above the truck's unladen weight, shares and speeds above zero (resampled).

    Parameters
    ----------
    n : int
    rng : numpy.random.Generator

    Returns
    -------
    FleetSample
    """
    gvw = _truncated(rng, *TABLE8["gvw_kN"], n, low=100.0) * KN
    s = np.column_stack([_truncated(rng, *TABLE8[k], n, low=0.01)
                         for k in ("share_axle1", "share_axle2", "share_tridem")])
    s /= s.sum(axis=1, keepdims=True)
    loads = gvw[:, None] * np.column_stack([s[:, 0], s[:, 1], s[:, 2:3].repeat(3, 1) / 3.0])
    speed = _truncated(rng, *TABLE8["speed_ms"], n, low=5.0)
    return FleetSample(gvw, loads, speed)


def _truncated(rng, mean, sd, n, low):
    x = rng.normal(mean, sd, n)
    bad = x < low
    while bad.any():
        x[bad] = rng.normal(mean, sd, int(bad.sum()))
        bad = x < low
    return x


def select_heaviest(sample: FleetSample, span: float, n_selected: int,
                    offsets: np.ndarray) -> np.ndarray:
    """Indices of the ``n_selected`` trucks with the largest static mid-span moment on this span.

    The maximum static moment at mid-span occurs with one of the axles over it, so it is
    exact: max over k of sum_i P_i G(L/2, L/2 + d_k - d_i) (Eq. 15 with the static loads).

    Parameters
    ----------
    sample : FleetSample
    span : float
        L, m.
    n_selected : int
    offsets : ndarray, shape (5,)
        Axle offsets d_i behind the front axle, m.

    Returns
    -------
    ndarray of int
        In increasing order.
    """
    pos = span / 2 + offsets[:, None] - offsets[None, :]  # (k, i): axle k at mid-span
    G = influence_line(np.array([span / 2]), pos, span)[..., 0]  # (k, i)
    M = (sample.axle_loads @ G.T).max(axis=1)  # (n,)
    n_selected = min(int(n_selected), M.size)
    return np.sort(np.argsort(-M, kind="stable")[:n_selected])


def fleet_vehicles(sample: FleetSample, indices=None,
                   base: ArticulatedTruck | None = None) -> list[tuple[ArticulatedTruck, float]]:
    """The sampled trucks as vehicle models in sequence: (vehicle, speed m/s) per truck.

    Parameters
    ----------
    sample : FleetSample
    indices : sequence of int, optional
        The trucks to take, in this order (all, in sample order, by default).
    base : ArticulatedTruck, optional
        The dynamic model (the Table 1 truck by default); each truck is it with m_S (and I_S
        in proportion) set from the sampled GVW, its axle loads following from its statics.

    Returns
    -------
    list of (ArticulatedTruck, float)
    """
    base = base or ArticulatedTruck()
    idx = range(sample.gvw.size) if indices is None else indices
    return [(base.with_gross_weight(float(sample.gvw[i])), float(sample.speed[i])) for i in idx]


def following_headways(n: int, rng: np.random.Generator, law: dict | None = None) -> np.ndarray:
    """Draw ``n`` time headways (s) from the truncated shifted lognormal :data:`HEADWAY`.

    Drawn by the inverse of the truncated distribution function (one uniform number per
    headway, so a smaller sample is the start of a larger one).

    Parameters
    ----------
    n : int
    rng : numpy.random.Generator
    law : dict, optional
        The keys of :data:`HEADWAY` [default: :data:`HEADWAY`].

    Returns
    -------
    ndarray, shape (n,)
    """
    from scipy.special import ndtr, ndtri

    h = dict(HEADWAY if law is None else law)
    z = [(np.log(x - h["shift_s"]) - h["mu"]) / h["sigma"] for x in (h["low_s"], h["high_s"])]
    lo, hi = ndtr(z[0]), ndtr(z[1])
    u = lo + (hi - lo) * rng.random(int(n))
    return h["shift_s"] + np.exp(h["mu"] + h["sigma"] * ndtri(u))


def headway_moments(law: dict | None = None) -> tuple[float, float]:
    """Mean and standard deviation (s) of the truncated headway law, by quadrature."""
    from scipy import integrate, stats

    h = dict(HEADWAY if law is None else law)
    d = stats.lognorm(s=h["sigma"], scale=np.exp(h["mu"]), loc=h["shift_s"])
    mass = d.cdf(h["high_s"]) - d.cdf(h["low_s"])
    m1 = integrate.quad(lambda x: x * d.pdf(x), h["low_s"], h["high_s"])[0] / mass
    m2 = integrate.quad(lambda x: x * x * d.pdf(x), h["low_s"], h["high_s"])[0] / mass
    return m1, float(np.sqrt(m2 - m1 * m1))


def free_headway_mean(flow_vph: float, following_share: float,
                      law: dict | None = None) -> float:
    """The mean (s) of the exponential part of the free headways that gives a lane the flow
    ``flow_vph`` (vehicles an hour) when ``following_share`` of its vehicles follow closely
    (headway law ``law``, :data:`MIXED_HEADWAY` by default): the mean headway is 3600 / flow
    = share E[h_following] + (1 - share) (:data:`FREE_HEADWAY_MIN_S` + mean).

    Raises
    ------
    ConfigError
        If no positive mean gives that flow (too many vehicles for the share).
    """
    from assess.errors import ConfigError

    p = float(following_share)
    if not 0.0 <= p < 1.0:
        raise ConfigError(f"following share = {following_share!r}: must be from 0 to below 1")
    if not flow_vph > 0 or not np.isfinite(flow_vph):
        raise ConfigError(f"flow = {flow_vph!r} vehicles/h: must be > 0")
    mean_h = 3600.0 / float(flow_vph)
    m_follow = headway_moments(MIXED_HEADWAY if law is None else law)[0] if p else 0.0
    m = (mean_h - p * m_follow) / (1.0 - p) - FREE_HEADWAY_MIN_S
    if not m > 0:
        most = 3600.0 / (p * m_follow + (1.0 - p) * FREE_HEADWAY_MIN_S)
        raise ConfigError(f"flow = {flow_vph:g} vehicles/h with a following share of {p:g}: "
                          f"at most {most:.0f} vehicles/h per lane (free headways are at least "
                          f"{FREE_HEADWAY_MIN_S:g} s)")
    return float(m)


def mixed_headways(n: int, flow_vph: float, following_share: float, rng: np.random.Generator,
                   law: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Time headways of ``n`` vehicles in one lane (module docstring): (headway s, following
    bool), each vehicle's to the one ahead of it (the first one's from the lane's start).

    Each vehicle follows with probability ``following_share`` (the first never does), with a
    headway of ``law`` (:data:`MIXED_HEADWAY`, :func:`following_headways`); else its headway
    is :data:`FREE_HEADWAY_MIN_S` plus an exponential of :func:`free_headway_mean`. Drawn in
    that order from ``rng``: n uniform numbers for the kinds, n following headways, n
    exponentials.
    """
    law = MIXED_HEADWAY if law is None else law
    mean = free_headway_mean(flow_vph, following_share, law)
    n = int(n)
    follows = rng.random(n) < following_share
    follows[:1] = False
    h_follow = following_headways(n, rng, law)
    h_free = FREE_HEADWAY_MIN_S + rng.exponential(mean, n)
    return np.where(follows, h_follow, h_free), follows


def lane_arrivals(headways: np.ndarray, follows: np.ndarray, speeds: np.ndarray,
                  lengths: np.ndarray, span: float, approach: float,
                  min_clear: float = MIN_CLEAR_GAP,
                  dt: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Place one lane's vehicles: (arrival s, speed m/s) of each, the arrival being when its
    front axle reaches the lane's entry support.

    A follower drives at its leader's speed, a free vehicle at its own (``speeds``). A
    follower arrives its headway after its leader's last axle (its **lead**: the time from
    the leader's last axle to its own front axle at the entry support), a free vehicle its
    headway after the leader's front axle; later if need be so that, from the start of
    its run-up (its front axle ``approach`` before the span) until the leader's last axle
    leaves the span, the leader's last axle stays at least ``min_clear`` ahead of its front
    axle (``lengths``: front to last axle, m): the gap is linear in time at constant speeds,
    so it is enough at both ends of that interval. With a time step ``dt`` each arrival is
    then put off (by less than ``dt``) until its run-up starts at a whole step of the lane's
    clock, so that a vehicle alone is simulated exactly as a crossing from its approach.
    """
    n = len(headways)
    t = np.zeros(n)
    v = np.asarray(speeds, dtype=float).copy()
    lengths = np.asarray(lengths, dtype=float)
    for k in range(n):
        if k == 0:
            t[k] = headways[0]
        else:
            if follows[k]:
                v[k] = v[k - 1]
            vl, vf, tl, ll = v[k - 1], v[k], t[k - 1], lengths[k - 1]
            least = max(tl + approach / vf + (min_clear + ll - approach) / vl,  # run-up start
                        tl + (span + ll) / vl - (span - min_clear) / vf)  # the leader leaves
            # a follower's headway is its lead, from its leader's last axle; a free one's
            # from its leader's front axle
            after = tl + (ll / vl if follows[k] else 0.0)
            t[k] = max(after + headways[k], least)
        if dt is not None:
            t[k] = math.ceil((t[k] - approach / v[k]) / dt - 1e-6) * dt + approach / v[k]
    return t, v
