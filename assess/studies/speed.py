"""The speed study (section 3.3, Fig. 6): DAF, FDAF and COP against vehicle speed."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from assess.errors import ConfigError
from assess.model.batch import CrossingCase, lane_chunks, simulate_batch
from assess.model.beam import Beam
from assess.model.road import RoadProfile
from assess.model.settings import DEFAULT_SETTINGS, Settings

__all__ = ["SweepRow", "parse_speed_range", "speed_sweep"]


@dataclass(frozen=True)
class SweepRow:
    speed: float  # m/s
    daf: float
    fdaf: float
    cop: float  # m
    safety_coefficient: float
    di_difference_pct: float
    uplift_steps: int


def parse_speed_range(text: str) -> np.ndarray:
    """'start:stop:step' (inclusive of stop), or a comma list, in the caller's unit."""
    try:
        parts = [float(p) for p in text.split(":" if ":" in text else ",")]
    except ValueError:
        parts = []
    if not parts or (":" in text and len(parts) != 3):
        raise ConfigError(f"speeds = {text!r}: expected start:stop:step or a comma-separated list")
    if ":" not in text:
        return np.array(parts)
    start, stop, step = parts
    if step <= 0 or stop < start:
        raise ConfigError(f"speeds = {text!r}: need start <= stop and step > 0 (start:stop:step)")
    n = int(np.floor((stop - start) / step + 1e-9)) + 1
    return start + step * np.arange(n)


def speed_sweep(
    vehicle,
    beam: Beam,
    speeds: Sequence[float],
    road: RoadProfile | None = None,
    approach: float | None = None,
    settings: Settings = DEFAULT_SETTINGS,
    progress: Callable[[int], None] | None = None,
) -> list[SweepRow]:
    """One crossing per speed (m/s) over the same road; rows in the order of ``speeds``."""
    speeds = np.asarray(speeds, dtype=float)
    if speeds.size == 0:
        raise ConfigError("speeds: at least one speed is needed")
    rows = []
    # batches of crossings side by side in the vector lanes (assess.model.batch)
    for part in lane_chunks(speeds.size):
        chunk = speeds[part]
        cases = [CrossingCase(vehicle, float(c), road, approach) for c in chunk]
        for c, m in zip(chunk, simulate_batch(cases, beam, settings), strict=True):
            rows.append(SweepRow(float(c), m.daf, m.fdaf, m.cop, m.safety_coefficient,
                                 m.di_difference_pct, m.uplift_steps))
        if progress is not None:
            progress(len(chunk))
    return rows
