"""Vehicles that follow and meet on the span: the running assessment estimates them
together as one event, flags what it cannot tell apart, and assesses a lone vehicle of
either lane.

The records are made here from events of two trucks (assess.model.event): the strain at the
gauges (Eqs. 14-16 over the gauges' depth), 1 microstrain of noise, two quiet seconds before
and one after, and each axle's passage of its lane's detectors from its motion.
"""

import numpy as np
import pytest

from assess.estimation import EstimatorModel
from assess.estimation.online import LANE_DETECTORS, OnlineAssessor
from assess.io.config import load_vehicle
from assess.model import ArticulatedTruck, beam_preset
from assess.model.beam import mode_shapes
from assess.model.event import Event, EventVehicle, simulate_event
from assess.model.moment import inertial_coefficients, static_moment
from sensors.gauges import default_layout

BEAM = beam_preset(25)
GAUGES = default_layout(BEAM, 5)
TRUCK = ArticulatedTruck()
NOISE = 1e-6


def _record(event, seed=0, gauges=None):
    """(strain blocks [(t0 s, (n, 5))], passages [(t s, detector)], event metrics), the
    gauges at ``gauges`` m [default: the layout's]."""
    c = simulate_event(event, BEAM)
    L = BEAM.span
    x = np.asarray(GAUGES.positions if gauges is None else gauges)
    kappa = inertial_coefficients(BEAM.mass_per_length, L, c.system.modes)
    M = (static_moment(x, c.tyre_forces, c.axle_positions(), L)
         - (c.modal_load * kappa) @ mode_shapes(x, L, c.system.modes).T)
    eps = M * GAUGES.depth / BEAM.flexural_rigidity
    dt = c.settings.dt
    step = int(round(1.0 / (GAUGES.sample_rate * dt)))
    lead = np.zeros((int(2.0 * GAUGES.sample_rate), x.size))
    tail = np.zeros((int(1.0 * GAUGES.sample_rate), x.size))
    y = np.vstack([lead, eps[::step], tail])
    y = y + np.random.default_rng(seed).normal(0.0, NOISE, y.shape)
    t0 = c.t0 - lead.shape[0] / GAUGES.sample_rate  # event time of the first sample
    blocks = [(t0 + k / GAUGES.sample_rate, y[k:k + 50]) for k in range(0, y.shape[0], 50)]
    m = c.motion
    enters, leaves = m.span_window(L)
    names = {v: {d: [n for n, (ln, r) in LANE_DETECTORS.items() if ln == d and r == v][0]
                 for d in ("forward", "backward")} for v in ("entry", "exit")}
    passages = []
    for i in range(m.n_axles):
        lane = "forward" if m.velocity[i] > 0 else "backward"
        passages += [(enters[i] + c.t0, names["entry"][lane]),
                     (leaves[i] + c.t0, names["exit"][lane])]
    return blocks, sorted(passages), c.metrics()


def _assess(blocks, passages, gauges=None):
    a = OnlineAssessor(EstimatorModel(BEAM, GAUGES.positions if gauges is None else gauges,
                                      GAUGES.depth), GAUGES.sample_rate, NOISE)
    out, k = [], 0
    for t0, y in blocks:  # each passage once the strain has reached it, as live
        while k < len(passages) and passages[k][0] <= t0:
            out += a.add_axle(*passages[k])
            k += 1
        out += a.add_strain(t0, y)
    for p in passages[k:]:
        out += a.add_axle(*p)
    return a, out + a.finish()


def _reasons(a):
    return [n.reason for n in a.not_assessed]


LIGHT = load_vehicle("truck2")


