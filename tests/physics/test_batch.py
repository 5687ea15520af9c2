"""The batched kernel and the approach recurrence give the single-crossing results."""

import numpy as np
import pytest

from assess.model import ArticulatedTruck, MovingForce, Settings, iso8608_profile, simulate
from assess.model.approach import approach_rows
from assess.model.batch import LANES, CrossingCase, lane_chunks, simulate_batch
from assess.model.coupled import coupled_system_for
from assess.model.motion import Motion
from assess.model.reference import integrate_reference


def _same(a, b):
    assert a.fdaf == pytest.approx(b.fdaf, rel=1e-9)
    assert a.daf == pytest.approx(b.daf, rel=1e-9)
    assert a.max_total == pytest.approx(b.max_total, rel=1e-9)
    assert a.cop == b.cop and a.uplift_steps == b.uplift_steps


def test_batch_equals_single_on_mixed_lanes(beam25):
    """More cases than lanes (a partial last chunk), mixed speeds, approaches, roads, a
    heavier truck (different matrices per lane) and wheel lift-off in some lanes."""
    truck, heavy = ArticulatedTruck(), ArticulatedTruck().with_gross_weight(600e3)
    roads = [iso8608_profile(c, -130, 45, np.random.default_rng(k))
             for k, c in enumerate("ABCDEF")]
    cases = []
    for k in range(LANES + 5):
        road = roads[k % len(roads)] if k % 3 else None
        cases.append(CrossingCase(heavy if k % 2 else truck, 12.0 + 1.7 * k, road,
                                  [None, 20.0, 80.0][k % 3]))
    s = Settings(modes=8, dt=1e-3)
    got = simulate_batch(cases, beam25, s)
    want = [simulate(c.vehicle, beam25, c.speed, c.road, c.approach, s).metrics() for c in cases]
    assert any(m.uplift_steps > 0 for m in want), "some lane must lift a wheel"
    for a, b in zip(got, want, strict=True):
        _same(a, b)


def test_batch_of_moving_forces(beam25):
    v = MovingForce((60e3, 60e3), (0.0, 1.2))
    cases = [CrossingCase(v, sp) for sp in (10.0, 20.0, 30.0)]
    for a, c in zip(simulate_batch(cases, beam25), cases, strict=True):
        _same(a, simulate(v, beam25, c.speed).metrics())


def test_approach_recurrence_is_the_general_step(beam25):
    """On a rough approach the linear recurrence is used and reproduces the reference
    integration's rows; near lift-off it steps aside."""
    sys = coupled_system_for(ArticulatedTruck(), beam25, 6)
    dt, theta, speed, x_front0 = 1e-3, 1.4, 20.0, -30.0
    offs = sys.vehicle.axle_offsets
    motion = Motion.constant(x_front0, speed, offs)
    n = motion.first_live_step(beam25.span, dt, theta) + 5
    for cls, used in (("B", True), ("H", False)):
        road = iso8608_profile(cls, -45, 5, np.random.default_rng(1))
        t = dt * np.arange(n + 1)
        x0 = x_front0 - offs
        r_n = road.elevation(x0[None, :] + speed * t[:, None])
        r_th = road.elevation(x0[None, :] + speed * (t[:-1, None] + theta * dt))
        Z, Zd, Zdd = (np.zeros((n + 1, sys.n)) for _ in range(3))
        Ft = np.zeros((n + 1, 5))
        first = min(motion.first_live_step(beam25.span, dt, theta), n)
        step0 = approach_rows(sys, first, r_n, r_th, dt, theta, Z, Zd, Zdd, Ft)
        assert (step0 > 0) is used, cls
        if used:
            ref = integrate_reference(sys, motion, dt, n, r_n, r_th, theta)
            scale = np.abs(ref.z[: step0 + 1]).max()
            assert np.abs(Z[: step0 + 1] - ref.z[: step0 + 1]).max() <= 1e-9 * scale
            assert np.abs(Ft[: step0 + 1] - ref.tyre_forces[: step0 + 1]).max() <= 1e-6


@pytest.mark.parametrize("cls, approach", [(None, 0.0), ("B", 20.0), ("H", 20.0)])
def test_crossing_onto_a_vibrating_beam_equals_reference(beam25, cls, approach):
    """Traffic leaves the beam vibrating: a crossing can start from a given modal state at
    its entry step, in both implementations (H lifts wheels on the approach: the general
    step runs from t = 0 there)."""
    q = np.zeros(8)
    qd = np.zeros(8)
    q[0], q[1], qd[0] = 1e-3, -2e-4, 0.01
    road = None if cls is None else iso8608_profile(cls, -35, 40, np.random.default_rng(1))
    s = Settings(modes=8, dt=1e-3)
    f = simulate(ArticulatedTruck(), beam25, 20.0, road, approach, s, beam_state=(q, qd))
    r = simulate(ArticulatedTruck(), beam25, 20.0, road, approach, s, method="reference",
                 beam_state=(q, qd))
    assert np.abs(f.result.z - r.result.z).max() <= 1e-9 * np.abs(r.result.z).max()
    assert f.result.uplift_steps == r.result.uplift_steps
    rest = simulate(ArticulatedTruck(), beam25, 20.0, road, approach, s)
    assert f.metrics().fdaf != pytest.approx(rest.metrics().fdaf, abs=1e-4)


@pytest.mark.parametrize("n", [0, 1, LANES, LANES + 1, 101])
def test_lane_chunks_cover_every_case_once_in_balanced_chunks(n):
    chunks = lane_chunks(n)
    covered = [k for c in chunks for k in range(n)[c]]
    assert covered == list(range(n))
    sizes = [c.stop - c.start for c in chunks]
    assert all(0 < s <= LANES for s in sizes)
    assert not sizes or max(sizes) - min(sizes) <= len(sizes)
