"""Imports point one way (DESIGN.md): checked on the source, so it cannot drift."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
IO_LIBS = {"zenoh", "mcap", "mcap_protobuf", "rerun", "click", "matplotlib", "tqdm"}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module.split(".")[0])
    return out


def test_assess_imports_neither_sensors_nor_replay():
    for p in (ROOT / "assess").rglob("*.py"):
        bad = _imports(p) & {"sensors", "replay"}
        assert not bad, f"{p.relative_to(ROOT)} imports {bad}"


def test_pure_packages_import_no_io_library():
    checked = 0
    for pkg in ("model", "estimation", "wire"):  # the pure ones that exist so far
        for p in (ROOT / "assess" / pkg).rglob("*.py"):
            bad = _imports(p) & IO_LIBS
            assert not bad, f"{p.relative_to(ROOT)} imports {bad}"
            checked += 1
    assert checked >= 5


def test_import_assess_model_loads_no_io_library():
    code = ("import sys, assess, assess.model, assess.studies; "
            f"print(sorted(m for m in {sorted(IO_LIBS)!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"
