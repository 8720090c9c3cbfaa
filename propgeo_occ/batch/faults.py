"""Fault injection for the batch's own tests (never active in a normal run): with
``PROPGEO_FAULT="crash:NAME,hang:NAME,oom:NAME"`` in its environment, a worker misbehaves on
files whose name contains NAME, to prove that the batch survives it. The task calls
:func:`inject` only when the variable is set."""

from __future__ import annotations

import os
import signal
import time

FAULT_ENV = "PROPGEO_FAULT"


def inject(path: str, spec: str) -> None:
    """Crash (SIGSEGV), hang, or run out of memory on ``path`` as ``spec`` says."""
    for item in filter(None, spec.split(",")):
        kind, _, name = item.partition(":")
        if name and name in os.path.basename(path):
            if kind == "crash":
                os.kill(os.getpid(), signal.SIGSEGV)
            if kind == "hang":
                time.sleep(3600)
            if kind == "oom":
                import numpy as np

                blocks = []
                while True:  # until the memory limit stops it
                    blocks.append(np.ones(1 << 27))
