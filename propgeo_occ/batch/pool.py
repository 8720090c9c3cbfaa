"""Running tasks in isolated worker processes with a time and a memory limit.

A worker is a long-lived ``python -m propgeo_occ.batch.worker`` (its start-up cost is paid once,
not per file). If it dies while working on a file (a segfault in OCCT, an out-of-memory kill),
that file's result is "crashed" with the signal, and a fresh worker takes the next file; if it
does not answer within the time limit it is killed and the result is "timed out". A worker that
dies at its memory limit (its peak near it, or its last words an allocation failure: OCCT dies by
SIGSEGV, OpenBLAS exits with status 1) ran "out of memory", as does one that cannot get ready
under the limit. Each worker slot has its own log (``workers.N.log``), so that a worker's last
words are its own.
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
from ..errors import PropgeoError
from ..io import dumps
from .worker import EXIT_OVERTIME, READY

MEMORY_SAMPLE_S = 0.25  # how often a working worker's peak memory is read
START_MARGIN = 1.2  # a memory limit must leave a worker this times its start-up memory
STARTUP_S = 120.0  # a worker that is not ready (its imports done) within this has failed to start
NEAR_LIMIT = 0.9  # a worker killed by a signal at this share of its memory limit ran out of memory
# what a process's last words say when an allocation failed (C++, Python, OpenBLAS, the loader)
MEMORY_WORDS = ("bad_alloc", "MemoryError", "Memory allocation", "Cannot allocate memory", "out of memory",
                "failed to map segment", "Standard_OutOfMemory")
LAST_WORDS = 1 << 16  # how much of a worker's log, since its task began, is read when it dies
# one thread each: parallelism is across workers (and OpenBLAS's per-thread buffers would count
# against a worker's memory limit, on a many-core machine by gigabytes)
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """Linux: the kernel sends SIGKILL to this process when the thread that started it dies
    (a kill -9 of the run included). Elsewhere the worker's own watchdog notices the orphaning."""
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def _limits(max_memory_mb: int | None):
    def apply():  # runs in the child before exec
        os.setsid()  # its own process group: a kill of the worker takes its children too
        _die_with_parent()
        if max_memory_mb:
            limit = int(max_memory_mb) << 20
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    return apply


def _read_line(proc: subprocess.Popen, limit: float) -> str | None:
    """The process's next stdout line within ``limit`` seconds: the text, "" on time-out, None
    if it exited first."""
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    buf, t0 = b"", time.perf_counter()
    try:
        while not buf.endswith(b"\n"):
            left = limit - (time.perf_counter() - t0)
            if left <= 0:
                return ""
            if not sel.select(left):
                continue
            chunk = os.read(proc.stdout.fileno(), 1 << 16)
            if not chunk:
                return None
            buf += chunk
    finally:
        sel.close()
    return buf.decode(errors="replace").strip()


def worker_start_mb() -> float:
    """The virtual memory (VmPeak, MB) a worker needs to get ready, measured on a worker
    started here without a limit."""
    w = WorkerProcess(None, None)
    try:
        if w._start() is not None:
            return 0.0
        return _vm_peak_mb(w.pid)
    finally:
        w.stop()


def check_memory_limit(max_memory_mb: int | None) -> None:
    """A worker limit above the hard limit of this shell cannot be set: say so before starting.
    (A limit below what a worker needs for its imports is found when the first worker cannot
    start, and refused then with the measured minimum: :meth:`WorkerProcess.run`.)"""
    if not max_memory_mb:
        return
    hard = resource.getrlimit(resource.RLIMIT_AS)[1]
    if hard != resource.RLIM_INFINITY and int(max_memory_mb) << 20 > hard:
        raise PropgeoError(f"--max-memory {max_memory_mb} MB is above this shell's hard memory limit "
                           f"(ulimit -v: {hard >> 20} MB); give at most {hard >> 20}")


