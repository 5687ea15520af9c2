"""The assessment node over a real Zenoh session on loopback, with real MCAP and .rrd files:
the same assessments as the offline run on the same frames, the view read back, and faults
survived and reported."""

import queue
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from assess.estimation.ingest import NodeCounters, assessor_for, handle
from assess.io.meta import query_meta
from assess.io.recording import read_messages
from assess.io.zenoh_session import (
    declare_reliable_subscriber,
    free_port,
    make_config,
    open_session,
)
from assess.model import beam_preset
from assess.node import AssessmentNode
from assess.wire import decode, encode, encode_strain
from assess.wire.streams import key
from sensors.daq import MeasurementModel
from sensors.gauges import default_layout
from sensors.service import meta_message, stream_items
from sensors.simulator import BridgeSimulation, TrafficSpec

EXE = str(Path(sys.executable).parent / "spanwise")


def rrd_column(path, entity, component, timeline=None):
    """Every value (and time) of one component of one entity in an .rrd file."""
    times, vals = [], []
    for c in RrdReader(str(path)).stream():
        if c.entity_path != entity:
            continue
        rb = c.to_record_batch()
        if component not in rb.schema.names:
            continue
        vals += rb.column(component).to_pylist()
        if timeline and timeline in rb.schema.names:
            col = rb.column(timeline)
            times += (col.cast(pa.int64()) if pa.types.is_duration(col.type) else col).to_pylist()
    return times, vals


def _offline(mcap, n_gauges_meta=None):
    """The node's per-message logic over the inputs a node recorded."""
    msgs = list(read_messages(mcap))
    meta = next(decode("BridgeMeta", d) for t, _, _, d in msgs if t.endswith("/meta"))
    a = assessor_for(beam_preset(25), meta.gauge_x_m, meta.gauge_z_m[0], meta.sample_rate_hz,
                     1.0)
    c = NodeCounters()
    out = []
    for topic, _, _, data in msgs:
        stream = topic.rsplit("/", 1)[-1]
        if stream in ("strain", "axles"):
            out += handle(a, c, stream, data)
    live = [decode("Assessment", d) for t, _, _, d in msgs if t.endswith("/assessment")]
    return out, live, msgs


