"""The public modules pass a type checker (mypy, installed with the test extras)."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.full  # the type check: `python -m pytest -m full` (.ci/run runs it)

ROOT = Path(__file__).resolve().parents[2]
PUBLIC = ["propgeo_occ/__init__.py", "propgeo_occ/brep", "propgeo_occ/errors.py", "propgeo_occ/settings.py",
          "propgeo_occ/io.py", "propgeo_occ/nurbs", "propgeo_occ/quadrature", "propgeo_occ/properties",
          "propgeo_occ/sections", "propgeo_occ/analysis", "propgeo_occ/api", "propgeo_occ/render", "propgeo_occ/occ/load.py"]


@pytest.mark.skipif(importlib.util.find_spec("mypy") is None, reason="mypy is not installed (pip install '.[test]')")
def test_public_modules_type_check(tmp_path):
    r = subprocess.run([sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "cache"), *PUBLIC],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
