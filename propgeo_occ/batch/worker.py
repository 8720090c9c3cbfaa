"""An isolated worker process: reads tasks (JSON lines: id, path, settings) on stdin, writes one
result line per task on its own copy of stdout. OCCT's console output goes to stderr (a log),
never into the protocol. Started by :mod:`propgeo_occ.batch.pool` with its limits applied."""

from __future__ import annotations

import json
import os
import sys

from ..io import dumps


def main() -> int:
    out = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # anything printed to stdout (OCCT messages) lands in the log
    from .task import process_file

    for line in sys.stdin:
        if not line.strip():
            continue
        task = json.loads(line)
        result = process_file(task["path"], task["settings"])
        out.write(dumps({"id": task["id"], "result": result}, indent=None) + "\n")
        out.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
