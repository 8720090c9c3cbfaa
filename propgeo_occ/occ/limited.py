"""An OCCT call with a time limit: OCCT's adaptive ``BRepGProp`` cannot be interrupted once it
runs, so it runs in a forked child (the shape is already in memory: nothing is copied but page
tables) that is killed at the limit; its result comes back pickled through a pipe."""

from __future__ import annotations

import os
import pickle
import select
import signal
import time
from dataclasses import dataclass
from typing import Any, Callable


@dataclass(frozen=True, slots=True)
class Limited:
    """What a limited call gave: its ``value`` (None when it did not finish or failed), the
    seconds it ran, whether it was stopped at the limit, and the failure in words ("" if none)."""

    value: Any
    seconds: float
    stopped: bool = False
    failure: str = ""


def run_limited(fn: Callable[..., Any], *args, seconds: float) -> Limited:
    """``fn(*args)`` with at most ``seconds`` of wall time (in a forked child; in this process
    where fork is not available, without a limit)."""
    t0 = time.perf_counter()
    if not hasattr(os, "fork"):
        return Limited(fn(*args), time.perf_counter() - t0)
    rd, wr = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: compute, send, leave without running any of the parent's cleanup
        try:
            os.close(rd)
            try:
                out = pickle.dumps(("ok", fn(*args)))
            except BaseException as exc:  # noqa: BLE001 - whatever it is, the parent says so
                out = pickle.dumps(("failed", f"{type(exc).__name__}: {exc}"[:300]))
            with os.fdopen(wr, "wb") as pipe:
                pipe.write(out)
        finally:
            os._exit(0)
    os.close(wr)
    chunks, stopped = [], False
    try:
        while True:
            left = seconds - (time.perf_counter() - t0)
            if left <= 0:
                stopped = True
                break
            ready, _, _ = select.select([rd], [], [], left)
            if not ready:
                continue
            chunk = os.read(rd, 1 << 20)
            if not chunk:
                break
            chunks.append(chunk)
    finally:
        os.close(rd)
        if stopped:
            os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
    took = time.perf_counter() - t0
    if stopped:
        return Limited(None, took, stopped=True)
    try:
        kind, value = pickle.loads(b"".join(chunks))
    except Exception:  # noqa: BLE001 - the child died before it sent anything (a crash in OCCT)
        return Limited(None, took, failure="it crashed")
    return Limited(value, took) if kind == "ok" else Limited(None, took, failure=value)
