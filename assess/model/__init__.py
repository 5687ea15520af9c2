"""The paper's vehicle-bridge interaction model: pure numpy/scipy (and numba) physics."""

from assess.model.beam import BEAM_PRESETS, Beam, beam_preset
from assess.model.crossing import (
    Crossing,
    CrossingMetrics,
    StaticSummary,
    simulate,
    static_summary,
)
from assess.model.road import ISO8608, ProfileConvention, RoadProfile, iso8608_profile, smooth_road
from assess.model.settings import DEFAULT_SETTINGS, Settings
from assess.model.vehicle import (
    ArticulatedTruck,
    MovingForce,
    QuarterCar,
    RigidVehicle,
    VehicleSystem,
)

__all__ = [
    "BEAM_PRESETS",
    "DEFAULT_SETTINGS",
    "ISO8608",
    "ArticulatedTruck",
    "Beam",
    "Crossing",
    "CrossingMetrics",
    "MovingForce",
    "ProfileConvention",
    "QuarterCar",
    "RigidVehicle",
    "RoadProfile",
    "Settings",
    "StaticSummary",
    "VehicleSystem",
    "beam_preset",
    "iso8608_profile",
    "simulate",
    "smooth_road",
    "static_summary",
]
