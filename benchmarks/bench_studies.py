"""Campaign throughput: Table 3 at the paper's scale, and a Dask cluster against the pool.

    python benchmarks/bench_studies.py [--json] [--table3] [--dask]

--table3  the roughness study of Table 3 as the paper ran it: 25 m, classes A, B, C,
          200 profiles each, 101 speeds (50-150 km/h) = 60,600 crossings, on a local pool
          of all cores.
--dask    a medium campaign (25 m, class A, 32 profiles x 21 speeds = 672 crossings) on the
          local pool (2 processes), serially, and on a Dask LocalCluster (127.0.0.1) of 1 and
          2 workers; and the per-task overhead of Dask from 200 one-crossing tasks.
Default: both.
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from assess.model import beam_preset  # noqa: E402
from assess.model.road import CANTERO2009  # noqa: E402
from assess.studies.campaigns import roughness_tasks  # noqa: E402
from assess.studies.paper import run_campaign  # noqa: E402
from assess.units import kmh_to_ms  # noqa: E402


def _time(fn):
    t = time.perf_counter()
    rows = fn()
    return time.perf_counter() - t, len(rows)


def table3():
    tasks = roughness_tasks([beam_preset(25)], "ABC", 200,
                            [kmh_to_ms(v) for v in range(50, 151)], seed=0,
                            convention=CANTERO2009)
    s, n = _time(lambda: run_campaign(tasks))
    return {"table3_crossings": n, "table3_seconds": round(s, 1),
            "table3_crossings_per_s": round(n / s, 1), "workers": os.cpu_count()}


def dask_scaling():
    from distributed import Client, LocalCluster

    speeds = [kmh_to_ms(v) for v in range(50, 151, 5)]
    tasks = roughness_tasks([beam_preset(25)], "A", 32, speeds, seed=1, convention=CANTERO2009)
    tiny = roughness_tasks([beam_preset(25)], "A", 200, speeds[:1], seed=2,
                           convention=CANTERO2009)
    run_campaign(tasks[:2], workers=1)  # load the compiled kernels
    out = {}
    s, n = _time(lambda: run_campaign(tasks, workers=1))
    out["serial_crossings_per_s"] = round(n / s, 1)
    s, n = _time(lambda: run_campaign(tasks, workers=2))
    out["pool2_crossings_per_s"] = round(n / s, 1)
    s_tiny_serial, _ = _time(lambda: run_campaign(tiny, workers=1))
    for w in (1, 2):
        with LocalCluster(n_workers=w, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None, worker_dashboard_address=None) as cl, \
                Client(cl) as client:
            client.run(lambda: run_campaign(tasks[:1], workers=1) and None)  # warm workers
            s, n = _time(lambda: run_campaign(tasks, scheduler=cl.scheduler_address))
            out[f"dask{w}_crossings_per_s"] = round(n / s, 1)
            if w == 1:
                s_tiny, _ = _time(lambda: run_campaign(tiny, scheduler=cl.scheduler_address))
                out["dask_overhead_ms_per_task"] = round((s_tiny - s_tiny_serial) / len(tiny)
                                                         * 1e3, 2)
    out["campaign_crossings"] = sum(t.n_crossings for t in tasks)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--table3", action="store_true")
    ap.add_argument("--dask", action="store_true")
    a = ap.parse_args()
    both = not (a.table3 or a.dask)
    out = {}
    if a.dask or both:
        out.update(dask_scaling())
    if a.table3 or both:
        out.update(table3())
    if a.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:32s} {v}")


if __name__ == "__main__":
    main()
