"""Batch validation of STEP collections: isolation (crash, hang, out of memory), the results
store (resume after kill -9, nothing recomputed), mutated files, Dask, the reports."""

import base64
import csv
import io
import html
import json
import os
import random
import re
import signal
import sqlite3
import subprocess
import sys
import time
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from propgeo_occ.batch.discover import discover
from propgeo_occ.render.validation import solid_rows
from propgeo_occ.batch.run import run_batch
from propgeo_occ.settings import BatchSettings
from propgeo_occ.batch.store import Store
from propgeo_occ.cli import main

REF = Path(__file__).resolve().parents[2] / "reference"
FAST = dict(mesh=False, thumbnails=False, progress=False)


def _copy(src: Path, dst: Path) -> Path:
    dst.parent.mkdir(parents=True, exist_ok=True)
    dst.write_bytes(src.read_bytes())
    return dst


@pytest.fixture
def small_folder(tmp_path):
    d = tmp_path / "in"
    _copy(REF / "c_beam_twin.step", d / "c_beam_twin.step")
    _copy(REF / "pipe_twin.step", d / "sub" / "PIPE.STP")
    _copy(REF / "torus.step", d / "sub" / "deeper" / "torus.Step")
    (d / "truncated.step").write_bytes((REF / "box.step").read_bytes()[:3000])
    (d / "garbage.stp").write_text("not a step file\n")
    (d / "notes.txt").write_text("ignored")
    return d


def test_discover_is_recursive_and_case_insensitive(small_folder):
    names = sorted(p.name for p in discover([small_folder]))
    assert names == ["PIPE.STP", "c_beam_twin.step", "garbage.stp", "torus.Step", "truncated.step"]
    with pytest.raises(Exception, match="no such file"):
        discover([small_folder / "missing"])


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tables, self.rows, self.images, self._table = {}, 0, [], None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._table = a.get("id", "")
            self.tables[self._table] = 0
        if tag == "tr" and self._table is not None:
            self.tables[self._table] += 1
        if tag == "img":
            self.images.append(a.get("src", ""))
        if tag in ("script", "link"):
            raise AssertionError(f"the report must be self-contained, found <{tag}>")


def test_batch_report_store_and_rerun(small_folder, tmp_path, capsys):
    rep = tmp_path / "rep"
    code = main(["validate", str(small_folder), "--report", str(rep), "--workers", "2", "--quiet"])
    assert code == 2  # two unreadable files: recorded, named, and the run completed
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("propgeo: error:") for line in err)
    assert any("truncated" in line for line in err) and any("not a STEP file" in line for line in err)
    for name in ("report.html", "report.md", "report.json", "report.csv", "results.sqlite"):
        assert (rep / name).stat().st_size > 0
    data = json.loads((rep / "report.json").read_text())
    by_name = {Path(f["path"]).name: f for f in data["files"]}
    assert by_name["c_beam_twin.step"]["verdict"] == "pass"
    assert by_name["truncated.step"]["status"] == "bad input"
    cb = by_name["c_beam_twin.step"]["result"]["report"]["solids"][0]
    assert cb["rim"]["volume"] == pytest.approx(102.5106186954104, rel=1e-12)  # closed form, shared/NOTES.md
    assert {m["deflection"] for m in cb["mesh"]} == {1e-2, 1e-3}
    page = _Page()
    page.feed((rep / "report.html").read_text())
    assert page.tables["results"] == 1 + 5  # header + 3 solids + 2 unreadable files
    pngs = [base64.b64decode(src.split(",", 1)[1]) for src in page.images if src.startswith("data:image/png")]
    assert len(pngs) == len(page.images) >= 3 + 3  # three plots, three part thumbnails
    from PIL import Image

    for png in pngs:
        img = Image.open(io.BytesIO(png))
        assert img.size[0] >= 100 and np.ptp(np.asarray(img.convert("L"))) > 2  # not blank
    # rerun: everything from the store (nothing computed again)
    assert main(["validate", str(small_folder), "--report", str(rep), "--quiet", "--json"]) == 2
    out = json.loads(capsys.readouterr().out)
    assert out["computed"] == 0 and out["reused"] == 5
    assert main(["validate", str(small_folder / "c_beam_twin.step"), "--report", str(rep), "--force",
                 "--quiet", "--json", "--no-mesh", "--no-thumbnails"]) == 0
    assert json.loads(capsys.readouterr().out)["computed"] == 1


