"""Running tasks in isolated worker processes with a time and a memory limit.

A worker is a long-lived ``python -m propgeo_occ.batch.worker`` (its start-up cost is paid once,
not per file). If it dies while working on a file (a segfault in OCCT, an out-of-memory kill),
that file's result is "crashed" with the signal, and a fresh worker takes the next file; if it
does not answer within the time limit it is killed and the result is "timed out".
"""

from __future__ import annotations

import json
import os
import queue
import resource
import selectors
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from ..analysis.reports import Verdict
from ..io import dumps


def _limits(max_memory_mb: int | None):
    def apply():  # runs in the child before exec
        os.setsid()  # its own process group: a kill of the worker takes its children too
        if max_memory_mb:
            limit = int(max_memory_mb) << 20
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    return apply


class WorkerProcess:
    """One isolated worker; :meth:`run` sends a task and waits for its result."""

    def __init__(self, max_memory_mb: int | None, log: Path | None):
        self.max_memory_mb = max_memory_mb
        self.log = log
        self.proc: subprocess.Popen | None = None

    def _start(self) -> None:
        err = open(self.log, "ab") if self.log else subprocess.DEVNULL
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "propgeo_occ.batch.worker"], stdin=subprocess.PIPE,
                stdout=subprocess.PIPE, stderr=err, preexec_fn=_limits(self.max_memory_mb), bufsize=0,
            )
        finally:
            if err is not subprocess.DEVNULL:
                err.close()

    @property
    def pid(self) -> int | None:
        return self.proc.pid if self.proc else None

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=10)
            except (OSError, subprocess.TimeoutExpired):
                self.kill()
        self.proc = None

    def kill(self) -> None:
        if self.proc and self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait()
        self.proc = None

    def run(self, task: dict, timeout: float) -> dict:
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        t0 = time.perf_counter()
        try:
            self.proc.stdin.write((dumps(task, indent=None) + "\n").encode())
            self.proc.stdin.flush()
        except OSError:
            return self._crashed(t0)
        sel = selectors.DefaultSelector()
        sel.register(self.proc.stdout, selectors.EVENT_READ)
        buf = b""
        try:
            while not buf.endswith(b"\n"):
                left = timeout - (time.perf_counter() - t0)
                if left <= 0 or not sel.select(left):
                    self.kill()
                    return {"status": "timed out", "verdict": str(Verdict.TIMED_OUT), "seconds": time.perf_counter() - t0,
                            "error": f"no result within the time limit ({timeout:g} s); the worker was killed"}
                chunk = os.read(self.proc.stdout.fileno(), 1 << 20)
                if not chunk:
                    return self._crashed(t0)
                buf += chunk
        finally:
            sel.close()
        return json.loads(buf)["result"]

    def _crashed(self, t0: float) -> dict:
        code = self.proc.wait() if self.proc else None
        self.proc = None
        if code is not None and code < 0:
            try:
                why = f"killed by signal {signal.Signals(-code).name}"
            except ValueError:
                why = f"killed by signal {-code}"
        else:
            why = f"exited with status {code}"
        return {"status": "crashed", "verdict": str(Verdict.CRASHED), "seconds": time.perf_counter() - t0,
                "error": f"the worker process {why} while working on this file"}


def run_local(tasks: list[dict], on_result, *, workers: int, timeout: float, max_memory_mb: int | None,
              log: Path | None = None) -> None:
    """Run ``tasks`` on ``workers`` isolated processes; ``on_result(task, result)`` is called (from
    the worker threads) as each finishes."""
    todo: queue.Queue = queue.Queue()
    for t in tasks:
        todo.put(t)
    procs = [WorkerProcess(max_memory_mb, log) for _ in range(max(1, workers))]
    errors: list[BaseException] = []

    def slot(w: WorkerProcess):
        try:
            while True:
                try:
                    task = todo.get_nowait()
                except queue.Empty:
                    return
                on_result(task, w.run(task, timeout))
        except BaseException as exc:  # noqa: BLE001 - surfaced after the other slots stop
            errors.append(exc)
        finally:
            w.stop()

    threads = [threading.Thread(target=slot, args=(w,), daemon=True) for w in procs]
    for th in threads:
        th.start()
    try:
        for th in threads:
            th.join()
    finally:
        for w in procs:
            w.kill()
    if errors:
        raise errors[0]


def isolated_task(task: dict, timeout: float, max_memory_mb: int | None) -> dict:
    """One task in a fresh isolated worker: the function a Dask cluster runs (the same task
    function, with the same limits, on the cluster's machines)."""
    w = WorkerProcess(max_memory_mb, None)
    try:
        return w.run(task, timeout)
    finally:
        w.stop()


def run_dask(tasks: list[dict], on_result, *, address: str, timeout: float, max_memory_mb: int | None) -> None:
    """Send the tasks to the Dask distributed scheduler at ``address``; results come back to
    this process (the store stays on the client)."""
    from distributed import Client, as_completed

    with Client(address, timeout="30s") as client:
        futures = {client.submit(isolated_task, t, timeout, max_memory_mb, pure=False): t for t in tasks}
        for fut in as_completed(futures):
            task = futures[fut]
            try:
                result = fut.result()
            except Exception as exc:  # noqa: BLE001 - a lost Dask worker is a crash of that file
                result = {"status": "crashed", "verdict": str(Verdict.CRASHED), "error": f"Dask task failed: {type(exc).__name__}: {exc}"}
            on_result(task, result)
