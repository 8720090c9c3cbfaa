"""A small, tolerant ISO 10303-21 reader: entity instances by id, with their type names and
parsed parameters (lazily). Enough to follow references through units, representations and
products; geometry itself is left to OCCT."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import PropgeoError
from ..io import regular_file


class Part21Error(PropgeoError):
    """The text is not a readable ISO 10303-21 exchange structure."""


# what our reading of a malformed instance can raise (a parameter missing, of the wrong type, a
# zero where a divisor is, references nested without end): turned into a typed refusal
MALFORMED = (TypeError, IndexError, ValueError, ZeroDivisionError, RecursionError, AttributeError, KeyError,
             OverflowError, StopIteration)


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


_TOKEN = re.compile(
    r"\s*(?:(?P<str>'(?:[^']|'')*')|(?P<ref>#\d+)|(?P<enum>\.[A-Z_0-9]+\.)|"
    r"(?P<num>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)|(?P<kw>[A-Za-z_][A-Za-z_0-9]*)|(?P<p>[(),$*=]))",
    re.S,
)
_HEAD = re.compile(r"\s*#(\d+)\s*=\s*(.*)\Z", re.S)
_COMMENT = re.compile(r"/\*.*?\*/", re.S)
_USE = re.compile(r"#(\d+)(?!\d)(?!\s*=)")  # a reference (an instance's own "#id =" is not one)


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


_ESCAPE = re.compile(r"\\X2\\((?:[0-9A-Fa-f]{4})*)\\X0\\|\\X4\\((?:[0-9A-Fa-f]{8})*)\\X0\\|\\X\\([0-9A-Fa-f]{2})"
                     r"|\\S\\(.)|\\P[A-I]\\|\\\\", re.S)


def decode_string(text: str) -> str:
    """An ISO 10303-21 string's text: \\X2\\…\\X0\\ (UCS-2) and \\X4\\…\\X0\\ (UCS-4) runs,
    \\X\\hh (ISO 8859-1), \\S\\c (the upper half of the code page), page switches \\Pc\\
    dropped, and \\\\ for a backslash."""
    if "\\" not in text:
        return text

    def one(m):
        ucs2, ucs4, latin, upper = m.group(1), m.group(2), m.group(3), m.group(4)
        if ucs2 is not None:
            return "".join(chr(int(ucs2[k:k + 4], 16)) for k in range(0, len(ucs2), 4))
        if ucs4 is not None:
            return "".join(chr(min(int(ucs4[k:k + 8], 16), 0x10FFFF)) for k in range(0, len(ucs4), 8))
        if latin is not None:
            return chr(int(latin, 16))
        if upper is not None:
            return chr(ord(upper) + 128) if ord(upper) < 128 else upper
        return "\\" if m.group(0) == "\\\\" else ""

    return _ESCAPE.sub(one, text)


def _parse_value(kind, val, toks):
    if kind == "str":
        return decode_string(val[1:-1].replace("''", "'"))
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

    last: int | None = None  # the instance read last: where a malformed one is named
    _types: dict | None = field(default=None, repr=False)  # type name → ids (of_type's index)
    refs: tuple | None = field(default=None, repr=False)  # (using instance, referenced id) arrays, from the read

    def get(self, ref) -> dict[str, tuple]:
        """{type name: parameters} of instance ``ref`` (a Ref or an int); {} if missing."""
        i = ref.id if isinstance(ref, Ref) else int(ref)
        self.last = i
        if i not in self._cache:
            body = self.raw.get(i)
            try:
                self._cache[i] = parse_record(body) if body is not None else {}
            except (Part21Error, StopIteration):
                self._cache[i] = {}
        return self._cache[i]

    def described(self, exc: BaseException) -> str:
        """A malformed-entity failure in words, naming the instance read last (no raw text)."""
        where = f"entity #{self.last}" if self.last is not None else "an entity"
        body = self.raw.get(self.last, "") if self.last is not None else ""
        kind = body.lstrip().split("(", 1)[0].strip()[:40] if body else ""
        what = {RecursionError: "nests its references too deep"}.get(type(exc), "does not have the parameters its type needs")
        return f"{where}{f' ({kind})' if kind else ''} {what}"

    def of_type(self, name: str):
        """Ids of instances of type ``name``: simple instances by their type name (an index
        built once), complex ones ``(A(...) B(...))`` when they name it."""
        if self._types is None:
            index: dict[str, list[int]] = {}
            for i, body in self.raw.items():
                head = body.lstrip()
                key = "(" if head.startswith("(") else head.split("(", 1)[0].strip().upper()
                index.setdefault(key, []).append(i)
            self._types = index
        name = name.upper()
        complex_ = [i for i in self._types.get("(", []) if name in self.raw[i].upper()]
        return sorted(self._types.get(name, []) + complex_)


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
    blank = _blank(body)
    codes = np.frombuffer(blank.encode("latin-1", "replace"), np.uint8)  # its bytes, for the vectorised scans
    _check_numbers(path, blank, codes)
    _check_nesting(path, blank, codes)
    raw: dict[int, str] = {}
    ends = np.flatnonzero(codes == 59)  # every ';' outside strings and comments ends a statement
    owner: list[int] = []  # the instance of each statement (-1: not an instance)
    start = 0
    for end in ends.tolist():
        stmt = body[start:end]
        if "/*" in stmt:  # a comment inside a statement: dropped, as a tokenizer would
            stmt = _COMMENT.sub("", stmt)
        h = _HEAD.match(stmt)
        start = end + 1
        if h:
            ident = int(h.group(1))
            if ident > MAX_ID:
                raise Part21Error(f"{path}: entity #{h.group(1)[:24]} has an id beyond 2^31-1 (readers keep ids in "
                                  "32-bit integers)")
            if ident in raw:
                raise Part21Error(f"{path}: entity #{ident} is defined twice (instance ids must be unique)")
            raw[ident] = h.group(2)
            owner.append(ident)
        elif stmt.strip().upper().startswith("ENDSEC"):
            owner.append(-1)
            ends = ends[:len(owner)]
            break
        elif stmt.strip().upper().startswith("END-ISO-10303-21"):
            raise Part21Error(f"{path}: the DATA section has no ENDSEC (it runs into END-ISO-10303-21)")
        elif stmt.strip():  # the DATA section holds instances only: this is a syntax error
            last = next((o for o in reversed(owner) if o >= 0), None)
            after = f"after entity #{last}" if last is not None else "before its first entity"
            shown = " ".join(stmt.split())[:40]
            raise Part21Error(f"{path}: the DATA section has text that is not an entity instance {after}: {shown!r}")
        else:
            owner.append(-1)
    # every reference used, with the instance using it: one scan of the blanked text
    uses = [(m.start(), int(m.group(1))) for m in _USE.finditer(blank, 0, int(ends[-1]) + 1 if len(ends) else 0)]
    if uses:
        pos, dst = np.array(uses, np.int64).T
        src = np.asarray(owner, np.int64)[np.searchsorted(ends, pos)]
        keep = src >= 0
        refs = (src[keep], dst[keep])
    else:
        refs = (np.zeros(0, np.int64), np.zeros(0, np.int64))
    if not raw:
        raise Part21Error(f"{path}: the DATA section holds no entity instances")
    return Part21(str(path), header, raw, refs=refs)


_STRING = re.compile(r"'(?:[^']|'')*'")
_REF = re.compile(r"#(\d+)")
# numbers OCCT's healing cannot live with (it loops for minutes on them): non-finite words,
# exponents beyond float64, mantissas of absurd length
_BAD_NUMBER = re.compile(r"(?<![\w.#'])(?:NAN|INF|INFINITY)(?![\w.(])|[-+]?\d[\d.]*[eE][-+]?\d{3,}|\d{40,}", re.I)
_INSTANCE = re.compile(r"#(\d+)\s*=")
_EXPONENT3 = re.compile(r"[eE][-+]?\d{3}")


def _maybe_bad(blank: str, codes: np.ndarray) -> bool:
    """Whether the text can hold a number _BAD_NUMBER refuses: a word NAN or INF, a
    three-digit exponent, or a run of 40 digits (found on the bytes, vectorised)."""
    upper = blank.upper()
    if "NAN" in upper or "INF" in upper or _EXPONENT3.search(blank):
        return True
    digit = np.concatenate(([False], (codes >= 48) & (codes <= 57), [False]))
    edges = np.flatnonzero(digit[1:] != digit[:-1])
    return bool(len(edges)) and int((edges[1::2] - edges[::2]).max()) >= 40


MAX_ID = 2**31 - 1  # OCCT (and most readers) keep instance ids in 32-bit integers
MAX_DEPTH = 64  # parameter lists nested deeper than this are refused (real files stay below 8)
_TEXT = re.compile(r"'(?:[^']|'')*'|/\*.*?\*/", re.S)


def _blank(body: str) -> str:
    """The DATA section with the insides of strings and comments blanked (lengths kept), so a
    scan for numbers, parentheses or references sees only the structure."""
    return _TEXT.sub(lambda m: m.group(0)[0] + " " * (len(m.group(0)) - 2) + m.group(0)[-1], body)


def _where(blank: str, pos: int) -> str:
    start = blank.rfind("#", 0, pos)
    while start >= 0:
        head = _INSTANCE.match(blank, start)
        if head:
            return f"entity #{head.group(1)}"
        start = blank.rfind("#", 0, start)
    return "the DATA section"


def _check_nesting(path, blank: str, data: np.ndarray) -> None:
    """Refuse parameter lists nested deeper than MAX_DEPTH (OCCT's reader recurses on them and
    overflows its stack: a segfault), naming the instance; one vectorised pass, in chunks."""
    depth, chunk = 0, 1 << 24
    for a in range(0, len(data), chunk):
        d = data[a:a + chunk]
        run = depth + np.cumsum((d == 40).astype(np.int32) - (d == 41), dtype=np.int32)
        if len(run) and run.max() > MAX_DEPTH:
            pos = a + int(np.argmax(run > MAX_DEPTH))
            raise Part21Error(f"{path}: {_where(blank, pos)} nests its parameters more than {MAX_DEPTH} deep")
        depth = int(run[-1]) if len(run) else depth


def _check_numbers(path, blank: str, codes: np.ndarray) -> None:
    """Reject a non-finite, overflowing or absurdly long real before OCCT sees the file, naming
    the instance that holds it (one scan of the DATA section, strings blanked)."""
    if not _maybe_bad(blank, codes):  # the common case: a few cheap scans
        return
    for m in _BAD_NUMBER.finditer(blank):
        tok = m.group(0)
        if re.fullmatch(r"[-+]?\d[\d.]*[eE][-+]?\d{3,}", tok):
            try:
                value = float(tok)
            except ValueError:
                value = math.inf
            if math.isfinite(value):
                continue  # an exponent of three digits within range (1e-120, 1e200)
        where = _where(blank, m.start())
        shown = tok if len(tok) <= 24 else f"{tok[:12]}... ({len(tok)} characters)"
        raise Part21Error(f"{path}: {where} holds the number {shown}, which is not a finite float64 value")


def check_references(p21: "Part21") -> None:
    """Every ``#id`` used must be defined, and no instance may reach itself through its
    references. A dangling reference or a cycle (an assembly that contains itself) crashes
    OCCT's reader or its transfer (segfaults, measured on mutated files), so both are reported
    before OCCT sees the file, naming the instances."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    ids = np.fromiter(p21.raw.keys(), np.int64, len(p21.raw))
    order = np.sort(ids)
    if p21.refs is not None:
        src_a, dst_a = p21.refs
    else:  # a Part21 built otherwise: its references from the instances' text
        src, dst = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
        for ident, body in p21.raw.items():
            refs = [int(r) for r in _REF.findall(_STRING.sub("''", body))]
            src.append(np.full(len(refs), ident, np.int64))
            dst.append(np.asarray(refs, np.int64))
        src_a, dst_a = np.concatenate(src), np.concatenate(dst)
    at = np.clip(np.searchsorted(order, dst_a), 0, max(len(order) - 1, 0))
    missing = np.flatnonzero(order[at] != dst_a) if len(order) else np.arange(len(dst_a))
    if len(missing):
        k = missing[0]
        raise Part21Error(f"{p21.path}: entity #{src_a[k]} refers to #{dst_a[k]}, which the file does not define")
    loop = np.flatnonzero(src_a == dst_a)
    if len(loop):
        raise Part21Error(f"{p21.path}: entity #{src_a[loop[0]]} refers to itself")
    a, b = np.searchsorted(order, src_a), np.searchsorted(order, dst_a)
    graph = coo_matrix((np.ones(len(a), np.int8), (a, b)), shape=(len(order), len(order))).tocsr()
    n, label = connected_components(graph, directed=True, connection="strong")
    if n < len(order):  # a strongly connected component of more than one instance: a cycle
        big = np.flatnonzero(np.bincount(label) > 1)[0]
        members = order[label == big]
        shown = ", ".join(f"#{x}" for x in members[:6]) + (f" and {len(members) - 6} more" if len(members) > 6 else "")
        raise Part21Error(f"{p21.path}: entities {shown} refer to each other in a cycle (an instance that "
                          "contains itself)")


