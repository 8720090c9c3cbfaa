"""What makes a file's geometry undefined, found in its entities before OCCT is trusted with it:
a DIRECTION of length zero (or not finite), a placement whose axis or reference direction is not
a DIRECTION, a VECTOR of no direction or no finite magnitude, a point beyond 1e50 (the integrals
overflow), where a face or a part's placement
rests on it (each a refusal naming the entity: OCCT reads them into areas of 1e201), and the B-splines OCCT would drop (a face whose surface or
edge curve is not a valid B-spline is left out of its solid: :func:`bspline_problem` says why, so
the body that lost the face can say so instead of being reported as if it were whole)."""

from __future__ import annotations

import math
import re

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order

from .part21 import Part21, Part21Error, Ref, attributes

MAX_DEGREE = 25  # OCCT's B-spline degree limit
MAX_COORDINATE = 1e50  # beyond it, x⁵ (inertia's integrand, times a volume) overflows double precision
SHELLS = ("CLOSED_SHELL", "OPEN_SHELL")
# where the geometry we integrate starts: faces, and the placements of parts in assemblies
# (PMI's annotation planes, presentation and drawings are not among them)
ROOTS = ("ADVANCED_FACE", "FACE_SURFACE", "ITEM_DEFINED_TRANSFORMATION", "REPRESENTATION_MAP")


def geometry_entities(p21: Part21) -> set[int]:
    """The ids of the entities the solids' geometry rests on: everything reachable from a
    face or a part's placement (one breadth-first walk of the reference graph)."""
    roots = sorted({i for kind in ROOTS for i in p21.of_type(kind)})
    if not roots:
        return set()
    src, dst = p21.references()
    ids = np.unique(np.concatenate([src, dst, np.asarray(roots, np.int64)]))
    n = len(ids)
    a, b = np.searchsorted(ids, src), np.searchsorted(ids, dst)
    start = np.searchsorted(ids, roots)  # a virtual node n points at every root
    rows = np.concatenate([a, np.full(len(start), n)])
    cols = np.concatenate([b, start])
    graph = csr_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(n + 1, n + 1))
    order = breadth_first_order(graph, n, directed=True, return_predecessors=False)
    return set(ids[order[order < n]].tolist())


def check_geometry(p21: Part21) -> None:
    """Refuse, naming the entity, geometry that is undefined (see the module docstring), where
    the solids' geometry rests on it (a zero direction in a PMI annotation plane is not ours to
    refuse)."""
    used = None

    def ours(ident: int) -> bool:
        nonlocal used
        if used is None:
            used = geometry_entities(p21)
        return ident in used

    directions_fine, points_fine = _all_fine(p21)  # the common case, decided in one pass over the text
    for ident in () if directions_fine else p21.of_type("DIRECTION"):
        values = _ratios(p21, ident)
        if values is None:
            raise Part21Error(f"{p21.path}: entity #{ident} (DIRECTION) has direction ratios that are not numbers")
        if (not values or not all(math.isfinite(v) for v in values) or math.fsum(v * v for v in values) == 0.0) \
                and ours(ident):
            raise Part21Error(f"{p21.path}: entity #{ident} (DIRECTION) has no direction (its ratios are "
                              f"{tuple(values)}): the geometry that uses it is undefined")
    for ident, token in _integer_exponents(p21):
        if ours(ident):
            kind = next(iter(p21.get(ident)), "an entity")
            raise Part21Error(f"{p21.path}: entity #{ident} ({kind}) holds the number {token}, which is not a Part 21 "
                              f"real (a real has a decimal point: {_with_point(token)}); OCCT misreads it")
    for ident in () if points_fine else p21.of_type("CARTESIAN_POINT"):
        values = _ratios(p21, ident, "CARTESIAN_POINT")
        if values is None:
            raise Part21Error(f"{p21.path}: entity #{ident} (CARTESIAN_POINT) has coordinates that are not numbers")
        if not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE for v in values) and ours(ident):
            raise Part21Error(f"{p21.path}: entity #{ident} (CARTESIAN_POINT) has a coordinate beyond {MAX_COORDINATE:.0e} "
                              f"({tuple(values)}): the powers of it that volumes and inertia integrate overflow double "
                              "precision")
    for kind, slots in (("AXIS2_PLACEMENT_3D", (2, 3)), ("AXIS1_PLACEMENT", (2,)), ("AXIS2_PLACEMENT_2D", (2,))):
        for ident in p21.of_type(kind):
            args = _refs(p21, ident, kind)
            for k in slots:
                ref = args[k] if len(args) > k else None
                if isinstance(ref, Ref) and not p21.is_a(ref.id, "DIRECTION") and ours(ident):
                    what = next(iter(p21.get(ref)), "nothing")
                    raise Part21Error(f"{p21.path}: entity #{ident} ({kind}) has #{ref.id} ({what}) where a DIRECTION "
                                      "must be: its frame is undefined")
    for ident in p21.of_type("VECTOR"):
        ref, magnitude = _vector(p21, ident)
        if isinstance(ref, Ref) and not p21.is_a(ref.id, "DIRECTION") and ours(ident):
            raise Part21Error(f"{p21.path}: entity #{ident} (VECTOR) has #{ref.id} ({next(iter(p21.get(ref)), 'nothing')}) "
                              "where its DIRECTION must be")
        if not (isinstance(magnitude, float) and math.isfinite(magnitude) and magnitude >= 0) and ours(ident):
            raise Part21Error(f"{p21.path}: entity #{ident} (VECTOR) has a magnitude that is not a finite, non-negative "
                              f"number ({magnitude!r})")


