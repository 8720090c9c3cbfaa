"""Properties of a user's STEP file: per body and in total, by our RIM and by OCCT, compared
with each other and with the validation properties the originating CAD system wrote."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import NotClosedError, PropgeoError
from ..progress import Progress, stage
from ..brep import Solid
from ..properties import MassProperties, combined, mass_properties, scaled, surface_properties
from ..properties.mass import moved, open_faces_volume, placement_between
from ..settings import TOL
from .matching import match_validation
from .reports import BodyKind, BodyReport, BodyStatus, FileReport

if TYPE_CHECKING:
    from ..occ.body_facts import BodyFacts
    from ..occ.step_read import Body


@dataclass(frozen=True)
class _Loaded:
    """A body as the load stage leaves it: the file's body, our solid in the report's unit (or
    why it has none), and what OCCT found (None: a body with no face)."""

    body: Body
    solid: Solid | str
    facts: BodyFacts | None


def _load(bodies, *, eps: float, engines: tuple[str, ...], f: float, adaptive: bool = True) -> list[_Loaded]:
    """The load stage after the file: our solids, then OCCT's findings, for every body at once
    (its adaptive rule at ``eps`` too, with ``adaptive``; otherwise only where the references
    stage finds it needed)."""
    from ..occ.body_facts import bodies_facts
    from ..occ.load import body_solids

    solids: list[Solid | str] = body_solids(bodies, f) if "rim" in engines else ["not asked"] * len(bodies)
    facts = bodies_facts(bodies, f=f, eps=eps, engines=engines, adaptive=adaptive)
    return [_Loaded(b, s, x) for b, s, x in zip(bodies, solids, facts)]


def _rim(x: _Loaded, solid: Solid, f: float, instances: dict | None) -> tuple[MassProperties, Solid, np.ndarray]:
    """RIM of a body; a repeated instance of a part integrated before is that result moved.
    Also the solid whose integrals stand for it, and the motion (4 × 4) from this body to that
    solid's frame (points about which the faces' open volume is wanted go through it)."""
    body = x.body
    first = instances.get(body.definition) if instances is not None and body.definition else None
    if first is not None:
        props, placement, ref = first
        m = placement_between(placement, body.placement)
        m[:3, 3] *= f
        back = placement_between(m, None)
        return moved(props, m[:3, :3], m[:3, 3]), ref, back
    props = mass_properties(solid)
    if instances is not None and body.definition:
        instances[body.definition] = (props, body.placement, solid)
    return props, solid, np.eye(4)


def _analyse_loaded(x: _Loaded, *, engines: tuple[str, ...], f: float, instances: dict | None = None) -> BodyReport:
    """One body's report from what the load stage gave (numpy only: RIM, and OCCT's numbers
    weighed, not re-run); ``instances``: RIM results by shape definition, for the repeated
    instances of an assembly's parts."""
    body, facts = x.body, x.facts
    base: dict[str, Any] = dict(name=body.name, product=body.product, kind=BodyKind(body.kind), faces=len(body.faces),
                                approximated_faces=body.approximated_faces)
    diagnostics = list(body.diagnostics)
    if facts is None:
        diagnostics.append("no B-rep face could be read (tessellated-only or unsupported geometry)")
        return BodyReport(status=BodyStatus.UNREADABLE, diagnostics=tuple(diagnostics), **base)
    if facts.error:
        raise PropgeoError(facts.error)
    diagnostics += facts.checks
    base["size"] = facts.size
    if body.diagnostics:
        diagnostics.append("faces are missing, so no volume or area is given (it would be wrong)")
        return BodyReport(status=BodyStatus.INCOMPLETE, diagnostics=tuple(diagnostics), **base)
    kind = BodyKind(body.kind)
    rim = open_volume = None
    open_allowance = 0.0
    status, rim_seconds, reoriented = BodyStatus.OK, 0.0, False
    if kind.has_volume:
        if "rim" in engines:
            t0 = time.perf_counter()
            try:  # the one closure and orientation policy of mass_properties, as for API callers
                solid = x.solid
                if isinstance(solid, str):  # cannot be: the body bounds a volume and was read whole
                    raise PropgeoError(f"{body.name}: {solid}")
                rim, ref, back = _rim(x, solid, f, instances)
                rim_seconds = time.perf_counter() - t0
                if rim.closing_area > 0 and facts.apex is not None:
                    # OCCT integrates the faces as they are, about its vertex barycentre: what the
                    # open faces give there is what it should agree with (a volume does not move
                    # with the body: the instance's about its apex is the part's about that point
                    # taken back)
                    open_volume, open_allowance = open_faces_volume(ref, back[:3, :3] @ facts.apex + back[:3, 3])
            except NotClosedError as exc:
                status = BodyStatus.NOT_CLOSED
                diagnostics.append(str(exc))
            if rim is not None:
                diagnostics += rim.notes
                reoriented = rim.reoriented
                if open_volume is not None and abs(open_volume - rim.volume) > 1e-12 * abs(rim.volume):
                    diagnostics.append(
                        f"OCCT integrates the faces open, about its vertex barycentre: there they give {open_volume:.12g} "
                        f"({abs(open_volume - rim.volume) / abs(rim.volume):.1e} from the closed volume), which is "
                        "what OCCT's volume is compared with"
                        + (f" (its open loops can move it by {open_allowance / abs(rim.volume):.1e} more)"
                           if open_allowance > 1e-12 * abs(rim.volume) else ""))
        if rim is not None or "rim" not in engines:
            return BodyReport(status=status, diagnostics=tuple(diagnostics), rim=rim, occt_default=facts.default,
                              occt_adaptive=facts.adaptive, occt_analytic=facts.analytic, reversed=reoriented,
                              rim_seconds=rim_seconds,
                              occt_seconds=facts.seconds, occt_open_volume=open_volume,
                              occt_open_allowance=open_allowance, **base)
    surface = scaled(surface_properties(body.faces), f) if "rim" in engines else None
    note = "open: area and area centroid only, no volume exists" if not kind.has_volume else ""
    return BodyReport(status=status, diagnostics=tuple(diagnostics), rim_surface=surface, occt_default=facts.default,
                      occt_adaptive=facts.adaptive, occt_surface=facts.surface, note=note, **base)


