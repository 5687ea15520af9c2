"""Convergence study behind the default numerical settings (docs/CONVERGENCE.md).

    python benchmarks/convergence.py [--markdown]

For the 25 m beam and the 5-axle truck at 90 km/h: FDAF, DAF and COP against the time step,
the number of modes and the section spacing, on a smooth road and on ISO 8608 class A and C
roads (0.01-10 cycles/m, 100 m approach, six profiles each). Errors are against the finest
setting of each series.
"""

from __future__ import annotations

import argparse

import numpy as np

from assess.model import ArticulatedTruck, Settings, beam_preset, iso8608_profile, simulate
from assess.units import kmh_to_ms

BEAM = beam_preset(25)
TRUCK = ArticulatedTruck()
SPEED = kmh_to_ms(90)
DTS = (1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5)
MODES = (1, 2, 4, 6, 8, 10, 15, 20)
SPACINGS = (0.2, 0.1, 0.05, 0.025, 0.0125)


def _m(road, **kw):
    return simulate(TRUCK, BEAM, SPEED, road, settings=Settings(**kw)).metrics()


def roads():
    out = [("smooth", [None])]
    for cls in "AC":
        out.append((f"class {cls}", [iso8608_profile(cls, -115, 40, np.random.default_rng(s))
                                     for s in range(6)]))
    return out


def table(title, header, rows, md):
    if md:
        print(f"\n**{title}**\n")
        print("| " + " | ".join(header) + " |")
        print("|" + "---|" * len(header))
        for r in rows:
            print("| " + " | ".join(r) + " |")
    else:
        print(f"\n{title}")
        print("  ".join(f"{h:>14s}" for h in header))
        for r in rows:
            print("  ".join(f"{c:>14s}" for c in r))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", action="store_true")
    md = ap.parse_args().markdown
    for name, rs in roads():
        # time step (10 modes)
        vals = np.array([[(m.fdaf, m.daf) for m in (_m(r, dt=dt) for dt in DTS)] for r in rs])
        err = np.abs(vals - vals[:, -1:, :]).max(axis=0)  # worst profile
        rows = [(f"{dt:g}", f"{err[i, 0]:.1e}", f"{err[i, 1]:.1e}")
                for i, dt in enumerate(DTS[:-1])]
        table(f"{name}: max |error| over {len(rs)} profile(s) against dt = {DTS[-1]:g} s "
              "(10 modes)", ["dt (s)", "FDAF", "DAF"], rows, md)
        # modes (dt fine enough for 20 modes)
        vals = np.array([[(m.fdaf, m.daf, m.cop) for m in (_m(r, dt=1.25e-4, modes=N)
                                                          for N in MODES)] for r in rs])
        err = np.abs(vals - vals[:, -1:, :]).max(axis=0)
        rows = [(str(N), f"{err[i, 0]:.1e}", f"{err[i, 1]:.1e}", f"{err[i, 2]:.2f}")
                for i, N in enumerate(MODES[:-1])]
        table(f"{name}: max |error| against {MODES[-1]} modes (dt = 1.25e-4 s)",
              ["modes", "FDAF", "DAF", "COP (m)"], rows, md)
    # section spacing, smooth road and one class A profile
    for name, r in (("smooth", None),
                    ("class A", iso8608_profile("A", -115, 40, np.random.default_rng(0)))):
        ms = [_m(r, section_spacing=h) for h in SPACINGS]
        rows = [(f"{h:g}", f"{m.fdaf:.6f}", f"{abs(m.fdaf - ms[-1].fdaf):.1e}", f"{m.cop:.3f}",
                 f"{m.static_cop:.3f}") for h, m in zip(SPACINGS, ms, strict=True)]
        table(f"{name}: section spacing", ["spacing (m)", "FDAF", "|dFDAF|", "COP (m)",
                                           "static COP (m)"], rows, md)


if __name__ == "__main__":
    main()
