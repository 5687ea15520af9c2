"""``spanwise demo``: a simulated bridge and the assessment node on loopback, estimates beside
the truth.

The simulated bridge (25 m, 7 gauges over the second third, 1 kHz, trucks from the paper's
fleet on a class A road; gauges as a real installation has them,
:meth:`sensors.daq.MeasurementModel.realistic`: 1 microstrain noise, zero offsets, thermal
strain over the day, drift; ``--ideal``: white noise only; any faults given) runs in a child
process and publishes its streams over Zenoh faster than real time; the node runs here,
assesses every crossing from the strains and axle passages alone, and the demo prints each
crossing's estimate beside the simulation's truth (which only the demo reads), then the
characteristic values. Everything stays on 127.0.0.1 with scouting off; the MCAP and .rrd
files stay in the folder it names.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from pathlib import Path

import click
import numpy as np

from assess.cli.options import count
from assess.cli.types import FILTER_NOISE, OUT_DIR, SEED, Whole, positive
from assess.errors import ConfigError
from assess.model.traffic import DEFAULT_FLOW_VPH
from sensors.cli import FaultText

__all__ = ["demo", "run_demo"]

DEMO_GAUGES = 7  # the simulated bridge's gauges


def _measurement(noise: float, ideal: bool, faults: tuple[str, ...]):
    """The demo's measurement chain; ConfigError for a fault that is wrong."""
    from assess.model import beam_preset
    from sensors.daq import MeasurementModel
    from sensors.faults import parse_fault
    from sensors.gauges import default_layout

    names = default_layout(beam_preset(25), DEMO_GAUGES).names
    parsed = tuple(parse_fault(f, names) for f in faults)
    if ideal:
        return MeasurementModel(noise_ue=noise, faults=parsed)
    return MeasurementModel.realistic(noise, faults=parsed)


def _publish_child(port: int, crossings: int, speedup: float, road: str, seed: int,
                   noise: float, ideal: bool = False, faults: tuple[str, ...] = (),
                   traffic: str = "fleet", flow: float = DEFAULT_FLOW_VPH) -> None:
    """The simulated bridge (in a child process)."""
    from assess.io.zenoh_session import make_config
    from assess.model import beam_preset
    from sensors.gauges import default_layout
    from sensors.service import meta_message, publish, stream_items
    from sensors.simulator import BridgeSimulation, TrafficSpec

    beam = beam_preset(25)
    g = default_layout(beam, DEMO_GAUGES)
    sim = BridgeSimulation("demo", beam, g, TrafficSpec(traffic, crossings, road=road,
                                                        flow_vph=flow),
                           _measurement(noise, ideal, faults), seed=seed)
    publish(stream_items(sim), "demo", meta_message("demo", beam, g, "simulation"),
            make_config(listen=[f"tcp/127.0.0.1:{port}"]), speedup, wait_subscriber_s=60.0)


