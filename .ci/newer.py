"""The dependencies that a dry-run eager upgrade (pip's --report JSON) would move to a newer
release than the venv holds, as ``name old -> new`` (nothing when every one is at its newest
allowed release); ``--tested``: the versions the venv holds, for the log."""

import json
import sys
from importlib import metadata


def _installed() -> dict[str, str]:
    return {d.metadata["Name"].lower().replace("_", "-"): d.version for d in metadata.distributions()}


def main(argv: list[str]) -> int:
    have = _installed()
    if argv[:1] == ["--tested"]:
        keys = ("numpy", "scipy", "cadquery-ocp", "build123d", "cadquery", "trimesh", "pytest", "mypy", "numba")
        print(", ".join(f"{k} {have[k]}" for k in keys if k in have))
        return 0
    report = json.loads(open(argv[0]).read())
    moved = []
    for item in report.get("install", []):
        name = item["metadata"]["name"].lower().replace("_", "-")
        new = item["metadata"]["version"]
        if name != "propgeo-occ" and have.get(name) != new:
            moved.append(f"{name} {have.get(name, 'none')} -> {new}")
    print("; ".join(moved))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