_USAGES = ("NEXT_ASSEMBLY_USAGE_OCCURRENCE", "ASSEMBLY_COMPONENT_USAGE", "PROMISSORY_USAGE_OCCURRENCE",
           "SPECIFIED_HIGHER_USAGE_OCCURRENCE", "QUANTIFIED_ASSEMBLY_COMPONENT_USAGE")


def check_assembly(p21: "Part21") -> None:
    """No product definition may contain itself through assembly usages (relating → related):
    OCCT's transfer recurses into such an assembly until it crashes. Reported with the usage
    that closes the cycle."""
    edges: dict[int, list[tuple[int, int]]] = {}
    for name in _USAGES:
        for i in p21.of_type(name):
            rec = p21.get(i)
            args = next((v for k, v in rec.items() if k in _USAGES), ())
            if len(args) >= 5 and isinstance(args[3], Ref) and isinstance(args[4], Ref):
                edges.setdefault(args[3].id, []).append((args[4].id, i))
    if not edges:
        return
    state: dict[int, int] = {}  # 1 on the path, 2 done
    for root in edges:
        if state.get(root):
            continue
        stack = [(root, iter(edges.get(root, ())))]
        state[root] = 1
        while stack:  # iterative depth-first search (a deep assembly must not overflow Python's stack)
            node, it = stack[-1]
            nxt = next(it, None)
            if nxt is None:
                state[node] = 2
                stack.pop()
                continue
            child, usage = nxt
            if state.get(child) == 1:
                raise Part21Error(f"{p21.path}: the assembly contains itself: usage #{usage} puts product definition "
                                  f"#{child} inside #{node}, which is already part of #{child}")
            if not state.get(child):
                state[child] = 1
                stack.append((child, iter(edges.get(child, ()))))
