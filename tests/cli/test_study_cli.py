"""`spanwise study` and `spanwise paper` as a user runs them."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

EXE = str(Path(sys.executable).parent / "spanwise")


def run(*args):
    return subprocess.run([EXE, *args], capture_output=True, text=True, timeout=600)


def test_study_speed_writes_results_and_figure(tmp_path):
    p = run("study", "speed", "--speeds", "60:120:20", "--out", str(tmp_path), "--workers", "1",
            "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["speed"][0]["n"] == 4
    assert (tmp_path / "results" / "speed.csv").exists()
    assert (tmp_path / "figures" / "fig06_speed.png").exists()


@pytest.mark.parametrize("args, words", [
    (["study", "roughness", "--profiles", "0"], ["profiles = 0"]),
    (["study", "roughness", "--classes", "A,Q"], ["road class = 'Q'"]),
    (["study", "roughness", "--convention", "mine"], ["convention = 'mine'", "cantero2009"]),
    (["study", "span", "--spans", "15,30"], ["span = 30", "preset"]),
    (["study", "fleet", "--trucks", "10", "--selected", "20"], ["selected = 20"]),
    (["study", "speed", "--workers", "0"], ["workers = 0"]),
    (["study", "damping", "--dampings", "x"], ["dampings = 'x'"]),
])
def test_bad_study_options_exit_2_with_one_line(args, words, tmp_path):
    p = run(*args, "--out", str(tmp_path))
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr
    for w in words:
        assert w in lines[0]
