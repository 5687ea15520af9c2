"""The paper's studies as campaigns of independent tasks, and their summaries.

Every study is a list of :class:`ProfileTask`: one road (the smooth road, or one random
profile of one ISO class) crossed by a list of (vehicle, speed) pairs on one beam. A task
turns into one row per crossing (:data:`ROW_FIELDS`). Studies (section of the paper):

- speed (3.3, Fig. 6): one truck, smooth road, a speed sweep;
- damping (3.3, Fig. 7): the speed sweep for several beam damping ratios;
- roughness (3.4, Figs. 8-10, Table 3): classes A, B, C x profiles x speeds, plus the smooth
  sweep, on one span;
- span (3.5, Tables 4-7): the roughness study on every span;
- fleet (4, Table 8, Figs. 11-12): Monte Carlo trucks from weigh-in-motion statistics.

Random numbers: every profile's generator is ``SeedSequence(seed, spawn_key=key)`` with a key
made of the study, span, class and profile index - the children ``SeedSequence.spawn`` makes,
addressed by their place rather than by their order - so results do not depend on the number
of workers, and a smaller campaign's profiles are the first profiles of a larger one.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from assess.errors import ConfigError, check_positive
from assess.model.batch import CrossingCase, simulate_batch
from assess.model.beam import Beam
from assess.model.road import ISO8608, ISO_CLASSES, ProfileConvention, iso8608_profile
from assess.model.settings import DEFAULT_SETTINGS, Settings
from assess.model.traffic import (
    fleet_sample,
    fleet_vehicles,
    select_heaviest,
)
from assess.model.vehicle import ArticulatedTruck
from assess.units import KN, ms_to_kmh

__all__ = [
    "ROW_FIELDS",
    "ProfileTask",
    "fleet_rng",
    "fleet_tasks",
    "roughness_tasks",
    "run_profile_task",
    "summarize",
    "sweep_tasks",
    "with_damping",
]

STUDY_KEYS = {"speed": 1, "damping": 2, "roughness": 3, "span": 3, "fleet": 5}
CLASS_INDEX = {c: i for i, c in enumerate(ISO_CLASSES)}

ROW_FIELDS = ("study", "span_m", "damping", "road", "profile", "vehicle", "gvw_kN",
              "speed_kmh", "daf", "fdaf", "cop_m", "static_cop_m", "static_max_mid_Nm",
              "static_max_Nm", "max_total_mid_Nm", "max_total_Nm", "safety_coefficient",
              "di_difference_pct", "uplift_steps")


@dataclass(frozen=True)
class ProfileTask:
    """One road on one beam crossed by ``crossings``: ((vehicle index, vehicle, speed m/s), ...)."""

    study: str
    beam: Beam
    road: str  # "smooth" or an ISO class letter
    profile: int  # index of the profile in its class (-1 on the smooth road)
    seed: int
    crossings: tuple
    approach: float | None = None
    convention: ProfileConvention = ISO8608
    settings: Settings = DEFAULT_SETTINGS

    @property
    def n_crossings(self) -> int:
        return len(self.crossings)

    def rng(self) -> np.random.Generator:
        key = (STUDY_KEYS[self.study], int(round(self.beam.span * 1000)),
               CLASS_INDEX[self.road], self.profile)
        return np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=key))


def run_profile_task(task: ProfileTask) -> list[dict]:
    """The rows of one task: generate its profile, run its crossings in vector-lane batches."""
    road = None
    approach = task.approach
    if task.road != "smooth":
        approach = 100.0 if approach is None else approach
        longest = max(v.system().length for _, v, _ in task.crossings)
        road = iso8608_profile(task.road, -approach - longest - 1.0,
                               task.beam.span + longest + 1.0, task.rng(), task.convention)
    cases = [CrossingCase(v, s, road, approach) for _, v, s in task.crossings]
    metrics = simulate_batch(cases, task.beam, task.settings)
    rows = []
    for (idx, v, speed), m in zip(task.crossings, metrics, strict=True):
        rows.append({
            "study": task.study, "span_m": task.beam.span, "damping": task.beam.damping,
            "road": task.road, "profile": task.profile, "vehicle": idx,
            "gvw_kN": round(float(v.system().gross_weight) / KN, 6),
            "speed_kmh": ms_to_kmh(speed), "daf": m.daf, "fdaf": m.fdaf, "cop_m": m.cop,
            "static_cop_m": m.static_cop, "static_max_mid_Nm": m.static_max_mid,
            "static_max_Nm": m.static_max, "max_total_mid_Nm": m.max_total_mid,
            "max_total_Nm": m.max_total, "safety_coefficient": m.safety_coefficient,
            "di_difference_pct": m.di_difference_pct, "uplift_steps": m.uplift_steps,
        })
    return rows


def _classes(classes: Iterable[str]) -> list[str]:
    out = []
    for c in classes:
        c = str(c).strip()
        if c.lower() == "smooth":
            out.append("smooth")
        elif c.upper() in ISO_CLASSES:
            out.append(c.upper())
        else:
            raise ConfigError(f"road class = {c!r}: allowed are smooth or ISO 8608 classes "
                              + ", ".join(ISO_CLASSES))
    if not out:
        raise ConfigError("classes: at least one road class is needed")
    return out


def sweep_tasks(study: str, beams: Sequence[Beam], speeds: Sequence[float], seed: int = 0,
                vehicle=None, settings: Settings = DEFAULT_SETTINGS) -> list[ProfileTask]:
    """Smooth-road speed sweeps (m/s), one task per beam (the speed and damping studies)."""
    vehicle = vehicle or ArticulatedTruck()
    if len(speeds) == 0:
        raise ConfigError("speeds: at least one speed is needed")
    for s in speeds:
        check_positive("speed", s, "m/s")
    return [ProfileTask(study, b, "smooth", -1, seed,
                        tuple((0, vehicle, float(s)) for s in speeds), settings=settings)
            for b in beams]


def roughness_tasks(beams: Sequence[Beam], classes: Iterable[str], n_profiles: int,
                    speeds: Sequence[float], seed: int = 0, approach: float | None = None,
                    convention: ProfileConvention = ISO8608, vehicle=None,
                    settings: Settings = DEFAULT_SETTINGS, study: str = "roughness"):
    """Each beam: the smooth sweep, and every profile of every class crossed at every speed."""
    if int(n_profiles) != n_profiles or n_profiles < 1:
        raise ConfigError(f"profiles = {n_profiles!r}: must be a whole number >= 1")
    vehicle = vehicle or ArticulatedTruck()
    cls = _classes(classes)
    tasks = []
    for b in beams:
        crossings = tuple((0, vehicle, float(s)) for s in speeds)
        for c in cls:
            if c == "smooth":
                tasks.append(ProfileTask(study, b, c, -1, seed, crossings, None, convention,
                                         settings))
                continue
            tasks += [ProfileTask(study, b, c, k, seed, crossings, approach, convention, settings)
                      for k in range(int(n_profiles))]
    return tasks


# -- the fleet (section 4): the sampler and the selection are the model's traffic -----------

def fleet_rng(seed: int) -> np.random.Generator:
    """The generator of the fleet sample of a campaign with this root seed."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(STUDY_KEYS["fleet"],)))


