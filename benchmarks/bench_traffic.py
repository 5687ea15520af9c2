"""Mixed traffic through the assessment: every vehicle accounted for, and how right the
events are (not a test).

    python benchmarks/bench_traffic.py [--case all|mixed,following,dense] [--roads A,B]
                                       [--crossings 300] [--seed 23] [--without-light]
                                       [--json]

Each (case, road) simulates a two-lane bridge (`spanwise sensors simulate --traffic mixed`:
25 m span, the default gauges and a detector pair per lane, realistic measurement, 1
microstrain, both directions, seed 23: one the estimator was not developed on, its
seeds being 5 and 11) and assesses the
recording offline (`spanwise assess`, the node's own path). Cases: ``mixed`` (600 vehicles an
hour in each lane, 20 % following closely), ``following`` (600 an hour, 70 % following at
0.5-2 s) and ``dense`` (1,500 an hour in each lane: many meetings).

Every vehicle of the truth is paired with what the assessment reported for it: an assessed
crossing (its lane, first entry within 0.05 s), a crossing not assessed (not_assessed.csv: a
record of its lane whose passages span its entry) or nothing (lost). It reports per case and
road:

- vehicles in the truth, assessed, not assessed by reason, lost (the goal: none lost);
- assessed crossings whose axles are not one vehicle's (a silent merge);
- per kind of event (single-vehicle and multiple-presence events with a truck of over 100
  kN, and of the single ones those of the fleet's five-axle truck, what the one-at-a-time
  figures of docs/ACCURACY.md are of; ``light``: events of light vehicles only, cars, whose
  FDAF is of no consequence), the
  |error| of the event's FDAF (median, p95) and of FDAF/DAF (%, p95) against the truth of its
  load event, the coverage of the stated 95 % intervals of FDAF and FDAF/DAF, and the events
  whose vehicles the assessment grouped unlike the truth;
- the trucks' (> 100 kN) gross-weight |error| (%, p95) and the coverage of its stated 95 %
  interval, per kind of event.

``--without-light`` runs each case again with the light vehicles' (cars', 100 kN or less)
axle passages taken out of the recording, as if the detectors never saw them: the events
are then scored against their truth with the cars in it, which is what leaving cars out of
the model costs (a multiple-presence event is one the truth has several vehicles in).
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from assess.wire import decode
from assess.wire.streams import SCHEMAS, TRUTH
from replay.readers import read_mcap

EXE = str(Path(sys.executable).parent / "spanwise")
CASES = {"mixed": (600.0, 0.2), "following": (600.0, 0.7), "dense": (1500.0, 0.2)}
Z95 = 1.959964
TRUCK_N = 100e3  # a truck: heavier than this (the library's cars weigh 14 kN)
FLEET_TRUCK = "5-axle articulated truck (Table 1)"  # the one-at-a-time traffic's truck


def run_case(case: str, road: str, crossings: int, seed: int,
             without_light: bool = False) -> dict:
    """Simulate and assess one case; the pairing's figures (module docstring). With
    ``without_light`` the light vehicles' axle passages are taken out of the recording
    first (as if the detectors missed every car): what leaving them out of the model
    costs."""
    flow, share = CASES[case]
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run.mcap"
        subprocess.run([EXE, "sensors", "simulate", "--traffic", "mixed", "--crossings",
                        str(crossings), "--seed", str(seed), "--flow", str(flow),
                        "--following-share", str(share), "--road", road, "--out", str(run)],
                       check=True, capture_output=True)
        truths = [decode(SCHEMAS[TRUTH], d) for st, d, _ in read_mcap(run).items
                  if st == TRUTH]
        omitted = {int(t.crossing) for t in truths if t.gvw_N <= TRUCK_N} if without_light \
            else set()
        if omitted:
            run = _without(run, [t for t in truths if int(t.crossing) in omitted])
        res = Path(tmp) / "res"
        subprocess.run([EXE, "assess", str(run), "--out", str(res)], check=True,
                       capture_output=True, text=True)
        rows = list(csv.DictReader((res / "crossings.csv").open()))
        flagged = list(csv.DictReader((res / "not_assessed.csv").open()))
    return score(rows, flagged, truths, omitted) | {
        "case": case + (" (light vehicles left out)" if without_light else ""), "road": road,
        "flow_vph": flow, "following_share": share, "seed": seed}


def _without(run: Path, vehicles) -> Path:
    """A copy of the recording without the axle passages of ``vehicles`` (truths): each
    axle's passage of its lane's detectors, from its entry time, offset and speed (within
    1 ms)."""
    from assess.io.recording import Recorder, read_messages

    L = next(decode("BridgeMeta", d) for t, _, _, d in read_messages(run)
             if t.endswith("/meta")).span_m
    drop = {"forward": [], "backward": []}
    for t in vehicles:
        t0 = t.t_enter_ns * 1e-9
        for d in t.axle_offsets_m:
            drop[t.lane] += [t0 + d / t.speed_ms, t0 + (d + L) / t.speed_ms]
    lane_of = {"entry": "forward", "exit": "forward", "entry_backward": "backward",
               "exit_backward": "backward"}
    out = run.with_name("without_light.mcap")
    with Recorder(out) as rec:
        for topic, message, t_ns, data in read_messages(run):
            if topic.endswith("/axles"):
                a = decode("AxleEvent", data)
                ts = np.asarray(drop[lane_of[a.detector]])
                if ts.size and np.abs(ts - a.t_ns * 1e-9).min() < 1e-3:
                    continue
            rec.write(topic, message, data, t_ns)
    return out


def score(rows, flagged, truths, omitted=frozenset()) -> dict:
    te = np.array([t.t_enter_ns for t in truths]) * 1e-9
    lanes = np.array([t.lane for t in truths])
    of_row: dict[int, int] = {}  # truth index -> assessed row index
    merged = 0
    for i, r in enumerate(rows):
        d = np.where(lanes == r["lane"], np.abs(te - float(r["t_first_entry_s"])), np.inf)
        k = int(np.argmin(d))
        if d[k] > 0.05:
            continue
        of_row[k] = i
        merged += int(r["axles"]) != len(truths[k].axle_loads_N)
    reasons: dict[str, int] = {}
    lost = 0
    for k, t in enumerate(truths):
        if k in of_row or int(t.crossing) in omitted:
            continue
        hit = [f for f in flagged if f["lane"] == t.lane and f["t_first_entry_s"] != "nan"
               and float(f["t_first_entry_s"]) - 0.05 <= te[k]
               <= max(float(f["t_last_exit_s"]) if f["t_last_exit_s"] != "nan" else -1.0,
                      float(f["t_first_entry_s"]) + 0.05)]
        if hit:
            reasons[hit[0]["reason"]] = reasons.get(hit[0]["reason"], 0) + 1
        else:
            lost += 1
    # events: the assessed rows by event, each against its first vehicle's load-event truth
    events: dict[str, list[int]] = {}
    for k, i in of_row.items():
        events.setdefault(rows[i]["event"], []).append(k)
    kinds = {name: {"fdaf": [], "sc": [], "fdaf_in": [], "sc_in": [], "regrouped": 0,
                    "gvw": [], "gvw_in": [], "gvw_z": []}
             for name in ("single", "single_fleet", "multiple", "light")}
    for ks in events.values():
        ks.sort(key=lambda k: te[k])
        r = rows[of_row[ks[0]]]
        tr = truths[ks[0]]
        truck = any(truths[k].gvw_N > TRUCK_N for k in ks)
        together = len(tr.event_crossings) > 1  # the truth's: light vehicles left out count
        kind = kinds[("multiple" if together else "single") if truck else "light"]
        # the fleet's trucks alone: what the one-at-a-time figures are of
        fleet = not together and tr.vehicle == FLEET_TRUCK
        seen = sorted(c for c in tr.event_crossings if c not in omitted)
        if sorted(int(truths[k].crossing) for k in ks) != seen or len(
                ks) != int(r["event_vehicles"]):
            kind["regrouped"] += 1
            continue
        for kd in (kind, kinds["single_fleet"]) if fleet else (kind,):
            e, sd = float(r["fdaf"]), float(r["fdaf_sd"])
            kd["fdaf"].append(abs(e - tr.event_fdaf))
            kd["fdaf_in"].append(abs(e - tr.event_fdaf) <= Z95 * sd)
            s, ssd = float(r["safety_coefficient"]), float(r["safety_sd"])
            kd["sc"].append(100 * abs(s / tr.event_safety_coefficient - 1))
            kd["sc_in"].append(abs(s - tr.event_safety_coefficient) <= Z95 * ssd)
            for k in ks:
                if truths[k].gvw_N > TRUCK_N:
                    w, w_sd = (float(rows[of_row[k]][c]) * 1e3
                               for c in ("gvw_kN", "gvw_sd_kN"))
                    kd["gvw"].append(100 * abs(w / truths[k].gvw_N - 1))
                    kd["gvw_in"].append(abs(w - truths[k].gvw_N) <= Z95 * w_sd)
                    kd["gvw_z"].append(abs(w - truths[k].gvw_N) / w_sd)

    def stats(v):
        v = np.asarray(v, float)
        return ({"n": int(v.size), "median": float(np.median(v)),
                 "p95": float(np.quantile(v, 0.95)), "max": float(v.max())} if v.size else
                {"n": 0})

    return {
        "vehicles": len(truths) - len(omitted), "left_out": len(omitted),
        "assessed": len(of_row), "not_assessed": reasons,
        "lost": lost, "assessed_not_one_vehicle": merged,
        **{f"{name}_events": {
            "events": len(kd["fdaf"]), "regrouped": kd["regrouped"],
            "fdaf_abs_error": stats(kd["fdaf"]), "safety_abs_error_pct": stats(kd["sc"]),
            "fdaf_in_95": float(np.mean(kd["fdaf_in"])) if kd["fdaf_in"] else None,
            "safety_in_95": float(np.mean(kd["sc_in"])) if kd["sc_in"] else None,
            "truck_gvw_abs_error_pct": stats(kd["gvw"]),
            "truck_gvw_in_95": float(np.mean(kd["gvw_in"])) if kd["gvw_in"] else None,
            "truck_gvw_abs_z": stats(kd["gvw_z"])}
            for name, kd in kinds.items()},
    }


def _line(o: dict) -> str:
    def ev(d):
        if not d["events"]:
            return "-"
        f, s, w = d["fdaf_abs_error"], d["safety_abs_error_pct"], d["truck_gvw_abs_error_pct"]
        return (f"{d['events']} ev: FDAF p95 {f['p95']:.4f}, FDAF/DAF p95 {s['p95']:.2f} %, "
                f"in 95 % {100 * d['fdaf_in_95']:.0f} %/{100 * d['safety_in_95']:.0f} %, "
                f"GVW p95 {w.get('p95', float('nan')):.2f} % (in 95 % "
                f"{100 * (d['truck_gvw_in_95'] or float('nan')):.0f} %)"
                + (f", regrouped {d['regrouped']}" if d["regrouped"] else ""))
    return (f"{o['case']:9s} {o['road']}  vehicles {o['vehicles']}: assessed {o['assessed']}, "
            f"not assessed {sum(o['not_assessed'].values())} {o['not_assessed']}, lost "
            f"{o['lost']}, merged {o['assessed_not_one_vehicle']}\n"
            f"            single   {ev(o['single_events'])}\n"
            f"              fleet  {ev(o['single_fleet_events'])}\n"
            f"            multiple {ev(o['multiple_events'])}\n"
            f"            light    {ev(o['light_events'])}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="all")
    ap.add_argument("--roads", default="A,B")
    ap.add_argument("--crossings", type=int, default=300)
    ap.add_argument("--seed", type=int, default=23)
    ap.add_argument("--without-light", action="store_true",
                    help="also each case with the light vehicles' passages left out")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    cases = list(CASES) if a.case == "all" else a.case.split(",")
    for c in cases:
        if c not in CASES:
            ap.error(f"--case {c}: allowed are all, " + ", ".join(CASES))
    out = []
    for c in cases:
        for road in a.roads.split(","):
            for without in (False, True) if a.without_light else (False,):
                o = run_case(c, road, a.crossings, a.seed, without)
                out.append(o)
                if not a.json:
                    print(_line(o), flush=True)
    if a.json:
        print(json.dumps(out))


if __name__ == "__main__":
    main()
