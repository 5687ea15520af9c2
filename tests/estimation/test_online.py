"""The running assessment: crossings found as the streams arrive, independent of how the
strain and axle streams interleave; gaps, restarts and the characteristic values."""

import concurrent.futures

import numpy as np
import pytest

from assess.estimation import EstimatorModel, characteristic_values
from assess.estimation.online import OnlineAssessor


@pytest.fixture(scope="module")
def stream(make_bridge):
    b, g, sim = make_bridge("o", 3, seed=31)
    events = list(sim.events())
    return b, g, events


def _assessor(b, g, **kw):
    return OnlineAssessor(EstimatorModel(b, g.positions, g.depth), g.sample_rate, 1e-6, **kw)


def _feed(a, items):
    out = []
    for kind, it in items:
        if kind == "strain":
            out += a.add_strain(it.t0_ns * 1e-9, it.strain)
        elif kind == "axle":
            out += a.add_axle(it.t_ns * 1e-9, it.detector)
    return out


def test_every_crossing_once_whatever_the_interleaving(stream, rng):
    """Axle events early (as the simulation makes them) or late (after all the strain):
    the same three crossings with bit-identical results."""
    b, g, events = stream
    early = _feed(_assessor(b, g), events)
    strains = [e for e in events if e[0] == "strain"]
    axles = [e for e in events if e[0] == "axle"]
    late = _feed(_assessor(b, g), strains[:-1] + axles + strains[-1:])
    first = OnlineAssessor(EstimatorModel(b, g.positions, g.depth), g.sample_rate, 1e-6)
    before = []  # every passage before the first frame (seen live under load), generation 0
    for _, ax in axles:
        before += first.add_axle(ax.t_ns * 1e-9, ax.detector, 0)
    for _, st in strains:
        before += first.add_strain(st.t0_ns * 1e-9, st.strain, 0)
    truths = [e for k, e in events if k == "truth"]
    assert len(early) == len(late) == len(before) == len(truths) == 3
    for r1, r2, r3, tr in zip(early, late, before, truths, strict=True):
        assert r1.estimate.fdaf == r2.estimate.fdaf == r3.estimate.fdaf
        assert r1.estimate.fdaf == pytest.approx(tr["fdaf"], abs=0.02)


def test_lost_frames_become_missing_samples(stream):
    """Dropping every 7th frame: counted as missing samples, the crossings still found and
    within 0.03 of the true FDAF (fewer samples; the filter bridges the gaps)."""
    b, g, events = stream
    a = _assessor(b, g)
    kept, dropped, k = [], 0, 0
    for e in events:
        if e[0] == "strain":
            k += 1
            if k % 7 == 0:
                dropped += e[1].strain.shape[0]
                continue
        kept.append(e)
    res = _feed(a, kept)
    assert a.counters["missing_samples"] == dropped
    truths = [e for kk, e in events if kk == "truth"]
    assert len(res) == 3
    for r, tr in zip(res, truths, strict=True):
        assert r.estimate.fdaf == pytest.approx(tr["fdaf"], abs=0.03)


def test_a_restarted_sensor_starts_a_new_record(stream):
    """The record going back in time (a sensor restarted with its clock at 0) is counted
    and the crossings after it are assessed from the new record alone."""
    b, g, events = stream
    a = _assessor(b, g)
    first = _feed(a, events)
    again = _feed(a, events)
    assert a.counters["restarts"] == 1
    assert len(first) == len(again) == 3
    assert [r.crossing for r in again] == [3, 4, 5]
    assert again[0].estimate.fdaf == first[0].estimate.fdaf


def test_characteristic_values_and_their_sampling_uncertainty():
    """Normal samples: the 90 % bootstrap interval of the mean and of the 95 % quantile holds
    the population value in 80-98 % of 60 repetitions (nominal 90 %; bootstrap percentile
    intervals undercover a little for n = 50, hence the wide band)."""
    from scipy.stats import norm

    r = np.random.default_rng(5)
    hit_mean = hit_q95 = 0
    for _ in range(60):
        x = r.normal(1.03, 0.01, 50)
        c = characteristic_values(x, resamples=400, rng=r)
        assert c["q95"].value == np.quantile(x, 0.95)
        hit_mean += c["mean"].low <= 1.03 <= c["mean"].high
        hit_q95 += c["q95"].low <= 1.03 + 0.01 * norm.ppf(0.95) <= c["q95"].high
    assert 0.80 <= hit_mean / 60 <= 0.98
    assert 0.70 <= hit_q95 / 60 <= 0.98
    one = characteristic_values([1.02])
    assert one["mean"].value == 1.02 and np.isnan(one["mean"].low)


