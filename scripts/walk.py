"""The walk of ``propgeo props FILE``: the rooms (modules of propgeo_occ) the file's path
enters from the pipeline's orchestrators (the CLI and analysis/files.py: the hall the rooms open
off, not rooms themselves), in order.

A *stay* is a run of calls of one room's functions (module-level functions: reading a typed
result's properties or methods is reading what a stage handed over, not a visit); a *return* is
a stay in a room already left. The bottom floor (errors, settings, io, progress, version,
faults) is not a room on the path. Run
on several files: ``python scripts/walk.py FILE ...`` (``--json`` for the figures only); with
``PYTHONPATH`` at another checkout it measures that checkout (the before/after figures)."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
from pathlib import Path

ORCHESTRATORS = {"propgeo_occ.cli", "propgeo_occ.analysis.files"}
INFRASTRUCTURE = {f"propgeo_occ.{m}" for m in ("errors", "settings", "io", "progress", "version", "faults")}


def walk(path: str, *args: str) -> list[str]:
    """The rooms entered, in order (consecutive calls into one room are one stay)."""
    from propgeo_occ.cli import main

    stays: list[str] = []

    def profile(frame, event, arg):
        if event != "call" or frame.f_back is None:
            return
        callee, caller = frame.f_globals.get("__name__", ""), frame.f_back.f_globals.get("__name__", "")
        fn = frame.f_globals.get(frame.f_code.co_name)
        if getattr(fn, "__code__", None) is not frame.f_code:  # a method, a property, a nested function
            return
        if caller in ORCHESTRATORS and callee.startswith("propgeo_occ") and callee not in ORCHESTRATORS \
                and callee not in INFRASTRUCTURE and (not stays or stays[-1] != callee):
            stays.append(callee)

    with contextlib.redirect_stdout(io.StringIO()):
        sys.setprofile(profile)
        try:
            main(["props", path, *args])
        finally:
            sys.setprofile(None)
    return [s.removeprefix("propgeo_occ.") for s in stays]


def figures(stays: list[str]) -> dict:
    """Stays, rooms and returns, by module and by package (floor)."""
    def count(seq):
        seen, returns, last = set(), 0, None
        for s in seq:
            if s != last:
                returns += s in seen
                seen.add(s)
            last = s
        return len(seen), returns

    rooms, returns = count(stays)
    floors = [s.split(".")[0] for s in stays]
    floor_rooms, floor_returns = count(floors)
    return {"stays": len(stays), "rooms": rooms, "returns": returns, "floors": floor_rooms, "floor_returns": floor_returns}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    out = {}
    for f in a.files:
        stays = walk(f)
        out[Path(f).name] = figures(stays) | {"walk": stays}
        if not a.json:
            print(f"{Path(f).name}: {figures(stays)}\n  " + " → ".join(stays))
    if a.json:
        print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
