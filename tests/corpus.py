"""The corpus of real STEP files, found in one place for every test: ``$PROPGEO_CORPUS`` if set,
else ``../shared/corpus`` beside the checkout (or beside its parent, for a worktree). A test that
needs it asks for the ``corpus`` fixture (tests/conftest.py) or, to parametrize at import,
reads :data:`CORPUS`; without it every such test skips with the one message :data:`ABSENT`."""

import os
from pathlib import Path

import pytest

_HERE = Path(__file__).resolve()


def _find() -> Path:
    if os.environ.get("PROPGEO_CORPUS"):
        return Path(os.environ["PROPGEO_CORPUS"]).expanduser().resolve()
    for base in (_HERE.parents[2], _HERE.parents[1]):
        if (base / "shared" / "corpus" / "manifest.json").exists():
            return base / "shared" / "corpus"
    return _HERE.parents[2] / "shared" / "corpus"


CORPUS = _find()
ABSENT = f"no corpus at {CORPUS} (set PROPGEO_CORPUS to a folder of the corpus's STEP files with its manifest.json)"


def present() -> bool:
    """Whether the corpus is here (its manifest is the mark of a whole copy)."""
    return (CORPUS / "manifest.json").exists()


class Corpus:
    """The corpus folder; ``corpus / name`` is one of its files, or the test skips (no corpus)
    or fails (a corpus without that file is not the corpus the test was written for)."""

    path = CORPUS

    def __truediv__(self, name: str) -> Path:
        if not present():
            pytest.skip(ABSENT)
        target = CORPUS / name
        if not target.exists():
            pytest.fail(f"{name} is not in the corpus at {CORPUS}")
        return target


def needs_corpus():
    """The skip mark of a test that reads the corpus at import (parametrized over its files)."""
    return pytest.mark.skipif(not present(), reason=ABSENT)
