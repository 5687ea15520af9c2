"""MCAP recordings: self-describing, complete, readable after a crash up to the last flush."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from assess.io.recording import Recorder, read_messages
from assess.wire import StrainBlock, decode, decode_strain, encode_strain

EXE = str(Path(sys.executable).parent / "spanwise")


def test_sensors_simulate_writes_every_stream(tmp_path):
    out = tmp_path / "run.mcap"
    p = subprocess.run([EXE, "sensors", "simulate", "--crossings", "2", "--gauges", "4",
                        "--road", "B", "--out", str(out)], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    msgs = list(read_messages(out))
    topics = {t for t, *_ in msgs}
    assert topics == {f"spanwise/bridge1/{s}" for s in ("meta", "strain", "axles", "truth",
                                                             "temperature")}
    frames = [decode_strain(d) for t, _, _, d in msgs if t.endswith("strain")]
    assert [f.seq for f in frames] == list(range(1, len(frames) + 1))
    assert all(f.strain.shape[1] == 4 for f in frames)
    truths = [decode("Truth", d) for t, _, _, d in msgs if t.endswith("truth")]
    assert len(truths) == 2 and all(tr.fdaf >= tr.daf for tr in truths)
    assert sum(t.endswith("axles") for t, *_ in msgs) == 2 * 2 * 5  # 2 trucks, 2 detectors
    # a standard MCAP reader decodes it from the schemas stored in the file alone
    with out.open("rb") as fh:
        r = make_reader(fh, decoder_factories=[DecoderFactory()])
        first = next(r.iter_decoded_messages(topics=["spanwise/bridge1/meta"]))
        assert first.decoded_message.span_m == 25.0
        assert first.schema.name == "spanwise.v1.BridgeMeta"


def test_truncated_recording_keeps_everything_flushed(tmp_path):
    path = tmp_path / "cut.mcap"
    rec = Recorder(path, flush_s=1e9)  # flush by hand only
    block = StrainBlock("b", 0, 0, 1000.0, np.ones((50, 4), np.float32))
    for k in range(30):
        rec.write("spanwise/b/strain", "StrainFrame", encode_strain(block), k * 50_000_000)
    rec.flush()
    size = path.stat().st_size
    for k in range(30, 40):
        rec.write("spanwise/b/strain", "StrainFrame", encode_strain(block), k * 50_000_000)
    rec._fh.flush()
    data = path.read_bytes()
    cut = tmp_path / "killed.mcap"
    cut.write_bytes(data[: size + (len(data) - size) // 2])  # die mid-chunk, no footer
    got = list(read_messages(cut))
    assert len(got) >= 30
    rec.close()
    assert len(list(read_messages(path))) == 40


def test_a_second_run_never_overwrites_the_first(tmp_path):
    """A restarted process (systemd, a supervisor) given the same place to record: the
    next free name, the same for every file of the run."""
    from assess.io.recording import free_name

    a, b = tmp_path / "node.mcap", tmp_path / "node.rrd"
    assert free_name(a, b) == [a, b]
    b.write_bytes(b"earlier run")
    assert free_name(a, b) == [tmp_path / "node.1.mcap", tmp_path / "node.1.rrd"]
    (tmp_path / "node.1.mcap").write_bytes(b"")
    assert free_name(a, b)[0] == tmp_path / "node.2.mcap"
    assert b.read_bytes() == b"earlier run"


def test_a_rotating_recorder_writes_complete_files_and_loses_nothing(tmp_path):
    """rotate_s = 0.2 s over about a second of writing: several files, each complete (index
    and footer), named rec.mcap, rec.1.mcap, ...; together every message once, in order."""
    import time

    from assess.io.recording import Recorder, read_messages, recording_is_complete
    from assess.wire import encode

    with Recorder(tmp_path / "rec.mcap", flush_s=0.05, rotate_s=0.2) as rec:
        for i in range(100):
            rec.write("spanwise/r/axles", "AxleEvent",
                      encode("AxleEvent", bridge="r", seq=i + 1, t_ns=i, detector="entry"), i)
            time.sleep(0.01)
    assert len(rec.paths) >= 3
    assert rec.paths[:2] == [tmp_path / "rec.mcap", tmp_path / "rec.1.mcap"]
    got = []
    for p in rec.paths:
        assert recording_is_complete(p)
        got += [t for _, _, t, _ in read_messages(p)]
    assert got == list(range(100))


def _syncs(monkeypatch):
    """Count the recorder's fsync calls (of its file and its folder) by file descriptor."""
    import os

    calls = []
    real = os.fsync

    def counted(fd):
        calls.append(fd)
        return real(fd)

    monkeypatch.setattr(os, "fsync", counted)
    return calls