def fleet_tasks(beams: Sequence[Beam], classes: Iterable[str], n_trucks: int, n_selected: int,
                n_profiles: int, seed: int = 0, convention: ProfileConvention = ISO8608,
                approach: float | None = None, settings: Settings = DEFAULT_SETTINGS,
                base: ArticulatedTruck | None = None):
    """The Monte Carlo fleet study (section 4).

    ``n_trucks`` trucks are drawn from Table 8 (:func:`assess.model.traffic.fleet_sample`);
    on each beam the ``n_selected`` with the largest static mid-span moment are analysed
    dynamically, each at its sampled speed, on the smooth road and on ``n_profiles`` profiles
    of every class. The dynamic model is the
    Table 1 truck with m_S (and I_S in proportion) set from the sampled GVW
    (:meth:`ArticulatedTruck.with_gross_weight`); its axle loads then follow from the model's
    statics.
    """
    base = base or ArticulatedTruck()
    for name, v in (("trucks", n_trucks), ("selected", n_selected), ("profiles", n_profiles)):
        if int(v) != v or v < 1:
            raise ConfigError(f"{name} = {v!r}: must be a whole number >= 1")
    if n_selected > n_trucks:
        raise ConfigError(f"selected = {n_selected} must not exceed trucks = {n_trucks}")
    sample = fleet_sample(int(n_trucks), fleet_rng(seed))
    offsets = base.system().axle_offsets
    cls = _classes(classes)
    tasks = []
    for b in beams:
        idx = select_heaviest(sample, b.span, n_selected, offsets)
        crossings = tuple((int(i), v, s)
                          for i, (v, s) in zip(idx, fleet_vehicles(sample, idx, base),
                                               strict=True))
        for c in cls:
            if c == "smooth":
                tasks.append(ProfileTask("fleet", b, c, -1, seed, crossings, None, convention,
                                         settings))
            else:
                tasks += [ProfileTask("fleet", b, c, k, seed, crossings, approach, convention,
                                      settings) for k in range(int(n_profiles))]
    return tasks


# -- summaries -----------------------------------------------------------------------------
def summarize(rows: Sequence[dict], by: Sequence[str] = ("span_m", "road")) -> dict:
    """Mean, 95th and 99th percentiles of FDAF and DAF per group, and the DI differences.

    The paper's "95 % / 99 % confidence interval" columns are the 95th and 99th percentiles of
    the sample of crossings (docs/STUDIES.md); its "DI diff." at each statistic is
    100 (FDAF - DAF) of that statistic. The safety coefficient FDAF/DAF is summarised the
    same way.
    """
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in by), []).append(r)
    out = {}
    for key, g in sorted(groups.items(), key=lambda kv: tuple(map(str, kv[0]))):
        f = np.array([r["fdaf"] for r in g])
        d = np.array([r["daf"] for r in g])
        sc = np.array([r["safety_coefficient"] for r in g])
        s = {"n": len(g)}
        for name, fn in (("mean", np.mean), ("p95", lambda a: np.percentile(a, 95)),
                         ("p99", lambda a: np.percentile(a, 99))):
            s[f"fdaf_{name}"] = float(fn(f))
            s[f"daf_{name}"] = float(fn(d))
            s[f"di_diff_{name}"] = 100.0 * (s[f"fdaf_{name}"] - s[f"daf_{name}"])
            s[f"safety_{name}"] = float(fn(sc))
        s["cop_mean"] = float(np.mean([r["cop_m"] for r in g]))
        s["cop_sd"] = float(np.std([r["cop_m"] for r in g]))
        s["uplift_crossings"] = int(sum(r["uplift_steps"] > 0 for r in g))
        out[key] = s
    return out


def with_damping(beam: Beam, ratios: Sequence[float]) -> list[Beam]:
    """Copies of ``beam`` with each damping ratio (the damping study)."""
    return [replace(beam, damping=float(z), name=f"{beam.name} zeta {100 * z:g} %")
            for z in ratios]