def run_demo(out_dir: Path, crossings: int = 40, speedup: float = 20.0, road: str = "A",
             seed: int = 1, noise: float = 1.0, echo=click.echo, ideal: bool = False,
             faults: tuple[str, ...] = (), traffic: str = "fleet",
             flow: float = DEFAULT_FLOW_VPH) -> dict:
    """Run the demo; returns the node's summary plus the paired rows. ``ideal``: gauges
    with white noise only; ``faults``: ``GAUGE:KIND@TIME[-UNTIL][=SIZE]`` texts
    (:func:`sensors.faults.parse_fault`); ``traffic``: 'fleet' (trucks one at a time) or
    'mixed' (both lanes, following and meeting, ``flow`` vehicles an hour in each)."""
    from assess.estimation.ingest import assessor_for
    from assess.estimation.results import PAIRED_HEADER, anomaly_lines, paired_line
    from assess.io.meta import query_meta
    from assess.io.zenoh_session import free_port, make_config
    from assess.model import beam_preset
    from assess.node import AssessmentNode

    if crossings < 1:
        raise ConfigError(f"crossings = {crossings}: must be >= 1")
    if not speedup > 0:
        raise ConfigError(f"speedup = {speedup:g}: must be > 0")
    if not noise > 0:  # checked here: the child's own error would leave this side waiting
        raise ConfigError(f"noise = {noise:g} microstrain: must be > 0")
    faults = tuple(faults)
    m = _measurement(noise, ideal, faults)  # checked here too, before the child starts
    port = free_port()
    child = mp.get_context("spawn").Process(
        target=_publish_child, args=(port, crossings, speedup, road, seed, noise, ideal,
                                     faults, traffic, flow), daemon=True)
    child.start()
    cfg = make_config(connect=[f"tcp/127.0.0.1:{port}"])
    try:
        meta = query_meta(cfg, "demo", timeout_s=60.0)
        if meta is None:
            raise ConfigError("demo: the simulated bridge did not answer within 60 s")
        beam = beam_preset(25)
        assessor = assessor_for(beam, meta.gauge_x_m, meta.gauge_z_m[0], meta.sample_rate_hz,
                                noise, gauge_names=list(meta.gauge_names) or None)
        rows: list[dict] = []
        pending: list = []
        echo(f"simulated bridge: 25 m span, {len(meta.gauge_x_m)} gauges at "
             f"{', '.join(f'{x:.1f}' for x in meta.gauge_x_m)} m, {noise:g} microstrain noise, "
             f"class {road} road, " + (
                 f"{crossings} trucks from the fleet" if traffic == "fleet" else
                 f"{crossings} vehicles of mixed traffic in both lanes ({flow:g} an hour "
                 "each), following and meeting") + f", at {speedup:g}x real time")
        echo("gauges: " + ("ideal (white noise only)" if ideal else
                           f"realistic (zero offsets up to ±{m.offset_ue:g} microstrain, "
                           f"{m.thermal_ue_per_c:g} microstrain/°C over a "
                           f"{m.temperature.daily_swing_c:g} °C daily swing, drift "
                           f"{m.drift_ue_per_sqrt_h:g} microstrain/√h)"))
        for f in m.faults:
            echo(f"fault: {f.gauge} {f.kind} from {f.t_s:g} s"
                 + ("" if f.until_s == float("inf") else f" to {f.until_s:g} s"))
        echo("each cell: estimate / truth (the factors are the event's: every vehicle on "
             "the span together)")
        echo(PAIRED_HEADER)

        def pair():
            truths = list(node.truths)
            for r in list(pending):
                tr = truth_of(r, truths)
                if tr is None:
                    continue
                pending.remove(r)
                e = r.estimate
                lo, hi = e.interval("fdaf")
                row = {"crossing": r.crossing, "e": e, "truth": tr,
                       "fdaf_in": lo <= tr.event_fdaf <= hi, "quality": r.quality,
                       "vehicles": e.event_vehicles, "first": e.vehicle == 0}
                rows.append(row)
                echo(paired_line(r, tr, row["fdaf_in"]))

        def on_result(r):
            pending.append(r)
            pair()

        node = AssessmentNode(cfg, "demo", assessor, list(meta.gauge_names), out_dir,
                              on_result=on_result)
        summary = node.run(seconds=600.0)
        pair()
    finally:
        child.join(timeout=30)
        if child.is_alive():
            child.kill()
            child.join()
    if not rows:
        raise ConfigError("demo: no crossing was assessed (see the node's status)")
    events = [r for r in rows if r["first"]]  # one row per event: its factors
    echo("")
    kinds = [("", events)]
    if any(r["vehicles"] > 1 for r in events):
        kinds += [("single-vehicle ", [r for r in events if r["vehicles"] == 1]),
                  ("multiple-presence ", [r for r in events if r["vehicles"] > 1])]
    for what, sel in kinds:
        if not sel:
            continue
        _summarize(what, sel, echo)
    aside: dict[str, dict[str, int]] = {}
    for r in rows:
        for g, why in r["quality"].excluded.items():
            aside.setdefault(g, {}).setdefault(why, 0)
            aside[g][why] += 1
    for g, whys in sorted(aside.items()):
        echo(f"gauge {g} set aside in " + ", ".join(
            f"{count(n, 'crossing')} ({why})" for why, n in whys.items())
             + f" of {count(len(rows), 'crossing')} assessed")
    for line in anomaly_lines(assessor.counters):
        echo(line)
    echo(f"node: {count(summary['frames_ok'], 'frame')}, {summary['frames_rejected']} rejected, "
         f"{summary['frames_lost']} lost; {summary['compute_median_s'] * 1e3:.0f} ms per "
         f"crossing; busy {summary['busy_s']:.1f} s of {summary['wall_s']:.1f} s")
    echo(f"files: {summary['mcap']}  {summary['rrd']}  (open with: rerun {summary['rrd']})")
    return summary | {"rows": rows}


