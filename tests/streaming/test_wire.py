"""The wire codec: round trips, and bad frames rejected with a reason, never a crash."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assess.wire import (
    SCHEMA_VERSION,
    FrameCounters,
    StrainBlock,
    WireError,
    decode,
    decode_strain,
    encode,
    encode_strain,
    message_class,
)


def test_strain_round_trip_is_exact(rng):
    b = StrainBlock("b1", 7, 1_700_000_000_000_000_000, 1000.0,
                    (rng.normal(0, 1e-5, (50, 16))).astype(np.float32), 3)
    r = decode_strain(encode_strain(b))
    assert (r.bridge, r.seq, r.t0_ns, r.sample_rate_hz, r.dropped_before) == ("b1", 7,
                                                                              b.t0_ns, 1000.0, 3)
    np.testing.assert_array_equal(r.strain, b.strain)
    assert r.times_ns()[1] - r.times_ns()[0] == 1_000_000


def test_nan_samples_survive_the_wire():
    s = np.ones((4, 2), np.float32)
    s[1, 0] = np.nan
    r = decode_strain(encode_strain(StrainBlock("b", 1, 0, 100.0, s)))
    assert np.isnan(r.strain[1, 0]) and r.strain[0, 0] == 1


def test_truth_of_a_vehicle_in_an_event_round_trips():
    """The event fields appended to Truth (the load event's, then its factors): their values
    survive, and the fields before them keep their numbers (a Truth from before still
    decodes to the same values)."""
    fields = {"bridge": "b", "crossing": 7, "t_enter_ns": 12, "t_exit_ns": 99, "speed_ms": 19.5,
              "axle_loads_N": [1.0, 2.0], "daf": 1.05, "fdaf": 1.1, "vehicle": "car",
              "uplift_steps": 3, "gauge_zero_ue": [0.5], "gauge_faults": ["g01:dead"],
              "event": 3, "lane": "backward", "event_vehicles": 2, "event_crossings": [6, 7],
              "alone": True, "event_daf": 1.02, "event_fdaf": 1.07, "event_cop_m": 11.5,
              "event_safety_coefficient": 1.049, "event_static_max_mid_Nm": 2.5e6,
              "event_max_total_Nm": 2.7e6}
    m = decode("Truth", encode("Truth", **fields))
    for k, v in fields.items():
        assert (list(getattr(m, k)) if isinstance(v, list) else getattr(m, k)) == v, k
    names = [f.name for f in message_class("Truth").DESCRIPTOR.fields]
    assert names[-11:-6] == ["event", "lane", "event_vehicles", "event_crossings", "alone"]
    assert names[-6:] == ["event_daf", "event_fdaf", "event_cop_m", "event_safety_coefficient",
                          "event_static_max_mid_Nm", "event_max_total_Nm"]
    assert [f.number for f in message_class("Truth").DESCRIPTOR.fields] == list(
        range(1, len(names) + 1))
    assert names.index("gauge_faults") == 21  # field 22, as before the event fields


def test_every_message_round_trips():
    for name, fields in [("AxleEvent", {"bridge": "b", "t_ns": 5, "detector": "entry"}),
                         ("Truth", {"bridge": "b", "fdaf": 1.07, "axle_loads_N": [1.0, 2.0]}),
                         ("Status", {"process": "x", "counter_names": ["a"],
                                     "counter_values": [3]}),
                         ("BridgeMeta", {"bridge": "b", "gauge_x_m": [10.0, 12.5]})]:
        m = decode(name, encode(name, **fields))
        assert m.version == SCHEMA_VERSION
        for k, v in fields.items():
            assert list(getattr(m, k)) == v if isinstance(v, list) else getattr(m, k) == v


@pytest.mark.parametrize("make, kind", [
    (lambda: message_class("StrainFrame")(version=SCHEMA_VERSION + 1, n_samples=1, n_gauges=1,
                                          strain=[0.0], sample_rate_hz=1.0), "version"),
    (lambda: message_class("StrainFrame")(version=SCHEMA_VERSION, n_samples=2, n_gauges=2,
                                          strain=[0.0] * 3, sample_rate_hz=1.0), "size"),
    (lambda: message_class("StrainFrame")(version=SCHEMA_VERSION, n_samples=0, n_gauges=2,
                                          sample_rate_hz=1.0), "shape"),
    (lambda: message_class("StrainFrame")(version=SCHEMA_VERSION, n_samples=1, n_gauges=1,
                                          strain=[0.0], sample_rate_hz=0.0), "shape"),
])
def test_bad_frames_are_rejected_with_their_reason(make, kind):
    c = FrameCounters()
    with pytest.raises(WireError) as e:
        decode_strain(make().SerializeToString())
    assert e.value.kind == kind
    c.reject(e.value)
    assert c.rejected == 1 and c[kind] == 1


def test_wrong_gauge_count_for_the_bridge():
    data = encode_strain(StrainBlock("b", 1, 0, 100.0, np.zeros((3, 4), np.float32)))
    with pytest.raises(WireError, match="4 gauges, the bridge has 7"):
        decode_strain(data, n_gauges=7)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=2000))
def test_random_bytes_never_crash_the_decoder(data):
    try:
        b = decode_strain(data)
    except WireError:
        return
    assert b.strain.ndim == 2
