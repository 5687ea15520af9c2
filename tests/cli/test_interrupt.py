"""Ctrl-C during a study that runs on a local process pool: the command exits at once and
leaves no worker behind (the pool's workers ignore SIGINT; the main process ends them)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

EXE = str(Path(sys.executable).parent / "spanwise")

# 400 profiles x 21 speeds on 2 workers: far more work than the few seconds the test allows
# (40 were once; the faster engine finished them before the Ctrl-C on a quiet machine)
STUDY = ["study", "roughness", "--span", "15", "--classes", "A", "--profiles", "400",
         "--speeds", "50:150:5", "--approach", "30", "--workers", "2", "--no-progress"]


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:  # field 4: ppid
                out.append(int(d.name))
    return out


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize("presses", [1, 2])
def test_ctrl_c_stops_a_pooled_study_at_once(presses, tmp_path):
    p = subprocess.Popen([EXE, *STUDY, "--out", str(tmp_path)], start_new_session=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t_end = time.monotonic() + 120  # start-up: imports and the pool, on a busy machine
        while len(_children(p.pid)) < 2 and time.monotonic() < t_end:
            time.sleep(0.1)
        assert len(_children(p.pid)) >= 2, "the pool's workers did not start"
        # a first task done: the workers are past their start-up (on a fresh checkout,
        # compiling the kernels), busy with the next ones; hundreds more are queued
        ck = tmp_path / "checkpoints" / "roughness"
        while (len([f for f in ck.glob("*") if f.name != "campaign.json"]) < 1
               and time.monotonic() < t_end and p.poll() is None):
            time.sleep(0.1)
        assert p.poll() is None, p.communicate()[1]
        # a terminal's Ctrl-C goes to the whole foreground group: the workers get it too
        os.killpg(p.pid, signal.SIGINT)
        if presses == 2:
            time.sleep(1.0)
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
        # generous: the stop itself is well under a second; the queued work is minutes
        _, err = p.communicate(timeout=15)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.communicate()
    assert p.returncode == 130, err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("spanwise: ")
    t_end = time.monotonic() + 5  # the workers were ended and joined before the exit
    while _group_alive(p.pid) and time.monotonic() < t_end:
        time.sleep(0.05)
    assert not _group_alive(p.pid), "a worker process outlived the command"


def _square(x):
    return x * x


def test_an_idle_worker_ended_by_the_stop_prints_no_traceback(capfd):
    """The stop ends the workers with SIGTERM; a forked worker inherits the command's SIGTERM
    handler (which turns it into KeyboardInterrupt), so an idle worker waiting for its next
    task printed a traceback of its own unless the handler is undone in the worker."""
    from assess.cli import _stop
    from assess.studies.runner import LocalPool

    old = signal.signal(signal.SIGTERM, _stop)  # as `spanwise` installs it
    try:
        pool = LocalPool(2)
        assert pool.submit(_square, 3).result(timeout=60) == 9
        assert pool.submit(_square, 4).result(timeout=60) == 16
        time.sleep(0.5)  # both workers idle, blocked on the task queue
        procs = list(pool._processes.values())
        pool.stop_now()
    finally:
        signal.signal(signal.SIGTERM, old)
    # the executor's own thread may reap a worker at the same moment as the stop: allow it
    t_end = time.monotonic() + 5
    while any(p.is_alive() for p in procs) and time.monotonic() < t_end:
        time.sleep(0.05)
    assert all(not p.is_alive() for p in procs), [(p.pid, p.exitcode) for p in procs]
    err = capfd.readouterr().err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
