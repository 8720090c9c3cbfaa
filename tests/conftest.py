import os
import sys
from pathlib import Path

from hypothesis import settings

settings.register_profile("ci", max_examples=40, deadline=None)
settings.register_profile("dev", max_examples=25, deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

# the tree mirrors the package (tests/nurbs, tests/occ, ...); the shared helpers
# (occ_builders, stepfiles) stay here, importable from every folder
sys.path.insert(0, str(Path(__file__).resolve().parent))
