"""Replay speed: offline assessment, playback, and the recorder under many bridges (not a test).

    python benchmarks/bench_replay.py [--gauges 16] [--crossings 20] [--bridges 10] [--json]

- assess: `spanwise assess`'s work (assess_recording: decode, estimate, MCAP, .rrd) on a
  recording of ``--gauges`` gauges at 1 kHz, fleet traffic on a class A road; data seconds per
  wall second with the estimates on every core (its default) and on one, with and without
  the .rrd view (the pool's start-up included);
- play: the recording published as fast as possible (replay.player.play) to a subscriber in
  another process that counts every frame;
- recorder: ``--bridges`` bridges' frames (16 gauges, 50-sample frames) published as fast as
  possible from another process, one recorder (one process, one writer thread) recording
  spanwise/**; frames per second it writes, against the 20 frames/s per bridge of real time.
"""

from __future__ import annotations

import argparse
import inspect
import json
import multiprocessing as mp
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from assess.io.recorder import record_bridge
from assess.io.zenoh_session import free_port, make_config, open_session
from assess.model import beam_preset
from assess.wire import StrainBlock, decode, encode_strain
from assess.wire.streams import key
from replay.offline import assess_recording
from replay.player import play
from replay.readers import read_mcap
from sensors.daq import MeasurementModel
from sensors.gauges import default_layout
from sensors.service import meta_message, record, stream_items
from sensors.simulator import BridgeSimulation, TrafficSpec

MP = mp.get_context("spawn")


def _counter(port, bridge, n, out):
    import queue

    q = queue.SimpleQueue()
    with open_session(make_config(connect=[f"tcp/127.0.0.1:{port}"])) as s:
        sub = s.declare_subscriber(key(bridge, "strain"), lambda smp: q.put(time.monotonic()))
        got, t0, t1 = 0, None, None
        t_end = time.monotonic() + 300
        while got < n and time.monotonic() < t_end:
            try:
                t = q.get(timeout=1.0)
            except Exception:
                continue
            got += 1
            t0 = t0 or t
            t1 = t
        sub.undeclare()
    out.put((got, (t1 or 0) - (t0 or 0)))


def _bridges_publisher(port, bridges, frames, gauges):
    import zenoh

    y = np.random.default_rng(0).normal(0, 1e-6, (50, gauges)).astype(np.float32)
    with open_session(make_config(listen=[f"tcp/127.0.0.1:{port}"])) as s:
        pubs = [s.declare_publisher(key(f"b{i:02d}", "strain"),
                                    congestion_control=zenoh.CongestionControl.BLOCK)
                for i in range(bridges)]
        t_end = time.monotonic() + 60
        while not all(p.matching_status.matching for p in pubs) and time.monotonic() < t_end:
            time.sleep(0.01)
        time.sleep(0.3)
        for k in range(frames):
            for i, p in enumerate(pubs):
                p.put(encode_strain(StrainBlock(f"b{i:02d}", k + 1, k * 50_000_000, 1000.0, y)))
        time.sleep(1.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gauges", type=int, default=16)
    ap.add_argument("--crossings", type=int, default=20)
    ap.add_argument("--bridges", type=int, default=10)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "run.mcap"
        b = beam_preset(25)
        g = default_layout(b, a.gauges)
        sim = BridgeSimulation("rb", b, g, TrafficSpec("fleet", a.crossings, road="A"),
                               MeasurementModel(noise_ue=1.0), seed=3)
        record(stream_items(sim), "rb", meta_message("rb", b, g, "simulation"), p)
        rec = read_mcap(p)
        frames = [decode("StrainFrame", d) for st, d, _ in rec.items if st == "strain"]
        data_s = sum(f.n_samples for f in frames) / g.sample_rate
        # spanwise assess's default is every core; one worker where the version has none
        pooled = "workers" in inspect.signature(assess_recording).parameters
        for view, workers in ((True, None), (False, None), (True, 1), (False, 1)):
            if workers == 1 and not pooled:
                continue
            kw = {"workers": workers} if pooled else {}
            t0 = time.perf_counter()
            s, res = assess_recording(rec, Path(tmp) / f"a{view}{workers}", rerun=view, **kw)
            w = time.perf_counter() - t0
            name = f"assess{'_rrd' if view else ''}{'_1core' if workers == 1 else ''}"
            out[name] = {"data_s": data_s, "wall_s": w, "x_real_time": data_s / w,
                         "crossings": len(res)}
        port = free_port()
        q = MP.Queue()
        c = MP.Process(target=_counter, args=(port, "rb", len(frames), q))
        c.start()
        t0 = time.perf_counter()
        play(rec, make_config(listen=[f"tcp/127.0.0.1:{port}"]), None, wait_subscriber_s=60)
        got, span = q.get(timeout=300)
        c.join()
        out["play"] = {"data_s": data_s, "frames": len(frames), "received": got,
                       "wall_s": span, "x_real_time": data_s / span if span else float("nan"),
                       "wall_with_setup_s": time.perf_counter() - t0}
        port = free_port()
        n_frames = 600  # 30 s of data per bridge
        pub = MP.Process(target=_bridges_publisher, args=(port, a.bridges, n_frames, 16))
        pub.start()
        stop = threading.Event()
        res: dict = {}
        rp = Path(tmp) / "rec.mcap"
        th = threading.Thread(target=lambda: res.update(record_bridge(
            make_config(connect=[f"tcp/127.0.0.1:{port}"]), "*", rp, stop=stop)))
        t0 = time.perf_counter()
        th.start()
        pub.join(timeout=300)
        stop.set()
        th.join()
        wall = time.perf_counter() - t0
        kept = sum(1 for st, _, _ in read_mcap(rp).items if st == "strain")
        out["recorder"] = {"bridges": a.bridges, "frames_sent": n_frames * a.bridges,
                           "frames_kept": kept, "wall_s": wall,
                           "frames_per_s": kept / wall,
                           "bridges_real_time": kept / wall / 20.0}
    if a.json:
        print(json.dumps(out))
        return
    for k in ("assess_rrd", "assess", "assess_rrd_1core", "assess_1core"):
        if k not in out:
            continue
        r = out[k]
        print(f"{k:10s}: {r['data_s']:.0f} s of data in {r['wall_s']:.2f} s = "
              f"{r['x_real_time']:.0f}x real time ({r['crossings']} crossings)")
    r = out["play"]
    print(f"play      : {r['received']}/{r['frames']} frames, {r['x_real_time']:.0f}x real time "
          f"(first to last frame at the subscriber)")
    r = out["recorder"]
    print(f"recorder  : {r['frames_kept']}/{r['frames_sent']} frames of {r['bridges']} bridges "
          f"in {r['wall_s']:.1f} s (publisher included) = {r['frames_per_s']:.0f} frames/s, "
          f"the real-time load of {r['bridges_real_time']:.0f} bridges")


if __name__ == "__main__":
    main()
