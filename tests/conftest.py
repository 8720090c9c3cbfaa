import os
import sys
from pathlib import Path

import pytest
from hypothesis import settings

settings.register_profile("ci", max_examples=40, deadline=None)
settings.register_profile("dev", max_examples=25, deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

# the tree mirrors the package (tests/nurbs, tests/occ, ...); the shared helpers
# (occ_builders, stepfiles) stay here, importable from every folder
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def corpus():
    """The corpus of real STEP files (tests/corpus.py): ``corpus / "as1-oc-214.stp"``; skips
    with one message when there is none ($PROPGEO_CORPUS, then ../shared/corpus)."""
    from corpus import Corpus

    return Corpus()
