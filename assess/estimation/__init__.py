"""Pure estimation: Kalman filtering of gauge strains into the full-length moment field."""

from assess.estimation.crossing import (
    CrossingEstimate,
    axle_geometry,
    estimate_crossing,
    group_axles,
)
from assess.estimation.statespace import EstimatorModel

__all__ = ["CrossingEstimate", "EstimatorModel", "axle_geometry", "estimate_crossing",
           "group_axles"]
