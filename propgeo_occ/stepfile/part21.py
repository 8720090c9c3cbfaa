"""A small, tolerant ISO 10303-21 reader: entity instances by id, with their type names and
parsed parameters (lazily). Enough to follow references through units, representations and
products; geometry itself is left to OCCT."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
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


# the partial entities that carry an instance's name (its first attribute) in a complex instance,
# whose partials each list only their own attributes, in alphabetical order (ISO 10303-21, 12.2.5.2)
_NAMED_ROOTS = ("REPRESENTATION_ITEM", "SHAPE_ASPECT", "REPRESENTATION", "PRODUCT_DEFINITION", "PROPERTY_DEFINITION",
                "GEOMETRIC_TOLERANCE", "SHAPE_ASPECT_RELATIONSHIP", "REPRESENTATION_RELATIONSHIP",
                "CHARACTERIZED_OBJECT", "NAMED_UNIT", "REPRESENTATION_CONTEXT")


def attributes(rec: Mapping[str, tuple], *names: str) -> tuple:
    """An instance's parameters: those of the first of ``names`` it has; else, for a simple
    instance, its one list, and for a complex instance ``(A() B(...) C(...))`` the first partial
    entity that carries any (each partial lists only its own attributes, so an empty one such as
    ``COMPOSITE_SHAPE_ASPECT()`` is passed over); () when there are none."""
    for name in names:
        if name in rec:
            return rec[name]
    return next((args for args in rec.values() if args), ())


def label(rec: Mapping[str, tuple]) -> str:
    """An instance's name (its first attribute, where that is a string): of a simple instance,
    or of the partial entity of a complex one that carries the name (its root supertype, such
    as SHAPE_ASPECT or REPRESENTATION_ITEM, wherever it stands in the list); "" when it has none."""
    first = attributes(rec, *_NAMED_ROOTS) if len(rec) > 1 else attributes(rec)
    if not (first and isinstance(first[0], str)):
        first = next((a for a in rec.values() if a and isinstance(a[0], str)), ())
    return first[0] if first else ""


class Statements(Mapping):
    """The DATA section's instances: id → parameter text, in file order, sliced from the text on
    demand (a file of millions of instances holds one string, not millions of them)."""

    def __init__(self, text: str, ids: np.ndarray, begin: np.ndarray, end: np.ndarray):
        self._text, self.ids = text, ids
        self._order = np.argsort(ids, kind="stable")
        self._sorted = ids[self._order]
        self._begin, self._end = begin, end
        top = int(self._sorted[-1]) if len(ids) else -1
        self._dense: np.ndarray | None = None  # id → position, where ids are not too sparse for it
        if 0 <= top <= 4 * len(ids) + 1024 and (not len(ids) or self._sorted[0] >= 0):
            self._dense = np.full(top + 1, -1, np.int64)
            self._dense[ids] = np.arange(len(ids))

    def _index(self, ident) -> int:
        if not isinstance(ident, (int, np.integer)):
            return -1
        if self._dense is not None:
            return int(self._dense[ident]) if 0 <= ident < len(self._dense) else -1
        k = int(np.searchsorted(self._sorted, ident))
        return int(self._order[k]) if k < len(self._sorted) and self._sorted[k] == ident else -1

    def __getitem__(self, ident) -> str:
        k = self._index(ident)
        if k < 0:
            raise KeyError(ident)
        return self._text[self._begin[k]:self._end[k]]

    def __contains__(self, ident) -> bool:
        return self._index(ident) >= 0

    def __iter__(self):
        return iter(self.ids.tolist())

    def __len__(self) -> int:
        return len(self.ids)

    def items(self):  # type: ignore[override]  # in file order, without a lookup per instance
        text = self._text
        return ((i, text[b:e]) for i, b, e in zip(self.ids.tolist(), self._begin.tolist(), self._end.tolist()))


@dataclass
class Part21:
    """The DATA section: raw instance text by id, parsed on demand."""

    path: str
    header: str
    raw: Mapping[int, str]  # a dict, or the Statements of a read
    _cache: dict = field(default_factory=dict, repr=False)

    last: int | None = None  # the instance read last: where a malformed one is named
    _types: dict | None = field(default=None, repr=False)  # type name → ids (of_type's index)
    _complex: dict | None = field(default=None, repr=False)  # name → ids of complex instances holding it
    int_exponents: np.ndarray | None = field(default=None, repr=False)  # where an integer has an exponent (6E0)
    refs: tuple | None = field(default=None, repr=False)  # (using instance, referenced id) arrays, from the read
    _by_target: tuple | None = field(default=None, repr=False)  # the references sorted by referenced id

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

    def references(self) -> tuple[np.ndarray, np.ndarray]:
        """Every reference used, as (using instance, referenced id) arrays: from the read, or
        (for a Part21 built otherwise) from the instances' text, strings left out."""
        if self.refs is None:
            src, dst = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
            for ident, body in self.raw.items():
                refs = [int(r) for r in _REF.findall(_STRING.sub("''", body))]
                src.append(np.full(len(refs), ident, np.int64))
                dst.append(np.asarray(refs, np.int64))
            self.refs = (np.concatenate(src), np.concatenate(dst))
        return self.refs

    def referrers(self, ident: int) -> list[int]:
        """The instances that refer to ``ident`` (each once, in file order of their references)."""
        if self._by_target is None:
            src, dst = self.references()
            order = np.argsort(dst, kind="stable")
            self._by_target = (dst[order], src[order])
        dst, src = self._by_target
        a, b = np.searchsorted(dst, ident), np.searchsorted(dst, ident, side="right")
        return list(dict.fromkeys(src[a:b].tolist()))

    def described(self, exc: BaseException) -> str:
        """A malformed-entity failure in words, naming the instance read last (no raw text)."""
        where = f"entity #{self.last}" if self.last is not None else "an entity"
        body = self.raw.get(self.last, "") if self.last is not None else ""
        kind = body.lstrip().split("(", 1)[0].strip()[:40] if body else ""
        what = {RecursionError: "nests its references too deep"}.get(type(exc), "does not have the parameters its type needs")
        return f"{where}{f' ({kind})' if kind else ''} {what}"

    def _index_types(self) -> dict:
        """type name → ids, built once: simple instances by their type name, complex ones
        ``(A(...) B(...))`` under "(" (and, in :meth:`_index_complex`, under every name)."""
        if self._types is None:
            index: dict[str, list[int]] = {}
            for i, body in self.raw.items():
                head = body.lstrip()
                key = "(" if head.startswith("(") else head.split("(", 1)[0].strip().upper()
                index.setdefault(key, []).append(i)
            self._types = index
        return self._types

    def _index_complex(self) -> dict:
        """name → ids of the complex instances that hold it (as a partial type or a typed
        parameter), built once."""
        if self._complex is None:
            index: dict[str, list[int]] = {}
            for i in self._index_types().get("(", []):
                for word in set(_WORD.findall(_STRING.sub("''", self.raw[i]).upper())):
                    index.setdefault(word, []).append(i)
            self._complex = index
        return self._complex

    def of_type(self, name: str):
        """Ids of instances of type ``name``: simple instances by their type name, complex
        ones ``(A(...) B(...))`` when they name it (indexes built once)."""
        name = name.upper()
        return sorted(self._index_types().get(name, []) + self._index_complex().get(name, []))

    def is_a(self, ident: int, name: str) -> bool:
        """Instance ``ident`` is of type ``name`` (simple, or a complex one that names it)."""
        body = self.raw.get(ident)
        if body is None:
            return False
        head = body.lstrip()
        if head.startswith("("):
            return name.upper() in _WORD.findall(_STRING.sub("''", head).upper())
        return head.split("(", 1)[0].strip().upper() == name.upper()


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
    if not data or data.isspace():
        raise Part21Error(f"{path}: the file is empty")
    text = data.decode("latin-1")
    del data
    if "ISO-10303-21" not in text[:2000]:
        raise Part21Error(f"{path}: not a STEP file (no ISO-10303-21 header)")
    m_data = re.search(r"\bDATA\s*(\([^;]*\))?\s*;", text)
    if not m_data:
        raise Part21Error(f"{path}: no DATA section")
    if not re.search(r"END-ISO-10303-21\s*;", text[-4000:] if len(text) > 4000 else text):
        raise Part21Error(f"{path}: truncated (no END-ISO-10303-21;)")
    header = text[: m_data.start()]
    end = _END.search(text, m_data.end())  # what follows END-ISO-10303-21; is no part of the file (OCCT ignores it too)
    body = text[m_data.end() - 1:end.end() if end else len(text)]  # from the ';' that closes the DATA header
    del text
    codes = _blanked(body)  # the bytes, strings and comments blanked, for the vectorised scans
    blank = codes.tobytes().decode("latin-1")  # the same as text, for the regular expressions
    if "/*" not in body and body.count("'") % 2:  # an odd count of quotes: a string never closed
        raise Part21Error(f"{path}: {_where(blank, body.rindex(chr(39)))} opens a string that is never closed")
    _check_numbers(path, blank, codes)
    _check_nesting(path, blank, codes)
    source = _uncommented(body) if "/*" in body else body  # comments inside statements dropped (lengths kept)
    sections = list(_NEXT_DATA.finditer(blank))
    if sections:  # more DATA sections: one id space (ISO 10303-21, 10), so read as one and refuse an id twice
        chars = bytearray(source.encode("latin-1", "replace"))
        for m in sections:
            a, b = m.start() + 1, m.end()  # keep the ';' that ends the statement before
            codes[a:b] = 32
            chars[a:b] = b" " * (b - a)
        blank = codes.tobytes().decode("latin-1")
        source = chars.decode("latin-1")
    try:
        raw, types, refs = _instances(path, source, blank, codes)
    except Part21Error as exc:
        if sections and "is defined twice" in str(exc):
            raise Part21Error(f"{exc} (the file has {len(sections) + 1} DATA sections, and an id may be used once in "
                              "all of them: a section repeated would count its bodies twice)") from None
        raise
    if not raw:
        raise Part21Error(f"{path}: the DATA section holds no entity instances")
    return Part21(str(path), header, raw, _types=types, refs=refs, int_exponents=_integer_exponents(codes))