@pytest.mark.parametrize("kind, others", [
    # at 15 m/s the leader's last axle enters at 0.69 s and leaves at 2.35 s: the follower
    # enters at 1.89 s, 1.2 s after that last entry (a vehicle of its own for the grouping)
    ("following", (EventVehicle(TRUCK, 15.0, "forward", -28.3),)),
    ("meeting", (EventVehicle(TRUCK, 13.0, "backward", -6.0),)),
    # a lighter truck following and a truck meeting both: three on the span together
    ("three", (EventVehicle(LIGHT, 17.0, "forward", -30.0),
               EventVehicle(TRUCK, 12.0, "backward", -10.0))),
])
def test_vehicles_on_the_span_together_are_estimated_jointly(kind, others):
    """Following and meeting vehicles are one event, estimated with every axle on the span:
    its DAF, FDAF and FDAF/DAF (against the static moment of all of them) hold the
    simulation's event truth in their 95 % intervals, each vehicle's weight is within 3 %
    of its own (the goal of docs/ACCURACY.md), every vehicle is reported once with the
    event's factors and its own lane and speed (1e-6: the detectors' times are exact)."""
    event = Event((EventVehicle(TRUCK, 15.0),) + others)
    blocks, passages, truth = _record(event)
    a, results = _assess(blocks, passages)
    assert _reasons(a) == [] and len(results) == len(event.vehicles), kind
    assert len({r.event for r in results}) == 1 and a.counters["events"] == 1
    # the characteristic values of the multiple-presence events apart (none single yet)
    ch = results[0].characteristic
    assert ch["multiple.fdaf.mean"].value == ch["fdaf.mean"].value == results[0].estimate.fdaf
    assert not any(k.startswith("single.") for k in ch)
    e = results[0].estimate
    assert e.event_vehicles == len(event.vehicles)
    for name, true in (("daf", truth.daf), ("fdaf", truth.fdaf),
                       ("safety_coefficient", truth.safety_coefficient)):
        lo, hi = e.interval(name)
        assert lo <= true <= hi, (kind, name, getattr(e, name), true, lo, hi)
    # results come in order of entry: each vehicle by its time at its entry support
    first = [-v.front_axle / v.speed for v in event.vehicles]
    for r, k in zip(results, np.argsort(first), strict=True):
        v = event.vehicles[k]
        w = v.vehicle.system().gross_weight
        assert r.estimate.gross_weight == pytest.approx(w, rel=0.03), kind
        assert r.estimate.lane == v.direction
        assert r.estimate.speed == pytest.approx(v.speed, rel=1e-6)
        assert r.estimate.fdaf == e.fdaf and r.event == results[0].crossing


def test_an_event_with_a_vehicle_that_cannot_be_assessed_has_no_answer():
    """A following pair the detectors cannot tell apart (5 m apart at one speed), met by a
    truck of the other lane:
    the pair is reported as not separable, the truck meeting it as multiple presence
    naming why - no numbers for any of them."""
    length = float(TRUCK.system().axle_offsets[-1])
    blocks, passages, _ = _record(Event((EventVehicle(TRUCK, 25.0),
                                         EventVehicle(TRUCK, 25.0, "forward", -(length + 5.0)),
                                         EventVehicle(TRUCK, 14.0, "backward", -12.0))))
    a, results = _assess(blocks, passages)
    assert results == []
    assert sorted(_reasons(a)) == ["multiple_presence", "vehicles_not_separable"]
    flagged = [n for n in a.not_assessed if n.reason == "multiple_presence"][0]
    assert "vehicles_not_separable" in flagged.detail and "2 vehicles" in flagged.detail


def test_a_follower_close_behind_is_told_apart_by_its_gap():
    """A follower 0.375 s (7.5 m) behind the leader's last axle at 20 m/s: its entries join
    the leader's run (within the 1 s grouping gap), but the gap at the vehicle's own speed is
    wider than one vehicle's axles are (6.5 m): two vehicles of one event, each its own
    weight (within 3 %, the goal; at 20 m/s, the fleet's mean speed: at 25 m/s this short
    smooth-road record underweighs even a lone truck by 2.5 %), never one of summed weight."""
    gap = 7.5
    length = float(TRUCK.system().axle_offsets[-1])
    blocks, passages, _ = _record(Event((EventVehicle(TRUCK, 20.0),
                                         EventVehicle(TRUCK, 20.0, "forward",
                                                      -(length + gap)))))
    a, results = _assess(blocks, passages)
    assert _reasons(a) == [] and [r.entry_s.size for r in results] == [5, 5]
    assert results[0].estimate.event_vehicles == 2
    for r in results:
        assert r.estimate.gross_weight == pytest.approx(TRUCK.system().gross_weight, rel=0.03)