def test_crash_hang_and_out_of_memory_are_recorded(tmp_path, monkeypatch):
    d = tmp_path / "in"
    for name in ("crash_me", "hang_me", "oom_me", "fine"):
        _copy(REF / "box_twin.step", d / f"{name}.step").write_text(
            (REF / "box_twin.step").read_text().replace("FILE_NAME('", f"FILE_NAME('{name}", 1))
    monkeypatch.setenv("PROPGEO_FAULT", "crash:crash_me,hang:hang_me,oom:oom_me")
    s = run_batch([d], BatchSettings(workers=2, timeout=20, max_memory_mb=3072, **FAST), report_dir=tmp_path / "rep")
    status = {Path(r["path"]).stem: r["status"] for r in s.rows}
    assert status == {"crash_me": "crashed", "hang_me": "timed out", "oom_me": "out of memory", "fine": "ok"}
    crash = next(r for r in s.rows if "crash_me" in r["path"])
    assert "SIGSEGV" in crash["result"]["error"]


def _variants(tmp_path, n) -> Path:
    d = tmp_path / "many"
    d.mkdir()
    text = (REF / "box_twin.step").read_text()
    for i in range(n):
        (d / f"part_{i:04d}.step").write_text(text.replace("FILE_NAME('", f"FILE_NAME('v{i}_", 1))
    return d


def _children(pid: int) -> list[int]:
    out = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                fields = (p / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(p.name))
    return out


def _count(db: Path) -> int:
    try:
        with sqlite3.connect(db, timeout=30) as con:
            return con.execute("SELECT COUNT(*) FROM results").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def test_killed_worker_and_killed_run_resume_without_recomputing(tmp_path):
    n = 240
    d = _variants(tmp_path, n)
    # one file holds its worker until the run is killed (injected): the run cannot finish before
    # the test kills it, whatever the machine's speed
    (d / f"part_{n - 1:04d}.step").rename(d / "part_hold_me.step")
    db = tmp_path / "store.sqlite"
    cmd = [sys.executable, "-m", "propgeo_occ.cli", "validate", str(d), "--db", str(db), "--report", str(tmp_path / "rep"),
           "--workers", "2", "--no-mesh", "--no-thumbnails", "--quiet", "--json"]
    run = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                           env=dict(os.environ, PROPGEO_FAULT="hang:hold_me"))
    deadline = time.time() + 400
    while _count(db) < 30 and time.time() < deadline and run.poll() is None:
        time.sleep(0.2)
    workers = _children(run.pid)
    assert workers, "the run has worker processes"
    os.kill(workers[0], signal.SIGKILL)  # one worker dies mid-run
    while _count(db) < 90 and time.time() < deadline and run.poll() is None:
        time.sleep(0.2)
    assert run.poll() is None, "the run must survive its worker's death"
    os.killpg(run.pid, signal.SIGKILL)  # then the whole run is killed
    run.wait()
    before = _count(db)
    assert 90 <= before < n
    with sqlite3.connect(db) as con:
        first = {k: (c, s) for k, c, s in con.execute("SELECT key, created, status FROM results")}
    failed = sum(1 for _, s in first.values() if s != "ok")  # the killed worker's file: retried
    assert failed <= 1
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode in (0, 1), again.stderr[-2000:]
    out = json.loads(again.stdout)
    assert out["files"] == n and out["computed"] == n - before + failed and out["reused"] == before - failed
    with sqlite3.connect(db) as con:
        rows = con.execute("SELECT key, path, status, created FROM results").fetchall()
    assert len(rows) == n and len({r[1] for r in rows}) == n  # exactly one result per file
    assert all(first[k][0] == c for k, _, _, c in rows if k in first and first[k][1] == "ok")  # none recomputed
    statuses = [r[2] for r in rows]
    assert statuses.count("ok") == n  # the retried file computes on the rerun


