"""The compiled evaluation kernels agree with their numpy form, and the engine runs without
numba (the core needs numpy and scipy only)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from propgeo_occ.nurbs import kernels


@pytest.mark.parametrize("pu, pv", [(1, 1), (2, 1), (3, 3), (5, 4), (9, 2)])
def test_patch_kernel_matches_numpy(pu, pv):
    rng = np.random.default_rng(pu * 10 + pv)
    pw = rng.random((7, pu + 1, pv + 1, 4)) + 0.5
    n = kernels.COMPILED_FROM  # as many points as take the compiled path
    idx, a, b = rng.integers(0, 7, n), rng.random(n), rng.random(n)
    for got, want in zip(kernels.patch_points(pw, idx, a, b), kernels._patch_points_numpy(pw, idx, a, b)):
        assert np.allclose(got, want, rtol=1e-14, atol=1e-14)


def test_small_evaluations_take_the_numpy_form_and_large_ones_the_compiled_one(monkeypatch):
    """The path depends on the size alone (a result never depends on what ran before it)."""
    if not kernels.COMPILED:
        pytest.skip("numba not installed")
    calls = []
    monkeypatch.setattr(kernels, "_piece_compiled", lambda *a: calls.append(len(a[1])) or kernels._piece_points_numpy(*a))
    pw = np.ones((2, 3, 3))
    kernels.piece_points(pw, np.zeros(10, int), np.full(10, 0.5))
    kernels.piece_points(pw, np.zeros(kernels.COMPILED_FROM, int), np.full(kernels.COMPILED_FROM, 0.5))
    assert calls == [kernels.COMPILED_FROM]


@pytest.mark.parametrize("p, dim", [(1, 3), (2, 3), (3, 4), (7, 3)])
def test_piece_kernel_matches_numpy(p, dim):
    rng = np.random.default_rng(p)
    pw = rng.random((5, p + 1, dim)) + 0.5
    n = kernels.COMPILED_FROM
    idx, t = rng.integers(0, 5, n), rng.random(n)
    for got, want in zip(kernels.piece_points(pw, idx, t), kernels._piece_points_numpy(pw, idx, t)):
        assert np.allclose(got, want, rtol=1e-14, atol=1e-14)


def test_the_engine_runs_without_numba(tmp_path):
    code = ("import json, propgeo_occ as pg, propgeo_occ.nurbs.kernels as k\n"
            "p = pg.mass_properties(pg.extrude(pg.Section.from_json('examples/c_beam.json'), 10.0))\n"
            "print(json.dumps([k.COMPILED, p.volume]))")
    out = {}
    for flag in ("1", ""):
        env = dict(__import__("os").environ, PROPGEO_NO_NUMBA=flag)
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120,
                             cwd=__import__("pathlib").Path(__file__).resolve().parents[2])
        assert res.returncode == 0, res.stderr
        out[flag] = json.loads(res.stdout)
    assert out["1"][0] is False
    assert out["1"][1] == pytest.approx(out[""][1], rel=1e-15) == pytest.approx(102.5106186954104, rel=1e-13)
