"""A small, tolerant ISO 10303-21 reader: entity instances by id, with their type names and
parsed parameters (lazily). Enough to follow references through units, representations and
products; geometry itself is left to OCCT."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import PropgeoError
from ..io import regular_file


class Part21Error(PropgeoError):
    """The text is not a readable ISO 10303-21 exchange structure."""


@dataclass(frozen=True, slots=True)
class Ref:
    """A reference ``#id`` to another instance."""

    id: int


@dataclass(frozen=True, slots=True)
class Typed:
    """A typed parameter such as ``LENGTH_MEASURE(25.4)``."""

    name: str
    args: tuple


@dataclass(frozen=True, slots=True)
class Enum:
    value: str


_CHUNK = re.compile(r"'(?:[^']|'')*'|/\*.*?\*/|;|[^';/]+|/", re.S)
_TOKEN = re.compile(
    r"\s*(?:(?P<str>'(?:[^']|'')*')|(?P<ref>#\d+)|(?P<enum>\.[A-Z_0-9]+\.)|"
    r"(?P<num>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)|(?P<kw>[A-Za-z_][A-Za-z_0-9]*)|(?P<p>[(),$*=]))",
    re.S,
)
_HEAD = re.compile(r"\s*#(\d+)\s*=\s*(.*)\Z", re.S)


def _tokens(text: str):
    pos, n = 0, len(text)
    while pos < n:
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            if text[pos:].strip() == "":
                return
            raise Part21Error(f"unexpected text {text[pos:pos + 20]!r}")
        pos = m.end()
        kind = m.lastgroup
        yield kind, m.group(kind)


def _parse_list(toks, closing=")"):
    out = []
    while True:
        kind, val = next(toks)
        if kind == "p" and val == closing:
            return tuple(out)
        if kind == "p" and val == ",":
            continue
        out.append(_parse_value(kind, val, toks))


def _parse_value(kind, val, toks):
    if kind == "str":
        return val[1:-1].replace("''", "'")
    if kind == "ref":
        return Ref(int(val[1:]))
    if kind == "enum":
        return Enum(val[1:-1])
    if kind == "num":
        return float(val)
    if kind == "kw":
        k2, v2 = next(toks)
        if k2 == "p" and v2 == "(":
            return Typed(val.upper(), _parse_list(toks))
        raise Part21Error(f"keyword {val} without parameters")
    if val == "(":
        return _parse_list(toks)
    if val in "$*":
        return None
    raise Part21Error(f"unexpected {val!r}")


def parse_record(body: str) -> dict[str, tuple]:
    """``NAME(args)`` or a complex ``(A(args) B(args))`` → {type name: args}."""
    toks = _tokens(body)
    kind, val = next(toks)
    if kind == "kw":
        k2, v2 = next(toks)
        if v2 != "(":
            raise Part21Error(f"{val}: expected '('")
        return {val.upper(): _parse_list(toks)}
    if val != "(":
        raise Part21Error("expected an entity name")
    parts = {}
    for kind, val in toks:
        if kind == "p" and val == ")":
            break
        if kind != "kw":
            raise Part21Error("expected an entity name in a complex instance")
        k2, v2 = next(toks)
        parts[val.upper()] = _parse_list(toks) if v2 == "(" else ()
    return parts


@dataclass
class Part21:
    """The DATA section: raw instance text by id, parsed on demand."""

    path: str
    header: str
    raw: dict[int, str]
    _cache: dict = field(default_factory=dict, repr=False)

    def get(self, ref) -> dict[str, tuple]:
        """{type name: parameters} of instance ``ref`` (a Ref or an int); {} if missing."""
        i = ref.id if isinstance(ref, Ref) else int(ref)
        if i not in self._cache:
            body = self.raw.get(i)
            try:
                self._cache[i] = parse_record(body) if body is not None else {}
            except (Part21Error, StopIteration):
                self._cache[i] = {}
        return self._cache[i]

    def of_type(self, name: str):
        """Ids of instances whose (first) type name is ``name`` (fast text scan)."""
        pat = re.compile(r"\s*\(?\s*" + name + r"\s*\(", re.I)
        return [i for i, body in self.raw.items() if pat.match(body) or (body.lstrip().startswith("(") and name in body.upper())]


