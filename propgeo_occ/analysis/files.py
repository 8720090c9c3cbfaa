"""Properties of a user's STEP file: per body and in total, by our RIM and by OCCT, compared
with each other and with the validation properties the originating CAD system wrote."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

from ..errors import NotClosedError, PropgeoError
from ..progress import Progress
from ..properties import MassProperties, combined, mass_properties, scaled, surface_properties
from ..settings import TOL
from .matching import match_validation
from .reports import BodyKind, BodyReport, BodyStatus, FileReport


def _occ_volume(shape, eps: float) -> tuple[MassProperties, MassProperties, tuple[float, float]]:
    from ..occ.gprop import occ_mass_properties

    t0 = time.perf_counter()
    default = occ_mass_properties(shape)
    t1 = time.perf_counter()
    adaptive = occ_mass_properties(shape, eps=eps)
    t2 = time.perf_counter()
    if default.volume < 0:  # OCCT sums reversed solids as negative
        default, adaptive = _negated(default), _negated(adaptive)
    return default, adaptive, (t1 - t0, t2 - t1)


def _negated(p: MassProperties) -> MassProperties:
    return dataclasses.replace(p, volume=-p.volume, mass=-p.mass, inertia=-p.inertia, inertia_origin=-p.inertia_origin,
                               principal_moments=-p.principal_moments[::-1])


def analyse_body(body, *, eps: float, engines: tuple[str, ...], f: float, faces: bool = False) -> BodyReport:
    """One body's report in the unit ``f`` (output units per mm) converts to; ``faces``: with
    the per-face cross-check against OCCT (:mod:`~propgeo_occ.analysis.faces`)."""
    rep = _analyse_body(body, eps=eps, engines=engines, f=f)
    if faces and body.faces and not body.diagnostics and "rim" in engines:
        from .faces import face_checks

        rep = dataclasses.replace(rep, face_checks=tuple(c.scaled(f) for c in face_checks(body)))
    return rep


def _analyse_body(body, *, eps: float, engines: tuple[str, ...], f: float) -> BodyReport:
    base = dict(name=body.name, product=body.product, kind=BodyKind(body.kind), faces=len(body.faces),
                approximated_faces=body.approximated_faces)
    diagnostics = list(body.diagnostics)
    if not body.faces:
        diagnostics.append("no B-rep face could be read (tessellated-only or unsupported geometry)")
        return BodyReport(status=BodyStatus.UNREADABLE, diagnostics=tuple(diagnostics), **base)
    from ..occ.checks import shape_checks

    checks, size = shape_checks(body.shape, TOL.tolerance_dominated)
    diagnostics += checks
    base["size"] = size * f
    if body.diagnostics:
        diagnostics.append("faces are missing, so no volume or area is given (it would be wrong)")
        return BodyReport(status=BodyStatus.INCOMPLETE, diagnostics=tuple(diagnostics), **base)
    kind = BodyKind(body.kind)
    rim = occ_default = occ_adaptive = open_volume = None
    open_allowance = 0.0
    status, rim_seconds, occ_seconds, reoriented = BodyStatus.OK, 0.0, (0.0, 0.0), False
    if kind.has_volume:
        if "rim" in engines:
            t0 = time.perf_counter()
            from ..occ.load import body_solid

            try:  # the one closure and orientation policy of mass_properties, as for API callers
                solid = body_solid(body, f)  # in the report's unit, as StepModel.solids() gives it
                if isinstance(solid, str):  # cannot be: the body bounds a volume and was read whole
                    raise PropgeoError(f"{body.name}: {solid}")
                rim = mass_properties(solid)
                rim_seconds = time.perf_counter() - t0
                if rim.closing_area > 0 and "occt" in engines:
                    # OCCT integrates the faces as they are, about its vertex barycentre: what the
                    # open faces give there is what it should agree with
                    from ..occ.gprop import occt_apex
                    from ..properties.mass import open_faces_volume

                    open_volume, open_allowance = open_faces_volume(solid, f * occt_apex(body.shape))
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
        if "occt" in engines:
            occ_default, occ_adaptive, occ_seconds = _occ_volume(body.shape, eps)
            occ_default, occ_adaptive = scaled(occ_default, f), scaled(occ_adaptive, f)
        if rim is not None or "rim" not in engines:
            return BodyReport(status=status, diagnostics=tuple(diagnostics), rim=rim, occt_default=occ_default,
                              occt_adaptive=occ_adaptive, reversed=reoriented, rim_seconds=rim_seconds,
                              occt_seconds=occ_seconds, occt_open_volume=open_volume,
                              occt_open_allowance=open_allowance, **base)
    surface = scaled(surface_properties(body.faces), f) if "rim" in engines else None
    occ_surface = None
    if "occt" in engines and not kind.has_volume:
        from ..occ.checks import occ_surface_properties

        area, c = occ_surface_properties(body.shape, eps)
        occ_surface = (area * f * f, tuple(x * f for x in c))
    note = "open: area and area centroid only, no volume exists" if not kind.has_volume else ""
    return BodyReport(status=status, diagnostics=tuple(diagnostics), rim_surface=surface, occt_default=occ_default,
                      occt_adaptive=occ_adaptive, occt_surface=occ_surface, note=note, **base)


def analyse_step(path, *, units: str | None = None, eps: float = TOL.occt_eps, engine: str = "all",
                 model=None, faces: bool = False, progress: bool = False) -> FileReport:
    """Everything ``propgeo props`` reports for one file.

    Parameters
    ----------
    path : the STEP file
    units : unit of the results (mm, cm, m, in; default the file's)
    eps : OCCT's adaptive-mode eps
    engine : "rim", "occt" or "all"
    model : the file already read with :func:`~propgeo_occ.occ.load.load_step`
    faces : add the per-face cross-check (RIM vs OCCT at eps 1e-12 and default, with causes)
    progress : solids done, the one running and an ETA on stderr when it is a terminal
        (or PROPGEO_PROGRESS=1)

    Raises
    ------
    StepReadError : the file cannot be read at all
    """
    from ..occ.load import load_step

    engines = ("rim", "occt") if engine == "all" else (engine,)
    model = model or load_step(path, units)
    f = 1.0 / model.unit[1]
    rows = []
    bar = Progress(len(model.bodies), f"solids of {Path(path).name}", enabled=progress and len(model.bodies) > 1)
    for body in model.bodies:
        bar.begin(f"{body.name} ({len(body.faces)} faces)")
        try:
            rep = analyse_body(body, eps=eps, engines=engines, f=f, faces=faces)
        except PropgeoError as exc:
            rep = BodyReport(body.name, body.product, BodyKind(body.kind), BodyStatus.ERROR, faces=len(body.faces),
                             diagnostics=(str(exc),))
        rows.append((body, rep))
        bar.update(rep.status != BodyStatus.ERROR)
    solids = [r.mass for _, r in rows if r.mass is not None]
    total = combined(solids) if solids else None
    products: dict[str, list] = {}
    for body, rep in rows:
        if rep.mass is not None:
            products.setdefault(body.product, []).append(rep.mass)
    report = FileReport(str(path), model.file_unit[0], model.unit[0], tuple(r for _, r in rows),
                        {k: combined(v) for k, v in products.items()}, total,
                        tuple(match_validation(model, rows, f, eps=eps, rim="rim" in engines)))
    if set(engines) != {"rim", "occt"}:
        return report  # a verdict weighs RIM against OCCT: with one engine there is none
    from .verdicts import judge_body, judge_file

    report = dataclasses.replace(report, bodies=tuple(judge_body(r, b, f) for b, r in rows))
    return dataclasses.replace(report, verdict=judge_file(report))