def test_passages_of_the_last_run_after_the_restart_still_count(stream):
    """The streams need not keep their order across a restart (seen live under load): the
    last truck's exit passages of run 0 arrive after run 1's first frames. The old run's
    record is kept aside for them, so all six crossings are assessed, the late one with its
    own run's strain (bit for bit as in order)."""
    b, g, events = stream
    in_order = _assessor(b, g)
    ref = []
    for gen in (0, 1):
        for kind, it in events:
            if kind == "strain":
                ref += in_order.add_strain(it.t0_ns * 1e-9, it.strain, gen)
            elif kind == "axle":
                ref += in_order.add_axle(it.t_ns * 1e-9, it.detector, gen)
    a = _assessor(b, g)
    exits = [i for i, (k, it) in enumerate(events) if k == "axle" and it.detector == "exit"]
    held = exits[-3:]  # the last truck's last three exits
    out = []
    for gen in (0, 1):
        for i, (kind, it) in enumerate(events):
            if gen == 0 and i in held:
                continue
            if kind == "strain":
                out += a.add_strain(it.t0_ns * 1e-9, it.strain, gen)
                if gen == 1 and it.seq == 1:  # the new run has begun: the old passages come
                    for j in held:
                        out += a.add_axle(events[j][1].t_ns * 1e-9, "exit", 0)
            elif kind == "axle":
                out += a.add_axle(it.t_ns * 1e-9, it.detector, gen)
    assert a.counters["restarts"] == 1 and a.counters["late_axles"] == 0
    assert len(out) == len(ref) == 6
    assert sorted(r.estimate.fdaf for r in out) == sorted(r.estimate.fdaf for r in ref)


def test_memory_is_bounded_however_long_the_stream(stream):
    """A window of 2 events: the assessor keeps the latest two (FDAF, FDAF/DAF, vehicles)
    and no result, and the characteristic values are those of the latest two (the
    bootstrap's work per crossing stays bounded)."""
    b, g, events = stream
    a = OnlineAssessor(EstimatorModel(b, g.positions, g.depth), g.sample_rate, 1e-6,
                       window=2)
    res = _feed(a, events)
    assert len(res) == 3 and not hasattr(a, "results")
    assert list(a.history) == [(r.estimate.fdaf, r.estimate.safety_coefficient, 1)
                               for r in res[1:]]
    # an estimate holds its own arrays, not views that would keep the filter run alive
    e = res[0].estimate
    for v in (e.static_loads, e.axle_offsets, e.times, e.moment_at_max, e.fitted_strain):
        assert v.base is None
    assert res[2].characteristic["fdaf.mean"].value == pytest.approx(
        (res[1].estimate.fdaf + res[2].estimate.fdaf) / 2, rel=1e-12)
    with pytest.raises(ValueError, match="window"):
        OnlineAssessor(EstimatorModel(b, g.positions, g.depth), g.sample_rate, 1e-6, window=0)


class _Inline(concurrent.futures.Executor):
    """Runs what is submitted at once, and counts it."""

    def __init__(self):
        self.calls = 0

    def submit(self, fn, /, *args, **kwargs):
        self.calls += 1
        f = concurrent.futures.Future()
        f.set_result(fn(*args, **kwargs))
        return f


def test_an_event_is_estimated_once_before_it_closes(stream):
    """The estimate is made once the event's strain is in, while another vehicle could still
    join it, and used when it closes (each event estimated exactly once on clean data, the
    results the same as in line); the frame that closes the event has no estimate left to
    make."""
    b, g, events = stream
    ex = _Inline()
    a = _assessor(b, g, estimates=ex)
    closing = []  # the estimates made while the frame that closed an event was assessed
    out = []
    for kind, it in events:
        before = ex.calls
        got = (a.add_strain(it.t0_ns * 1e-9, it.strain) if kind == "strain" else
               a.add_axle(it.t_ns * 1e-9, it.detector) if kind == "axle" else [])
        if got:
            closing.append(ex.calls - before)
        out += got
    inline = _feed(_assessor(b, g), events)
    assert len(out) == len(inline) == 3 and ex.calls == 3
    assert closing == [0, 0, 0]
    for r1, r2 in zip(out, inline, strict=True):
        assert r1.estimate.fdaf == r2.estimate.fdaf and r1.crossing == r2.crossing