def test_node_live_equals_offline_and_the_view_reads_back(tmp_path, wait_until):
    port = free_port()
    sensor = subprocess.Popen([EXE, "sensors", "run", "--name", "n1", "--listen",
                               f"tcp/127.0.0.1:{port}", "--gauges", "5", "--crossings", "3",
                               "--road", "A", "--seed", "4", "--as-fast-as-possible",
                               "--wait-subscriber", "60"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        cfg = make_config(connect=[f"tcp/127.0.0.1:{port}"])
        meta = query_meta(cfg, "n1", timeout_s=30)
        assert meta is not None and len(meta.gauge_x_m) == 5
        a = assessor_for(beam_preset(25), meta.gauge_x_m, meta.gauge_z_m[0],
                         meta.sample_rate_hz, 1.0)
        got = queue.Queue()
        # peers do not route for each other: the node connects to the sensor and to us
        mine = free_port()
        with open_session(make_config(listen=[f"tcp/127.0.0.1:{mine}"])) as s:
            sub = declare_reliable_subscriber(s, key("n1", "assessment"),
                                              lambda smp: got.put(smp.payload.to_bytes()))
            node = AssessmentNode(make_config(connect=[f"tcp/127.0.0.1:{port}",
                                                       f"tcp/127.0.0.1:{mine}"]), "n1", a,
                                  list(meta.gauge_names), tmp_path)
            summary = node.run(seconds=120)
            assert wait_until(lambda: got.qsize() >= 3, 10)
            sub.undeclare()
        assert sensor.wait(timeout=60) == 0
    finally:
        if sensor.poll() is None:
            sensor.kill()
            sensor.wait()
    assert summary["crossings"] == 3 and summary["frames_rejected"] == 0
    assert summary["frames_lost"] == 0 and summary["restarts"] == 0
    offline, recorded, msgs = _offline(node.mcap_path)
    published = [decode("Assessment", got.get()) for _ in range(3)]
    assert len(offline) == len(recorded) == 3
    for r, m, p in zip(offline, recorded, published, strict=True):
        # bit for bit: the same frames through the same logic
        assert (m.fdaf, m.daf, m.cop_m, m.gvw_N) == (r.estimate.fdaf, r.estimate.daf,
                                                      r.estimate.cop, r.estimate.gross_weight)
        assert p.SerializeToString() == m.SerializeToString()
    truths = [decode("Truth", d) for t, _, _, d in msgs if t.endswith("/truth")]
    assert len(truths) == 3, "the truth is recorded (for scoring) though never used"
    topics = {t for t, _, _, _ in msgs}
    assert {"spanwise/n1/strain", "spanwise/n1/axles", "spanwise/n1/assessment",
            "spanwise/n1/status", "spanwise/n1/status/node", "spanwise/n1/meta"} <= topics
    # the view
    rrd = tmp_path / "node.rrd"
    _, fdaf = rrd_column(rrd, "/crossing/fdaf", "Scalars:scalars")
    assert [v[0] for v in fdaf] == [m.fdaf for m in recorded]
    t_raw, raw = rrd_column(rrd, "/gauges/raw", "Scalars:scalars", "time")
    n_samples = sum(decode("StrainFrame", d).n_samples for t, _, _, d in msgs
                    if t == "spanwise/n1/strain")
    assert len(raw) == n_samples and len(raw[0]) == 5
    first = decode("StrainFrame", next(d for t, _, _, d in msgs if t == "spanwise/n1/strain"))
    assert abs(t_raw[0] - first.t0_ns) <= 1
    assert raw[0] == pytest.approx(np.asarray(first.strain[:5]) * 1e6, rel=1e-6)
    _, lines = rrd_column(rrd, "/span/moment", "LineStrips2D:strips")
    assert len(lines) == 3
    _, cop = rrd_column(rrd, "/span/cop", "Points2D:positions")
    # Points2D stores float32
    assert [p[0][0] for p in cop] == pytest.approx([m.cop_m for m in recorded], abs=1e-5)
    _, filt = rrd_column(rrd, "/gauges/filtered", "Scalars:scalars")
    assert len(filt) > 100


def test_bad_frames_a_silent_gauge_and_a_restart_are_survived(tmp_path, wait_until,
                                                              as_sensors):
    """The test is the sensor: garbage and wrong-shape frames, one gauge silent for the
    whole run, then the sensor restarting (sequence and clock from the start). The node
    keeps assessing, counts each fault and logs them to the view."""
    b = beam_preset(25)
    g = default_layout(b, 5)
    sim = BridgeSimulation("f1", b, g, TrafficSpec("fleet", 2, road="A"),
                           MeasurementModel(noise_ue=1.0), seed=8)
    items = list(stream_items(sim))
    port = free_port()
    cfg_pub = make_config(listen=[f"tcp/127.0.0.1:{port}"])
    meta = meta_message("f1", b, g, "test")
    a = assessor_for(b, g.positions, g.depth, g.sample_rate, 1.0)
    node = AssessmentNode(make_config(connect=[f"tcp/127.0.0.1:{port}"]), "f1", a,
                          list(g.names), tmp_path)
    with open_session(cfg_pub) as s:
        qbl, pubs = as_sensors(s, "f1", meta)
        ready = threading.Event()
        th = threading.Thread(target=lambda: node.run(seconds=120, ready=ready))
        th.start()
        assert ready.wait(30)
        assert wait_until(lambda: pubs["strain"].matching_status.matching, 10)
        from assess.wire import decode_strain

        for run in range(2):
            for i, it in enumerate(items):
                data = it.data
                if it.stream == "strain":
                    blk = decode_strain(data)
                    y = blk.strain.copy()
                    y[:, 1] = np.nan  # gauge 2 silent
                    data = encode_strain(type(blk)(blk.bridge, blk.seq, blk.t0_ns,
                                                   blk.sample_rate_hz, y))
                    if run == 0 and i == 40:
                        pubs["strain"].put(b"\x08\x01garbage")
                    if run == 0 and i == 80:
                        pubs["strain"].put(encode_strain(type(blk)(
                            "f1", blk.seq, blk.t0_ns, 1000.0, np.zeros((50, 3), np.float32))))
                pubs[it.stream].put(data)
        pubs["status"].put(encode("Status", bridge="f1", process="sensors", state="finished"))
        th.join(timeout=120)
        assert not th.is_alive()
        for p in pubs.values():
            p.undeclare()
        qbl.undeclare()
    c = node.counters
    assert c.frames.rejected == 2 and c.frames["decode"] + c.frames["shape"] == 2
    assert c.restarts == 1
    assert c.silent_gauges == 1
    assert len(node.results) == 4, ("two crossings before the restart, two after",
                                    a.counters, [r.entry_s[0] for r in node.results])
    truths = [decode("Truth", it.data) for it in items if it.stream == "truth"]
    for r, tr in zip(node.results, truths * 2, strict=True):
        assert r.estimate.fdaf == pytest.approx(tr.fdaf, abs=0.03)
    msgs = list(read_messages(node.mcap_path))
    assert sum(t == "spanwise/f1/strain/rejected" for t, _, _, _ in msgs) == 2, \
        "rejected frames are recorded too"
    _, text = rrd_column(tmp_path / "node.rrd", "/events", "TextLog:text")
    joined = " ".join(v[0] for v in text)
    assert "rejected" in joined and "restarted" in joined and "silent" in joined
    status = [decode("Status", d) for t, _, _, d in msgs if t == "spanwise/f1/status/node"]
    last = dict(zip(status[-1].counter_names, status[-1].counter_values, strict=True))
    assert last["frames_rejected"] == 2 and last["restarts"] == 1 and last["crossings"] == 4


def test_the_node_status_carries_every_counter_the_assessor_reports(tmp_path, monkeypatch):
    """The node's Status takes the assessor's status() as it is: a counter the assessor
    adds (gauges set aside, by gauge) is in the message without a change to the node."""
    from types import SimpleNamespace

    a = assessor_for(beam_preset(25), [10.0, 12.5, 15.0], 0.5, 1000.0, 1.0)
    reported = a.status() | {"gauges_excluded": 3, "excluded.g2": 2, "excluded.g3": 1}
    monkeypatch.setattr(a, "status", lambda: reported)
    node = AssessmentNode(None, "st", a, ["g1", "g2", "g3"], tmp_path, rerun=False)
    sent, written = [], []
    node._status(SimpleNamespace(put=sent.append), SimpleNamespace(
        write=lambda *w: written.append(w)), "running")
    m = decode("Status", sent[0])
    got = dict(zip(m.counter_names, m.counter_values, strict=True))
    assert {k: got[k] for k in reported} == reported
    assert m.process == "node" and m.state == "running"
    assert written[0][0] == "spanwise/st/status/node" and written[0][2] == sent[0]


def test_mixed_traffic_live_equals_offline_every_vehicle_reported(tmp_path):
    """Mixed traffic in both lanes, dense enough that vehicles follow and meet: the node's
    live assessments are those of the offline run on its recording bit for bit, an event of
    several vehicles is among them (each vehicle a message with the event's factors), and
    every vehicle of the truth is assessed or told not assessed."""
    port = free_port()
    sensor = subprocess.Popen([EXE, "sensors", "run", "--name", "mx", "--listen",
                               f"tcp/127.0.0.1:{port}", "--gauges", "5", "--crossings", "14",
                               "--traffic", "mixed", "--flow", "1500", "--following-share",
                               "0.5", "--seed", "3", "--as-fast-as-possible",
                               "--wait-subscriber", "60"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        cfg = make_config(connect=[f"tcp/127.0.0.1:{port}"])
        meta = query_meta(cfg, "mx", timeout_s=30)
        assert meta is not None
        a = assessor_for(beam_preset(25), meta.gauge_x_m, meta.gauge_z_m[0],
                         meta.sample_rate_hz, 1.0)
        node = AssessmentNode(cfg, "mx", a, list(meta.gauge_names), tmp_path)
        summary = node.run(seconds=120)
        assert sensor.wait(timeout=60) == 0
    finally:
        if sensor.poll() is None:
            sensor.kill()
            sensor.wait()
    offline, recorded, msgs = _offline(node.mcap_path)
    assert len(offline) == len(recorded) == summary["crossings"] > 0
    for r, m in zip(offline, recorded, strict=True):
        assert (m.crossing, m.event, m.event_vehicles, m.fdaf, m.gvw_N, m.lane) == (
            r.crossing, r.event, r.estimate.event_vehicles, r.estimate.fdaf,
            r.estimate.gross_weight, r.estimate.lane)
    assert max(m.event_vehicles for m in recorded) > 1
    assert {m.lane for m in recorded} == {"forward", "backward"}
    truths = [decode("Truth", d) for t, _, _, d in msgs if t.endswith("/truth")]
    assert len(truths) == 14
    assert len(recorded) + a.counters["failed_crossings"] >= len(truths)
    assert len(node.not_assessed) == a.counters["failed_crossings"]


def test_the_view_rotates_with_the_recording_every_crossing_in_one_rrd(tmp_path, live_node,
                                                                        make_bridge,
                                                                        wait_until):
    """With rotate_s the node's .rrd rotates with its MCAP file: node.rrd, node.1.rrd, ...
    beside node.mcap, node.1.mcap, ...; read back with the Rerun SDK, every crossing is in
    exactly one .rrd file (and its assessment in exactly one MCAP file), and every .rrd
    starts with the static view (the gauges)."""
    b, g, sim = make_bridge("rv", 5, seed=4, min_gap_s=3.0)
    items = list(stream_items(sim))
    ends = [it.t_ns for it in items if it.stream == "truth"]
    with live_node(tmp_path, "rv", b, g, rerun=True, rotate_s=1.0) as (node, pubs):
        done = 0
        for k, t_end in enumerate(ends):  # a crossing at a time, > 1 s apart: files rotate
            for it in items:
                if done <= it.t_ns <= t_end + 500_000_000 or (
                        k == len(ends) - 1 and it.t_ns >= done):
                    pubs[it.stream].put(it.data)
            done = t_end + 500_000_001
            assert wait_until(lambda k=k: node.crossings > k, 60)
            time.sleep(1.2)
    n = len(ends)
    assert node.crossings == n
    rrds, mcaps = node.rrd_paths, node.mcap_paths
    assert len(rrds) >= 3, rrds
    assert rrds[:2] == [tmp_path / "node.rrd", tmp_path / "node.1.rrd"]
    assert [p.with_suffix(".mcap") for p in rrds] == mcaps, "matching names"
    assert sorted(tmp_path.glob("node*.rrd")) == sorted(rrds)
    in_rrd, in_mcap = [], []
    for rrd, mcap in zip(rrds, mcaps, strict=True):
        seqs, fdaf = rrd_column(rrd, "/crossing/fdaf", "Scalars:scalars", "crossing")
        assert len(seqs) == len(fdaf)
        in_rrd += seqs
        assert rrd_column(rrd, "/span/gauges", "Points2D:positions")[1], \
            f"{rrd.name} starts without the static view"
        in_mcap += [decode("Assessment", d).crossing for t, _, _, d in read_messages(mcap)
                    if t == key("rv", "assessment")]
    assert sorted(in_rrd) == list(range(n)), f"{in_rrd} over {[p.name for p in rrds]}"
    assert sorted(in_mcap) == list(range(n))
