"""Bad input: errors that name the parameter, the value, the unit and what is allowed."""

import pytest

from assess.errors import ConfigError
from assess.model import ArticulatedTruck, Beam, Settings, beam_preset, simulate


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Beam(-25.0, 18358.0), r"span = -25 m: must be a finite number > 0"),
        (lambda: Beam(25.0, -1.0), r"mass per length = -1 kg/m"),
        (lambda: Beam(25.0, 18358.0, damping=-0.1), r"damping ratio = -0.1: must be between"),
        (lambda: Beam(25.0, 18358.0, inertia=0.0), r"inertia = 0 m\^4"),
        (lambda: ArticulatedTruck(m_S=-5.0), r"vehicle.m_S = -5 kg"),
        (lambda: ArticulatedTruck(k_t1=0.0), r"vehicle.k_t1 = 0 N/m"),
        (lambda: beam_preset(30), r"span = 30 m has no preset beam: presets are 15, 25, 35, 70"),
        (lambda: Settings(modes=0), r"modes = 0: must be a whole number from 1 to 200"),
        (lambda: Settings(dt=-1e-3), r"dt = -0.001 s"),
        (lambda: simulate(ArticulatedTruck(), beam_preset(25), -3.0), r"speed = -3 m/s"),
        (lambda: simulate(ArticulatedTruck(), beam_preset(25), 25.0, settings=Settings(dt=0.01)),
         r"dt = 0.01 s is too coarse for mode 10 \(f = 409.2 Hz\): need dt <= 0.00122 s"),
    ],
)
def test_clear_errors(make, match):
    with pytest.raises(ConfigError, match=match):
        make()