def read_part21(path: str | Path) -> Part21:
    """Read and split a STEP file. Raises :class:`Part21Error` for a file that is not STEP,
    is empty, or is truncated (no END-ISO-10303-21 / no DATA section)."""
    path = Path(path)
    try:
        data = regular_file(path, "STEP file").read_bytes()
    except PropgeoError as exc:
        raise Part21Error(str(exc)) from None
    except OSError as exc:
        raise Part21Error(f"{path}: cannot read ({exc.strerror or exc})") from None
    if not data.strip():
        raise Part21Error(f"{path}: the file is empty")
    text = data.decode("latin-1")
    if "ISO-10303-21" not in text[:2000]:
        raise Part21Error(f"{path}: not a STEP file (no ISO-10303-21 header)")
    m_data = re.search(r"\bDATA\s*(\([^;]*\))?\s*;", text)
    if not m_data:
        raise Part21Error(f"{path}: no DATA section")
    if not re.search(r"END-ISO-10303-21\s*;", text[-4000:] if len(text) > 4000 else text):
        raise Part21Error(f"{path}: truncated (no END-ISO-10303-21;)")
    header = text[: m_data.start()]
    body = text[m_data.end():]
    _check_numbers(path, body)
    raw: dict[int, str] = {}
    buf: list[str] = []
    for m in _CHUNK.finditer(body):
        tok = m.group(0)
        if tok.startswith("/*"):
            continue
        if tok == ";":
            stmt = "".join(buf)
            buf = []
            h = _HEAD.match(stmt)
            if h:
                ident = int(h.group(1))
                if ident in raw:
                    raise Part21Error(f"{path}: entity #{ident} is defined twice (instance ids must be unique)")
                raw[ident] = h.group(2)
            elif stmt.strip().upper().startswith("ENDSEC"):
                break
            continue
        buf.append(tok)
    if not raw:
        raise Part21Error(f"{path}: the DATA section holds no entity instances")
    return Part21(str(path), header, raw)


_STRING = re.compile(r"'(?:[^']|'')*'")
_REF = re.compile(r"#(\d+)")
# numbers OCCT's healing cannot live with (it loops for minutes on them): non-finite words,
# exponents beyond float64, mantissas of absurd length
_BAD_NUMBER = re.compile(r"(?<![\w.#'])(?:NAN|INF|INFINITY)(?![\w.(])|[-+]?\d[\d.]*[eE][-+]?\d{3,}|\d{40,}", re.I)
_INSTANCE = re.compile(r"#(\d+)\s*=")


def _check_numbers(path, body: str) -> None:
    """Reject a non-finite, overflowing or absurdly long real before OCCT sees the file, naming
    the instance that holds it (one scan of the DATA section, strings blanked)."""
    blank = _STRING.sub(lambda m: "'" + " " * (len(m.group(0)) - 2) + "'", body)
    for m in _BAD_NUMBER.finditer(blank):
        tok = m.group(0)
        if re.fullmatch(r"[-+]?\d[\d.]*[eE][-+]?\d{3,}", tok):
            try:
                value = float(tok)
            except ValueError:
                value = math.inf
            if math.isfinite(value):
                continue  # an exponent of three digits within range (1e-120, 1e200)
        start = blank.rfind("#", 0, m.start())
        head = _INSTANCE.match(blank, start) if start >= 0 else None
        where = f"entity #{head.group(1)}" if head else "the DATA section"
        shown = tok if len(tok) <= 24 else f"{tok[:12]}... ({len(tok)} characters)"
        raise Part21Error(f"{path}: {where} holds the number {shown}, which is not a finite float64 value")


def check_references(p21: "Part21") -> None:
    """Every ``#id`` used must be defined. A dangling reference can crash OCCT's reader (a
    segfault, measured on mutated files), so it is reported before OCCT sees the file, naming
    the instance that uses it."""
    for ident, body in p21.raw.items():  # over instances; one regex scan each
        for ref in _REF.findall(_STRING.sub("''", body)):
            if int(ref) not in p21.raw:
                raise Part21Error(f"{p21.path}: entity #{ident} refers to #{ref}, which the file does not define")
