"""Smoke test of scripts/bench.py on one case (no timing assertions: speed is measured, not
tested)."""

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "bench.py"


def test_bench_runs_on_one_case(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), "--only", "suite,section", "--cases", "box", "--repeat", "1",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    data = json.loads((tmp_path / "bench.json").read_text())
    names = {row["name"] for row in data["rows"]}
    assert "box" in names and any(n.startswith("c_beam") for n in names)
    box = next(row for row in data["rows"] if row["name"] == "box")
    assert {"rim", "occt_default", "occt_1e-9", "occt_1e-12", "nurbs_occt_default"} <= set(box["engines"])
    assert box["engines"]["rim"]["error"] < 1e-13
    assert any(k.startswith("mesh_") for k in box["engines"])
    assert any("RIM / occt_default" in line for line in data["summary"])
    for name in ("bench.md", "time_vs_faces.png", "error_vs_time.png"):
        assert (tmp_path / name).stat().st_size > 0
