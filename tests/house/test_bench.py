"""Smoke test of scripts/bench.py on one case (no timing assertions: speed is measured, not
tested)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.full  # the benchmark's own runs: `python -m pytest -m full` (.ci/run)

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "bench.py"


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


def test_bench_part21_group_on_two_files(tmp_path):
    """Our Part 21 pass against OCCT's read, on a small corpus and a 1 MB file made from it."""
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    root = SCRIPT.parents[1]
    for src in (root / "reference" / "box_twin.step", root / "examples" / "c_beam.step"):
        (corpus / src.name).write_bytes(src.read_bytes())
    r = subprocess.run([sys.executable, str(SCRIPT), "--only", "part21", "--corpus", str(corpus), "--big-mb", "1",
                        "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    data = json.loads((tmp_path / "out" / "bench.json").read_text())
    rows = {row["name"]: row for row in data["rows"] if row["group"] == "part21"}
    assert set(rows) == {"box_twin.step", "c_beam.step"} and all(row["read"] for row in rows.values())
    big = next(row for row in data["rows"] if row["group"] == "part21_big")
    assert big["megabytes"] > 0.9 and big["read"] and big["ours_peak_mb"] >= 0 and big["occt_peak_mb"] >= 0
    assert any(line.startswith("target part21: our Part 21 pass") for line in data["summary"])
    assert any("MB file" in line for line in data["summary"])


def test_bench_command_cad_and_pipeline_groups_on_one_file(tmp_path):
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    src = SCRIPT.parents[1] / "reference" / "box_twin.step"
    (corpus / src.name).write_bytes(src.read_bytes())
    r = subprocess.run([sys.executable, str(SCRIPT), "--only", "command,cad,pipeline", "--corpus", str(corpus),
                        "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    data = json.loads((tmp_path / "out" / "bench.json").read_text())
    (row,) = [row for row in data["rows"] if row["group"] == "command"]
    assert row["exit"] == 0 and row["occt_exit"] == 0 and row["ours"] > 0 and row["occt"] > 0
    assert row["peak_mb"] > 0 and row["occt_peak_mb"] > 0
    cads = [row for row in data["rows"] if row["group"] == "cad"]
    assert [c["name"] for c in cads] == ["README part", "README part, modules loaded"]
    assert all(abs(c["rim"] - c["volume"]) <= 1e-9 * c["volume"] for c in cads)
    for head in ("target command:", "target memory:", "target cad:", "cad: the same first call"):
        assert any(line.startswith(head) for line in data["summary"]), head
    (conv,) = [row for row in data["rows"] if row["group"] == "convert"]
    assert conv["faces"] == 6 and conv["seconds"] > 0 and conv["bodies"] == 1
    (cmp,) = [row for row in data["rows"] if row["group"] == "compare"]
    assert cmp["name"] == "C-beam against itself" and cmp["verdict"].startswith("equal") and cmp["pairs"] == 1
    assert any(line.startswith("target conversion:") for line in data["summary"])
    assert any(line.startswith("target compare: C-beam") for line in data["summary"])