def test_axles_of_two_vehicles_the_detectors_cannot_tell_apart():
    """A follower 5 m behind the leader's last axle at the same speed: ten axles over 27 m
    with no gap wider than one vehicle's - reported as more than one vehicle the detectors
    cannot tell apart, never one of summed weight."""
    length = float(TRUCK.system().axle_offsets[-1])
    blocks, passages, _ = _record(Event((EventVehicle(TRUCK, 25.0),
                                         EventVehicle(TRUCK, 25.0, "forward",
                                                      -(length + 5.0)))))
    a, results = _assess(blocks, passages)
    assert results == []
    assert _reasons(a) == ["vehicles_not_separable"]
    assert "10 axles over" in a.not_assessed[0].detail


def test_far_apart_both_assessed():
    """The follower entering 2.5 s after the leader left (its quiet second clear): two
    crossings, each assessed, within 0.03 of its own FDAF (test_online's tolerance for five
    gauges at 1 microstrain on a shortened record)."""
    solo = _record(Event((EventVehicle(TRUCK, 25.0),)))[2]
    blocks, passages, _ = _record(Event((EventVehicle(TRUCK, 25.0),
                                         EventVehicle(TRUCK, 25.0, "forward", -97.8))))
    a, results = _assess(blocks, passages)
    assert _reasons(a) == [] and len(results) == 2
    for r in results:
        assert r.estimate.fdaf == pytest.approx(solo.fdaf, abs=0.03)


def test_a_lone_truck_of_the_backward_lane_is_its_mirror_image():
    """A truck from x = L to 0, alone, is the forward crossing of the bridge seen from its
    other end: its estimate equals that of the forward truck with every gauge at L - x (the
    same strain record, the same noise), its COP and sections mirrored (1e-7: the same
    filter but for the signs of the even modes and the rounding of L - x)."""
    L = BEAM.span
    mirror = tuple(L - x for x in GAUGES.positions)
    bwd = Event((EventVehicle(TRUCK, 25.0, "backward", -3.0),))
    fwd = Event((EventVehicle(TRUCK, 25.0, "forward", -3.0),))
    a, results = _assess(*_record(bwd)[:2])
    assert len(results) == 1, _reasons(a)
    _, same = _assess(*_record(fwd, gauges=mirror)[:2], gauges=mirror)
    e, f = results[0].estimate, same[0].estimate
    assert e.lane == "backward" and f.lane == "forward"
    for k in ("fdaf", "daf", "gross_weight", "fdaf_sd", "speed"):
        assert getattr(e, k) == pytest.approx(getattr(f, k), rel=1e-7), k
    assert e.cop == pytest.approx(L - f.cop, abs=1e-7)
    assert e.cop_interval[0] == pytest.approx(L - f.cop_interval[1], abs=1e-7)
    assert e.envelope == pytest.approx(f.envelope[::-1], rel=1e-7, abs=1e-6)  # (N m)
    x = e.axle_positions([e.t_first_entry])[0]
    assert x[0] == pytest.approx(L) and np.all(x[1:] > L)


def test_an_unknown_detector_is_refused_naming_the_lanes():
    a = OnlineAssessor(EstimatorModel(BEAM, GAUGES.positions, GAUGES.depth),
                       GAUGES.sample_rate, NOISE)
    with pytest.raises(ValueError, match="entry_backward"):
        a.add_axle(1.0, "middle")