@pytest.mark.parametrize("policy", ["never", "chunk", "always", 3600.0])
def test_each_fsync_policy_syncs_when_it_says_and_the_file_reads_back(tmp_path, monkeypatch,
                                                                      policy):
    """flush_s = 0: every message ends a flush. never: no sync; chunk: one per flush, plus
    the close and the new file's folder; always: one per message (each its own chunk);
    3600 s: only the close (and the folder). Each file complete, every message in it."""
    from assess.io.recording import Recorder, read_messages, recording_is_complete
    from assess.wire import encode

    calls = _syncs(monkeypatch)
    n = 20
    with Recorder(tmp_path / "f.mcap", flush_s=0.0, fsync=policy) as rec:
        for i in range(n):
            rec.write("spanwise/f/axles", "AxleEvent",
                      encode("AxleEvent", bridge="f", seq=i + 1, t_ns=i, detector="entry"), i)
    want = {"never": 0, "chunk": n + 1, "always": n + 1, 3600.0: 1}[policy]
    assert rec.syncs == want
    assert len(calls) == want + (policy != "never")  # the folder, when the file was created
    assert recording_is_complete(tmp_path / "f.mcap")
    assert [t for _, _, t, _ in read_messages(tmp_path / "f.mcap")] == list(range(n))


def test_always_writes_every_message_in_its_own_chunk_before_the_next(tmp_path):
    """fsync always: a message given to write() is in a closed chunk when write() returns
    (readable by a reader of the unfinished file: what a power cut leaves)."""
    from assess.io.recording import Recorder, read_messages
    from assess.wire import encode

    with Recorder(tmp_path / "a.mcap", fsync="always") as rec:
        for i in range(5):
            rec.write("spanwise/f/axles", "AxleEvent",
                      encode("AxleEvent", bridge="f", seq=i + 1, t_ns=i, detector="entry"), i)
            assert rec.messages_on_disk == i + 1
            assert [t for _, _, t, _ in read_messages(tmp_path / "a.mcap")] == list(range(i + 1))


@pytest.mark.parametrize("bad", ["sometimes", "", "0", "-5", "nan", "inf", "3601", "5ss", True,
                                 None, 0.0])
def test_a_bad_fsync_policy_is_one_error_naming_the_value(bad, tmp_path):
    from assess.errors import ConfigError
    from assess.io.recording import Recorder, fsync_policy

    with pytest.raises(ConfigError, match=r"fsync = .*: must be never, chunk, always, or "
                                          r"seconds between syncs .*<= 3600 s"):
        fsync_policy(bad)
    with pytest.raises(ConfigError):
        Recorder(tmp_path / "x.mcap", fsync=bad)
    assert not (tmp_path / "x.mcap").exists()


def test_fsync_policies_in_their_spellings():
    from assess.io.recording import fsync_policy

    assert fsync_policy("CHUNK") == "chunk" and fsync_policy(" never ") == "never"
    assert fsync_policy("5") == 5.0 == fsync_policy("5s") == fsync_policy(5)
    assert fsync_policy("3600") == 3600.0
