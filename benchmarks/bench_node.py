"""The assessment node's speed: throughput against real time, and report latency (not a test).

    python benchmarks/bench_node.py [--gauges 16] [--crossings 20] [--latency-crossings 4]
                                    [--traffic fleet|mixed] [--flow 1250] [--json]

A simulated bridge (25 m, ``--gauges`` gauges over the second third, 1 kHz, fleet traffic on
a class A road, or ``--traffic mixed``: both lanes at ``--flow`` vehicles an hour each, 80 %
of them trucks, following and meeting; 1 microstrain) is first recorded to MCAP, so that the
simulation does not compete with what is measured. Then:

- core: the node's per-message logic alone (:func:`assess.estimation.ingest.handle`: decode, buffer,
  estimate), no network or files, on one core: data seconds per wall second;
- node: the recording published as fast as possible from another process over Zenoh on
  loopback, the full node (Zenoh, MCAP, Rerun, estimation) on its one worker thread; data
  seconds per second of the node's wall time from the first frame to the last assessment, and
  the worker's busy time;
- latency: the recording published at real time; the time from the node receiving an
  event's last exit (its last vehicle's last axle leaving) to publishing its assessments
  (the assessment needs ``post_s`` = 0.02 s of strain after the exit, for an event the
  0.1 s in which no other vehicle joined it, then the frame holding it (50 ms) to arrive,
  then the estimate).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import tempfile
import time
from pathlib import Path

from assess.estimation.ingest import NodeCounters, assessor_for, handle
from assess.io.recording import read_messages
from assess.io.zenoh_session import free_port, make_config, open_session
from assess.model import beam_preset
from assess.node import AssessmentNode
from assess.wire import decode, encode
from assess.wire.streams import DATA_STREAMS, META, key, parse_key
from sensors.daq import MeasurementModel
from sensors.gauges import default_layout
from sensors.service import meta_message, record, stream_items
from sensors.simulator import BridgeSimulation, TrafficSpec

MP = mp.get_context("spawn")


def _record(path, gauges, crossings, seed=3, traffic="fleet", flow=1250.0):
    b = beam_preset(25)
    g = default_layout(b, gauges)
    sim = BridgeSimulation("bn", b, g, TrafficSpec(traffic, crossings, road="A",
                                                   flow_vph=flow),
                           MeasurementModel(noise_ue=1.0), seed=seed)
    record(stream_items(sim), "bn", meta_message("bn", b, g, "simulation"), path)
    return b, g


def _publisher(path, port, speedup):
    import zenoh

    msgs = [(t, lt, d) for t, _, lt, d in read_messages(path)
            if parse_key(t).stream in DATA_STREAMS]
    meta = next(d for t, _, _, d in read_messages(path) if parse_key(t).stream == META)
    with open_session(make_config(listen=[f"tcp/127.0.0.1:{port}"])) as s:
        qbl = s.declare_queryable(key("bn", "meta"), lambda q: q.reply(key("bn", "meta"), meta))
        pubs = {st: s.declare_publisher(key("bn", st),
                                        congestion_control=zenoh.CongestionControl.BLOCK)
                for st in ("strain", "axles", "truth", "status")}
        t_end = time.monotonic() + 60
        while not pubs["strain"].matching_status.matching and time.monotonic() < t_end:
            time.sleep(0.01)
        time.sleep(0.3)
        start = time.monotonic()
        for topic, lt, data in msgs:
            if speedup:
                delay = start + lt / 1e9 / speedup - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            pubs[parse_key(topic).stream].put(data)
        pubs["status"].put(encode("Status", bridge="bn", process="sensors", state="finished"))
        time.sleep(1.0)
        for p in pubs.values():
            p.undeclare()
        qbl.undeclare()


def core(path, b, g):
    msgs = [(parse_key(t).stream, d) for t, _, _, d in read_messages(path)]
    a = assessor_for(b, g.positions, g.depth, g.sample_rate, 1.0)
    c = NodeCounters()
    t0 = time.perf_counter()
    n = 0
    for st, d in msgs:
        n += len(handle(a, c, st, d))
    return time.perf_counter() - t0, n


def live(path, b, g, speedup, out_dir):
    port = free_port()
    p = MP.Process(target=_publisher, args=(str(path), port, speedup))
    p.start()
    a = assessor_for(b, g.positions, g.depth, g.sample_rate, 1.0)
    first = []

    class N(AssessmentNode):
        def _process(self, item, rec, pub_a):
            if not first and item[0] == "strain":
                first.append(time.monotonic())
            super()._process(item, rec, pub_a)

    node = N(make_config(connect=[f"tcp/127.0.0.1:{port}"]), "bn", a, list(g.names), out_dir)
    s = node.run(seconds=900)
    last = time.monotonic()
    p.join(timeout=60)
    return s, last - first[0] if first else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gauges", type=int, default=16)
    ap.add_argument("--crossings", type=int, default=20)
    ap.add_argument("--latency-crossings", type=int, default=4)
    ap.add_argument("--traffic", choices=("fleet", "mixed"), default="fleet")
    ap.add_argument("--flow", type=float, default=1250.0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mcap"
        b, g = _record(path, a.gauges, a.crossings, traffic=a.traffic, flow=a.flow)
        frames = [decode("StrainFrame", d) for t, _, _, d in read_messages(path)
                  if t.endswith("/strain")]
        data_s = sum(f.n_samples for f in frames) / g.sample_rate
        wall, n = core(path, b, g)
        out["core"] = {"data_s": data_s, "wall_s": wall, "x_real_time": data_s / wall,
                       "crossings": n, "ms_per_crossing": 1e3 * wall / max(n, 1)}
        s, wall = live(path, b, g, None, Path(tmp) / "afap")
        out["node"] = {"data_s": data_s, "wall_s": wall, "x_real_time": data_s / wall,
                       "busy_s": s["busy_s"], "x_real_time_busy": data_s / s["busy_s"],
                       "crossings": s["crossings"], "frames_ok": s["frames_ok"],
                       "compute_median_ms": 1e3 * s["compute_median_s"]}
        lpath = Path(tmp) / "lat.mcap"
        _record(lpath, a.gauges, a.latency_crossings, seed=4, traffic=a.traffic, flow=a.flow)
        s, _ = live(lpath, b, g, 1.0, Path(tmp) / "rt")
        out["latency"] = {"crossings": s["crossings"],
                          "median_ms": 1e3 * s["latency_median_s"],
                          "p95_ms": 1e3 * s["latency_p95_s"],
                          "max_ms": 1e3 * s["latency_max_s"]}
    if a.json:
        print(json.dumps(out))
        return
    c, n, lt = out["core"], out["node"], out["latency"]
    print(f"{a.gauges} gauges at 1 kHz, {c['data_s']:.0f} s of data, {c['crossings']} crossings")
    print(f"core (handle only, 1 core): {c['x_real_time']:.1f}x real time, "
          f"{c['ms_per_crossing']:.0f} ms per crossing")
    print(f"node over Zenoh (MCAP + Rerun): {n['x_real_time']:.1f}x real time "
          f"(busy {n['busy_s']:.1f} s: {n['x_real_time_busy']:.1f}x), {n['crossings']} "
          f"crossings, estimate {n['compute_median_ms']:.0f} ms median")
    print(f"latency at real time ({lt['crossings']} crossings): median {lt['median_ms']:.0f} ms,"
          f" p95 {lt['p95_ms']:.0f} ms, max {lt['max_ms']:.0f} ms after an event's last exit")


if __name__ == "__main__":
    main()
