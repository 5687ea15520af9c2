"""The estimate's cost: one truck, and events of two trucks following and meeting (not a
test).

    python benchmarks/bench_estimate.py [--gauges 16] [--crossings 6] [--repeats 5] [--json]

Crossings of the fleet's trucks on a class A road (25 m span, ``--gauges`` gauges of the
default layout, 1 microstrain, seed 11) are simulated once; each is then estimated
``--repeats`` times (``estimate_crossing``, the node's and ``spanwise assess``'s path, on the
record from 1 s before its first entry to 0.02 s after its last exit, decimated 4:1). The
two-truck events are made from two of these records added together, the second shifted to
enter 1.2 s after the first (following, both forward) or 0.5 s after it the other way
(meeting: its passages declared on the backward lane): a timing of the event estimate
(``estimate_event``) at its real size (every axle of both trucks in the state, the longer
record), whose answers are not scored here (docs/ACCURACY.md scores events).

Reports the median wall time per estimate of each case, ms, and the steps and state size.
Only the public estimation API is used, so the same script measures an older commit.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from assess.estimation import EstimatorModel, estimate_crossing, group_axles
from assess.estimation.crossing import estimate_event
from assess.model import beam_preset
from sensors.daq import MeasurementModel
from sensors.gauges import default_layout
from sensors.simulator import BridgeSimulation, TrafficSpec, record_arrays

NOISE = 1e-6


def crossings(gauges: int, n: int, seed: int = 11):
    b = beam_preset(25)
    g = default_layout(b, gauges)
    sim = BridgeSimulation("e", b, g, TrafficSpec("fleet", n, road="A"),
                           MeasurementModel(noise_ue=1.0), seed=seed)
    t, y, entry, exit_, _ = record_arrays(list(sim.events()))
    model = EstimatorModel(b, g.positions, g.depth)
    out = []
    for ent, ext in group_axles(entry, exit_):
        sel = (t >= ent[0] - 1.0) & (t <= ext[-1] + 0.02)
        out.append((t[sel], y[sel], ent, ext))
    return model, out


def pair(a, b, delay: float, lane: str):
    """An event of record ``a``'s vehicle and ``b``'s, entering ``delay`` s after it."""
    ta, ya, ea, xa = a
    tb, yb, eb, xb = b
    shift = ea[0] + delay - eb[0]
    dt = ta[1] - ta[0]
    end = max(xa[-1], xb[-1] + shift) + 0.02
    t = np.arange(ta[0], end, dt)
    y = np.zeros((t.size, ya.shape[1]))
    for tt, yy, s in ((ta, ya, 0.0), (tb, yb, shift)):
        i0 = int(round((tt[0] + s - t[0]) / dt))
        n = min(yy.shape[0], t.size - i0)
        y[i0:i0 + n] += yy[:n]
    return t, y, [(ea, xa, "forward"), (eb + shift, xb + shift, lane)]


def timed(fn, args, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(*args)
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gauges", type=int, default=16)
    ap.add_argument("--crossings", type=int, default=6)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    model, cs = crossings(a.gauges, a.crossings)
    # compile / warm up
    t, y, ent, ext = cs[0]
    estimate_crossing(model, t, y, ent, ext, NOISE)
    res = {}
    walls = []
    for t, y, ent, ext in cs:
        walls += timed(estimate_crossing, (model, t, y, ent, ext, NOISE), a.repeats)
    res["one_truck_ms"] = 1e3 * float(np.median(walls))
    res["one_truck_steps"] = int(np.median([len(c[0]) // 4 for c in cs]))
    res["one_truck_states"] = 2 * model.modes + 2 * len(cs[0][2]) + a.gauges
    for name, delay, lane in (("following", 1.2, "forward"), ("meeting", 0.5, "backward")):
        walls, steps = [], []
        for i in range(len(cs) - 1):
            t, y, veh = pair(cs[i], cs[i + 1], delay, lane)
            steps.append(len(t) // 4)
            walls += timed(estimate_event, (model, t, y, veh, NOISE), a.repeats)
        res[f"two_trucks_{name}_ms"] = 1e3 * float(np.median(walls))
        res[f"two_trucks_{name}_steps"] = int(np.median(steps))
    res["gauges"] = a.gauges
    if a.json:
        print(json.dumps(res, indent=1))
    else:
        for k, v in res.items():
            print(f"{k:28s} {v:10.1f}" if isinstance(v, float) else f"{k:28s} {v:10d}")


if __name__ == "__main__":
    main()
