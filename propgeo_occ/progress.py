"""Progress on stderr for long work (batch files, suite cases, the solids of one file, and any
command's single long steps): how many are done, which one is running, elapsed time and an
ETA. On a terminal one line is redrawn in place, and a ticker redraws it every
:data:`TICK` seconds so that no wait is silent; elsewhere (a log, CI) a line is printed per
tenth of the work, and only when asked (``always``, or ``PROPGEO_PROGRESS=1``). Nothing goes to
stdout, so JSON output stays clean.

The ETA comes from the measured rate of work done, where work is each item's weight (a file's
bytes, a solid's faces) rather than its count, and the shown ETA moves by at most a factor
:data:`ETA_STEP` from one reading to the next (less the time between them): one slow item
makes it climb over a few readings, not jump."""

from __future__ import annotations

import os
import sys
import threading
import time

ENV = "PROPGEO_PROGRESS"
TICK = 0.5  # seconds between redraws of a terminal line
QUIET_START = 1.0  # an activity shows itself once it has taken this long (fast commands stay silent)
ETA_STEP = 2.0

_lock = threading.RLock()
_shown: list = []  # what the terminal line shows: the innermost running Progress or Activity last
_ticker: threading.Thread | None = None


def progress_wanted() -> bool:
    """Progress goes to stderr when it is a terminal, or when PROPGEO_PROGRESS=1 asks for it."""
    return os.environ.get(ENV) == "1" or sys.stderr.isatty()


def _tick() -> None:
    while True:
        time.sleep(TICK)
        with _lock:
            if _shown:
                _shown[-1].redraw()


def _push(item) -> None:
    global _ticker
    with _lock:
        _shown.append(item)
        if _ticker is None or not _ticker.is_alive():
            _ticker = threading.Thread(target=_tick, name="propgeo-progress", daemon=True)
            _ticker.start()


def _pop(item) -> None:
    with _lock:
        if item in _shown:
            _shown.remove(item)
            if _shown:
                _shown[-1].redraw()


def stage(text: str) -> None:
    """Name what the running command does now (shown by the innermost :class:`Activity`)."""
    from .text import visible

    with _lock:
        for item in reversed(_shown):
            if isinstance(item, Activity):
                item.detail = visible(text)
                return


class Activity:
    """A long step with no count (reading a file, comparing a pair): on a terminal, once it has
    taken :data:`QUIET_START` s, ``propgeo compare: reading a.step, elapsed 3 s`` redrawn every
    :data:`TICK` s until it ends (a context manager); :func:`stage` names the step within it."""

    def __init__(self, what: str, *, enabled: bool | None = None):
        self.what, self.detail = what, ""
        self.t0 = time.perf_counter()
        self.tty = sys.stderr.isatty()
        self.enabled = self.tty if enabled is None else enabled and self.tty
        self._drawn = False

    def redraw(self) -> None:
        el = time.perf_counter() - self.t0
        if self.enabled and el >= QUIET_START:
            what = f"{self.what}: {self.detail}" if self.detail else self.what
            print("\r\x1b[K" + f"{what}, elapsed {el:.0f} s"[:160], end="", file=sys.stderr, flush=True)
            self._drawn = True

    def __enter__(self) -> "Activity":
        if self.enabled:
            _push(self)
        return self

    def __exit__(self, *exc) -> None:
        if self.enabled:
            with _lock:
                if self._drawn:
                    print("\r\x1b[K", end="", file=sys.stderr, flush=True)
                _pop(self)


class Progress:
    """``total`` items of ``unit`` (files, cases, solids); :meth:`begin` names the one running,
    :meth:`update` counts one done. ``always``: print (a line per tenth) even when stderr is not
    a terminal. ``work``: the whole work in the units that :meth:`update` counts (bytes, faces;
    default: one per item), for the ETA."""

    def __init__(self, total: int, unit: str = "files", *, enabled: bool = True, always: bool = False,
                 work: float | None = None):
        self.total, self.unit, self.done, self.failed = total, unit, 0, 0
        self.t0 = time.perf_counter()
        self.tty = sys.stderr.isatty()
        self.enabled = enabled and total > 0 and (always or progress_wanted())
        self._last_tenth = -1
        self._current = ""
        self._all, self._work = (float(work) if work else float(total)) or 1.0, 0.0
        self._eta: tuple[float, float] | None = None  # (the ETA last shown, when)
        if self.enabled and self.tty:
            _push(self)

    def eta(self) -> float | None:
        """Seconds left from the measured rate of work, moved at most ETA_STEP× from the last reading."""
        if not self.done:
            return None
        now = time.perf_counter()
        raw = (now - self.t0) / max(self._work, 1e-12) * (self._all - self._work)
        if self._eta is not None:
            last, when = self._eta
            ref = max(last - (now - when), 0.5)
            raw = min(max(raw, ref / ETA_STEP), ref * ETA_STEP)
        self._eta = (raw, now)
        return raw

    def _line(self) -> str:
        el = time.perf_counter() - self.t0
        left = self.eta() if self.done < self.total else None
        eta = f", ETA {left:.0f} s" if left is not None else ""
        bar = "#" * int(30 * self.done / self.total)
        failed = f", {self.failed} failed" if self.failed else ""
        now = f"; now {self._current}" if self._current and self.done < self.total else ""
        return f"[{bar:30s}] {self.done}/{self.total} {self.unit}{failed}, elapsed {el:.0f} s{eta}{now}"

    def redraw(self) -> None:
        if self.enabled and self.tty and self.done < self.total:
            print("\r\x1b[K" + self._line()[:160], end="", file=sys.stderr, flush=True)

    def _show(self, force_line: bool = False) -> None:
        if self.tty:
            line = self._line()[:160]
            print("\r\x1b[K" + line, end="" if self.done < self.total else "\n", file=sys.stderr, flush=True)
            if self.done >= self.total:
                _pop(self)
        elif force_line or self.done * 10 // self.total > self._last_tenth:
            self._last_tenth = self.done * 10 // self.total
            print(self._line(), file=sys.stderr, flush=True)

    def begin(self, name: str) -> None:
        """``name`` is the item now running (shown on a terminal, and on the first line)."""
        from .text import visible

        with _lock:
            self._current = visible(name)
            if self.enabled and (self.tty or self.done == 0):
                self._show(force_line=self.done == 0 and self._last_tenth < 0)

    def update(self, ok: bool = True, work: float | None = None) -> None:
        """One item done; ``work``: its share of the whole (default one item's)."""
        with _lock:
            self._work = min(self._all, self._work + (self._all / self.total if work is None else float(work)))
            self.done += 1
            self.failed += 0 if ok else 1
            if self.enabled:
                self._show()

    def close(self) -> None:
        """The work stopped before its end (an error): the line is no longer redrawn."""
        with _lock:
            if self.enabled and self.tty and self.done < self.total:
                print(file=sys.stderr, flush=True)
            _pop(self)