# the simple instances as writers write them, read without the full parser (a file holds tens of
# thousands of each); anything else takes the parser
_NAME = r"\s*'(?:[^']|'')*'\s*"
_DIRECTION = re.compile(rf"\s*DIRECTION\s*\({_NAME},\s*\(([^()'#$*]*)\)\s*\)\s*")
_ALL_DIRECTIONS = re.compile(r"(?<![\w'])DIRECTION\s*\(\s*'(?:[^']|'')*'\s*,\s*\(([^()'#$*]*)\)\s*\)")
_ALL_POINTS = re.compile(r"(?<![\w'])CARTESIAN_POINT\s*\(\s*'(?:[^']|'')*'\s*,\s*\(([^()'#$*]*)\)\s*\)")
_POINT = re.compile(rf"\s*CARTESIAN_POINT\s*\({_NAME},\s*\(([^()'#$*]*)\)\s*\)\s*")
_PLACEMENT = re.compile(rf"\s*[A-Z0-9_]+\s*\({_NAME}((?:,\s*(?:#\d+|\$)\s*)+)\)\s*")
_VECTOR = re.compile(rf"\s*VECTOR\s*\({_NAME},\s*#(\d+)\s*,\s*([-+]?\d*\.\d*(?:[Ee][-+]?\d+)?)\s*\)\s*")


# an integer with an exponent (6E0, 1E-09): no Part 21 number (a REAL needs its point), and
# OCCT's scanner takes it apart into something else
_INT_EXPONENT = re.compile(r"(?<![\w.#'])[-+]?\d+[eE][-+]?\d+(?![\w.])")
_STRINGS = re.compile(r"'(?:[^']|'')*'")


def _numbers(text: str, pattern: re.Pattern) -> tuple[np.ndarray, np.ndarray] | None:
    """Every number list that ``pattern`` captures in ``text``, flat, with each list's length;
    None when one is not a list of numbers."""
    groups = [m.group(1) for m in pattern.finditer(text)]
    if not groups:
        return np.zeros(0), np.zeros(0, np.int64)
    lengths = np.array([g.count(",") + 1 for g in groups])
    try:
        values = np.array(",".join(groups).split(","), dtype=np.float64)
    except ValueError:
        return None
    return values, lengths