_END = re.compile(r"ENDSEC[ \t\r\n\f]*;[ \t\r\n\f]*END-ISO-10303-21[ \t\r\n\f]*;")
# the end of one DATA section and the start of the next, from the ';' before ENDSEC
_NEXT_DATA = re.compile(r";[ \t\r\n\f]*ENDSEC[ \t\r\n\f]*;[ \t\r\n\f]*DATA[ \t\r\n\f]*(\([^;]*\))?[ \t\r\n\f]*;")


# a statement's head, found at the ';' before it: "#id =" and its type name ("(" for a complex instance)
_HEADS = re.compile(r";[ \t\r\n\f]*#\d+[ \t\r\n\f]*=[ \t\r\n\f]*(\(|[A-Za-z_][A-Za-z_0-9]*)?")
_HEAD_ID = re.compile(r";[ \t\r\n\f]*#(\d+)")
_ENDSEC = re.compile(r"ENDSEC[ \t\r\n\f]*;")


def _instances(path, source: str, blank: str, codes: np.ndarray):
    """The DATA section's instances: {id: parameter text}, the type index, and every reference
    used as (using instance, referenced id) arrays. The text starts at the ';' that closes the
    DATA header; statements end at the ';' of the blanked text, and every statement before
    ENDSEC must be an instance ``#id = ...``. Vectorised: one regex pass over the statement
    heads (each found at the ';' before it), one numpy pass over the '#' characters."""
    stop = _endsec(blank)
    ends = np.flatnonzero(codes[:len(blank) if stop is None else stop] == 59)
    heads = _HEADS.findall(blank, 0, len(blank) if stop is None else stop)
    if stop is None or len(heads) != len(ends) - 1:
        _refuse_statements(path, blank, ends, stop)
    # outside strings, '=' is only in the heads "#id =": one per statement, its parameters after it
    equals = np.flatnonzero(codes[:int(ends[-1])] == 61)
    if len(equals) != len(heads):  # every statement has its head's; one has another
        second = equals[1:][np.diff(np.searchsorted(ends[1:], equals)) == 0][0]
        raise Part21Error(f"{path}: {_where(blank, int(second))} has an '=' outside a string (only an instance's "
                          "name has one)")
    hashes = np.flatnonzero(codes[:int(ends[-1])] == 35)
    heads_at = hashes[np.searchsorted(hashes, equals) - 1]  # each statement's own '#': the last before its '='
    ids, digits = _digits(codes, heads_at)
    if np.any(digits > 10) or (len(ids) and ids.max() > MAX_ID):
        k = int(np.argmax((digits > 10) | (ids > MAX_ID)))
        shown = _HEAD_ID.match(blank, int(ends[k])).group(1)
        raise Part21Error(f"{path}: entity #{shown[:24]} has an id beyond 2^31-1 (readers keep ids in 32-bit integers)")
    raw = Statements(source, ids, equals + 1, ends[1:])
    twice = np.flatnonzero(raw._sorted[1:] == raw._sorted[:-1])
    if len(twice):
        raise Part21Error(f"{path}: entity #{int(raw._sorted[twice[0]])} is defined twice (instance ids must be unique)")
    types: dict[str, list[int]] = {}
    for ident, kind in zip(ids.tolist(), heads):
        if kind not in types:
            types[kind] = []
        types[kind].append(ident)
    for kind in [k for k in types if k.upper() != k]:  # type names are case-insensitive
        types.setdefault(kind.upper(), []).extend(types.pop(kind))
    return raw, types, _references(path, blank, codes, ends[1:], ids, equals, hashes)


