"""compare.html in a real headless browser at 1280 px: it fits the width, the picture of where is
there and drawn (not blank), and the verdict and its reasons are on the page."""

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from propgeo_occ.settings import CompareSettings
from propgeo_occ.translation.pairs import compare
from propgeo_occ.render.comparison import write_comparison

BROWSER = next((shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome", "chrome") if shutil.which(b)), None)
WIDTH, HEIGHT = 1280, 1400


def _png_pixels(path: Path) -> np.ndarray:
    from PIL import Image  # comes with matplotlib

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.int32)


@pytest.mark.skipif(BROWSER is None, reason="no chromium on this machine (the system package 'chromium')")
def test_compare_page_in_a_headless_browser_at_1280px(tmp_path):
    from build123d import Box, export_step, fillet

    a, b = tmp_path / "a.step", tmp_path / "b.step"
    export_step(fillet(Box(10, 20, 30).edges(), 2), str(a))
    export_step(fillet(Box(10, 20, 30).edges()[1:], 2), str(b))  # one fillet removed
    c = compare(a, b, CompareSettings(budget=30))
    write_comparison(c, tmp_path / "report")
    page = (tmp_path / "report" / "compare.html").read_text()
    assert "class='where'" in page and "differs" in page and "max deviation" in page
    shot = tmp_path / "shot.png"
    r = subprocess.run([BROWSER, "--headless=new", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                        f"--window-size={WIDTH},{HEIGHT}", f"--screenshot={shot}",
                        (tmp_path / "report" / "compare.html").as_uri()],
                       capture_output=True, text=True, timeout=120)
    assert shot.exists(), r.stderr
    px = _png_pixels(shot)
    assert px.shape[:2] == (HEIGHT, WIDTH)
    # it fits the width: the last 8 px columns are the page's white margin
    assert (px[:, -8:] >= 250).all()
    # the picture is drawn: many distinct colours (the deviation's colour map, the views)
    body = px[200:1200, 20:-20].reshape(-1, 3)
    colours = np.unique(body[::7] // 8, axis=0)
    assert len(colours) > 200
    assert (body.min(axis=1) < 200).mean() > 0.05  # not a blank page
