"""Crossings, speed and axles from the strains alone (no axle detectors)."""

import numpy as np
import pytest

from assess.errors import ConfigError
from assess.estimation import EstimatorModel, find_events, identify_axles
from assess.estimation.online import OnlineAssessor
from sensors.simulator import record_arrays


@pytest.fixture(scope="module")
def record(make_bridge):
    b, g, sim = make_bridge("d", 6, seed=41, gauges=7)
    events = list(sim.events())
    return b, g, events, record_arrays(events)


def test_every_truck_is_one_event(record):
    b, g, _, (t, y, entry, exit_, truths) = record
    ev = find_events(t, y, 3e-6)
    assert len(ev) == len(truths)
    for (a, z), tr in zip(ev, truths, strict=True):
        # the event lies inside the truck's time on the span
        assert tr["t_enter_ns"] * 1e-9 - 0.05 <= a <= z <= tr["t_exit_ns"] * 1e-9 + 0.05


def test_speed_and_weight_from_the_strains(record):
    """Gauges over 8 m of the middle third only: the static fit's speed is within 6 % (it
    runs 1-5 % fast: the beam's inertia delays the response the fit reads as static; see
    docs/ACCURACY.md) and the fitted loads sum to the gross weight within 12 %."""
    b, g, _, (t, y, entry, exit_, truths) = record
    for ev, tr in zip(find_events(t, y, 3e-6), truths, strict=True):
        f = identify_axles(t, y, g.positions, g.depth, b.span, b.flexural_rigidity, ev)
        assert f.speed == pytest.approx(tr["speed_ms"], rel=0.06)
        assert f.loads.sum() == pytest.approx(tr["gvw_N"], rel=0.12)
        assert 2 <= f.entry_s.size <= 7
        np.testing.assert_allclose(f.exit_s - f.entry_s, b.span / f.speed)


def test_the_running_assessment_without_detectors(record):
    b, g, events, (_, _, _, _, truths) = record
    a = OnlineAssessor(EstimatorModel(b, g.positions, g.depth), g.sample_rate, 1e-6,
                       detectors=False)
    out = []
    for kind, it in events:
        if kind == "strain":
            out += a.add_strain(it.t0_ns * 1e-9, it.strain)
    assert len(out) == len(truths) - 1, "the last waits for more record..."
    out += a.finish()
    assert len(out) == len(truths) and all(r.detection == "strain" for r in out), \
        "...until the stream ends"
    with pytest.raises(ConfigError, match="speed range"):
        identify_axles(np.arange(10) / 1e3, np.zeros((10, 7)), g.positions, g.depth, b.span,
                       b.flexural_rigidity, (0.0, 0.01), speed_range=(20.0, 10.0))