def _failed(body: Body, exc: PropgeoError) -> BodyReport:
    return BodyReport(body.name, body.product, BodyKind(body.kind), BodyStatus.ERROR, faces=len(body.faces),
                      diagnostics=(str(exc),))


def analyse_body(body: Body, *, eps: float, engines: tuple[str, ...], f: float, faces: bool = False,
                 adaptive: bool = True) -> BodyReport:
    """One body's report in the unit ``f`` (output units per mm) converts to; ``faces``: with
    the per-face cross-check against OCCT (:mod:`~propgeo_occ.analysis.faces`)."""
    (x,) = _load([body], eps=eps, engines=engines, f=f, adaptive=adaptive)
    rep = _analyse_loaded(x, engines=engines, f=f)
    return _with_face_checks(rep, body, engines, f) if faces else rep


def _with_face_checks(rep: BodyReport, body: Body, engines: tuple[str, ...], f: float) -> BodyReport:
    if body.faces and not body.diagnostics and "rim" in engines:
        from .faces import face_checks

        rep = dataclasses.replace(rep, face_checks=tuple(c.scaled(f) for c in face_checks(body, referee=True)))
    return rep


ENGINES = ("auto", "all", "rim", "occt")


def analyse_step(path, *, units: str | None = None, eps: float = TOL.occt_eps, engine: str = "auto",
                 model=None, faces: bool = False, progress: bool = False, materials=None, mass_unit: str = "kg",
                 about=None, overlaps: str = "auto") -> FileReport:
    """Everything ``propgeo props`` reports for one file.

    Parameters
    ----------
    path : the STEP file
    units : unit of the results (mm, cm, m, in; default the file's)
    eps : OCCT's adaptive-mode eps (engine "all", and "occt")
    engine : "auto" (RIM and OCCT's default rule; OCCT's adaptive rule, the referee and the
        per-face check only where those do not settle RIM's result), "all" (RIM and OCCT's
        default and adaptive rules on every body), "rim" or "occt"
    model : the file already read with :func:`~propgeo_occ.occ.load.load_step`
    faces : add the per-face cross-check (RIM vs OCCT at eps 1e-12 and default, with causes)
    progress : solids done, the one running and an ETA on stderr when it is a terminal
        (or PROPGEO_PROGRESS=1)
    materials : a :class:`~propgeo_occ.analysis.materials.MaterialMap` (or what
        :func:`~propgeo_occ.analysis.materials.load_material_map` takes: a TOML or CSV path, a
        mapping, a callable) for the densities the file does not give, or overrides
    mass_unit : kg, g or lb (inertia in mass_unit · length²)
    about : (point, axes or None): the total's inertia about that point in those axes too
    overlaps : "auto" (default: the solids of each product occurrence checked, the sum kept),
        "report" (every pair of solids checked, the sum kept), "subtract" (every pair, overlaps
        taken out of the total) or "off"

    Raises
    ------
    StepReadError : the file cannot be read at all
    """
    from ..occ.load import load_step

    if engine not in ENGINES:
        raise PropgeoError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    engines = ("rim", "occt") if engine in ("all", "auto") else (engine,)
    model = model or load_step(path, units)
    f = 1.0 / model.unit[1]
    # the stages in order, none visited twice: load (the file, then OCCT's findings on each
    # body), analyse (RIM, numpy only), references (what OCCT must add where its default rule
    # does not settle RIM's result), judge (the file's own values, then the verdicts)
    loaded = _load(model.bodies, eps=eps, engines=engines, f=f, adaptive=engine != "auto")
    instances: dict = {}  # a part placed several times is integrated once
    rows = []
    bar = Progress(len(model.bodies), f"solids of {Path(path).name}", enabled=progress and len(model.bodies) > 1,
                   work=sum(len(b.faces) + 1 for b in model.bodies))
    stage(f"{Path(path).name}: integrating {len(model.bodies)} bodies")
    for x in loaded:
        body = x.body
        bar.begin(f"{body.name} ({len(body.faces)} faces)")
        try:
            rep = _analyse_loaded(x, engines=engines, f=f, instances=instances)
        except PropgeoError as exc:
            rep = _failed(body, exc)
        if faces:
            rep = _with_face_checks(rep, body, engines, f)
        if body.placement is not None:
            rep = dataclasses.replace(rep, position=tuple(float(v) * f for v in body.placement[:3, 3]))
        rows.append((body, rep))
        bar.update(rep.status != BodyStatus.ERROR, work=len(body.faces) + 1)
    bar.close()
    solids = [r.mass for _, r in rows if r.mass is not None]
    total = combined(solids) if solids else None
    products: dict[str, list] = {}
    for body, rep in rows:
        if rep.mass is not None:
            products.setdefault(body.product, []).append(rep.mass)
    per_product = {k: combined(v) for k, v in products.items()}
    if set(engines) == {"rim", "occt"}:  # what OCCT must add where its default rule does not settle RIM's result
        from .references import referenced

        rows = list(zip([b for b, _ in rows], referenced(rows, f, faces=faces)))
    stage(f"{Path(path).name}: materials, assembly masses and overlaps")
    from .mass_report import mass_report
    from .materials import MaterialMap, load_material_map

    mapping = materials if materials is None or isinstance(materials, MaterialMap) else load_material_map(materials)
    masses = mass_report(model, rows, materials=mapping, mass_unit=mass_unit, about=about, overlaps=overlaps)
    report = FileReport(str(path), model.file_unit[0], model.unit[0], tuple(r for _, r in rows), per_product, total,
                        tuple(match_validation(model, rows, f, eps=eps, rim="rim" in engines)), masses=masses)
    if set(engines) != {"rim", "occt"}:
        return report  # a verdict weighs RIM against OCCT: with one engine there is none
    from .verdicts import judge_body, judge_file

    report = dataclasses.replace(report, bodies=tuple(judge_body(r, b, f) for b, r in rows))
    return dataclasses.replace(report, verdict=judge_file(report))

