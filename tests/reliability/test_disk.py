"""A full disk under the recorder: one clear error naming the file, the cause and how many
messages are on disk; what was written stays readable and recovers to another disk.

A real full disk without mounting one: the writer runs in a child process whose file-size
limit (RLIMIT_FSIZE, SIGXFSZ ignored) makes every write past it fail with EFBIG, exactly as
a full disk fails with ENOSPC. /dev/full gives the ENOSPC path itself.
"""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from assess.errors import RecordingError
from assess.io.recording import Recorder, read_messages, recording_is_complete, recover
from assess.io.zenoh_session import free_port
from assess.wire import decode_strain

EXE = str(Path(sys.executable).parent / "spanwise")
LIMIT = 250_000  # bytes: a few 1 s chunks of a 5-gauge stream (about 80 kB/s)

# run argv[2:] with a file-size limit of argv[1] bytes: writes past it fail with EFBIG
WRAPPER = """\
import os, resource, signal, sys
limit = int(sys.argv[1])
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
os.execv(sys.argv[2], sys.argv[2:])
"""

# a Recorder filling a limited file: frames in chunks of 10 (a flush after every 10th)
WRITER = """\
import json, sys
from pathlib import Path
import numpy as np
from assess.errors import RecordingError
from assess.io.recording import Recorder
from assess.wire import StrainBlock, encode_strain

path = Path(sys.argv[1])
rng = np.random.default_rng(0)
rec, first = None, None
try:
    with Recorder(path, flush_s=1e9) as rec:
        for k in range(1, 100_000):
            block = StrainBlock("b", k, k * 50_000_000, 1000.0,
                                rng.normal(0, 50, (50, 4)).astype(np.float32))
            rec.write("spanwise/b/strain", "StrainFrame", encode_strain(block),
                      k * 50_000_000)
            if k % 10 == 0:
                rec.flush()
except RecordingError as exc:
    first = exc
assert first is not None and rec.error is first, "the with block raised the first error"
size = path.stat().st_size
again = []
for call in (lambda: rec.write("spanwise/b/strain", "StrainFrame", b"x", 0), rec.flush):
    try:
        call()
    except RecordingError as exc:
        again.append(str(exc))
rec.close()  # quiet after the failure
rec.close()
print(json.dumps({"error": str(first), "errno": first.errno, "messages": first.messages,
                  "on_disk": first.messages_on_disk, "again": again,
                  "grew": path.stat().st_size - size}))
"""


def _limited(limit, *argv):
    return [sys.executable, "-c", WRAPPER, str(limit), *argv]


def _strain_seqs(msgs):
    return [decode_strain(d).seq for topic, _, _, d in msgs if topic.endswith("/strain")]


def _kept(n, k):
    """How the error says that k of n messages are on disk."""
    return (f"after {n} messages; "
            + (f"all {k} are on disk but the file is not finished" if k == n else
               f"the first {k} are on disk"))


