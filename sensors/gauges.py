"""Strain-gauge arrays: where the gauges are and what they read (pure).

A gauge at section x_g, a distance z below the neutral axis, reads the bending strain of the
bottom fibre there: eps = M(x_g, t) z / (E J), sagging (positive M) stretching it.

The neutral-axis distance is a bridge parameter (``Beam.neutral_axis_depth``); when a beam
does not give one, :func:`neutral_axis_depth` derives it from the equivalent solid
rectangular concrete section with the beam's mass and inertia: mu = rho b h and
J = b h^3 / 12 give h = sqrt(12 J rho / mu), z = h / 2, with rho = 2400 kg/m^3. For the
paper's beams: 15 m 0.37 m, 25 m 0.74 m, 35 m 1.06 m, 70 m 2.14 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from assess.errors import ConfigError, check_positive
from assess.model.beam import Beam

__all__ = ["CONCRETE_DENSITY", "GaugeArray", "default_layout", "neutral_axis_depth", "strain"]

CONCRETE_DENSITY = 2400.0  # kg/m^3


def neutral_axis_depth(beam: Beam) -> float:
    """z, m: the beam's own value, or that of its equivalent solid concrete rectangle."""
    if beam.neutral_axis_depth is not None:
        return float(beam.neutral_axis_depth)
    return 0.5 * math.sqrt(12.0 * beam.inertia * CONCRETE_DENSITY / beam.mass_per_length)


@dataclass(frozen=True)
class GaugeArray:
    """Gauges at ``positions`` (m from the left support), ``depth`` m below the neutral axis,
    sampled at ``sample_rate`` Hz. They report strain as a plain ratio; ``gauge_factor`` is the
    foil gauges' (bridge voltage per strain, for a logger that records volts)."""

    positions: tuple[float, ...]
    depth: float
    sample_rate: float = 1000.0
    names: tuple[str, ...] = ()
    gauge_factor: float = 2.0

    def __post_init__(self) -> None:
        if len(self.positions) == 0:
            raise ConfigError("gauges: at least one gauge position is needed")
        check_positive("gauge depth", self.depth, "m")
        check_positive("sample rate", self.sample_rate, "Hz")
        check_positive("gauge factor", self.gauge_factor, "")
        names = self.names or tuple(f"g{k + 1:02d}" for k in range(len(self.positions)))
        if len(names) != len(self.positions):
            raise ConfigError(f"gauges: {len(names)} names for {len(self.positions)} positions")
        object.__setattr__(self, "names", tuple(names))
        object.__setattr__(self, "positions", tuple(float(p) for p in self.positions))

    @property
    def n(self) -> int:
        return len(self.positions)

    @property
    def x(self) -> np.ndarray:
        return np.asarray(self.positions)

    def check_on(self, beam: Beam) -> None:
        """Every gauge strictly inside the span (a gauge on a support reads nothing)."""
        for name, p in zip(self.names, self.positions, strict=True):
            if not 0.0 < p < beam.span:
                raise ConfigError(f"gauge {name} at x = {p:g} m: must lie inside the span "
                                  f"(0 to {beam.span:g} m)")


def default_layout(beam: Beam, n: int = 7, sample_rate: float = 1000.0) -> GaugeArray:
    """``n`` gauges evenly over the second third of the span [L/3, 2L/3] (the paper's advice);
    for odd ``n`` the middle one is at mid-span."""
    if int(n) != n or n < 1:
        raise ConfigError(f"gauges = {n!r}: must be a whole number >= 1")
    L = beam.span
    pos = (L / 2,) if n == 1 else tuple(np.linspace(L / 3, 2 * L / 3, int(n)))
    return GaugeArray(pos, neutral_axis_depth(beam), sample_rate)


def strain(moment: np.ndarray, beam: Beam, depth: float) -> np.ndarray:
    """eps = M z / (E J): bottom-fibre strain (plain ratio) from moment (N m)."""
    return np.asarray(moment) * (depth / beam.flexural_rigidity)
