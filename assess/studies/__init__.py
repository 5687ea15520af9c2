"""The paper's studies as functions over the model."""

from assess.studies.speed import SweepRow, speed_sweep

__all__ = ["SweepRow", "speed_sweep"]