def truth_of(r, truths):
    """The simulation's truth of an assessed crossing: the vehicle of its lane whose first
    axle entered nearest to it (within 0.5 s), or None."""
    t0, lane = float(r.entry_s[0]), r.estimate.lane
    near = [t for t in truths if t.lane == lane and abs(t.t_enter_ns * 1e-9 - t0) < 0.5]
    return min(near, key=lambda t: abs(t.t_enter_ns * 1e-9 - t0), default=None)


def _summarize(what: str, rows: list, echo) -> None:
    """Characteristic values and errors of the events ``rows`` (one row each)."""
    from assess.estimation.characteristic import characteristic_values

    est = {"FDAF": [r["e"].fdaf for r in rows],
           "FDAF/DAF": [r["e"].safety_coefficient for r in rows]}
    tru = {"FDAF": [r["truth"].event_fdaf for r in rows],
           "FDAF/DAF": [r["truth"].event_safety_coefficient for r in rows]}
    echo(f"characteristic values over {count(len(rows), what + 'event')} (90 % bootstrap "
         "intervals), estimated | true:")
    for name in est:
        ce, ct = characteristic_values(est[name]), characteristic_values(tru[name])
        echo(f"  {name:8s} " + "   ".join(
            f"{k} {ce[k].value:.4f} [{ce[k].low:.4f}, {ce[k].high:.4f}] | {ct[k].value:.4f}"
            for k in ("mean", "q95", "q99")))
    err = np.array([abs(r["e"].fdaf - r["truth"].event_fdaf) for r in rows])
    sc = np.array([100 * abs(r["e"].safety_coefficient
                             / r["truth"].event_safety_coefficient - 1) for r in rows])
    cover = np.mean([r["fdaf_in"] for r in rows])
    echo(f"  |FDAF error| median {np.median(err):.4f}, max {err.max():.4f}; |FDAF/DAF error| "
         f"median {np.median(sc):.2f} %, max {sc.max():.2f} %; FDAF 95 % interval held the "
         f"truth in {100 * cover:.0f} % of events")


@click.command("demo")
@click.option("--crossings", type=Whole(1, 100_000), default=40, show_default=True,
              help="Number of vehicles.")
@click.option("--traffic", type=click.Choice(["fleet", "mixed"]), default="fleet",
              show_default=True,
              help="Trucks of the fleet one at a time, or mixed traffic in both lanes "
                   "(trucks, light trucks and cars, following and meeting; docs/SENSORS.md).")
@click.option("--flow", type=positive("vehicles/h", high=1e4), default=DEFAULT_FLOW_VPH,
              show_default=True, help="Mixed traffic: vehicles an hour in each lane.")
@click.option("--speedup", type=positive(), default=20.0, show_default=True,
              help="Times faster than real time.")
@click.option("--road", type=click.Choice(["smooth", "A", "B", "C"], case_sensitive=False),
              default="A", show_default=True, help="The bridge's road.")
@click.option("--seed", type=SEED, default=1, show_default=True, help="Seed of the simulation.")
@click.option("--noise", type=FILTER_NOISE, default=1.0, show_default=True,
              help="Gauge noise, microstrain RMS.")
@click.option("--ideal", is_flag=True,
              help="Perfect gauges: white noise only (default: offsets, thermal strain and "
                   "drift as a real installation has them).")
@click.option("--fault", "faults", type=FaultText(), multiple=True,
              help="A gauge's fault, GAUGE:KIND@TIME[-UNTIL][=SIZE] (s from the start), e.g. "
                   "g04:dead_zero@120; repeatable.")
@click.option("--out", "out_dir", type=OUT_DIR, default=None,
              help="Folder for the MCAP and .rrd files [default: runs/demo-<time>].")
def demo(crossings, traffic, flow, speedup, road, seed, noise, ideal, faults, out_dir):
    """A simulated bridge and the assessment node on loopback: estimates beside the truth."""
    out = Path(out_dir) if out_dir else Path("runs") / time.strftime("demo-%Y%m%d-%H%M%S")
    OUT_DIR.check(out, "--out")
    t = time.perf_counter()
    run_demo(out, crossings, speedup, road.upper() if road.lower() != "smooth" else "smooth",
             seed, noise, ideal=ideal, faults=faults, traffic=traffic, flow=flow)
    click.echo(f"demo finished in {time.perf_counter() - t:.0f} s; files in {out}/")