def _endsec(blank: str) -> int | None:
    """Where the DATA section's ENDSEC statement starts (None if it has none)."""
    for m in _ENDSEC.finditer(blank):
        j = m.start() - 1
        while j >= 0 and blank[j] in " \t\r\n\f":
            j -= 1
        if j >= 0 and blank[j] == ";":
            return j + 1
    return None


def _digits(codes: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The number after each '#' at ``at`` and how many digits it has (read up to 11: an id has
    at most 10)."""
    value = np.zeros(len(at), np.int64)
    digits = np.zeros(len(at), np.int64)
    going = np.ones(len(at), bool)
    for k in range(1, 12):
        c = codes[np.minimum(at + k, len(codes) - 1)].astype(np.int64) - 48
        going &= (c >= 0) & (c <= 9) & (at + k < len(codes))
        if not going.any():
            break
        value = np.where(going, value * 10 + c, value)
        digits += going
    return value, digits


def _references(path, blank: str, codes: np.ndarray, ends: np.ndarray, ids: np.ndarray, equals: np.ndarray,
                hashes: np.ndarray):
    """Every ``#id`` used after an instance's head, as (using instance, referenced id) arrays:
    the '#' characters of the blanked text after each statement's '=', and their digits, read
    in chunks. A '#' without digits, or with more than ids have, is refused."""
    src, dst = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
    chunk = 1 << 20
    for a in range(0, len(hashes), chunk):
        at = hashes[a:a + chunk]
        at = at[at > equals[np.searchsorted(ends, at)]]  # a statement's own "#id =" is not a reference
        value, digits = _digits(codes, at)
        bad = np.flatnonzero((digits == 0) | (digits > 10) | (value > MAX_ID))
        if len(bad):
            what = "a '#' without an id" if digits[bad[0]] == 0 else "a reference to an id beyond 2^31-1"
            raise Part21Error(f"{path}: {_where(blank, int(at[bad[0]]))} holds {what}")
        src.append(ids[np.searchsorted(ends, at)])
        dst.append(value)
    return np.concatenate(src), np.concatenate(dst)


def _refuse_statements(path, blank: str, ends: np.ndarray, stop: int | None) -> None:
    """The precise refusal for a DATA section whose statements are not all instances."""
    for k in range(len(ends) - 1):
        a, b = int(ends[k]), int(ends[k + 1])
        stmt = blank[a + 1:b]
        head = _HEADS.match(blank, a)
        if head and stop is None and re.search(r"\bENDSEC\s*$", stmt):
            raise Part21Error(f"{path}: entity #{_HEAD_ID.match(blank, a).group(1)} runs into ENDSEC (the ';' that "
                              "ends it is missing)")
        if head or not stmt.strip():
            continue
        if stmt.strip().upper().startswith("END-ISO-10303-21"):
            raise Part21Error(f"{path}: the DATA section has no ENDSEC (it runs into END-ISO-10303-21)")
        before = _HEAD_ID.findall(blank, 0, a)
        after = f"after entity #{before[-1]}" if before else "before its first entity"
        shown = " ".join(stmt.split())[:40]
        raise Part21Error(f"{path}: the DATA section has text that is not an entity instance {after}: {shown!r}")
    if stop is None:
        raise Part21Error(f"{path}: the DATA section has no ENDSEC")
    raise Part21Error(f"{path}: the DATA section has an empty statement (a ';' with nothing before it)")


_STRING = re.compile(r"'(?:[^']|'')*'")
_REF = re.compile(r"#(\d+)")
_WORD = re.compile(r"[A-Z_][A-Z0-9_]*")  # a type name (upper case, as Part 21 writes them)
_INSTANCE = re.compile(r"#(\d+)\s*=")
# an exponent of 100 or more (a negative one, however long, gives a finite value)
_EXPONENT3 = re.compile(r"[eE]\+?0*[1-9]\d\d")


def _integer_exponents(codes: np.ndarray) -> np.ndarray:
    """Offsets of the exponent letters of integers written with an exponent (``6E0``,
    ``1E-09``: no Part 21 number, which OCCT's scanner misreads), strings and comments blanked:
    an E after a digit run that no point, letter or underscore precedes. Vectorised over the E
    letters."""
    n = len(codes)
    e = np.flatnonzero((codes == 69) | (codes == 101))
    e = e[(e > 0) & (e + 2 < n)]
    if not len(e):
        return e
    digit = lambda c: (c >= 48) & (c <= 57)  # noqa: E731
    after = codes[e + 1]
    e = e[digit(after) | (((after == 43) | (after == 45)) & digit(codes[np.minimum(e + 2, n - 1)]))]
    e = e[digit(codes[e - 1])]  # a digit before the E
    j = e - 1
    going = np.ones(len(e), bool)
    for _ in range(64):  # back over the digits (a longer run is checked as 'not an integer': fine)
        going &= (j > 0) & digit(codes[np.maximum(j, 0)])
        if not going.any():
            break
        j = np.where(going, j - 1, j)
    before = codes[np.maximum(j, 0)]
    word = ((before >= 65) & (before <= 90)) | ((before >= 97) & (before <= 122)) | (before == 95) | (before == 46)
    return e[~word & (j >= 0)]


def _maybe_bad(blank: str, codes: np.ndarray) -> bool:
    """Whether the text can hold a number that float64 cannot (see :func:`_check_numbers`): a
    word NAN or INF, an exponent of 100 or more, or a run of 40 digits (a value beyond float64
    needs an exponent of 309 or as many digits; most long runs are finite, and are then read
    one by one). Vectorised on the bytes: a run of 40 digits holds an
    aligned block of 20, an exponent is a letter E followed by digits; a leading zero in an
    exponent is read exactly)."""
    n, chunk = len(codes), 20 << 20  # chunks of a multiple of 20 bytes
    for a in range(0, n, chunk):
        upper = blank[a:a + chunk + 3].upper()
        if "NAN" in upper or "INF" in upper:
            return True
        d = codes[a:a + chunk]
        blocks = d[:len(d) - len(d) % 20].reshape(-1, 20)
        if np.any(((blocks >= 48) & (blocks <= 57)).all(axis=1)):
            return True
        e = a + np.flatnonzero((d == 69) | (d == 101))
        e = e[e + 4 < n]
        q = e + 1 + (codes[e + 1] == 43)  # past a '+' (a '-' gives a finite value, however long)
        three = np.ones(len(q), bool)
        for k in range(3):
            c = codes[q + k]
            three &= (c >= 48) & (c <= 57)
        first = codes[q[three]]
        if np.any(first != 48):
            return True
        if len(first) and _EXPONENT3.search(blank, a, a + chunk + 8):  # leading zeros in an exponent: read exactly
            return True
    return False


MAX_ID = 2**31 - 1  # OCCT (and most readers) keep instance ids in 32-bit integers
MAX_DEPTH = 64  # parameter lists nested deeper than this are refused (real files stay below 8)
_TEXT = re.compile(r"'(?:[^']|'')*'|/\*.*?\*/", re.S)


def _blanked(body: str) -> np.ndarray:
    """The text's bytes with the insides of strings and comments blanked (lengths kept), so a
    scan for numbers, parentheses or references sees only the structure. Without comments, on
    the bytes: a character is inside a string when an odd number of quotes precede it (a doubled
    quote inside a string toggles twice), in chunks of 16 MB."""
    if "/*" in body:  # strings keep their quotes, comments become spaces
        body = _TEXT.sub(lambda m: "'" + " " * (len(m.group(0)) - 2) + "'" if m.group(0)[0] == "'"
                         else " " * len(m.group(0)), body)
        return np.frombuffer(body.encode("latin-1", "replace"), np.uint8)
    out = np.frombuffer(body.encode("latin-1", "replace"), np.uint8).copy()
    inside, chunk = 0, 1 << 24
    for a in range(0, len(out), chunk):
        d = out[a:a + chunk]
        quote = d == 39
        odd = np.bitwise_xor.accumulate(quote.view(np.uint8)) ^ inside
        d[(odd == 1) & ~quote] = 32
        inside = int(odd[-1])
    return out


def _blank(body: str) -> str:
    """:func:`_blanked` as text."""
    return _blanked(body).tobytes().decode("latin-1")


def _uncommented(body: str) -> str:
    """The text with its comments (outside strings) turned to spaces, lengths kept."""
    return _TEXT.sub(lambda m: m.group(0) if m.group(0)[0] == "'" else " " * len(m.group(0)), body)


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
    overflows its stack: a segfault), a ')' without its '(' and a statement that ends (';')
    with a list still open, naming the instance; the parentheses and ';' only, in chunks."""
    depth, chunk = 0, 1 << 24
    for a in range(0, len(data), chunk):
        d = data[a:a + chunk]
        at = np.flatnonzero((d == 40) | (d == 41) | (d == 59))
        step = np.where(d[at] == 40, 1, np.where(d[at] == 41, -1, 0))
        run = depth + np.cumsum(step, dtype=np.int64)
        if len(run) and run.max() > MAX_DEPTH:
            pos = a + int(at[np.argmax(run > MAX_DEPTH)])
            raise Part21Error(f"{path}: {_where(blank, pos)} nests its parameters more than {MAX_DEPTH} deep")
        bad = (run < 0) | ((d[at] == 59) & (run != 0))
        if bad.any():
            k = int(np.argmax(bad))
            pos = a + int(at[k])
            what = "closes a parameter list it never opened" if run[k] < 0 else "ends with a parameter list still open"
            raise Part21Error(f"{path}: {_where(blank, pos)} {what}")
        depth = int(run[-1]) if len(run) else depth


# a number token of the Part 21 grammar (REAL = [sign] digit {digit} "." {digit} ["E" [sign] digit
# {digit}], and integers), as a whole: not inside a name, a reference or another number
_NUMBER = re.compile(r"(?<![\w.#])[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?(?![\w.])")
_WORDS = re.compile(r"(?<![\w.#'])(?:NAN|INF|INFINITY)(?![\w.(])", re.I)


def _check_numbers(path, blank: str, codes: np.ndarray) -> None:
    """Reject a non-finite or overflowing real (a NAN or INF word, 1.E999, a 5000-digit integer
    part) before OCCT sees the file, naming the instance that holds it: OCCT's healing loops for
    minutes on them. A real of any length whose value float64 holds is read (zoo.dev writes
    ``-0.000…0104589167905263``, 48 characters, for 1.05e-34). One cheap scan decides whether
    the text can hold such a number at all; only then are its long numbers read."""
    if not _maybe_bad(blank, codes):  # the common case: a few cheap scans
        return
    for m in _WORDS.finditer(blank):
        raise Part21Error(f"{path}: {_where(blank, m.start())} holds the number {m.group(0)}, which is not a finite "
                          "float64 value")
    for m in _NUMBER.finditer(blank):
        tok = m.group(0)
        if len(tok) < 24 and not _EXPONENT3.search(tok):
            continue  # short, with an exponent below 100: finite
        try:
            value = float(tok)
        except (ValueError, OverflowError):
            value = math.inf
        if math.isfinite(value):
            continue
        shown = tok if len(tok) <= 24 else f"{tok[:12]}... ({len(tok)} characters)"
        raise Part21Error(f"{path}: {_where(blank, m.start())} holds the number {shown}, which is not a finite "
                          "float64 value")


def check_references(p21: "Part21") -> None:
    """Every ``#id`` used must be defined, and no instance may reach itself through its
    references. A dangling reference or a cycle (an assembly that contains itself) crashes
    OCCT's reader or its transfer (segfaults, measured on mutated files), so both are reported
    before OCCT sees the file, naming the instances."""
    ids = p21.raw.ids if isinstance(p21.raw, Statements) else np.fromiter(p21.raw.keys(), np.int64, len(p21.raw))
    order = np.sort(ids)
    src_a, dst_a = p21.references()
    at = np.clip(np.searchsorted(order, dst_a), 0, max(len(order) - 1, 0))
    missing = np.flatnonzero(order[at] != dst_a) if len(order) else np.arange(len(dst_a))
    if len(missing):
        k = missing[0]
        raise Part21Error(f"{p21.path}: entity #{src_a[k]} refers to #{dst_a[k]}, which the file does not define")
    loop = np.flatnonzero(src_a == dst_a)
    if len(loop):
        raise Part21Error(f"{p21.path}: entity #{src_a[loop[0]]} refers to itself")
    a, b = np.searchsorted(order, src_a), np.searchsorted(order, dst_a)
    if _acyclic(len(order), a, b):
        return
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    graph = coo_matrix((np.ones(len(a), np.int8), (a, b)), shape=(len(order), len(order))).tocsr()
    n, label = connected_components(graph, directed=True, connection="strong")
    if n < len(order):  # a strongly connected component of more than one instance: a cycle
        big = np.flatnonzero(np.bincount(label) > 1)[0]
        members = order[label == big]
        shown = ", ".join(f"#{x}" for x in members[:6]) + (f" and {len(members) - 6} more" if len(members) > 6 else "")
        raise Part21Error(f"{p21.path}: entities {shown} refer to each other in a cycle (an instance that "
                          "contains itself)")


PEEL_ROUNDS = 64  # reference depth a file's graph is peeled to (real files stay below 30)


def _acyclic(n: int, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the graph of edges a → b on n nodes is acyclic, shown by peeling it: the nodes
    that refer to nothing left go, round after round (Kahn's algorithm, a round at a time). False
    when a round takes none (a cycle) or the graph is deeper than PEEL_ROUNDS (undecided: the
    strongly connected components decide)."""
    left = np.bincount(a, minlength=n)  # references each node still makes to nodes not yet gone
    alive = np.ones(n, bool)
    for _ in range(PEEL_ROUNDS):
        now = alive & (left == 0)
        if not now.any():
            break
        alive &= ~now
        left -= np.bincount(a[now[b]], minlength=n)  # the sources of the edges into them
    return not alive.any()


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
