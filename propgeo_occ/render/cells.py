"""How a number or a text becomes a cell: the digits that tell engines apart, relative
differences, Markdown and CSV escaping. Every report uses these, so a value reads the same in
the console, report.md, report.csv and the pages."""

from __future__ import annotations

import csv
import html
import io
import math

from ..text import visible, visible_lines  # noqa: F401 - the reports' too


def shared_digits(values) -> int:
    """Significant digits enough to tell the values apart: those the closest two share, plus
    two (6 to 17). Values equal to the last bit get 17."""
    vals = [float(v) for v in values if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)]
    if len(vals) < 2 or any(v == 0 for v in vals):
        return 10
    ref = max(abs(v) for v in vals)
    gaps = [abs(a - b) for i, a in enumerate(vals) for b in vals[i + 1:] if a != b]
    if not gaps:
        return 17
    first = max(1, int(math.floor(-math.log10(min(gaps) / ref))) + 1)  # where the closest two first differ
    return max(6, min(17, first + 2))


def fmt(v, relative: bool = False) -> str:
    """A stored value as a cell: relative differences in 2-digit scientific notation, small
    numbers in scientific, others to 10 digits; booleans yes/NO; lists in parentheses."""
    if v is None or v == "":
        return ""
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, float):
        v += 0.0  # no -0
        if relative:
            return f"{v:.2e}"
        return f"{v:.3e}" if (v != 0 and abs(v) < 1e-3) else f"{v:.10g}"
    if isinstance(v, list):
        return "(" + ", ".join(fmt(x) for x in v) + ")"
    return str(v)


def g3(x: float) -> str:
    """Three significant digits; a dash for a value that is no finite number."""
    return f"{x:.3g}" if math.isfinite(x) else "—"


_MD_SPECIAL = str.maketrans({c: "\\" + c for c in "\\`*_[]|~!#"})


def md_escape(text: str) -> str:
    """A table cell that Markdown renders as the text it is: HTML escaped (no tag from a file or
    product name reaches the page), Markdown punctuation backslash-escaped, control and
    bidirectional characters shown as escapes (:func:`visible`), one line."""
    one_line = " ".join(visible(text).split())
    return html.escape(one_line, quote=False).translate(_MD_SPECIAL)


_CSV_FORMULA = ("=", "+", "-", "@", "\t", "\r")


def csv_cell(v):
    """OWASP's CSV-injection rule: a text cell that a spreadsheet would read as a formula
    (starting with = + - @ tab or CR) gets a leading apostrophe; control and bidirectional
    characters are shown as escapes (:func:`visible`). Numbers stay numbers."""
    if isinstance(v, str) and v.startswith(_CSV_FORMULA):
        return "'" + visible(v)
    return visible(v) if isinstance(v, str) else v


def csv_text(rows: list[dict], keys: list[str]) -> str:
    """Rows as CSV with the given columns (cells guarded by :func:`csv_cell`)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: csv_cell(v) for k, v in r.items()})
    return buf.getvalue()