def _vm_mb(pid: int, *fields: str) -> list[float]:
    """The process's memory figures from /proc (VmPeak, VmSize, VmRSS ..., MB); 0 for each that
    cannot be read (a process gone, a zombie, not Linux)."""
    out = dict.fromkeys(fields, 0.0)
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                key = line.split(":", 1)[0]
                if key in out:
                    out[key] = int(line.split()[1]) / 1024
    except (OSError, ValueError, IndexError):
        pass
    return [out[k] for k in fields]


def _vm_peak_mb(pid: int) -> float:
    """The process's peak virtual memory (VmPeak, MB); 0 when it cannot be read."""
    return _vm_mb(pid, "VmPeak")[0]


def _memory_words(text: str) -> bool:
    return any(w in text for w in MEMORY_WORDS)


class WorkerProcess:
    """One isolated worker; :meth:`run` sends a task and waits for its result."""

    def __init__(self, max_memory_mb: int | None, log: Path | None):
        self.max_memory_mb = max_memory_mb
        self.log = log
        self.proc: subprocess.Popen | None = None
        self.peak_mb = 0.0
        self.unresident_mb = 0.0  # virtual memory not resident when ready (libraries mapped, not read)
        self.log_start = 0  # the log's size when the current task (or start-up) began

    def _last_words(self) -> str:
        """What the worker wrote to its log since its task (or its start) began, the last
        :data:`LAST_WORDS` bytes of it."""
        if not self.log:
            return ""
        try:
            with open(self.log, "rb") as f:
                f.seek(0, os.SEEK_END)
                end = f.tell()
                f.seek(max(self.log_start, end - LAST_WORDS))
                return f.read().decode(errors="replace")
        except OSError:
            return ""

    def _log_size(self) -> int:
        try:
            return os.path.getsize(self.log) if self.log else 0
        except OSError:
            return 0

    def _start(self) -> dict | None:
        """Start the worker and wait until it is ready (its imports done: start-up is not
        counted in any task's time limit, it has its own, :data:`STARTUP_S`). None, or the
        result record of a start that failed: "out of memory" when it reached its memory
        limit or said an allocation failed, else "failed"."""
        self.log_start = self._log_size()
        err = open(self.log, "ab") if self.log else subprocess.DEVNULL
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "propgeo_occ.batch.worker"], stdin=subprocess.PIPE,
                stdout=subprocess.PIPE, stderr=err, preexec_fn=_limits(self.max_memory_mb), bufsize=0,
                env={**WORKER_ENV, **os.environ},
            )
        finally:
            if err is not subprocess.DEVNULL:
                err.close()
        line = _read_line(self.proc, STARTUP_S)
        if line == READY:
            size, rss = _vm_mb(self.proc.pid, "VmSize", "VmRSS")
            self.unresident_mb = max(0.0, size - rss)
            return None
        peak = _vm_peak_mb(self.proc.pid)  # alive (not ready in time) or a zombie (0)
        self.kill()
        limit = f" under --max-memory {self.max_memory_mb} MB" if self.max_memory_mb else ""
        how = "it exited during its imports" if line is None else f"not ready within {STARTUP_S:g} s"
        if self.max_memory_mb and (peak >= NEAR_LIMIT * self.max_memory_mb or _memory_words(self._last_words())):
            reached = f", at {peak:.0f} MB" if peak else ""
            return {"status": "out of memory", "verdict": str(Verdict.OUT_OF_MEMORY), "seconds": 0.0,
                    "error": f"out of memory: the worker could not start{limit} ({how}{reached})"}
        return {"status": "failed", "verdict": str(Verdict.FAILED), "seconds": 0.0,
                "error": f"the worker did not start{limit} ({how})"}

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
            failed = self._start()
            if failed is not None and self.max_memory_mb:
                need = worker_start_mb()  # measured on a worker started without the limit
                if need and self.max_memory_mb < START_MARGIN * need:
                    raise PropgeoError(f"--max-memory {self.max_memory_mb} MB is below what a worker needs to start "
                                       f"here (measured: {need:.0f} MB of virtual memory for its imports alone); give "
                                       f"at least {int(START_MARGIN * need) + 1}, more for large files")
            if failed is not None:
                return failed
        t0 = time.perf_counter()  # the worker is ready: from here on it is the task's time
        self.peak_mb = 0.0
        self.log_start = self._log_size()
        try:  # the worker enforces the limit itself too (see worker.py), in case we die
            self.proc.stdin.write((dumps(task | {"timeout": timeout}, indent=None) + "\n").encode())
            self.proc.stdin.flush()
        except OSError:
            return self._crashed(t0)
        sel = selectors.DefaultSelector()
        sel.register(self.proc.stdout, selectors.EVENT_READ)
        buf = b""
        try:
            while not buf.endswith(b"\n"):
                left = timeout - (time.perf_counter() - t0)
                if left <= 0:
                    self.kill()
                    return {"status": "timed out", "verdict": str(Verdict.TIMED_OUT), "seconds": time.perf_counter() - t0,
                            "error": f"no result within the time limit ({timeout:g} s); the worker was killed"}
                if not sel.select(min(left, MEMORY_SAMPLE_S)):
                    self.peak_mb = max(self.peak_mb, _vm_peak_mb(self.proc.pid))
                    continue
                chunk = os.read(self.proc.stdout.fileno(), 1 << 20)
                if not chunk:
                    return self._crashed(t0)
                buf += chunk
        finally:
            sel.close()
        return json.loads(buf)["result"]

    def _crashed(self, t0: float) -> dict:
        """The record of a worker that died while working: out of memory, its own time limit,
        or crashed (with its signal or exit status, and its last line in the log)."""
        code, rss_mb = None, 0.0
        if self.proc:
            self.peak_mb = max(self.peak_mb, _vm_peak_mb(self.proc.pid))
            try:
                _, status, usage = os.wait4(self.proc.pid, 0)
                code = -os.WTERMSIG(status) if os.WIFSIGNALED(status) else os.WEXITSTATUS(status)
                self.proc.returncode = code
                rss_mb = usage.ru_maxrss / 1024
            except ChildProcessError:
                code = self.proc.wait()
        self.proc = None
        seconds = time.perf_counter() - t0
        # the peak: as sampled while it worked, or (if it died between samples) its largest
        # resident set plus what was mapped but not resident when it got ready
        peak = max(self.peak_mb, rss_mb + self.unresident_mb if rss_mb else 0.0)
        words = self._last_words()
        how = f"died by {_signal_name(-code)}" if code is not None and code < 0 else f"exited with status {code}"
        if code == -signal.SIGXCPU or code == EXIT_OVERTIME:
            return {"status": "timed out", "verdict": str(Verdict.TIMED_OUT), "seconds": seconds,
                    "error": "the worker stopped itself at its own time limit (the --timeout, enforced in the worker)"}
        if code not in (None, 0) and self.max_memory_mb and (peak >= NEAR_LIMIT * self.max_memory_mb
                                                              or _memory_words(words)):
            # OCCT dies by SIGSEGV or SIGABRT when an allocation fails deep inside it, OpenBLAS exits
            return {"status": "out of memory", "verdict": str(Verdict.OUT_OF_MEMORY), "seconds": seconds,
                    "error": f"out of memory (at {peak:.0f} MB of {self.max_memory_mb} MB): the worker {how} at its "
                             "memory limit"}
        last = next((ln.strip() for ln in reversed(words.splitlines()) if ln.strip()), "")
        said = f"; its last words: {last[:200]!r}" if last else ""
        return {"status": "crashed", "verdict": str(Verdict.CRASHED), "seconds": seconds,
                "error": f"the worker process {how.replace('died by', 'killed by signal')} while working on this "
                         f"file{said}"}