def _all_fine(p21: Part21) -> tuple[bool, bool]:
    """(every DIRECTION has a finite, non-zero direction; every CARTESIAN_POINT is finite and
    within :data:`MAX_COORDINATE`), read from the whole text at once; False where it cannot
    tell (the per-entity checks then decide, and name)."""
    if getattr(p21.raw, "_text", None) is None:
        return False, False
    raw = p21.raw
    directions_text = "\n".join(raw[i] for i in p21.of_type("DIRECTION"))
    points_text = "\n".join(raw[i] for i in p21.of_type("CARTESIAN_POINT"))
    with np.errstate(all="ignore"):
        d = _numbers(directions_text, _ALL_DIRECTIONS)
        directions = d is not None and len(d[0]) == int(d[1].sum()) and bool(np.all(np.isfinite(d[0]))) and (
            not len(d[1]) or bool(np.all(np.add.reduceat(d[0] * d[0], np.cumsum(d[1]) - d[1]) > 0)))
        c = _numbers(points_text, _ALL_POINTS)
        points = c is not None and bool(np.all(np.abs(c[0]) <= MAX_COORDINATE))  # NaN fails it too
    counted = len(p21.of_type("DIRECTION")), len(p21.of_type("CARTESIAN_POINT"))
    return (directions and d is not None and len(d[1]) == counted[0],
            points and c is not None and len(c[1]) == counted[1])


def _with_point(token: str) -> str:
    m = re.match(r"([-+]?\d+)([eE].*)", token)
    return f"{m.group(1)}.{m.group(2)}" if m else token


def _integer_exponents(p21: Part21):
    """(id, token) of every instance that holds an integer with an exponent outside its
    strings: from the read's vectorised scan (:attr:`Part21.int_exponents`); only the instances
    it hits are looked at again."""
    raw = p21.raw
    at = p21.int_exponents
    if at is not None and hasattr(raw, "_begin"):
        if not len(at):
            return
        order = np.argsort(raw._begin)
        starts = raw._begin[order]
        seen = set()
        for pos in at.tolist():
            k = int(np.searchsorted(starts, pos, side="right")) - 1
            if k < 0:
                continue
            ident = int(raw.ids[order[k]])
            if ident not in seen:
                seen.add(ident)
                m = _INT_EXPONENT.search(_STRINGS.sub("''", raw[ident]))
                if m:
                    yield ident, m.group(0)
        return
    for ident, body in raw.items():
        m = _INT_EXPONENT.search(_STRINGS.sub("''", body))
        if m:
            yield ident, m.group(0)


def _ratios(p21: Part21, ident: int, kind: str = "DIRECTION") -> list[float] | None:
    """A DIRECTION's ratios or a CARTESIAN_POINT's coordinates; None when they are not numbers."""
    m = (_DIRECTION if kind == "DIRECTION" else _POINT).fullmatch(p21.raw.get(ident, ""))
    if m:
        try:
            return [float(x) for x in m.group(1).split(",")] if m.group(1).strip() else []
        except ValueError:
            pass
    args = attributes(p21.get(ident), kind)
    ratios = args[1] if len(args) > 1 and isinstance(args[1], tuple) else ()
    try:
        return [float(x) for x in ratios]
    except (TypeError, ValueError):
        return None


def _refs(p21: Part21, ident: int, kind: str) -> tuple:
    """A placement's parameters (its name first), references as :class:`Ref`."""
    m = _PLACEMENT.fullmatch(p21.raw.get(ident, ""))
    if m and p21.raw[ident].lstrip().upper().startswith(kind):
        items = [x.strip() for x in m.group(1).split(",")[1:]]
        return ("",) + tuple(Ref(int(x[1:])) if x.startswith("#") else None for x in items)
    return attributes(p21.get(ident), kind)


def _vector(p21: Part21, ident: int) -> tuple:
    """A VECTOR's (direction reference, magnitude)."""
    m = _VECTOR.fullmatch(p21.raw.get(ident, ""))
    if m:
        try:
            return Ref(int(m.group(1))), float(m.group(2))
        except ValueError:
            pass
    args = attributes(p21.get(ident), "VECTOR")
    return (args[1] if len(args) > 1 else None), (args[2] if len(args) > 2 else None)


def _counts(x) -> list:
    return list(x) if isinstance(x, tuple) else []


