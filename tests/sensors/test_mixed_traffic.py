"""Mixed two-lane traffic on the simulated bridge: the arrivals' law, events of following
and meeting vehicles, the detectors of both lanes, one truth per vehicle, and a vehicle alone
simulated exactly as its crossing."""

import hashlib
import json

import numpy as np
import pytest

from assess.cli import main
from assess.io.recording import read_messages
from assess.model import Settings, beam_preset, simulate
from assess.model.approach import free_beam_rows
from assess.model.coupled import coupled_system_for
from assess.model.event import EVENT_GAP_S, simulate_event
from assess.model.traffic import (
    DEFAULT_FLOW_VPH,
    DEFAULT_FOLLOWING_SHARE,
    FREE_HEADWAY_MIN_S,
    MIN_CLEAR_GAP,
    MIXED_HEADWAY,
    free_headway_mean,
    headway_moments,
    lane_arrivals,
    mixed_headways,
)
from assess.wire import decode
from sensors.daq import MeasurementModel
from sensors.gauges import default_layout
from sensors.service import meta_message
from sensors.simulator import BridgeSimulation, TrafficSpec

DT = Settings().dt


def _sim(n, seed, road="A", noise=0.0, **kw):
    beam = beam_preset(25)
    sim = BridgeSimulation("m", beam, default_layout(beam, 3), TrafficSpec("mixed", n, road=road,
                                                                           **kw),
                           MeasurementModel(noise_ue=noise), seed=seed)
    return beam, sim, list(sim.events())


@pytest.fixture(scope="module")
def default_run():
    """40 vehicles at the default flow and following share."""
    return _sim(40, 2)


# -- the law ---------------------------------------------------------------------------------
def test_headways_follow_the_documented_law():
    """200,000 headways at the default flow and share. Following: share 0.2 (binomial standard
    error 0.0009; 5 se), in [0.5, 2] s, mean and standard deviation those of the truncated
    lognormal by quadrature (standard error of the mean sd/sqrt(40,000) = 0.0016 s; 0.01 s
    tolerance, and 2 % on the sd). Free: 2 s plus an exponential whose mean (5.24 s) gives
    600 vehicles an hour (se 5.24/sqrt(160,000) = 0.013 s; 0.07 s); the lane's mean headway
    is 3600/600 = 6 s within 0.06 s (1 %, about 5 se)."""
    rng = np.random.default_rng(11)
    h, f = mixed_headways(200_000, DEFAULT_FLOW_VPH, DEFAULT_FOLLOWING_SHARE, rng)
    assert not f[0]
    assert f.mean() == pytest.approx(DEFAULT_FOLLOWING_SHARE, abs=0.0045)
    hf, hfree = h[f], h[~f]
    assert hf.min() >= 0.5 and hf.max() <= 2.0 and hfree.min() >= FREE_HEADWAY_MIN_S
    m, sd = headway_moments(MIXED_HEADWAY)
    assert hf.mean() == pytest.approx(m, abs=0.01)
    assert hf.std() == pytest.approx(sd, rel=0.02)
    mean_free = free_headway_mean(DEFAULT_FLOW_VPH, DEFAULT_FOLLOWING_SHARE)
    assert mean_free == pytest.approx(5.236, abs=0.001)
    assert (hfree - FREE_HEADWAY_MIN_S).mean() == pytest.approx(mean_free, abs=0.07)
    assert h.mean() == pytest.approx(3600.0 / DEFAULT_FLOW_VPH, rel=0.01)


def test_a_follower_never_overlaps_its_leader():
    """Short headways behind long, slow vehicles: from each follower's run-up start until its
    leader's last axle leaves the span, the leader's last axle stays MIN_CLEAR_GAP ahead
    (1e-9 m: rounding); a follower drives at its leader's speed; run-ups start on the grid."""
    rng = np.random.default_rng(5)
    n, L, A = 400, 25.0, 100.0
    h = rng.uniform(0.1, 4.0, n)
    f = rng.random(n) < 0.5
    v = rng.uniform(8.0, 30.0, n)
    lengths = rng.choice([2.7, 5.0, 16.6], n)
    t, speed = lane_arrivals(h, f, v, lengths, L, A, dt=DT)
    assert np.all(np.diff(t) >= h[1:] - 1e-9)
    assert np.all(speed[1:][f[1:]] == speed[:-1][f[1:]])
    starts = (t - A / speed) / DT
    np.testing.assert_allclose(starts, np.round(starts), atol=1e-6)
    for k in range(1, n):
        for when in (t[k] - A / speed[k], t[k - 1] + (L + lengths[k - 1]) / speed[k - 1]):
            gap = speed[k - 1] * (when - t[k - 1]) - lengths[k - 1] - speed[k] * (when - t[k])
            assert gap >= MIN_CLEAR_GAP - 1e-9, k


