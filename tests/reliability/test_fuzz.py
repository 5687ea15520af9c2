"""Property-based fuzzing of every parser: any input gives a counted rejection or a clear
ConfigError, never another exception (bounded examples, so it runs in `make test`)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from assess.errors import ConfigError
from assess.io.config import load_bridge, load_profile_csv, load_vehicle
from assess.model import beam_preset
from assess.node import NodeCounters, assessor_for, handle
from assess.wire import StrainBlock, encode, encode_strain
from replay.readers import read_csv, read_mcap

FUZZ = settings(max_examples=150, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def assessor():
    return assessor_for(beam_preset(25), [10.0, 12.5, 15.0], 0.74, 1000.0, 1.0)


def _good_frame(seq, t0_ns):
    return encode_strain(StrainBlock("f", seq, t0_ns, 1000.0, np.zeros((50, 3), np.float32)))


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(["strain", "axles", "truth", "status"]),
                          st.binary(max_size=400)), max_size=30))
def test_the_node_survives_any_bytes(assessor, msgs):
    c = NodeCounters()
    for stream, data in msgs:
        handle(assessor, c, stream, data)  # must not raise
    assert c.frames["ok"] + c.frames.rejected <= len(msgs)


@FUZZ
@given(st.binary(min_size=1, max_size=64), st.integers(0, 4000))
def test_corrupted_frames_are_rejected_or_accepted_never_a_crash(assessor, junk, at):
    good = bytearray(_good_frame(1, 0))
    at = at % len(good)
    bad = bytes(good[:at] + junk + good[at + len(junk):])
    c = NodeCounters()
    handle(assessor, c, "strain", bad)
    assert c.frames["ok"] + c.frames.rejected == 1


@FUZZ
@given(st.integers(-2**62, 2**62),
       st.one_of(st.sampled_from(["entry", "exit"]), st.text(max_size=12)),
       st.floats(allow_nan=True))
def test_axle_events_with_any_fields(assessor, t_ns, detector, x):
    """Any time and position are taken; an unknown detector is counted as rejected."""
    c = NodeCounters()
    handle(assessor, c, "axles", encode("AxleEvent", bridge="f", seq=1, t_ns=t_ns,
                                        detector=detector, x_m=x))
    assert c.axle_events == 1
    assert c.frames.rejected == (detector not in ("entry", "exit"))


@FUZZ
@given(st.binary(max_size=3000))
def test_mcap_reader_on_any_bytes(tmp_path_factory, data):
    p = tmp_path_factory.mktemp("m") / "x.mcap"
    p.write_bytes(b"\x89MCAP0\r\n" + data)
    try:
        read_mcap(p)
    except ConfigError:
        pass


@FUZZ
@given(st.text(max_size=400))
def test_csv_reader_on_any_text(tmp_path_factory, text):
    d = tmp_path_factory.mktemp("c")
    (d / "m.toml").write_text('[bridge]\nspan_m = 25.0\n[time]\ncolumn = "t_s"\n'
                              '[[channel]]\ncolumn = "SG1"\nx_m = 10.0\ndepth_m = 0.74\n')
    (d / "d.csv").write_text("t_s,SG1\n" + text)
    try:
        read_csv(d / "d.csv", d / "m.toml")
    except ConfigError:
        pass


@FUZZ
@given(st.text(max_size=300))
def test_mapping_and_toml_loaders_on_any_text(tmp_path_factory, text):
    d = tmp_path_factory.mktemp("t")
    for name in ("b.toml", "v.toml", "m.toml"):
        (d / name).write_text(text)
    (d / "d.csv").write_text("t_s,SG1\n0,1\n0.001,2\n")
    for f in (lambda: load_bridge(d / "b.toml"), lambda: load_vehicle(d / "v.toml"),
              lambda: read_csv(d / "d.csv", d / "m.toml")):
        try:
            f()
        except ConfigError:
            pass


@FUZZ
@given(st.text(max_size=300))
def test_profile_csv_on_any_text(tmp_path_factory, text):
    p = tmp_path_factory.mktemp("p") / "r.csv"
    p.write_text("x_m,r_m\n" + text)
    try:
        load_profile_csv(p)
    except ConfigError:
        pass
