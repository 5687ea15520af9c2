"""Soak: many simulated bridges, one node per bridge and one recorder, for minutes on end.

    python benchmarks/soak.py --bridges 10 --minutes 10          # the 10-minute soak
    python benchmarks/soak.py --find-max --minutes 1.5           # the most bridges sustained

Every bridge is a real ``spanwise sensors run`` process (16 gauges at 1 kHz, fleet traffic on
a class A road, real time, BLOCK congestion control), assessed by its own ``spanwise node``
process; one ``spanwise record`` process records every bridge (spanwise/**). They meet at a
``spanwise router`` on 127.0.0.1 (clients, scouting off), as a site would be deployed.

Measured, from the recorder's file and the processes themselves:

- frames lost: published (the sensors' last status) minus assessed (the node's frames_ok) and
  minus recorded (strain messages of the bridge in the recorder's file); inbox drops;
- memory: resident set size of every node, the recorder and the router every 5 s; the
  growth from the end of the first minute to the end (MB, and MB per minute);
- lag: each node's inbox lag (its status's lag_max_us, the longest a message waited in any
  1 s) and the assessment delay (recorder's receive time of the Assessment minus that of the
  crossing's last exit event), p50 / p99 / max over every bridge, after the first minute
  (processes still importing, first crossings cold);
- whether the run was sustained: nothing lost, inbox lag p99 under 1 s, and no node left
  behind (every crossing the sensors completed assessed).

``--find-max`` runs 10, 20, 30, ... bridges (``--start``, ``--step``) for ``--minutes`` each
until one is not sustained, and reports the largest that was. A JSON summary goes to
``--out``/soak.json.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from assess.io.recording import read_messages  # noqa: E402
from assess.io.zenoh_session import free_port, make_config, open_session  # noqa: E402
from assess.model import beam_preset  # noqa: E402
from assess.wire import decode  # noqa: E402
from sensors.gauges import default_layout  # noqa: E402

EXE = str(Path(sys.executable).parent / "spanwise")


def _rss_mb(pid: int) -> float:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def _configs(d: Path, port: int) -> tuple[Path, Path]:
    scout = {"multicast": {"enabled": False}, "gossip": {"enabled": False}}
    router = d / "router.json5"
    router.write_text(json.dumps({"mode": "router", "scouting": scout,
                                  "listen": {"endpoints": [f"tcp/127.0.0.1:{port}"]},
                                  "connect": {"endpoints": []}}))
    client = d / "client.json5"
    client.write_text(json.dumps({"mode": "client", "scouting": scout,
                                  "connect": {"endpoints": [f"tcp/127.0.0.1:{port}"]},
                                  "listen": {"endpoints": []}}))
    return router, client


def _wait_ready(client: Path, n: int, timeout_s: float) -> None:
    """Until every node has declared its liveliness token and the recorder has published
    its status (both have subscribed by then)."""
    seen_recorder = []
    with open_session(make_config(config_file=str(client))) as s:
        sub = s.declare_subscriber("spanwise/recorder/status/record",
                                   lambda smp: seen_recorder.append(1))
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            alive = sum(1 for r in s.liveliness().get("spanwise/*/alive/node", timeout=1.0)
                        if r.ok)
            if alive >= n and seen_recorder:
                sub.undeclare()
                time.sleep(1.0)
                return
            time.sleep(0.5)
        sub.undeclare()
    raise RuntimeError(f"only {alive} of {n} nodes (recorder: {bool(seen_recorder)}) came up "
                       f"in {timeout_s:g} s")


def _counters(m) -> dict:
    return dict(zip(m.counter_names, m.counter_values, strict=True))


def soak(n: int, minutes: float, out: Path, gauges: int = 16) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    router_cfg, client = _configs(out, free_port())
    seconds = minutes * 60.0
    procs: dict[str, subprocess.Popen] = {}
    logs = []

    def start(name, args):
        log = (out / f"{name}.log").open("w")
        logs.append(log)
        procs[name] = subprocess.Popen([EXE, *args], stdout=log, stderr=subprocess.STDOUT)

    rss: dict[str, list[tuple[float, float]]] = {}
    t_begin = time.monotonic()
    try:
        start("router", ["router", "--zenoh-config", str(router_cfg)])
        time.sleep(1.0)
        bridges = [f"s{i:02d}" for i in range(n)]
        g = default_layout(beam_preset(25), gauges)  # what `sensors run --gauges N` lays out
        layout = ["--gauges", ",".join(f"{x:.6f}" for x in g.positions), "--depth",
                  f"{g.depth:.6f}", "--rate", f"{g.sample_rate:g}"]
        start("record", ["record", "--name", "*", "--zenoh-config", str(client), "--out",
                         str(out / "record.mcap")])
        for b in bridges:
            start(f"node-{b}", ["node", "--name", b, "--zenoh-config", str(client), "--out",
                                str(out / b), "--no-rerun", *layout])
        _wait_ready(client, n, 60.0 + 3.0 * n)
        for i, b in enumerate(bridges):
            start(f"sensors-{b}", ["sensors", "run", "--name", b, "--zenoh-config",
                                   str(client), "--gauges", str(gauges), "--crossings",
                                   str(int(seconds / 2) + 10), "--seconds", str(seconds),
                                   "--seed", str(100 + i), "--wait-subscriber", "60"])
        t_sensors = time.monotonic()
        steady_ns = time.time_ns() + int(min(60.0, seconds / 2) * 1e9)  # after the warm-up
        watched = [k for k in procs if not k.startswith("sensors")]
        while any(procs[f"sensors-{b}"].poll() is None for b in bridges):
            t = time.monotonic() - t_sensors
            for k in watched:
                rss.setdefault(k, []).append((t, _rss_mb(procs[k].pid)))
            if t > seconds + 180:
                raise RuntimeError("the sensors did not finish in time")
            time.sleep(5.0)
        for b in bridges:  # a node ends when its sensors report 'finished'
            procs[f"node-{b}"].wait(timeout=120)
        time.sleep(1.0)
        procs["record"].send_signal(signal.SIGTERM)  # a clean stop: the file is finished
        try:
            procs["record"].wait(timeout=60)
        except subprocess.TimeoutExpired:  # killed below; its file reads up to its last flush
            print("the recorder did not stop in 60 s: killed")
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
        for log in logs:
            log.close()
    wall = time.monotonic() - t_begin
    return _analyse(out, bridges, rss, seconds, wall, steady_ns,
                    {k: p.returncode for k, p in procs.items()})


def _analyse(out, bridges, rss, seconds, wall, steady_ns, codes) -> dict:
    """The figures; lag, delay and memory from the end of the warm-up (the first minute,
    while the processes still import and the first crossings run cold) to the end."""
    published, sensor_done, node_last, node_lag = {}, {}, {}, []
    recorded = dict.fromkeys(bridges, 0)
    exits: dict[tuple[str, int], int] = {}
    delays = []
    for topic, _, t_ns, data in read_messages(out / "record.mcap"):
        parts = topic.split("/")
        b, stream = parts[1], "/".join(parts[2:])
        if b not in recorded:
            continue
        if stream == "strain":
            recorded[b] += 1
        elif stream == "axles":
            m = decode("AxleEvent", data)
            if m.detector == "exit":
                exits[(b, m.t_ns)] = t_ns
        elif stream == "assessment":
            m = decode("Assessment", data)
            t_exit = exits.get((b, m.t_last_exit_ns))
            if t_exit is not None and t_exit >= steady_ns:
                delays.append((t_ns - t_exit) / 1e9)
        elif stream.startswith("status"):
            m = decode("Status", data)
            c = _counters(m)
            if m.process == "sensors":
                published[b] = c["strain"]
                sensor_done[b] = m.state == "finished"
            elif m.process == "node":
                node_last[b] = c
                if m.state == "running" and t_ns >= steady_ns:
                    node_lag.append(c["lag_max_us"] / 1e6)
    per = {}
    for b in bridges:
        nl = node_last.get(b, {})
        per[b] = {"published": published.get(b, 0), "assessed": nl.get("frames_ok", 0),
                  "recorded": recorded[b], "crossings": nl.get("crossings", 0),
                  "failed": nl.get("failed_crossings", 0),
                  "node_dropped": nl.get("queue_dropped", 0),
                  "node_lost": nl.get("frames_lost", 0), "finished": sensor_done.get(b, False)}
    lost_node = sum(p["published"] - p["assessed"] for p in per.values())
    lost_rec = sum(p["published"] - p["recorded"] for p in per.values())
    mem = {}
    for k, series in rss.items():
        series = [s for s in series if np.isfinite(s[1])]  # not after the process ended
        if not series:
            continue
        t = np.array([s[0] for s in series])
        v = np.array([s[1] for s in series])
        sel = t >= min(60.0, t.max() / 2)  # after the first minute (warm-up)
        after, t_after = v[sel], t[sel]
        growth = float(after[-1] - after[0]) if after.size > 1 else float("nan")
        minutes = float(t_after[-1] - t_after[0]) / 60.0 if after.size > 1 else float("nan")
        mem[k] = {"start_mb": float(after[0]) if after.size else float("nan"),
                  "end_mb": float(v[-1]), "max_mb": float(np.nanmax(v)),
                  "growth_mb": growth, "growth_mb_per_min": growth / minutes if minutes
                  else float("nan")}
    node_growth = [m["growth_mb"] for k, m in mem.items() if k.startswith("node")]
    node_rate = [m["growth_mb_per_min"] for k, m in mem.items() if k.startswith("node")]
    lag = np.array(node_lag) if node_lag else np.array([np.nan])
    dl = np.array(delays) if delays else np.array([np.nan])
    crossings = sum(p["crossings"] for p in per.values())
    summary = {
        "bridges": len(bridges), "minutes": seconds / 60.0, "wall_s": wall,
        "frames_published": sum(p["published"] for p in per.values()),
        "frames_lost_node": lost_node, "frames_lost_recorder": lost_rec,
        "node_inbox_dropped": sum(p["node_dropped"] for p in per.values()),
        "crossings": crossings, "failed_crossings": sum(p["failed"] for p in per.values()),
        "inbox_lag_s": {"p50": float(np.nanmedian(lag)), "p99": float(np.nanquantile(lag, 0.99)),
                        "max": float(np.nanmax(lag))},
        "assessment_delay_s": {"p50": float(np.nanmedian(dl)),
                               "p99": float(np.nanquantile(dl, 0.99)),
                               "max": float(np.nanmax(dl)), "n": int(np.isfinite(dl).sum())},
        "memory": mem,
        "node_rss_growth_mb": {"median": float(np.nanmedian(node_growth)),
                               "max": float(np.nanmax(node_growth)),
                               "per_minute_max": float(np.nanmax(node_rate))},
        "exit_codes": codes, "per_bridge": per,
        "rss_series_mb": {k: [(round(t, 1), round(v, 1)) for t, v in series[::6]]
                          for k, series in rss.items()},  # every 30 s
    }
    summary["sustained"] = bool(lost_node == 0 and lost_rec == 0
                                and summary["inbox_lag_s"]["p99"] < 1.0
                                and all(p["finished"] for p in per.values())
                                and crossings > 0)
    return summary


def _print(s: dict) -> None:
    lag, dl, g = s["inbox_lag_s"], s["assessment_delay_s"], s["node_rss_growth_mb"]
    print(f"{s['bridges']} bridges x {s['minutes']:g} min: {s['frames_published']} frames "
          f"published; lost by the nodes {s['frames_lost_node']}, by the recorder "
          f"{s['frames_lost_recorder']}; inbox drops {s['node_inbox_dropped']}; "
          f"{s['crossings']} crossings ({s['failed_crossings']} failed)")
    print(f"  inbox lag p50 {lag['p50'] * 1e3:.1f} ms, p99 {lag['p99'] * 1e3:.1f} ms, max "
          f"{lag['max'] * 1e3:.1f} ms; assessment delay after the last exit p50 "
          f"{dl['p50'] * 1e3:.0f} ms, p99 {dl['p99'] * 1e3:.0f} ms, max {dl['max'] * 1e3:.0f} ms"
          f" (n {dl['n']})")
    rec, rt = s["memory"].get("record", {}), s["memory"].get("router", {})
    print(f"  memory: node RSS growth after minute 1 median {g['median']:+.1f} MB, max "
          f"{g['max']:+.1f} MB ({g['per_minute_max']:+.2f} MB/min); recorder "
          f"{rec.get('start_mb', float('nan')):.0f} -> {rec.get('end_mb', float('nan')):.0f} MB"
          f"; router {rt.get('start_mb', float('nan')):.0f} -> "
          f"{rt.get('end_mb', float('nan')):.0f} MB")
    print(f"  sustained: {'yes' if s['sustained'] else 'NO'}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bridges", type=int, default=10)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--gauges", type=int, default=16)
    ap.add_argument("--find-max", action="store_true",
                    help="Step the number of bridges up until one is not sustained.")
    ap.add_argument("--step", type=int, default=10)
    ap.add_argument("--start", type=int, default=None,
                    help="With --find-max: the first number of bridges [default: --step].")
    ap.add_argument("--out", type=Path, default=None,
                    help="Folder for the files [default: a temporary one].")
    a = ap.parse_args(argv)
    out = a.out or Path(tempfile.mkdtemp(prefix="spanwise-soak-"))
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    print(f"files in {out}")
    results = []
    if a.find_max:
        n, best = a.start or a.step, 0
        while True:
            s = soak(n, a.minutes, out / f"n{n}", a.gauges)
            _print(s)
            results.append(s)
            if not s["sustained"]:
                break
            best = n
            n += a.step
        print("largest number of bridges sustained in real time: "
              + (str(best) if best else f"fewer than {a.start or a.step}"))
    else:
        s = soak(a.bridges, a.minutes, out, a.gauges)
        _print(s)
        results.append(s)
    (out / "soak.json").write_text(json.dumps(results, indent=1))
    return 0 if all(r["sustained"] for r in results[:1]) else 1


if __name__ == "__main__":
    sys.exit(main())