def _signal_name(n: int) -> str:
    try:
        return signal.Signals(n).name
    except ValueError:
        return str(n)


class Deferred:
    """Tasks another run holds: retried (claimed once its lease is free or stale) until a
    result we keep is in the store."""

    def __init__(self, gate, poll: float = 1.0):
        self.gate, self.poll = gate, poll
        self.waiting: list[dict] = []
        self.lock = threading.Lock()

    def take(self, task: dict) -> bool:
        """True when this run may compute ``task`` now; False when another run has stored its
        result meanwhile (dropped) or holds it (it waits here)."""
        if self.gate is None:
            return True
        mine = self._try(task)
        if mine is None:
            with self.lock:
                self.waiting.append(task)
        return bool(mine)

    def _try(self, task: dict) -> bool | None:
        """True: ours to compute; False: its result is stored (by another run); None: another
        run holds it."""
        if self.gate.settled(task):
            return False
        if not self.gate.claim(task):
            return None
        return not self.gate.settled(task)  # finished by its holder just before our claim

    def next(self) -> dict | None:
        """A waiting task that became ours, or None when none waits any more (blocks while
        others hold them)."""
        while True:
            with self.lock:
                if not self.waiting:
                    return None
                for task in list(self.waiting):
                    mine = self._try(task)
                    if mine is not None:
                        self.waiting.remove(task)
                    if mine:
                        return task
                if not self.waiting:
                    return None
            time.sleep(self.poll)


