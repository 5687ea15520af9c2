"""Engine throughput: crossings per second on this machine (not a test).

    python benchmarks/bench_engine.py [--json] [--repeats 5]

Cases (25 m beam of Table 2, the 5-axle truck of Table 1, 10 modes, dt = 5e-4 s, sections
every 0.05 m; a crossing is simulate + metrics, i.e. DAF, FDAF and COP):
- smooth: 90 km/h on a smooth road (approach 0), one crossing at a time;
- rough: 90 km/h on an ISO 8608 class A road with a 100 m approach, one at a time (the
  profile is generated once; its generation is timed separately);
- batch_1core / batch_2cores: a 101-speed sweep (50-150 km/h) on a smooth road, in
  vector-lane batches, on one process / on two processes each doing the same sweep;
- rough_batch_1core / rough_batch_2cores: 64 class A profiles at 90 km/h in batches;
- event_follow / event_meet: events of two trucks on class A lanes (one profile per lane,
  100 m run-up): the second following 1.2 s behind the first (30 m at 90 km/h), or meeting
  it from the other lane (both on the span together); their cost is quoted against the rough
  single crossing of the same run (`event_*_cost_x`, the goal 1.6).

Each figure is the median over ``--repeats`` runs measured in this one invocation; the
machine is shared, so compare ratios from one run rather than figures from different runs.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import statistics
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from assess.model import ArticulatedTruck, Settings, beam_preset, iso8608_profile, simulate  # noqa: E402
from assess.model.batch import CrossingCase, simulate_batch  # noqa: E402
from assess.model.event import Event, EventVehicle, simulate_event  # noqa: E402
from assess.model.memory import retain_freed_memory  # noqa: E402
from assess.units import kmh_to_ms  # noqa: E402

BEAM = beam_preset(25)
TRUCK = ArticulatedTruck()
SPEED = kmh_to_ms(90)
SWEEP = kmh_to_ms(np.arange(50.0, 151.0))


def _profiles(n, seed=2024):
    rng = np.random.default_rng(seed)
    return [iso8608_profile("A", -115.0, 40.0, rng) for _ in range(n)]


def _median_rate(fn, n_crossings, repeats):
    fn()  # warm-up: compiled kernels load from the cache
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return n_crossings / statistics.median(times)


def _sweep_job(_):
    simulate_batch([CrossingCase(TRUCK, float(c)) for c in SWEEP], BEAM)
    return len(SWEEP)


def _rough_job(seed):
    profs = _profiles(32, seed)
    simulate_batch([CrossingCase(TRUCK, SPEED, p) for p in profs], BEAM)
    return 32


def _two_cores(job, args, repeats):
    with mp.get_context("fork").Pool(2) as pool:
        pool.map(job, args)  # warm-up in both workers
        times = []
        n = 0
        for _ in range(repeats):
            t = time.perf_counter()
            n = sum(pool.map(job, args))
            times.append(time.perf_counter() - t)
    return n / statistics.median(times)


def _events():
    rng = np.random.default_rng(5)
    lanes = {d: iso8608_profile("A", -250.0, 80.0, rng) for d in ("forward", "backward")}
    follow = Event((EventVehicle(TRUCK, SPEED), EventVehicle(TRUCK, SPEED, front_axle=-30.0)))
    meet = Event((EventVehicle(TRUCK, SPEED), EventVehicle(TRUCK, SPEED, "backward", -5.0)))
    return lanes, follow, meet


def fdaf_error(road=None, dt=5e-4):
    """|FDAF(dt) - FDAF(dt/8)| for the benchmark case: how converged the figure is."""
    f = [simulate(TRUCK, BEAM, SPEED, road, settings=Settings(dt=h)).metrics().fdaf
         for h in (dt, dt / 8)]
    return abs(f[0] - f[1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    R = a.repeats
    retain_freed_memory()  # as a campaign's processes do (assess.model.memory)
    road = _profiles(1)[0]
    t = time.perf_counter()
    _profiles(20, 7)
    profile_ms = (time.perf_counter() - t) / 20 * 1e3
    n_single = 40
    smooth = _median_rate(lambda: [simulate(TRUCK, BEAM, SPEED).metrics()
                                   for _ in range(n_single)], n_single, R)
    rough = _median_rate(lambda: [simulate(TRUCK, BEAM, SPEED, road).metrics()
                                  for _ in range(n_single // 2)], n_single // 2, R)
    batch1 = _median_rate(lambda: _sweep_job(0), len(SWEEP), R)
    batch2 = _two_cores(_sweep_job, [0, 1], R)
    profs = _profiles(32, 11)
    rough_batch1 = _median_rate(
        lambda: simulate_batch([CrossingCase(TRUCK, SPEED, p) for p in profs], BEAM), 32, R)
    rough_batch2 = _two_cores(_rough_job, [11, 12], R)
    lanes, follow, meet = _events()
    n_ev = n_single // 2
    ev_follow = _median_rate(lambda: [simulate_event(follow, BEAM, lanes).metrics()
                                      for _ in range(n_ev)], n_ev, R)
    ev_meet = _median_rate(lambda: [simulate_event(meet, BEAM, lanes).metrics()
                                    for _ in range(n_ev)], n_ev, R)
    out = {
        "crossings_per_s_smooth": round(smooth, 1),
        "crossings_per_s_rough": round(rough, 1),
        "crossings_per_s_batch_1core": round(batch1, 1),
        "crossings_per_s_batch_2cores": round(batch2, 1),
        "crossings_per_s_rough_batch_1core": round(rough_batch1, 1),
        "crossings_per_s_rough_batch_2cores": round(rough_batch2, 1),
        "events_per_s_follow": round(ev_follow, 1),
        "events_per_s_meet": round(ev_meet, 1),
        "event_follow_cost_x": round(rough / ev_follow, 2),
        "event_meet_cost_x": round(rough / ev_meet, 2),
        "profile_generation_ms": round(profile_ms, 3),
        "fdaf_error_smooth_at_dt": fdaf_error(None),
        "fdaf_error_rough_at_dt": fdaf_error(road),
        "settings": {"span_m": 25, "speed_kmh": 90, "modes": 10, "dt_s": 5e-4,
                     "section_spacing_m": 0.05, "approach_rough_m": 100, "road_rough": "A",
                     "batch": "101 speeds 50-150 km/h, smooth", "repeats": R},
        "machine": {"cpu": platform.processor() or platform.machine(),
                    "cores": os.cpu_count(), "python": platform.python_version()},
    }
    if a.json:
        print(json.dumps(out))
        return
    for k, v in out.items():
        print(f"{k:40s} {v}")


if __name__ == "__main__":
    main()
