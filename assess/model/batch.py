"""Many crossings at once: the same Wilson-theta step as :mod:`assess.model.fast`, with
independent crossings side by side in the vector lanes of the processor
(:func:`assess.model.kernels.batch_steps`).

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

import numpy as np

from assess.errors import ConfigError, check_positive
from assess.model.approach import approach_rows
from assess.model.beam import Beam
from assess.model.coupled import coupled_system_for, step_constants
from assess.model.crossing import MAX_SPEED, CrossingMetrics, approach_for, static_reference
from assess.model.kernels import batch_steps
from assess.model.moment import field_maximum, inertial_coefficients, section_grid
from assess.model.motion import Motion
from assess.model.road import RoadProfile
from assess.model.settings import DEFAULT_SETTINGS, Settings, check_time_step

__all__ = ["LANES", "CrossingCase", "lane_chunks", "simulate_batch"]

LANES = 32  # crossings per kernel call: eight AVX2 (four AVX-512) vectors of float64; more lanes
# share the per-loop cost of the short lane loops (32 measured 1.3x faster than 16 per crossing)


@dataclass(frozen=True)
class CrossingCase:
    """One crossing of a batch: a vehicle model, a speed (m/s), a road and an approach (m)."""

    vehicle: object
    speed: float
    road: RoadProfile | None = None
    approach: float | None = None


def _lane_constants(vehicle, beam: Beam, settings: Settings):
    sys = coupled_system_for(vehicle, beam, settings.modes)
    Sv_inv, sb_inv = step_constants(sys, settings.dt, settings.theta)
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
    for chunk in lane_chunks(len(cases)):
        out.extend(_run_chunk(list(cases[chunk]), beam, settings))
    return out


def lane_chunks(n: int) -> list[slice]:
    """The kernel calls of ``n`` crossings: balanced chunks of at most :data:`LANES` (101
    crossings run as 4 chunks of 23-26 lanes, not 3 of 32 and one of 5)."""
    n_chunks = max(1, math.ceil(n / LANES))
    size = max(math.ceil(n / n_chunks), 1)
    return [slice(start, min(start + size, n)) for start in range(0, n, size)]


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
        motion = Motion.constant(-approach[l], speeds[l], sys.vehicle.axle_offsets)
        s0 = min(motion.first_live_step(L, dt, theta), int(steps[l]))
        if rough:
            ra = c.road.elevation_along(x0, speeds[l], dt, s0 + 1)
            rt = c.road.elevation_along(x0, speeds[l], dt, s0, theta * dt)
        else:
            ra, rt = np.zeros((s0 + 1, na)), np.zeros((s0, na))
        Z, Zd, Zdd = (np.empty((s0 + 1, n)) for _ in range(3))
        Fa = np.empty((s0 + 1, na))
        s0 = approach_rows(sys, s0, ra, rt, dt, theta, Z, Zd, Zdd, Fa, store=False)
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
    batch_steps((Cv, Kv, Sv, v0.axle_dof, kt, P, offs),
                (sys0.c_b, sys0.k_b, sb_inv, float(L), two_zeta_omega,
                 1.0 if settings.damping_moment else 0.0),
                (x_start, speeds, float(dt), float(theta), n_live, live),
                (r_n, r_th), (d0, vel0, a0), (Ft, ML, uplift))
    xs = section_grid(L, settings.section_spacing)
    kappa = inertial_coefficients(beam.mass_per_length, L, N)
    out = []
    for l in range(B):
        sys = prepared[l][0]
        n_t = int(live[l]) + 1
        # before its first kernel step a lane has no axle on the span: M = 0 there
        motion = Motion.constant(x_start[l], speeds[l], sys.vehicle.axle_offsets)
        best, g, t_best, mid, _ = field_maximum(
            xs, L, kappa, motion.positions(dt * np.arange(n_t)), dt, Ft[l, :n_t],
            ML[l, :n_t])
        t_best += start[l] * dt
        static_cop, static_max, ref = static_reference(sys, settings.section_spacing)
        out.append(CrossingMetrics(
            daf=mid / ref, fdaf=best / ref, cop=float(xs[g]), time_of_max=t_best,
            front_axle_at_max=float(-approach[l] + speeds[l] * t_best), static_cop=static_cop,
            static_max=static_max, static_max_mid=ref, max_total=best, max_total_mid=mid,
            uplift_steps=int(uplift[l])))
    return out
