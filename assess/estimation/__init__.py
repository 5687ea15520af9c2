"""Pure estimation: Kalman filtering of gauge strains into the full-length moment field."""

from assess.estimation.characteristic import Characteristic, characteristic_values
from assess.estimation.crossing import (
    CrossingEstimate,
    axle_geometry,
    estimate_crossing,
    group_axles,
)
from assess.estimation.detection import AxleFit, find_events, identify_axles
from assess.estimation.statespace import EstimatorModel

__all__ = ["AxleFit", "Characteristic", "CrossingEstimate", "EstimatorModel", "axle_geometry",
           "characteristic_values", "estimate_crossing", "find_events", "group_axles",
           "identify_axles"]