def _mutants(tmp_path) -> Path:
    d = tmp_path / "mutants"
    d.mkdir()
    src = (REF / "c_beam_twin.step").read_bytes()
    rng = random.Random(7)
    lines = src.decode().splitlines(keepends=True)
    data = [i for i, l in enumerate(lines) if l.startswith("#")]
    for k in range(3):
        (d / f"truncated_{k}.step").write_bytes(src[: rng.randrange(100, len(src) - 10)])
        flipped = bytearray(src)
        for _ in range(20):
            i = rng.randrange(len(flipped))
            flipped[i] = rng.randrange(256)
        (d / f"flipped_{k}.step").write_bytes(bytes(flipped))
        cut = set(rng.sample(data, 5))
        (d / f"deleted_{k}.step").write_text("".join(l for i, l in enumerate(lines) if i not in cut))
        bad = list(lines)
        for i in rng.sample(data, 3):
            bad[i] = bad[i].replace("#", "#9999", 2) if bad[i].count("#") > 1 else bad[i]
        (d / f"dangling_{k}.step").write_text("".join(bad))
    return d


def test_mutated_step_files_never_stop_the_batch(tmp_path):
    d = _mutants(tmp_path)
    s = run_batch([d], BatchSettings(workers=2, timeout=120, **FAST), report_dir=tmp_path / "rep")
    assert s.files == 12
    for r in s.rows:  # every file has a result: numbers, or a diagnostic naming the problem
        assert r["status"] in ("ok", "bad input"), (r["path"], r["status"], r["result"].get("error"))
        if r["status"] != "ok":
            assert Path(r["path"]).name in r["result"]["error"] or "step" in r["result"]["error"].lower()
    assert any(r["status"] == "bad input" for r in s.rows)


def test_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    d = tmp_path / "in"
    _copy(REF / "c_beam_twin.step", d / "c_beam.step")
    _copy(REF / "sphere_twin.step", d / "sphere.step")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True, host="127.0.0.1",
                                  dashboard_address=None, local_directory=str(tmp_path / "dask")) as cluster:
        s = run_batch([d], BatchSettings(scheduler=cluster.scheduler_address, **FAST), report_dir=tmp_path / "rep")
    assert s.computed == 2 and all(r["status"] == "ok" for r in s.rows)
    local = run_batch([d], BatchSettings(workers=1, **FAST), report_dir=tmp_path / "rep2")
    vol = lambda rows: sorted(r["result"]["report"]["solids"][0]["rim"]["volume"] for r in rows)  # noqa: E731
    assert vol(s.rows) == vol(local.rows)


def test_store_writes_are_transactional(tmp_path):
    store = Store(tmp_path / "s.sqlite")
    store.put("k1", sha256="a", settings={}, version="v", path="p", result={"status": "ok"}, run_id="r")
    with pytest.raises(TypeError):  # a result that cannot be stored leaves nothing behind
        store.put("k2", sha256="b", settings={}, version="v", path="q", result={"status": "ok", "x": object()}, run_id="r")
    assert [r["key"] for r in store.rows()] == ["k1"]
    store.close()


BROWSER = next((b for b in ("chromium", "chromium-browser", "google-chrome") if __import__("shutil").which(b)), None)


