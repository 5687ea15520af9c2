"""Accuracy and calibration of the crossing estimator against simulated truth (not a test).

    python benchmarks/bench_accuracy.py [--crossings 200] [--roads A,B] [--noise 1,3]
                                        [--seed 101] [--no-detectors] [--json]

For each road class and noise level: a simulated bridge (25 m, 7 gauges over the second third,
1 kHz, fleet traffic from Table 8, a seed the estimator was not developed on) and the
estimator on every crossing, with only the strains and the axle-detector times (or, with
``--no-detectors``, the strains alone). Prints the median, 95th percentile and maximum of
|error| of FDAF, DAF, the safety coefficient (%), the COP (m), the true envelope at the
estimated COP (% below the true maximum) and the gross weight (%), and how often the stated
95 % intervals hold the truth. The estimator's interval scale factors are fitted with
``--calibrate`` on the development seeds (5-8, four roads), never on the seed scored.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import numpy as np

from assess.estimation import (
    EstimatorModel,
    estimate_crossing,
    find_events,
    group_axles,
    identify_axles,
)
from assess.model import Settings, beam_preset
from assess.model.moment import section_grid
from assess.model.settings import DEFAULT_SETTINGS
from sensors.daq import MeasurementModel
from sensors.gauges import default_layout
from sensors.simulator import BridgeSimulation, TrafficSpec, record_arrays

Z95 = 1.959964
CALIBRATION_SEEDS = (5, 6, 7, 8)  # development seeds, never scored


def crossings(road: str, noise: float, n: int, seed: int, detectors: bool = True,
              model_kw: dict | None = None, gauges: int = 7, settings=DEFAULT_SETTINGS,
              beam_change: dict | None = None, depth_scale: float = 1.0,
              noise_assumed: float | None = None, post_s: float = 0.02):
    """Per-crossing records: estimate, truth, errors and standardized errors.

    ``settings`` is the truth's simulation; ``beam_change`` (factors on the beam's
    parameters), ``depth_scale`` and ``noise_assumed`` make the estimator's bridge, gauge
    depth and noise differ from it."""
    b = beam_preset(25)
    g = default_layout(b, gauges)
    sim = BridgeSimulation("acc", b, g, TrafficSpec("fleet", n, road=road),
                           MeasurementModel(noise_ue=noise), seed=seed, keep_envelopes=True,
                           settings=settings)
    events = list(sim.events())
    t, y, entry, exit_, truths = record_arrays(events)
    b_est = dataclasses.replace(b, **{k: getattr(b, k) * v for k, v in beam_change.items()}) \
        if beam_change else b
    model = EstimatorModel(b_est, g.positions, g.depth * depth_scale, **(model_kw or {}))
    sd = max(noise if noise_assumed is None else noise_assumed, 0.05) * 1e-6
    if detectors:
        groups = group_axles(entry, exit_)
    else:
        groups = []
        for ev in find_events(t, y, max(3 * sd, 2e-6)):
            f = identify_axles(t, y, g.positions, g.depth, b.span, b.flexural_rigidity, ev)
            groups.append((f.entry_s, f.exit_s))
    out = []
    for ent, ext in groups:
        # the truth of the crossing whose first axle entered nearest (scoring only)
        tr = min(truths, key=lambda r: abs(r["t_enter_ns"] * 1e-9 - ent[0]))
        if abs(tr["t_enter_ns"] * 1e-9 - ent[0]) > 1.0:
            continue  # a detection that matches no truck
        sel = (t >= ent[0] - 1.0) & (t <= ext[-1] + post_s)
        t0 = time.perf_counter()
        e = estimate_crossing(model, t[sel], y[sel], ent, ext, sd)
        wall = time.perf_counter() - t0
        out.append({"e": e, "tr": tr, "wall": wall})
    return out, sim


def true_envelope_at(sim, tr, x):
    """The true total-moment envelope at section x relative to the true maximum (for the
    COP criterion 'the true envelope at the estimated COP within 0.5 %')."""
    env = sim.envelopes[tr["crossing"]]
    xs = section_grid(sim.beam.span, 0.05)
    return float(np.interp(x, xs, env)) / tr["max_total_Nm"]


def score(recs, sim=None, envelope: bool = False):
    err = {k: [] for k in ("fdaf", "daf", "safety_pct", "cop_m", "gvw_pct")}
    z = {k: [] for k in ("fdaf", "daf", "safety", "gvw")}
    cop_in, env_gap = [], []
    for r in recs:
        e, tr = r["e"], r["tr"]
        err["fdaf"].append(abs(e.fdaf - tr["fdaf"]))
        err["daf"].append(abs(e.daf - tr["daf"]))
        err["safety_pct"].append(100 * abs(e.safety_coefficient / tr["safety_coefficient"] - 1))
        err["cop_m"].append(abs(e.cop - tr["cop_m"]))
        err["gvw_pct"].append(100 * abs(e.gross_weight / tr["gvw_N"] - 1))
        z["fdaf"].append((e.fdaf - tr["fdaf"]) / e.fdaf_sd)
        z["daf"].append((e.daf - tr["daf"]) / e.daf_sd)
        z["safety"].append((e.safety_coefficient - tr["safety_coefficient"]) / e.safety_sd)
        z["gvw"].append((e.gross_weight - tr["gvw_N"]) / e.gross_weight_sd)
        cop_in.append(e.cop_interval[0] <= tr["cop_m"] <= e.cop_interval[1])
        if envelope:
            env_gap.append(100 * (1 - true_envelope_at(sim, tr, e.cop)))
    res = {k: {"median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
               "max": float(np.max(v))} for k, v in err.items()}
    res["coverage95"] = {k: float(np.mean(np.abs(v) <= Z95)) for k, v in z.items()}
    res["coverage95"]["cop"] = float(np.mean(cop_in))
    res["z_p95"] = {k: float(np.percentile(np.abs(v), 95)) for k, v in z.items()}
    if envelope:
        res["cop_envelope_pct"] = {"median": float(np.median(env_gap)),
                                   "p95": float(np.percentile(env_gap, 95))}
        ok = [(c <= 0.5) or (g <= 0.5) for c, g in zip(err["cop_m"], env_gap, strict=True)]
        res["cop_goal_rate"] = float(np.mean(ok))
    res["crossings"] = len(recs)
    res["wall_median_s"] = float(np.median([r["wall"] for r in recs]))
    return res


ROBUSTNESS = {
    "reference (the data's own model)": {},
    "finer truth: 20 modes, dt 0.25 ms": {"settings": Settings(modes=20, dt=2.5e-4)},
    "estimator's EJ 5 % too high": {"beam_change": {"youngs_modulus": 1.05}},
    "estimator's mass 5 % too low": {"beam_change": {"mass_per_length": 0.95}},
    "estimator's damping 2 % (true 3 %)": {"beam_change": {"damping": 2 / 3}},
    "gauge depth 3 % too large": {"depth_scale": 1.03},
    "noise 1.5 microstrain, assumed 1": {"noise": 1.5, "noise_assumed": 1.0},
}


def robustness(n: int, seed: int, road: str = "A") -> dict:
    """The estimator on data it was not built from: a finer model, wrong bridge parameters."""
    out = {}
    for name, kw in ROBUSTNESS.items():
        kw = dict(kw)
        noise = kw.pop("noise", 1.0)
        recs, sim = crossings(road, noise, n, seed, True, **kw)
        out[name] = score(recs, sim, True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--crossings", type=int, default=200)
    ap.add_argument("--roads", default="A,B")
    ap.add_argument("--noise", default="1,3")
    ap.add_argument("--seed", type=int, default=101)
    ap.add_argument("--no-detectors", action="store_true")
    ap.add_argument("--gauges", type=int, default=7,
                    help="gauges evenly over the second third (the default layout has 7)")
    ap.add_argument("--calibrate", action="store_true",
                    help="fit the interval scale factors on the development seeds 5-8 (raw "
                         "covariances): the 95th percentile of |z| / 1.96, pooled")
    ap.add_argument("--robustness", action="store_true",
                    help="class A, 1 microstrain: a finer truth model and wrong bridge "
                         "parameters in the estimator (--crossings each)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    out = {}
    if a.robustness:
        res = robustness(a.crossings, a.seed)
        if a.json:
            print(json.dumps(res))
            return
        print(f"{'case':40s} {'FDAF p95':>9} {'DAF p95':>8} {'SC p95 %':>9} {'GVW p95 %':>10}"
              f" {'COP goal':>9} {'cover FDAF':>10}")
        for name, r in res.items():
            print(f"{name:40s} {r['fdaf']['p95']:9.4f} {r['daf']['p95']:8.4f} "
                  f"{r['safety_pct']['p95']:9.3f} {r['gvw_pct']['p95']:10.3f} "
                  f"{100 * r['cop_goal_rate']:8.1f}% {100 * r['coverage95']['fdaf']:9.1f}%")
        return
    pooled: dict[str, list] = {}
    for road in a.roads.split(","):
        for noise in (float(x) for x in a.noise.split(",")):
            if a.calibrate:  # several roads: crossings on one road share its errors
                recs = []
                for sd in CALIBRATION_SEEDS:
                    recs += crossings(road, noise, a.crossings // len(CALIBRATION_SEEDS), sd,
                                      not a.no_detectors, {"sd_scale": (1.0,) * 4},
                                      a.gauges)[0]
                out[f"{road} {noise:g} ue"] = score(recs)
            else:
                recs, sim = crossings(road, noise, a.crossings, a.seed, not a.no_detectors,
                                      gauges=a.gauges)
                out[f"{road} {noise:g} ue"] = score(recs, sim, True)
            for r in recs:
                e, tr = r["e"], r["tr"]
                for k, v in (("fdaf", (e.fdaf - tr["fdaf"]) / e.fdaf_sd),
                             ("daf", (e.daf - tr["daf"]) / e.daf_sd),
                             ("safety", (e.safety_coefficient - tr["safety_coefficient"])
                              / e.safety_sd),
                             ("gvw", (e.gross_weight - tr["gvw_N"]) / e.gross_weight_sd)):
                    pooled.setdefault(k, []).append(abs(v))
    if a.calibrate:
        out["scale"] = {k: float(np.percentile(v, 95) / Z95) for k, v in pooled.items()}
    if a.json:
        print(json.dumps(out))
        return
    for case, r in out.items():
        if case == "scale":
            print("interval scale factors (fdaf, daf, safety, gvw):",
                  tuple(round(r[k], 3) for k in ("fdaf", "daf", "safety", "gvw")))
            continue
        print(f"{case} ({r['crossings']} crossings, {r['wall_median_s'] * 1e3:.0f} ms each):")
        for k in ("fdaf", "daf", "safety_pct", "cop_m", "gvw_pct"):
            v = r[k]
            print(f"  |{k}| median {v['median']:.4f}  p95 {v['p95']:.4f}  max {v['max']:.4f}")
        if "cop_envelope_pct" in r:
            print(f"  true envelope at the estimated COP: {r['cop_envelope_pct']['median']:.3f}"
                  f" / {r['cop_envelope_pct']['p95']:.3f} % below the maximum; COP goal met "
                  f"in {100 * r['cop_goal_rate']:.1f} %")
        print("  95 % intervals hold the truth: " + ", ".join(
            f"{k} {100 * v:.1f} %" for k, v in r["coverage95"].items()))


if __name__ == "__main__":
    main()
