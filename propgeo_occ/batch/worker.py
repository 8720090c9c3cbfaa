"""An isolated worker process: reads tasks (JSON lines: id, path, settings, timeout) on stdin,
writes one result line per task on its own copy of stdout. OCCT's console output goes to stderr
(a log), never into the protocol. Started by :mod:`propgeo_occ.batch.pool` with its limits
applied.

A worker never outlives its run, and never runs past its time limit even when nobody is left to
kill it: on Linux the kernel kills it when its parent goes (``PR_SET_PDEATHSIG``, set by the
pool); a watchdog thread also exits when it is orphaned or when a task runs past its time limit
(with a margin, so the parent's own timeout normally comes first); and a CPU-time rlimit set per
task stops a computation spinning inside OCCT, where no Python thread can run.
"""

from __future__ import annotations

import json
import os
import resource
import sys
import threading
import time

from ..io import dumps

READY = "ready"  # the first line a worker writes, once its imports are done
MARGIN = 1.25  # the worker's own limits: this times the task's timeout, plus GRACE seconds
GRACE = 5.0
EXIT_ORPHANED, EXIT_OVERTIME = 70, 71


class Watchdog(threading.Thread):
    """Exits the process when its parent is gone or the current task is over its limit."""

    def __init__(self, parent: int, poll: float = 0.5):
        super().__init__(daemon=True)
        self.parent, self.poll = parent, poll
        self.deadline: float | None = None

    def run(self) -> None:
        while True:
            time.sleep(self.poll)
            if os.getppid() != self.parent:
                os._exit(EXIT_ORPHANED)
            if self.deadline is not None and time.monotonic() > self.deadline:
                os._exit(EXIT_OVERTIME)


def _cpu_limit(timeout: float | None) -> None:
    """Let this task use at most ``MARGIN × timeout + GRACE`` more seconds of CPU (SIGXCPU)."""
    if not timeout:
        return
    used = resource.getrusage(resource.RUSAGE_SELF)
    soft = int(used.ru_utime + used.ru_stime + MARGIN * timeout + GRACE) + 1
    hard = resource.getrlimit(resource.RLIMIT_CPU)[1]
    if hard != resource.RLIM_INFINITY:
        soft = min(soft, hard)
    resource.setrlimit(resource.RLIMIT_CPU, (soft, hard))


def _slow_start(spec: str) -> float:
    """Seconds of ``slowstart:S`` in a PROPGEO_FAULT spec (0: none)."""
    for item in filter(None, spec.split(",")):
        kind, _, value = item.partition(":")
        if kind == "slowstart":
            try:
                return float(value)
            except ValueError:
                return 0.0
    return 0.0


def main() -> int:
    import faulthandler

    out = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # anything printed to stdout (OCCT messages) lands in the log
    faulthandler.enable()  # a crash in OCCT leaves its Python stack in the log: the worker's last words
    dog = Watchdog(os.getppid())
    dog.start()
    from .task import process_task, warm_up

    warm_up()  # every heavy import before "ready": a task's time limit counts only its work
    if os.environ.get("PROPGEO_FAULT"):  # the tests' start-up faults
        from ..faults import start_fault

        start_fault(os.environ["PROPGEO_FAULT"])
    slow = _slow_start(os.environ.get("PROPGEO_FAULT", ""))
    if slow:  # the tests' fault injection: a start-up as slow as a loaded machine's
        time.sleep(slow)
    out.write(READY + "\n")
    out.flush()

    for line in sys.stdin:
        if not line.strip():
            continue
        task = json.loads(line)
        timeout = task.get("timeout")
        _cpu_limit(timeout)
        dog.deadline = time.monotonic() + MARGIN * timeout + GRACE if timeout else None
        result = process_task(task)
        dog.deadline = None
        out.write(dumps({"id": task["id"], "result": result}, indent=None) + "\n")
        out.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
