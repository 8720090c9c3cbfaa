"""Fault injection for the tests (never active in a normal run): with
``PROPGEO_FAULT="crash:NAME,hang:NAME,overtime:NAME,slow:NAME,oom:NAME,oomsegv:NAME,badalloc:NAME"`` in its environment, a batch worker, or
``load_step`` in any command, misbehaves on files whose name contains NAME, to prove that the
batch and the CLI survive it. Callers call :func:`inject` only when the variable is set.
``startfill`` makes a worker fill its memory limit and wait before it is ready (see
:func:`start_fault`)."""

from __future__ import annotations

import os
import signal
import time

FAULT_ENV = "PROPGEO_FAULT"
SLOW_S = 5.0  # how long a "slow" fault takes
EXIT_OVERTIME = 71  # batch/worker.EXIT_OVERTIME (a test checks they agree): faults sits below batch
MARK_ENV = "PROPGEO_FAULT_MARK"  # a file a hang writes the path it hangs on to, once it hangs


def inject(path: str, spec: str) -> None:
    """Crash (SIGSEGV), hang, run out of memory (MemoryError), or die by SIGSEGV once memory is
    exhausted, as OCCT does when an allocation fails deep inside it, on ``path`` as ``spec`` says."""
    for item in filter(None, spec.split(",")):
        kind, _, name = item.partition(":")
        if name and name in os.path.basename(path):
            if kind == "crash":
                os.kill(os.getpid(), signal.SIGSEGV)
            if kind == "hang":
                mark = os.environ.get(MARK_ENV)
                if mark:  # the test waits for this before it interrupts the run
                    with open(mark, "w") as f:
                        f.write(path)
                time.sleep(3600)
            if kind == "oomsegv":
                import numpy as np

                blocks = []
                try:
                    while True:
                        blocks.append(np.ones(1 << 24))
                except MemoryError:
                    os.kill(os.getpid(), signal.SIGSEGV)
            if kind == "overtime":  # the worker's own watchdog firing (batch/worker.EXIT_OVERTIME), at once
                os._exit(EXIT_OVERTIME)
            if kind == "slow":  # a long step that is not a hang (progress must show it)
                time.sleep(SLOW_S)
            if kind == "badalloc":  # what pybind11 makes of OCCT's std::bad_alloc
                raise MemoryError("std::bad_alloc")
            if kind == "oom":
                import numpy as np

                blocks = []
                while True:  # until the memory limit stops it
                    blocks.append(np.ones(1 << 27))


def start_fault(spec: str) -> None:
    """A worker's start-up fault: ``startfill`` maps memory until its memory limit refuses more
    (as imports that cannot get their memory do) and then waits, never ready; inert in a worker
    without a limit."""
    import resource

    limited = resource.getrlimit(resource.RLIMIT_AS)[0] != resource.RLIM_INFINITY
    if limited and "startfill" in [item.partition(":")[0] for item in filter(None, spec.split(","))]:
        import mmap

        maps = []
        size = 64 << 20
        while size >= 1 << 20:
            try:
                maps.append(mmap.mmap(-1, size))  # address space only: nothing is touched
            except (OSError, MemoryError):
                size //= 2
        time.sleep(3600)