def test_bad_flow_is_refused_with_the_most_allowed():
    with pytest.raises(Exception, match="at most 1988 vehicles/h"):
        TrafficSpec("mixed", 2, flow_vph=5000.0)
    with pytest.raises(Exception, match="following share"):
        TrafficSpec("mixed", 2, following_share=1.0)


# -- events and truth ------------------------------------------------------------------------
def test_events_hold_following_and_meeting_vehicles(default_run):
    _, sim, ev = default_run
    truths = [e for k, e in ev if k == "truth"]
    lanes = {}
    for tr in truths:
        lanes.setdefault(tr["event"], []).append(tr["lane"])
    following = [e for e, ls in lanes.items() if len(ls) - len(set(ls)) >= 1]
    meeting = [e for e, ls in lanes.items() if len(set(ls)) == 2]
    assert following and meeting, lanes
    assert len(lanes) < len(truths), "some events hold several vehicles"


def test_every_vehicle_has_one_truth_and_its_event_fields_agree(default_run):
    _, sim, ev = default_run
    truths = [e for k, e in ev if k == "truth"]
    assert sorted(tr["crossing"] for tr in truths) == list(range(40))
    events = {}
    for tr in truths:
        p = sim.plan[tr["crossing"]]
        assert tr["lane"] == p.lane and tr["speed_ms"] == p.speed
        assert tr["vehicle"] == p.vehicle.system().name
        assert tr["crossing"] in tr["event_crossings"]
        assert tr["event_vehicles"] == len(tr["event_crossings"])
        events.setdefault(tr["event"], []).append(tr)
    assert sorted(events) == list(range(len(events)))
    covered = []
    for e, trs in events.items():
        assert sorted(t["crossing"] for t in trs) == trs[0]["event_crossings"], e
        for key in ("uplift_steps", "event_vehicles", "event_fdaf", "event_daf",
                    "event_safety_coefficient"):
            assert len({t[key] for t in trs}) == 1, (e, key)
        # each vehicle's factors are its own passage's, the event's for a vehicle alone
        if len(trs) == 1:
            assert trs[0]["alone"] and trs[0]["event_fdaf"] == trs[0]["fdaf"]
        else:  # an event's maximum is at least each passage's (they are parts of its time)
            assert all(t["event_max_total_Nm"] >= t["max_total_Nm"] - 1e-6 for t in trs)
        covered += trs[0]["event_crossings"]
        # each vehicle of a load event enters while one before it is on the span or within
        # EVENT_GAP_S of its leaving (1 ns for rounding)
        on = sorted((t["t_enter_ns"], t["t_exit_ns"]) for t in trs)
        last_out = on[0][1]
        for t_in, t_out in on[1:]:
            assert t_in < last_out + EVENT_GAP_S * 1e9 + 1, e
            last_out = max(last_out, t_out)
    assert sorted(covered) == list(range(40))
    # distinct load events are at least EVENT_GAP_S apart
    bounds = sorted((min(t["t_enter_ns"] for t in trs), max(t["t_exit_ns"] for t in trs))
                    for trs in events.values())
    assert all(b[0] >= a[1] + EVENT_GAP_S * 1e9 - 1
               for a, b in zip(bounds, bounds[1:], strict=False))