def slot_log(log: Path, k: int) -> Path:
    """The log of worker slot ``k`` beside ``log`` (workers.log: workers.1.log, workers.2.log ...)."""
    return log.with_name(f"{log.stem}.{k}{log.suffix}")


def run_local(tasks: list[dict], on_result, *, workers: int, timeout: float, max_memory_mb: int | None,
              log: Path | None = None, gate=None) -> None:
    """Run ``tasks`` on ``workers`` isolated processes; ``on_result(task, result)`` is called (from
    the worker threads) as each finishes. ``gate`` (claim, settled): leases shared with other
    runs on the same store; a task another run holds is left to it."""
    todo: queue.Queue = queue.Queue()
    for t in tasks:
        todo.put(t)
    n = max(1, workers)
    procs = [WorkerProcess(max_memory_mb, slot_log(log, k) if log else None) for k in range(1, n + 1)]
    errors: list[BaseException] = []
    deferred = Deferred(gate)
    stopping = threading.Event()  # set when the run is interrupted: a worker we kill is no result

    def slot(w: WorkerProcess):
        try:
            while True:
                try:
                    task = todo.get_nowait()
                except queue.Empty:
                    task = deferred.next()
                    if task is None:
                        return
                else:
                    if not deferred.take(task):
                        continue
                result = w.run(task, timeout)
                if stopping.is_set():  # interrupted (Ctrl-C): the file was not finished, store nothing
                    return
                on_result(task, result)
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
        stopping.set()
        for w in procs:
            w.kill()
    if errors:
        raise errors[0]


def isolated_task(task: dict, timeout: float, max_memory_mb: int | None) -> dict:
    """One task in a fresh isolated worker: the function a Dask cluster runs (the same task
    function, with the same limits, on the cluster's machines)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="propgeo-worker-") as tmp:  # its last words, if it dies
        w = WorkerProcess(max_memory_mb, Path(tmp) / "worker.log")
        try:
            return w.run(task, timeout)
        finally:
            w.stop()


def run_dask(tasks: list[dict], on_result, *, address: str, timeout: float, max_memory_mb: int | None,
             gate=None) -> None:
    """Send the tasks to the Dask distributed scheduler at ``address``; results come back to
    this process (the store and the leases stay on the client)."""
    from distributed import as_completed

    from .cluster import connect

    deferred = Deferred(gate)
    with connect(address) as client:
        mine = [t for t in tasks if deferred.take(t)]
        while mine:
            futures = {client.submit(isolated_task, t, timeout, max_memory_mb, pure=False): t for t in mine}
            for fut in as_completed(futures):
                task = futures[fut]
                try:
                    result = fut.result()
                except Exception as exc:  # noqa: BLE001 - a lost Dask worker is a crash of that file
                    result = {"status": "crashed", "verdict": str(Verdict.CRASHED),
                              "error": f"Dask task failed: {type(exc).__name__}: {exc}"}
                on_result(task, result)
            nxt = deferred.next()
            mine = [nxt] if nxt is not None else []
