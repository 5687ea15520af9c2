"""Accuracy of the crossing estimator against simulated truth (not a test).

    python benchmarks/bench_accuracy.py [--crossings 200] [--roads A,B] [--noise 1,3] [--seed 101]

For each road class and noise level: a simulated bridge (25 m, 7 gauges over the second third,
1 kHz, fleet traffic from Table 8, seeds the estimator was not developed on) and the
estimator on every crossing, with only the strains and the axle-detector times. Prints the
median and 95th percentile of |error| of FDAF, DAF, the safety coefficient (%), the COP (m)
and the gross weight (%).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from assess.estimation import EstimatorModel, estimate_crossing, group_axles
from assess.model import beam_preset
from sensors.daq import MeasurementModel
from sensors.gauges import default_layout
from sensors.simulator import BridgeSimulation, TrafficSpec, record_arrays


def run(road: str, noise: float, n: int, seed: int) -> dict:
    b = beam_preset(25)
    g = default_layout(b, 7)
    sim = BridgeSimulation("acc", b, g, TrafficSpec("fleet", n, road=road),
                           MeasurementModel(noise_ue=noise), seed=seed)
    t, y, entry, exit_, truths = record_arrays(list(sim.events()))
    model = EstimatorModel(b, g.positions, g.depth, modes=4)
    err = {k: [] for k in ("fdaf", "daf", "safety_pct", "cop_m", "gvw_pct")}
    for (ent, ext), tr in zip(group_axles(entry, exit_), truths, strict=True):
        sel = (t >= ent[0] - 1.0) & (t <= ext[-1] + 0.5)
        e = estimate_crossing(model, t[sel], y[sel], ent, ext, max(noise, 0.05) * 1e-6)
        err["fdaf"].append(abs(e.fdaf - tr["fdaf"]))
        err["daf"].append(abs(e.daf - tr["daf"]))
        err["safety_pct"].append(100 * abs(e.safety_coefficient / tr["safety_coefficient"] - 1))
        err["cop_m"].append(abs(e.cop - tr["cop_m"]))
        err["gvw_pct"].append(100 * abs(e.gross_weight / tr["gvw_N"] - 1))
    return {k: {"median": float(np.median(v)), "p95": float(np.percentile(v, 95))}
            for k, v in err.items()} | {"crossings": len(truths)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--crossings", type=int, default=200)
    ap.add_argument("--roads", default="A,B")
    ap.add_argument("--noise", default="1,3")
    ap.add_argument("--seed", type=int, default=101)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    out = {}
    for road in a.roads.split(","):
        for noise in (float(x) for x in a.noise.split(",")):
            out[f"{road} {noise:g} ue"] = run(road, noise, a.crossings, a.seed)
    if a.json:
        print(json.dumps(out))
        return
    for case, r in out.items():
        print(f"{case} ({r['crossings']} crossings): " + "; ".join(
            f"{k} {v['median']:.4f} / {v['p95']:.4f}" for k, v in r.items() if k != "crossings"))


if __name__ == "__main__":
    main()