def test_detectors_of_both_lanes_report_every_axle(default_run):
    """Each axle at its lane's entry and exit detector at the time its motion gives (arrival
    plus offset over speed; within one time step), and the meta lists the four detectors."""
    beam, sim, ev = default_run
    L = beam.span
    axles = [a for k, a in ev if k == "axle"]
    want = {"entry": [], "exit": [], "entry_backward": [], "exit_backward": []}
    for p in sim.plan:
        fw = p.lane == "forward"
        for d in p.vehicle.system().axle_offsets:
            want["entry" if fw else "entry_backward"].append(p.arrival + d / p.speed)
            want["exit" if fw else "exit_backward"].append(p.arrival + (L + d) / p.speed)
    x = {"entry": 0.0, "exit": L, "entry_backward": L, "exit_backward": 0.0}
    for name, times in want.items():
        got = sorted(a.t_ns * 1e-9 for a in axles if a.detector == name)
        assert len(got) == len(times), name
        np.testing.assert_allclose(got, sorted(times), atol=DT)
        assert {a.x_m for a in axles if a.detector == name} == {x[name]}
    assert [a.seq for a in axles] == list(range(1, len(axles) + 1))
    meta = decode("BridgeMeta", meta_message("m", beam, sim.gauges, "simulation",
                                             sim.detectors))
    assert list(meta.detector_names) == list(x)
    assert list(meta.detector_x_m) == list(x.values())


def test_record_is_continuous(default_run):
    _, _, ev = default_run
    frames = [e for k, e in ev if k == "strain"]
    t = np.concatenate([f.times_ns() for f in frames])
    assert np.all(np.diff(t) == 1_000_000), "one sample every ms from start to end"
    y = np.vstack([f.strain for f in frames]).astype(float)
    assert np.abs(np.diff(y, axis=0)).max() < 0.05 * np.abs(y).max(), "no step between events"


def test_a_vehicle_alone_is_its_crossing_from_the_same_beam_state():
    """At 40 vehicles an hour no two are on the span together: each event is one vehicle, and
    its truth is its crossing alone by ``simulate`` on its lane's road from the beam state the
    previous vehicles left (1e-9: the same integrator on the same motion, positions from a
    different sum). A backward vehicle is the mirror image of a forward one: the lane's
    profile in its own coordinate, the beam state mirrored (mode j times (-1)^(j+1)), and
    COP -> L - COP."""
    beam, sim, ev = _sim(6, 3, road="B", flow_vph=40.0, following_share=0.0)
    truths = [e for k, e in ev if k == "truth"]
    assert [t["event_vehicles"] for t in truths] == [1] * 6
    assert {t["lane"] for t in truths} == {"forward", "backward"}
    s = Settings()
    sign = (-1.0) ** np.arange(s.modes)
    for tr, state in zip(truths, sim.beam_states, strict=True):
        p = sim.plan[tr["crossing"]]
        fw = p.lane == "forward"
        if state is not None and not fw:
            state = (state[0] * sign, state[1] * sign)
        m = simulate(p.vehicle, beam, p.speed, sim.roads[p.lane], 100.0, s,
                     beam_state=state).metrics()
        for key, want in (("daf", m.daf), ("fdaf", m.fdaf), ("static_max_Nm", m.static_max),
                          ("max_total_Nm", m.max_total), ("max_total_mid_Nm", m.max_total_mid)):
            assert tr[key] == pytest.approx(want, rel=1e-9), (tr["crossing"], key)
        cop = m.cop if fw else beam.span - m.cop
        assert tr["cop_m"] == pytest.approx(cop, abs=1e-9)
        assert tr["uplift_steps"] == m.uplift_steps
    assert sim.beam_states[0] is None and sim.beam_states[1] is not None


