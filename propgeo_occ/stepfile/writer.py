"""Writing Part 21 beside the reader: edits of a file's DATA section that know strings,
comments and the id limit. Instances are dropped by id and new ones appended before ENDSEC
with fresh ids; the rest of the file is kept byte for byte."""

from __future__ import annotations

import re

from ..errors import PropgeoError
from .part21 import MAX_ID, Part21, _blank


def real(x: float) -> str:
    """A REAL parameter that reads back as the same float64."""
    return f"{float(x) + 0.0:.17E}"  # + 0.0: never -0 (the same number, without a sign that means nothing)


def string(s: str) -> str:
    """A STRING parameter: quotes doubled, backslashes and characters beyond ASCII encoded
    as ISO 10303-21 has them (\\\\, \\X2\\...\\X0\\, \\X4\\...\\X0\\), so any reader decodes the
    same text."""
    out = []
    for ch in s:
        code = ord(ch)
        if ch == "'":
            out.append("''")
        elif ch == "\\":
            out.append("\\\\")
        elif 32 <= code < 127:
            out.append(ch)
        elif code <= 0xFFFF:
            out.append(f"\\X2\\{code:04X}\\X0\\")
        else:
            out.append(f"\\X4\\{code:08X}\\X0\\")
    return "'" + "".join(out) + "'"


def fresh_ids(used, n: int):
    """n instance ids not in ``used``, above the largest if there is room below 2^31-1, else
    the smallest free ones (ids need not be ordered; readers keep them in 32-bit integers)."""
    top = max(used)
    if top + n <= MAX_ID:
        return iter(range(top + 1, top + n + 1))
    free = (i for i in range(1, MAX_ID + 1) if i not in used)
    return iter([next(free) for _ in range(n)])


_DATA = re.compile(r"\bDATA\s*(\([^;]*\))?\s*;")
_ENDSEC = re.compile(r"\bENDSEC\s*;")


class DataEdit:
    """Changes to one file's DATA section: ``drop`` ids, :meth:`add` instances (each gets a
    fresh id, below 2^31 at most ``capacity`` of them), then :meth:`applied` to the file's text."""

    def __init__(self, p21: Part21, capacity: int):
        self._fresh = fresh_ids(p21.raw, capacity)
        self._next = next(self._fresh)
        self.lines: list[str] = []
        self.ids: list[int] = []  # of the added instances, in order
        self.drop: set[int] = set()

    def add(self, body: str) -> int:
        """Append ``#id=body;`` and return its id."""
        if self._next is None:
            raise PropgeoError("more new instances than the edit was sized for")
        i, self._next = self._next, next(self._fresh, None)
        self.lines.append(f"#{i}={body};")
        self.ids.append(i)
        return i

    def applied(self, text: str, comment: str, where: object) -> tuple[str, int]:
        """(the edited text, how many statements were dropped). Statements, ';' and ENDSEC are
        found on the text with strings and comments blanked (same offsets), so none inside a
        string or a comment is taken for one; the new block goes before the DATA section's
        ENDSEC, in the file's own line ends. ``where`` names the file in errors."""
        m_data = _DATA.search(text)
        if m_data is None:
            raise PropgeoError(f"{where}: no DATA section")
        start = m_data.end()
        blank = _blank(text)
        end = _endsec_at(blank, start, where)
        removed = 0
        if self.drop:
            spans = _statement_spans(blank, start, end, self.drop)
            removed = len(spans)
            for a, b in sorted(spans, reverse=True):
                text, blank = text[:a] + text[b:], blank[:a] + blank[b:]
            end = _endsec_at(blank, start, where)
        line_end = "\r\n" if "\r\n" in text[:4000] else "\n"
        block = line_end.join([f"/* {comment} */"] + self.lines) + line_end
        return text[:end] + block + text[end:], removed


def _endsec_at(blank: str, start: int, where) -> int:
    """Where the DATA section's ENDSEC statement starts (never a word inside a string)."""
    m = _ENDSEC.search(blank, start)
    if m is None:
        raise PropgeoError(f"{where}: the DATA section has no ENDSEC")
    return m.start()


def _statement_spans(blank: str, start: int, end: int, ids: set[int]) -> list[tuple[int, int]]:
    """Spans of the statements ``#id = ...;`` (with their line end) of ``ids`` in the DATA
    section, on the blanked text."""
    spans = []
    for m in re.finditer(r"#(\d+)\s*=", blank[start:end]):
        if int(m.group(1)) not in ids:
            continue
        i = start + m.start()
        j = blank.find(";", start + m.end(), end)
        j = end if j < 0 else j + 1
        while j < end and blank[j] in "\r\n":
            j += 1
        spans.append((i, j))
    return spans
