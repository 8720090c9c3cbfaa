"""One corpus setting: every test that reads the corpus finds it through tests/corpus.py, which
honours $PROPGEO_CORPUS before ../shared/corpus."""

import os
import re
import subprocess
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]


def test_no_test_builds_the_corpus_path_itself():
    spelled = re.compile(r'"shared"\s*/\s*"corpus"|shared/corpus"')
    offenders = [p.relative_to(TESTS).as_posix() for p in TESTS.rglob("*.py")
                 if p.name != "corpus.py" and p != Path(__file__).resolve() and spelled.search(p.read_text())]
    assert offenders == []


def test_the_variable_comes_first(tmp_path):
    code = "import corpus; print(corpus.CORPUS); print(corpus.present())"
    (tmp_path / "manifest.json").write_text('{"files": []}')
    env = dict(os.environ, PROPGEO_CORPUS=str(tmp_path))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=TESTS, env=env, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == [str(tmp_path.resolve()), "True"]
    env["PROPGEO_CORPUS"] = str(tmp_path / "nowhere")
    r = subprocess.run([sys.executable, "-c", code + "; print(corpus.ABSENT)"], capture_output=True, text=True,
                       cwd=TESTS, env=env, timeout=60)
    assert r.stdout.split()[1] == "False" and "set PROPGEO_CORPUS" in r.stdout