def test_each_event_starts_from_the_free_vibration_the_previous_one_left():
    """The state an event starts from is the previous event's last state carried by the free
    vibration to the event's first step on the span (exact up to rounding: the same steps)."""
    beam, sim, _ = _sim(8, 4, road="A", flow_vph=300.0)
    s = Settings()
    free = coupled_system_for(sim.vehicles[0], beam, s.modes)
    for k in range(1, len(sim._groups)):
        g0p, evp = sim._event(sim._groups[k - 1])
        cp = simulate_event(evp, beam, sim.roads, 100.0, s, beam_state=sim.beam_states[k - 1])
        end = g0p + cp.time.size - 1
        g0, ev = sim._event(sim._groups[k])
        c = simulate_event(ev, beam, sim.roads, 100.0, s)
        entry = g0 + c.motion.first_live_step(beam.span, s.dt, s.theta)
        q, qd, _ = free_beam_rows(free, s.dt, s.theta, cp.modal_displacement[-1],
                                  cp.modal_velocity[-1], entry - end + 1,
                                  cp.modal_acceleration[-1])
        scale = np.abs(cp.modal_displacement).max()
        np.testing.assert_allclose(sim.beam_states[k][0], q[-1], rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(sim.beam_states[k][1], qd[-1], rtol=0,
                                   atol=1e-12 * np.abs(cp.modal_velocity).max())


# -- the old kinds are what they were --------------------------------------------------------
OLD_FIELDS = ["bridge", "crossing", "t_enter_ns", "t_exit_ns", "speed_ms", "axle_loads_N",
              "axle_offsets_m", "gvw_N", "daf", "fdaf", "cop_m", "static_cop_m",
              "static_max_mid_Nm", "static_max_Nm", "max_total_Nm", "max_total_mid_Nm",
              "safety_coefficient", "vehicle", "uplift_steps", "gauge_zero_ue", "gauge_faults"]
# sha256 (first 16 hex digits) of the strain, axles and truth (its fields before mixed
# traffic) of a fixed and a fleet run, computed before mixed traffic was added; re-recorded
# when the engine's approach recurrence and capacitance solve changed their rounding (the
# strain and axles bit for bit the same, the truth's factors within 3e-15 relative)
BEFORE_MIXED = {("fixed", 2, "A", 3): "a9d17a370702a505", ("fleet", 3, "B", 4): "771cb4efda45435b"}


@pytest.mark.parametrize("kind, n, road, seed", list(BEFORE_MIXED))
def test_single_lane_kinds_give_the_records_they_gave_before(kind, n, road, seed):
    beam = beam_preset(25)
    sim = BridgeSimulation("b", beam, default_layout(beam, 3), TrafficSpec(kind, n, road=road),
                           MeasurementModel(noise_ue=1.0), seed=seed)
    h = hashlib.sha256()
    truths = []
    for k, e in sim.events():
        if k == "strain":
            h.update(np.ascontiguousarray(e.strain).tobytes())
            h.update(str(e.t0_ns).encode())
        elif k == "axle":
            h.update(repr((e.seq, e.t_ns, e.detector, e.x_m)).encode())
        elif k == "truth":
            h.update(json.dumps({f: e[f] for f in OLD_FIELDS}).encode())
            truths.append(e)
    assert h.hexdigest()[:16] == BEFORE_MIXED[(kind, n, road, seed)]
    for tr in truths:
        assert (tr["event"], tr["lane"], tr["event_vehicles"], tr["event_crossings"]) == (
            tr["crossing"], "forward", 1, [tr["crossing"]])
    assert sim.detectors == [("entry", 0.0), ("exit", 25.0)]


# -- the command line ------------------------------------------------------------------------
def test_cli_simulates_mixed_traffic_into_a_recording(tmp_path, capsys):
    out = tmp_path / "run.mcap"
    rc = main(["sensors", "simulate", "--traffic", "mixed", "--crossings", "6", "--gauges", "3",
               "--flow", "900", "--following-share", "0.3", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0 and "6 crossings" in text, text
    msgs = list(read_messages(out))
    truths = [decode("Truth", d) for t, _, _, d in msgs if t.endswith("/truth")]
    assert sorted(tr.crossing for tr in truths) == list(range(6))
    assert {tr.lane for tr in truths} <= {"forward", "backward"}
    meta = next(decode("BridgeMeta", d) for t, _, _, d in msgs if t.endswith("/meta"))
    assert list(meta.detector_names) == ["entry", "exit", "entry_backward", "exit_backward"]
    assert main(["replay", "info", str(out)]) == 0
    assert "truth 6" in capsys.readouterr().out


@pytest.mark.parametrize("args, words", [
    (["--flow", "0"], ["--flow", "> 0"]),
    (["--flow", "5000"], ["flow = 5000", "at most 1988"]),
    (["--following-share", "1"], ["--following-share", "< 1"]),
    (["--following-share", "-0.1"], ["--following-share"]),
])
def test_bad_mixed_options_end_in_one_line_and_exit_2(args, words, tmp_path, capsys):
    out = tmp_path / "x.mcap"
    rc = main(["sensors", "simulate", "--traffic", "mixed", "--crossings", "2", *args,
               "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    for w in words:
        assert w in err[0], err[0]
    assert not out.exists()
