"""Fault injection for the tests (never active in a normal run): with
``PROPGEO_FAULT="crash:NAME,hang:NAME,oom:NAME,oomsegv:NAME"`` in its environment, a batch worker, or
``load_step`` in any command, misbehaves on files whose name contains NAME, to prove that the
batch and the CLI survive it. Callers call :func:`inject` only when the variable is set."""

from __future__ import annotations

import os
import signal
import time

FAULT_ENV = "PROPGEO_FAULT"


def inject(path: str, spec: str) -> None:
    """Crash (SIGSEGV), hang, run out of memory (MemoryError), or die by SIGSEGV once memory is
    exhausted, as OCCT does when an allocation fails deep inside it, on ``path`` as ``spec`` says."""
    for item in filter(None, spec.split(",")):
        kind, _, name = item.partition(":")
        if name and name in os.path.basename(path):
            if kind == "crash":
                os.kill(os.getpid(), signal.SIGSEGV)
            if kind == "hang":
                time.sleep(3600)
            if kind == "oomsegv":
                import numpy as np

                blocks = []
                try:
                    while True:
                        blocks.append(np.ones(1 << 24))
                except MemoryError:
                    os.kill(os.getpid(), signal.SIGSEGV)
            if kind == "oom":
                import numpy as np

                blocks = []
                while True:  # until the memory limit stops it
                    blocks.append(np.ones(1 << 27))
