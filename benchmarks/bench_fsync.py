"""What each fsync policy of the recordings costs (not a test).

    python benchmarks/bench_fsync.py [--frames 40000] [--seconds 60] [--gauges 16]
                                     [--repeats 5] [--dir DIR] [--json]

One :class:`~assess.io.recording.Recorder` (the node's and ``spanwise record``'s writer) writes
strain frames (``--gauges`` gauges x 50 samples of float32, noisy as the sensors send them: 16
gauges at 1 kHz is 20 frames a second) under each fsync policy: ``never``, ``chunk`` (the
default: a sync at every flush, each second) and ``always`` (every message its own chunk,
synced). (A policy of N seconds syncs at one flush in N: between ``never`` and ``chunk``.)

- live: ``--seconds`` seconds of data, each second's 20 frames written and then flushed as
  the recorder does once a second (its own flush, called at once: no waiting); the writer's
  time per second of data, and the median time of one sync;
- throughput: ``--frames`` frames as fast as the writer can (``always``: a tenth of them,
  at least 500); frames per second.

Each figure is the median of ``--repeats`` runs, each into a fresh file under ``--dir``, on
the disk the recordings go to (a tmpfs makes every fsync free). Run it on an idle machine: a
disk shared with other writers stretches every sync.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from assess.io.recording import Recorder
from assess.wire import StrainBlock, encode_strain

POLICIES = ("never", "chunk", "always")
PER_SECOND = 20  # frames of 50 samples in one second at 1 kHz


def _frames(n: int, gauges: int, seed: int = 0) -> list[bytes]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        strain = (rng.normal(0.0, 1e-6, (50, gauges))).astype(np.float32)
        out.append(encode_strain(StrainBlock(bridge="bf", seq=i + 1, t0_ns=i * 50_000_000,
                                             sample_rate_hz=1000.0, strain=strain)))
    return out


def run_once(folder: Path, frames: list[bytes], policy, live: bool = False) -> dict:
    """One file written under ``policy``: frames/s, syncs, s per message (live: each
    second's frames then a flush, and the writer's time per second of data)."""
    path = folder / f"fsync-{policy}.mcap"
    t0 = time.perf_counter()
    sync_s: list[float] = []
    with Recorder(path, fsync=policy, metadata={"bench": "fsync"},
                  flush_s=3600.0 if live else 1.0) as rec:
        sync = rec._fh.sync

        def timed():  # each sync's own time (the file object is replaced on rotation only)
            s0 = time.perf_counter()
            sync()
            sync_s.append(time.perf_counter() - s0)

        rec._fh.sync = timed
        for i, f in enumerate(frames):
            rec.write("spanwise/bf/strain", "StrainFrame", f, i * 50_000_000)
            if live and (i + 1) % PER_SECOND == 0:
                rec.flush()  # what the recorder's clock does once a second
    wall = time.perf_counter() - t0
    size = path.stat().st_size
    path.unlink()
    return {"frames_per_s": len(frames) / wall, "syncs": rec.syncs, "wall_s": wall,
            "ms_per_frame": 1e3 * wall / len(frames), "bytes": size,
            "ms_per_data_s": 1e3 * wall * PER_SECOND / len(frames),
            "ms_per_sync": 1e3 * statistics.median(sync_s) if sync_s else 0.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=40000)
    ap.add_argument("--seconds", type=int, default=60)
    ap.add_argument("--gauges", type=int, default=16)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--dir", default=None,
                    help="Folder to write in (default: a temporary folder under runs/, on "
                         "the disk recordings usually go to).")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    if a.dir:
        folder = Path(a.dir)
        folder.mkdir(parents=True, exist_ok=True)
        owned = None
    else:
        Path("runs").mkdir(exist_ok=True)
        folder = owned = Path(tempfile.mkdtemp(prefix="bench-fsync-", dir="runs"))
    frames = _frames(max(a.frames, a.seconds * PER_SECOND), a.gauges)
    out = {"frames": a.frames, "seconds": a.seconds, "gauges": a.gauges,
           "repeats": a.repeats, "frame_bytes": len(frames[0]), "dir": str(folder),
           "live": {}, "throughput": {}}
    med = statistics.median
    try:
        for policy in POLICIES:
            runs = [run_once(folder, frames[: a.seconds * PER_SECOND], policy, live=True)
                    for _ in range(a.repeats)]
            out["live"][policy] = {
                "ms_per_data_s": med(r["ms_per_data_s"] for r in runs),
                "syncs": med(r["syncs"] for r in runs),
                "ms_per_sync": med(r["ms_per_sync"] for r in runs)}
            # "always" syncs every frame: a tenth of the frames keeps its run as short
            fs = frames[: a.frames] if policy != "always" else frames[: max(a.frames // 10, 500)]
            runs = [run_once(folder, fs, policy) for _ in range(a.repeats)]
            out["throughput"][policy] = {
                "frames": len(fs),
                "frames_per_s": med(r["frames_per_s"] for r in runs),
                "all_frames_per_s": [round(r["frames_per_s"], 1) for r in runs]}
    finally:
        if owned is not None:
            shutil.rmtree(owned, ignore_errors=True)
    if a.json:
        print(json.dumps(out, indent=1))
        return
    print(f"{a.gauges} gauges x 50 samples a frame ({out['frame_bytes']} bytes), median of "
          f"{a.repeats}, in {folder}")
    for p in POLICIES:
        lv, th = out["live"][p], out["throughput"][p]
        print(f"  fsync {p:>6}: live {lv['ms_per_data_s']:7.2f} ms of writing a second of "
              f"data ({lv['syncs']:.0f} syncs in {a.seconds} s, {lv['ms_per_sync']:.2f} ms "
              f"each); throughput {th['frames_per_s']:7.0f} frames/s")

if __name__ == "__main__":
    main()