def _problem(degree, ctrl_count: int, mults, knots) -> str:
    """What is wrong with one direction of a B-spline (degree, its control point count, knot
    multiplicities and knots), "" when nothing."""
    if not isinstance(degree, float) or degree != int(degree) or not 1 <= degree <= MAX_DEGREE:
        return f"its degree {degree!r} is not an integer from 1 to {MAX_DEGREE}"
    p = int(degree)
    mults, knots = _counts(mults), _counts(knots)
    if not mults or len(mults) != len(knots):
        return f"it has {len(mults)} knot multiplicities for {len(knots)} knots"
    if not all(isinstance(m, float) and m == int(m) and m >= 1 for m in mults):
        return "a knot multiplicity is not a positive integer"
    if not all(isinstance(k, float) and math.isfinite(k) for k in knots):
        return "a knot is not a finite number"
    if any(b <= a for a, b in zip(knots, knots[1:])):
        return "its knots do not increase"
    if any(m > p for m in mults[1:-1]) or mults[0] > p + 1 or mults[-1] > p + 1:
        return f"a knot's multiplicity exceeds what degree {p} allows"
    if ctrl_count < p + 1:
        return f"it has {ctrl_count} control points, too few for degree {p}"
    if int(sum(mults)) != ctrl_count + p + 1:
        return (f"its multiplicities add up to {int(sum(mults))}, where {ctrl_count} control points of degree {p} need "
                f"{ctrl_count + p + 1}")
    return ""


def _weights_problem(weights, shape: tuple[int, ...]) -> str:
    flat = [w for row in weights for w in row] if weights and isinstance(weights[0], tuple) else list(weights or ())
    count = 1
    for n in shape:
        count *= n
    if len(flat) != count:
        return f"it has {len(flat)} weights for {count} control points"
    if not all(isinstance(w, float) and math.isfinite(w) and w > 0 for w in flat):
        return "a weight is not positive"
    return ""


def bspline_problem(p21: Part21, ident: int) -> str:
    """Why entity ``ident`` (a B-spline curve or surface, simple or complex) is not a valid
    B-spline, in words; "" when it is one, or is not a B-spline at all."""
    rec = p21.get(ident)
    if "B_SPLINE_SURFACE_WITH_KNOTS" in rec:
        if "B_SPLINE_SURFACE" in rec:  # complex: the parts on their own partials
            head, knots = rec["B_SPLINE_SURFACE"], rec["B_SPLINE_SURFACE_WITH_KNOTS"]
            du, dv, ctrl = (list(head) + [None] * 3)[:3]
            mu, mv, ku, kv = (list(knots) + [None] * 4)[:4]
        else:
            args = list(rec["B_SPLINE_SURFACE_WITH_KNOTS"]) + [None] * 13
            du, dv, ctrl, mu, mv, ku, kv = args[1], args[2], args[3], args[8], args[9], args[10], args[11]
        rows = _counts(ctrl)
        nu, nv = len(rows), (len(rows[0]) if rows and isinstance(rows[0], tuple) else 0)
        if not nu or not nv or any(not isinstance(r, tuple) or len(r) != nv for r in rows):
            return "its control net is not a rectangular grid"
        for name, degree, count, mults, kn in (("u", du, nu, mu, ku), ("v", dv, nv, mv, kv)):
            why = _problem(degree, count, mults, kn)
            if why:
                return f"in {name}, {why}"
        if "RATIONAL_B_SPLINE_SURFACE" in rec:
            return _weights_problem(rec["RATIONAL_B_SPLINE_SURFACE"][0] if rec["RATIONAL_B_SPLINE_SURFACE"] else (),
                                    (nu, nv))
        return ""
    if "B_SPLINE_CURVE_WITH_KNOTS" in rec:
        if "B_SPLINE_CURVE" in rec:
            head, knots = rec["B_SPLINE_CURVE"], rec["B_SPLINE_CURVE_WITH_KNOTS"]
            degree, ctrl = (list(head) + [None] * 2)[:2]
            mults, kn = (list(knots) + [None] * 2)[:2]
        else:
            args = list(rec["B_SPLINE_CURVE_WITH_KNOTS"]) + [None] * 9
            degree, ctrl, mults, kn = args[1], args[2], args[6], args[7]
        count = len(_counts(ctrl))
        why = _problem(degree, count, mults, kn)
        if why:
            return why
        if "RATIONAL_B_SPLINE_CURVE" in rec:
            return _weights_problem(rec["RATIONAL_B_SPLINE_CURVE"][0] if rec["RATIONAL_B_SPLINE_CURVE"] else (), (count,))
        return ""
    return ""


