"""Road profiles: ISO 8608 statistics, reproducibility, contact (Eq. 5)."""

import numpy as np
import pytest

from assess.errors import ConfigError, ProfileCoverageError
from assess.model import ArticulatedTruck, RoadProfile, iso8608_profile, simulate
from assess.model.road import ISO8608, ISO_CLASSES


def test_class_values_are_iso_geometric_means():
    assert ISO_CLASSES["A"] == pytest.approx(16e-6)
    assert ISO_CLASSES["C"] == pytest.approx(256e-6)
    assert ISO_CLASSES["H"] == pytest.approx(16e-6 * 4**7)


@pytest.mark.parametrize("cls", ["A", "C"])
def test_profile_variance_is_the_psd_integral(cls, rng):
    """Var r = int G_d dn = G_d(n0) n0^2 (1/n_min - 1/n_max) for w = 2. Over a whole FFT
    record each harmonic contributes A_k^2 / 2 exactly; on the part kept, and on a grid of
    discrete frequencies, the variance is within 10 % for a 2 km record (the lowest
    harmonics dominate and have few cycles in it)."""
    c = ISO8608
    expected = ISO_CLASSES[cls] * c.n0**2 * (1 / c.n_min - 1 / c.n_max)
    v = [np.var(iso8608_profile(cls, 0, 2000, rng).r) for _ in range(8)]
    assert np.mean(v) == pytest.approx(expected, rel=0.10)


def test_profile_reproducible_from_seed():
    a = iso8608_profile("B", -100, 50, np.random.default_rng(5))
    b = iso8608_profile("B", -100, 50, np.random.default_rng(5))
    c = iso8608_profile("B", -100, 50, np.random.default_rng(6))
    np.testing.assert_array_equal(a.r, b.r)
    assert not np.array_equal(a.r, c.r)


def test_unknown_class_named_in_error(rng):
    with pytest.raises(ConfigError, match="road class = 'Q'.*smooth or ISO 8608 classes A"):
        iso8608_profile("Q", 0, 10, rng)


def test_profile_must_cover_every_axle(beam25):
    road = RoadProfile(np.array([-5.0, 50.0]), np.zeros(2), name="short.csv")
    with pytest.raises(ProfileCoverageError, match=r"missing -15\.300 to -5\.000 m"):
        simulate(ArticulatedTruck(), beam25, 25.0, road, approach=5.0)


def test_tyres_never_pull_and_uplift_is_counted(beam25):
    """A very rough road at speed lifts wheels: forces stay >= 0 and the steps are counted."""
    road = iso8608_profile("F", -60, 40, np.random.default_rng(2))
    c = simulate(ArticulatedTruck(), beam25, 30.0, road, approach=40.0)
    assert c.result.uplift_steps > 0
    assert c.tyre_forces.min() >= 0.0
    assert np.any(c.tyre_forces == 0.0)


def test_bump_compresses_the_tyre(beam25):
    """Sign convention (Eq. 5): a step up (r > 0) raises the tyre force of the axle on it."""
    x = np.array([-45.0, -20.0, -19.99, 50.0])
    road = RoadProfile(x, np.array([0.0, 0.0, 0.01, 0.01]))
    c = simulate(ArticulatedTruck(), beam25, 10.0, road, approach=30.0)
    i = np.searchsorted(c.time, 1.0)  # front axle at -20 m after 1 s
    assert c.tyre_forces[i + 1, 0] > c.system.vehicle.static_loads[0] + 1e3
