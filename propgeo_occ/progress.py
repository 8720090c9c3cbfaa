"""Progress on stderr for long work (batch files, suite cases, the solids of one file): how
many are done, which one is running, elapsed time and an ETA. On a terminal one line is
redrawn in place; elsewhere (a log, CI) a line is printed per tenth of the work, and only when
asked (``always``, or ``PROPGEO_PROGRESS=1``). Nothing goes to stdout, so JSON output stays
clean."""

from __future__ import annotations

import os
import sys
import threading
import time

ENV = "PROPGEO_PROGRESS"


def progress_wanted() -> bool:
    """Progress goes to stderr when it is a terminal, or when PROPGEO_PROGRESS=1 asks for it."""
    return os.environ.get(ENV) == "1" or sys.stderr.isatty()


class Progress:
    """``total`` items of ``unit`` (files, cases, solids); :meth:`begin` names the one running,
    :meth:`update` counts one done. ``always``: print (a line per tenth) even when stderr is not
    a terminal."""

    def __init__(self, total: int, unit: str = "files", *, enabled: bool = True, always: bool = False):
        self.total, self.unit, self.done, self.failed = total, unit, 0, 0
        self.t0 = time.perf_counter()
        self.tty = sys.stderr.isatty()
        self.enabled = enabled and total > 0 and (always or progress_wanted())
        self._lock = threading.Lock()
        self._last_tenth = -1
        self._current = ""

    def _line(self) -> str:
        el = time.perf_counter() - self.t0
        eta = f", ETA {el / self.done * (self.total - self.done):.0f} s" if self.done else ""
        bar = "#" * int(30 * self.done / self.total)
        failed = f", {self.failed} failed" if self.failed else ""
        now = f"; now {self._current}" if self._current and self.done < self.total else ""
        return f"[{bar:30s}] {self.done}/{self.total} {self.unit}{failed}, elapsed {el:.0f} s{eta}{now}"

    def _show(self, force_line: bool = False) -> None:
        if self.tty:
            line = self._line()[:160]
            print("\r\x1b[K" + line, end="" if self.done < self.total else "\n", file=sys.stderr, flush=True)
        elif force_line or self.done * 10 // self.total > self._last_tenth:
            self._last_tenth = self.done * 10 // self.total
            print(self._line(), file=sys.stderr, flush=True)

    def begin(self, name: str) -> None:
        """``name`` is the item now running (shown on a terminal, and on the first line)."""
        from .text import visible

        with self._lock:
            self._current = visible(name)
            if self.enabled and (self.tty or self.done == 0):
                self._show(force_line=self.done == 0 and self._last_tenth < 0)

    def update(self, ok: bool = True) -> None:
        with self._lock:
            self.done += 1
            self.failed += 0 if ok else 1
            if self.enabled:
                self._show()