def face_problem(p21: Part21, face: int) -> str:
    """Why OCCT could not read face ``face`` (an ADVANCED_FACE or FACE_SURFACE), as far as its
    entities tell: its surface or one of its edges' curves is not a valid B-spline; "" when
    nothing in them is wrong that we can see."""
    rec = p21.get(face)
    args = attributes(rec, "ADVANCED_FACE", "FACE_SURFACE")
    if len(args) > 2 and isinstance(args[2], Ref):
        why = bspline_problem(p21, args[2].id)
        if why:
            return f"its surface #{args[2].id} is not a valid B-spline: {why}"
    for bound in args[1] if len(args) > 1 and isinstance(args[1], tuple) else ():
        loop = attributes(p21.get(bound), "FACE_OUTER_BOUND", "FACE_BOUND")
        edges = attributes(p21.get(loop[1]), "EDGE_LOOP") if len(loop) > 1 and isinstance(loop[1], Ref) else ()
        for oe in edges[1] if len(edges) > 1 and isinstance(edges[1], tuple) else ():
            o = attributes(p21.get(oe), "ORIENTED_EDGE")
            ec = attributes(p21.get(o[3]), "EDGE_CURVE") if len(o) > 3 and isinstance(o[3], Ref) else ()
            curve = ec[3] if len(ec) > 3 and isinstance(ec[3], Ref) else None
            if curve is None:
                continue
            crec = p21.get(curve)
            inner = attributes(crec, "SURFACE_CURVE", "SEAM_CURVE")
            target = inner[1] if ("SURFACE_CURVE" in crec or "SEAM_CURVE" in crec) and len(inner) > 1 else curve
            if isinstance(target, Ref):
                why = bspline_problem(p21, target.id)
                if why:
                    return f"the curve #{target.id} of its edge #{o[3].id} is not a valid B-spline: {why}"
    return ""


def invalid_bsplines(p21: Part21) -> dict[int, str]:
    """Every B-spline curve or surface entity that is not a valid B-spline: {id: why}."""
    out = {}
    for kind in ("B_SPLINE_SURFACE_WITH_KNOTS", "B_SPLINE_CURVE_WITH_KNOTS"):
        for ident in p21.of_type(kind):
            why = bspline_problem(p21, ident)
            if why:
                out[ident] = why
    return out


def taken_anyway(p21: Part21, read: set[int]) -> dict[int, str]:
    """The faces OCCT read although their surface or an edge's curve is not a valid B-spline
    (OCCT takes decreasing knots, for one, and integrates whatever it makes of them): {face id:
    why}. Empty at once when the file has no invalid B-spline."""
    if not invalid_bsplines(p21):
        return {}
    return {f: why for f in sorted(read) if (why := face_problem(p21, f))}


def lost_faces(p21: Part21, read: set[int]) -> dict[int, list[tuple[int, str]]]:
    """The faces OCCT left out of shells it read some faces of: {shell id: [(face id, why)]},
    ``read`` the face entities of every body read. A shell none of whose faces was read is not
    one OCCT transferred (or it lost them all), and is not listed."""
    out: dict[int, list[tuple[int, str]]] = {}
    for kind in SHELLS:
        for shell in p21.of_type(kind):
            args = attributes(p21.get(shell), kind)
            faces = [r.id for r in args[1]] if len(args) > 1 and isinstance(args[1], tuple) else []
            missing = [f for f in faces if f not in read]
            if missing and len(missing) < len(faces):
                out[shell] = [(f, face_problem(p21, f) or "OCCT could not read it") for f in missing]
    return out