@pytest.mark.skipif(BROWSER is None, reason="no headless browser on this machine (.ci/run installs Debian's chromium)")
def test_report_opens_in_a_headless_browser(tmp_path):
    """The HTML report, rendered by a real browser with no network: the DOM has the results
    table, and the screenshot shows the plots and thumbnails (many colours, not a blank page)."""
    from PIL import Image

    d = tmp_path / "in"
    _copy(REF / "c_beam_twin.step", d / "c_beam.step")
    _copy(REF / "torus_twin.step", d / "torus.step")
    run_batch([d], BatchSettings(workers=2, progress=False), report_dir=tmp_path / "rep")
    page = (tmp_path / "rep" / "report.html").as_uri()
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
             f"--user-data-dir={tmp_path / 'profile'}"]
    dom = subprocess.run([BROWSER, *flags, "--dump-dom", page], capture_output=True, text=True, timeout=120)
    assert dom.returncode == 0, dom.stderr[-1000:]
    assert "id=\"results\"" in dom.stdout and dom.stdout.count("<tr") >= 3 and "data:image/png;base64," in dom.stdout
    shot = tmp_path / "shot.png"
    r = subprocess.run([BROWSER, *flags, "--window-size=1400,2400", f"--screenshot={shot}", page],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and shot.exists(), r.stderr[-1000:]
    img = np.asarray(Image.open(shot).convert("RGB"))
    blue = np.mean((img[..., 2] > img[..., 0] + 40) & (img[..., 2] > 120))  # plots' bars, shaded parts
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 100 and blue > 0.005


PROBE = """<pre id='probe'></pre><script>
const rows = [...document.querySelectorAll('#results tr')].slice(1);
document.getElementById('probe').textContent = JSON.stringify({
  width: document.documentElement.scrollWidth,
  rows: rows.map(r => ({h: r.getBoundingClientRect().height,
                        right: r.querySelector('td.v').getBoundingClientRect().right,
                        verdict: r.querySelector('td.v b').innerText,
                        reason: (r.querySelector('td.v span') || {innerText: ''}).innerText}))});
</script>"""


@pytest.mark.skipif(BROWSER is None, reason="no headless browser on this machine (.ci/run installs Debian's chromium)")
def test_report_reads_at_1280_pixels(tmp_path):
    """report.html in a 1280 px window: no horizontal scrolling, rows a few lines high (the
    diagnostics folded), each verdict and its reason inside the window."""
    import re

    d = tmp_path / "in"
    _copy(REF / "c_beam_twin.step", d / "c_beam.step")
    beam = (Path(__file__).resolve().parents[2] / "examples" / "c_beam.step").read_text(encoding="latin-1")
    (d / "vol0.step").write_text(re.sub(r"VOLUME_MEASURE\(\s*[-+0-9.Ee]+\s*\)", "VOLUME_MEASURE(0.)", beam, count=1),
                                 encoding="latin-1")
    run_batch([d], BatchSettings(workers=2, progress=False), report_dir=tmp_path / "rep")
    page = (tmp_path / "rep" / "report.html").read_text()
    probe = tmp_path / "probe.html"
    probe.write_text(page.replace("</body>", PROBE + "</body>"))
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
             f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1280,1600"]
    dom = subprocess.run([BROWSER, *flags, "--virtual-time-budget=3000", "--dump-dom", probe.as_uri()],
                         capture_output=True, text=True, timeout=120)
    assert dom.returncode == 0, dom.stderr[-1000:]
    found = re.search(r"<pre id=\"probe\">(.*?)</pre>", dom.stdout, re.S)
    assert found, dom.stdout[-2000:]
    info = json.loads(html.unescape(found.group(1)))
    assert info["width"] <= 1280, info["width"]
    assert len(info["rows"]) == 2
    for r in info["rows"]:
        assert r["right"] <= 1280 and r["h"] <= 160, r
    differs = [r for r in info["rows"] if r["verdict"] != "pass"]
    assert differs and "validation value" in differs[0]["reason"]
    shot = tmp_path / "shot.png"
    subprocess.run([BROWSER, *flags, f"--screenshot={shot}", (tmp_path / "rep" / "report.html").as_uri()],
                   capture_output=True, text=True, timeout=120)
    assert shot.exists()


HOSTILE_FILE = "<img src=x onerror=alert(1)> & \"q\" 'é' ü"
HOSTILE_PRODUCT = "<script>alert(1)</script> [x](javascript:y) |*_ & \"q\""


def test_reports_neutralise_hostile_names(tmp_path):
    """File and product names with tags, quotes, ampersands, unicode and formula prefixes reach
    the page, the Markdown and the CSV as text: no tag, no link, no formula."""
    d = tmp_path / "in"
    text = (REF / "box_twin.step").read_text()
    product = HOSTILE_PRODUCT.replace("'", "''")
    (d).mkdir()
    (d / f"{HOSTILE_FILE}.step").write_text(text.replace("'box (build123d twin)'", f"'{product}'"))
    (d / "=HYPERLINK(1).step").write_text(text.replace("'box (build123d twin)'", "'=HYPERLINK(\"http://x\")'"))
    (d / "@cmd.step").write_text(text)
    rep = tmp_path / "rep"
    s = run_batch([d], BatchSettings(workers=2, **FAST), report_dir=rep)
    assert s.files == 3 and set(s.verdicts) == {"pass"}
    names = {r["solid"] for r in solid_rows(s.rows)}
    assert any(n.startswith(HOSTILE_PRODUCT) for n in names)  # the name read back exactly, quotes and all
    page = (rep / "report.html").read_text()
    _Page().feed(page)  # no <script> or <link> element
    assert "<img src=x" not in page and "<script>alert" not in page
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page and "é" in page and "ü" in page
    md = (rep / "report.md").read_text()
    assert "<script" not in md and "<img" not in md
    assert not re.search(r"(?<!\\)\]\(", md)  # no unescaped link syntax
    assert "&lt;script&gt;" in md and "\\[x\\]" in md and "'é' ü" in md
    cells = [c for row in csv.reader(io.StringIO((rep / "report.csv").read_text())) for c in row]
    assert not any(c.startswith(("=", "+", "@", "\t", "\r")) for c in cells)
    assert "'=HYPERLINK(1).step" in cells and "'@cmd.step" in cells
    assert any(c.startswith('\'=HYPERLINK("http://x")') for c in cells)
    assert any(HOSTILE_FILE in c for c in cells)
    assert s.code and s.code in md and s.code in page  # the code fingerprint is shown


def _one_line_exit_2(capsys, argv, *names):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own refusals
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("propgeo") and "error:" in err[0], (code, err)
    assert all(n in err[0] for n in names), err[0]
    return err[0]


def test_environment_problems_are_one_line_exit_2(tmp_path, capsys):
    """Unusable report folders, stores and limits: exit 2 with one line naming the path or the option."""
    step = _copy(REF / "box_twin.step", tmp_path / "in" / "box.step")
    base = ["validate", str(step), "--quiet", "--no-mesh", "--no-thumbnails"]
    rep = ["--report", str(tmp_path / "rep")]
    not_a_dir = tmp_path / "plain.txt"
    not_a_dir.write_text("x")
    _one_line_exit_2(capsys, base + ["--report", str(not_a_dir / "rep")], str(not_a_dir))
    _one_line_exit_2(capsys, base + ["--report", "/sys/propgeo-report"], "/sys/propgeo-report")
    if os.geteuid() != 0:  # root writes through permissions
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        _one_line_exit_2(capsys, base + ["--report", str(ro)], str(ro))
    text_db = tmp_path / "notes.sqlite"
    text_db.write_text("these are my notes, not a database\n" * 50)
    _one_line_exit_2(capsys, base + rep + ["--db", str(text_db)], str(text_db))
    assert text_db.read_text().startswith("these are my notes")  # untouched
    good = tmp_path / "good.sqlite"
    assert main(base + rep + ["--db", str(good)]) == 0
    capsys.readouterr()
    truncated = tmp_path / "truncated.sqlite"
    truncated.write_bytes(good.read_bytes()[:3000])
    _one_line_exit_2(capsys, base + rep + ["--db", str(truncated)], str(truncated))
    folder = tmp_path / "a-folder"
    folder.mkdir()
    _one_line_exit_2(capsys, base + rep + ["--db", str(folder)], str(folder))
    for opt, value in (("--timeout", "inf"), ("--timeout", "nan"), ("--timeout", "0"), ("--max-memory", "0"),
                       ("--max-memory", "-1")):
        _one_line_exit_2(capsys, base + rep + [opt, value], opt)


def test_hard_memory_ulimit_below_max_memory_is_named(tmp_path):
    import resource

    step = _copy(REF / "box_twin.step", tmp_path / "box.step")
    hard = 6 << 30

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (hard, hard))

    r = subprocess.run([sys.executable, "-m", "propgeo_occ.cli", "validate", str(step), "--report", str(tmp_path / "rep"),
                        "--max-memory", "8000", "--quiet"], capture_output=True, text=True, timeout=120, preexec_fn=limit)
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1 and "--max-memory" in err[0] and "6144" in err[0], r.stderr[-2000:]


def test_report_cells_show_the_digits_where_engines_differ():
    """Volumes of 1.46e7 by three engines: the report prints them to the digits that tell
    them apart (plus two), not as 1.464e+07 three times."""
    from propgeo_occ.render.cells import shared_digits
    from propgeo_occ.render.validation import _cell

    row = {"rim_volume": 14640000.123456, "occt_default_volume": 14640003.9, "occt_adaptive_volume": 14640000.1234}
    cells = [_cell(row, k) for k in ("rim_volume", "occt_default_volume", "occt_adaptive_volume")]
    assert len(set(cells)) == 3 and all("e+" not in c for c in cells), cells
    assert shared_digits([1.0, 1.0]) == 17 and shared_digits([1.0, 1.1]) == 6
    assert shared_digits([1.0, 1.0 + 1e-12]) in (14, 15)  # they first differ at the 13th digit (or the 12th, by rounding)
    assert _cell({"rim_vs_occt_adaptive_volume": 3.2e-14}, "rim_vs_occt_adaptive_volume") == "3.20e-14"
