"""Text as a terminal or a page may show it: what a file or product name holds is shown, never
obeyed (the console, the reports, the progress line and the CLI's error lines all use this)."""

from __future__ import annotations

import unicodedata

# characters that change what a terminal or a page shows instead of showing themselves: control
# characters (ESC recolours a terminal, BEL rings, a newline forges a line), the bidirectional
# controls (U+202E reverses the text after it: "gpj.exe" shows as "exe.jpg"), line separators
_BIDI = frozenset("\u061c\u200e\u200f\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069")


def _shown(c: str) -> str:
    if c == "\n":
        return "\\n"
    if c == "\t":
        return "\\t"
    if c == "\r":
        return "\\r"
    return f"\\x{ord(c):02x}" if ord(c) < 0x100 else f"\\u{ord(c):04x}"


def visible(text) -> str:
    """``text`` with every character that would act instead of show (control characters, the
    bidirectional overrides and isolates, line and paragraph separators) written as its escape
    (``\\x1b``, ``\\u202e``, ``\\n``): what a file or product name holds is shown, never obeyed.
    Everything else, accents and other scripts included, stays as it is."""
    text = str(text)
    if text.isprintable():
        return text
    return "".join(_shown(c) if (unicodedata.category(c) in ("Cc", "Zl", "Zp") or c in _BIDI) else c for c in text)


def visible_lines(lines) -> str:
    """Lines of a console report joined, each made :func:`visible` (a name's newline is shown as
    ``\\n``, so it cannot forge a line of ours)."""
    return "\n".join(visible(line) for line in lines)


def count(n: int, one: str, many: str | None = None) -> str:
    """``1 file``, ``2 files``; ``many`` for a plural that is not ``one + "s"`` (body, bodies)."""
    return f"{n} {one if n == 1 else (many or one + 's')}"


def indexed(names: list[str]) -> list[str]:
    """The names told apart: one that repeats gets its occurrence index (``bolt #1``, ``bolt #2``),
    one that does not stays as it is."""
    from collections import Counter

    total, seen, out = Counter(names), Counter(), []
    for n in names:
        seen[n] += 1
        out.append(f"{n} #{seen[n]}" if total[n] > 1 else n)
    return out