def _one_line(stderr):
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert "Traceback" not in stderr, stderr
    assert len(lines) == 1, stderr
    return lines[0]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_dev_full_is_a_clear_error_at_once():
    with pytest.raises(RecordingError) as ei:
        Recorder("/dev/full", metadata={"bridge": "b"})
    msg = str(ei.value)
    assert msg == ("recording /dev/full: disk full (No space left on device) after 0 messages;"
                   " nothing is on disk")
    assert ei.value.messages == ei.value.messages_on_disk == 0


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full")
def test_record_cli_onto_dev_full_is_one_line_exit_2():
    r = subprocess.run([EXE, "record", "--name", "b", "--connect",
                        f"tcp/127.0.0.1:{free_port()}", "--out", "/dev/full", "--seconds", "5"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert _one_line(r.stderr) == ("spanwise: error: recording /dev/full: disk full (No space "
                                   "left on device) after 0 messages; nothing is on disk")


def test_a_recorder_past_the_size_limit_stops_with_what_is_on_disk(tmp_path):
    f = tmp_path / "cut.mcap"
    r = subprocess.run(_limited(LIMIT, sys.executable, "-c", WRITER, str(f)),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got["errno"] == 27  # EFBIG
    n, k = got["messages"], got["on_disk"]
    assert got["error"] == (f"recording {f}: file size limit reached (File too large) "
                            + _kept(n, k))
    assert got["again"] == [got["error"]] * 2, "refuses to write on, same error"
    assert got["grew"] == 0
    assert f.stat().st_size <= LIMIT
    assert 100 < k <= n and k % 10 == 0  # complete chunks only
    msgs = list(read_messages(f))
    assert not recording_is_complete(f)
    assert len(msgs) == k, "exactly what the error said is on disk"
    assert _strain_seqs(msgs) == list(range(1, k + 1))
    assert recover(f, tmp_path / "ok.mcap") == k
    assert recording_is_complete(tmp_path / "ok.mcap")
    assert _strain_seqs(read_messages(tmp_path / "ok.mcap")) == list(range(1, k + 1))


def test_spanwise_record_on_a_full_disk(tmp_path):
    port = free_port()
    s = subprocess.Popen([EXE, "sensors", "run", "--name", "d1", "--listen",
                          f"tcp/127.0.0.1:{port}", "--gauges", "5", "--crossings", "12",
                          "--speedup", "4", "--wait-subscriber", "60"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    f = tmp_path / "rec.mcap"
    try:
        r = subprocess.run(_limited(LIMIT, EXE, "record", "--name", "d1", "--connect",
                                    f"tcp/127.0.0.1:{port}", "--out", str(f),
                                    "--seconds", "120"),
                           capture_output=True, text=True, timeout=200)
    finally:
        if s.poll() is None:
            s.kill()
        s.wait(timeout=30)
    assert r.returncode == 2, r.stderr
    line = _one_line(r.stderr)
    m = re.fullmatch(rf"spanwise: error: recording {re.escape(str(f))}: file size limit "
                     r"reached \(File too large\) after (\d+) messages; (?:the first|all) "
                     r"(\d+) are on disk(?: but the file is not finished)?; recover them onto "
                     r"another disk with: spanwise replay recover "
                     rf"{re.escape(str(f))} --out OTHER_DISK/rec\.recovered\.mcap", line)
    assert m, line
    written, on_disk = int(m[1]), int(m[2])
    assert _kept(written, on_disk) in line
    assert f.stat().st_size <= LIMIT
    assert not recording_is_complete(f)
    msgs = list(read_messages(f))
    assert len(msgs) == on_disk <= written, "exactly what the error said is on disk"
    seqs = _strain_seqs(msgs)
    assert len(seqs) > 50
    assert seqs == list(range(1, len(seqs) + 1)), "no holes up to the failure"
    ok = tmp_path / "other_disk" / "rec.recovered.mcap"
    r = subprocess.run([EXE, "replay", "recover", str(f), "--out", str(ok)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert recording_is_complete(ok)
    back = list(read_messages(ok))
    assert len(back) == len(msgs)
    assert _strain_seqs(back) == seqs


class _FullAfter:
    """A file that takes ``writes`` more writes, then fails as a full disk does."""

    def __init__(self, raw, writes):
        self.raw, self.writes = raw, writes

    def write(self, data):
        if self.writes <= 0:
            raise OSError(28, "No space left on device")
        self.writes -= 1
        return self.raw.write(data)

    @property
    def closed(self):
        return self.raw.closed

    def close(self):
        self.raw.close()


def _frame(k):
    import numpy as np

    from assess.wire import StrainBlock, encode_strain

    return encode_strain(StrainBlock("b", k, k * 50_000_000, 1000.0,
                                     np.zeros((50, 4), np.float32)))


def test_a_disk_full_at_the_finish_says_all_are_on_disk(tmp_path):
    f = tmp_path / "end.mcap"
    with pytest.raises(RecordingError) as ei:
        with Recorder(f, flush_s=1e9) as rec:
            for k in range(1, 21):
                rec.write("spanwise/b/strain", "StrainFrame", _frame(k), k)
            rec._fh._raw = _FullAfter(rec._fh._raw, 2)  # the chunk and its index fit
    assert str(ei.value) == (f"recording {f}: disk full (No space left on device) after 20 "
                             "messages; all 20 are on disk but the file is not finished")
    assert not recording_is_complete(f)
    assert _strain_seqs(read_messages(f)) == list(range(1, 21))


def test_a_chunk_on_disk_without_its_index_is_counted(tmp_path):
    f = tmp_path / "half.mcap"
    rec = Recorder(f, flush_s=1e9)
    for k in range(1, 11):
        rec.write("spanwise/b/strain", "StrainFrame", _frame(k), k)
    rec.flush()
    for k in range(11, 21):
        rec.write("spanwise/b/strain", "StrainFrame", _frame(k), k)
    rec._fh._raw = _FullAfter(rec._fh._raw, 1)  # the chunk fits, its message index not
    with pytest.raises(RecordingError, match="all 20 are on disk but the file is not finished"):
        rec.flush()
    rec.close()
    assert _strain_seqs(read_messages(f)) == list(range(1, 21))


def test_the_blocks_own_error_is_kept_and_the_disk_full_noted(tmp_path):
    f = tmp_path / "bug.mcap"
    with pytest.raises(KeyError) as ei:
        with Recorder(f, flush_s=1e9) as rec:
            rec.write("spanwise/b/strain", "StrainFrame", _frame(1), 1)
            rec._fh._raw = _FullAfter(rec._fh._raw, 0)
            raise KeyError("a bug in the caller")
    assert ei.value.__notes__ == [f"recording {f}: disk full (No space left on device) after "
                                  "1 messages; nothing is on disk"]
    assert rec.error is not None and rec._fh.closed
