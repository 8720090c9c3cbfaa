"""The main job: every built-in case built both ways (native NURBS and OCCT twins), its
properties computed by the RIM, OCCT default and OCCT adaptive, compared with the closed form,
and written to a report a person can read (``report.md``) and a program can read
(``report.json``), plus the STEP files of the native solid and of the twin."""

from __future__ import annotations

import datetime as _dt
import platform
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis.reports import Verdict
from ..errors import PropgeoError
from ..io import write_atomic, write_json
from ..properties import MassProperties
from ..settings import TOL
from ..version import __version__
from .cases import Case, builtin_cases
from .compare import compare
from .engines import ENGINES, run_engines
from ..render.suite import markdown_report, sections_markdown, suite_table


COMPONENTS = ("volume", "area", "centroid_x", "centroid_y", "centroid_z", "Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz")
_INERTIA_INDEX = {"Ixx": (0, 0), "Iyy": (1, 1), "Izz": (2, 2), "Ixy": (0, 1), "Iyz": (1, 2), "Ixz": (0, 2)}


def quantity_values(volume, area, centroid, inertia) -> dict:
    out = {"volume": float(volume), "area": float(area)}
    for k, axis in enumerate("xyz"):
        out[f"centroid_{axis}"] = float(centroid[k])
    for name, (i, j) in _INERTIA_INDEX.items():
        out[name] = float(inertia[i][j])
    return out


def quantity_errors(values: dict, ref: dict, size: float, inertia_scale: float) -> dict:
    """Relative error per quantity: volume and area against themselves, centroid components
    against the solid's size, inertia entries against the tensor's largest entry."""
    out = {}
    for q in COMPONENTS:
        if q in ("volume", "area"):
            scale = abs(ref[q])
        elif q.startswith("centroid"):
            scale = size
        else:
            scale = inertia_scale
        out[q] = abs(values[q] - ref[q]) / scale
    return out


def versions() -> dict:
    """Provenance: the versions of everything that produced the numbers."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"propgeo_occ": __version__, "python": platform.python_version(), "numpy": np.__version__}
    for pkg in ("cadquery-ocp", "build123d", "cadquery"):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = "not installed"
    from ..occ import occt_version

    out["OCCT"] = occt_version()
    return out


def _engine_entry(props: MassProperties, seconds: float) -> dict:
    return {
        "values": quantity_values(props.volume, props.area, props.centroid, props.inertia),
        "principal_moments": props.principal_moments.tolist(),
        "error_estimate": props.error.to_dict(),
        "seconds": seconds,
    }


def run_case(case: Case, *, eps: float = TOL.occt_eps, step_dir: Path | None = None, tolerance: float = TOL.suite) -> dict:
    """One case as a report entry; a failure is recorded in the entry, never raised."""
    entry = {"name": case.name, "description": case.description, "operation": case.describe_operation(),
             "section": case.section.to_dict()}
    try:
        run = run_engines(case, eps)
        exact = case.exact()
    except PropgeoError as exc:
        entry.update(error=str(exc), verdict="error")
        return entry
    solid = run.solid
    size = solid.size
    ref = quantity_values(exact.volume, exact.area, exact.centroid, exact.inertia)
    inertia_scale = float(np.abs(exact.inertia).max())
    engines = {k: _engine_entry(r.props, r.seconds) for k, r in run.engines.items()}
    errors = {k: quantity_errors(e["values"], ref, size, inertia_scale) for k, e in engines.items()}
    rim_cmp = compare(run.engines["rim"].props, exact, size)
    rim_ok = max(errors["rim"].values()) <= tolerance and rim_cmp.estimate_holds()
    twin_ok = max(run.twin_agreement.values()) <= TOL.twins
    entry.update(
        faces=len(solid.faces),
        reference="closed form: " + case.closed_form_source,
        closed_form=ref,
        engines=engines,
        errors=errors,
        rim_estimate_holds=rim_cmp.estimate_holds(),
        twin_agreement=run.twin_agreement,
        tolerance=tolerance,
        verdict=str(Verdict.PASS if rim_ok and twin_ok else Verdict.DIFFERS),
    )
    if step_dir is not None:
        entry["step_files"] = export_case_step(case, run, step_dir)
    return entry


def export_case_step(case: Case, run, step_dir: Path) -> list[str]:
    """The native NURBS solid and the build123d twin as STEP, each carrying the RIM's volume,
    area and centroid as validation properties."""
    from ..occ.step_io import ValidationProperties, write_step

    rim = run.engines["rim"].props
    props = ValidationProperties(rim.volume, rim.area, rim.centroid)
    native = write_step(run.native_shape, Path(step_dir) / f"{case.name}.step", name=case.name, props=props)
    twin = write_step(run.twin_shape, Path(step_dir) / f"{case.name}_twin.step", name=f"{case.name} (build123d twin)", props=props)
    return [native.name, twin.name]


def run_suite(
    report_dir: Path | None,
    *,
    eps: float = TOL.occt_eps,
    tolerance: float = TOL.suite,
    cases: list[Case] | None = None,
    export_step: bool = True,
    progress: bool = False,
    sections: list[dict] | None = None,
) -> list[dict]:
    """Run every case; write ``report.md``, ``report.json`` and ``step/`` into ``report_dir``.
    ``progress``: cases done, the one running and an ETA on stderr when it is a terminal;
    ``sections``: the plane-section rows (:func:`.sections.run_section_suite`) for the report."""
    from ..progress import Progress

    step_dir = Path(report_dir) / "step" if report_dir is not None and export_step else None
    cases = cases or builtin_cases()
    bar = Progress(len(cases), "cases", enabled=progress)
    rows = []
    for c in cases:
        bar.begin(c.name)
        rows.append(run_case(c, eps=eps, step_dir=step_dir, tolerance=tolerance))
        bar.update(rows[-1].get("verdict") == Verdict.PASS)
    if report_dir is not None:
        header = {
            "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "versions": versions(), "eps": eps, "tolerance": tolerance, "twin_tolerance": TOL.twins,
            "engines": ENGINES,
        }
        from .sections import TORSION_TOLERANCE

        write_json(Path(report_dir) / "report.json", {"header": header, "cases": rows, "sections": sections or []})
        md = markdown_report(rows, header)
        write_atomic(Path(report_dir) / "report.md", md + ("\n" + "\n".join(sections_markdown(sections, TORSION_TOLERANCE)) if sections else ""))
    return rows


@dataclass(frozen=True, slots=True)
class SuiteRun:
    """A run of ``propgeo validate`` without PATH: the cases, and the batch run of their
    exported STEP files (None without a report folder)."""

    rows: list[dict]
    tolerance: float
    report_dir: Path | None = None
    batch: object | None = None
    sections: tuple[dict, ...] = ()

    @property
    def passed(self) -> int:
        return sum(r["verdict"] == Verdict.PASS for r in self.rows)

    @property
    def sections_passed(self) -> int:
        return sum(r["verdict"] == Verdict.PASS for r in self.sections)

    @property
    def ok(self) -> bool:
        return self.passed == len(self.rows) and self.sections_passed == len(self.sections)


def validate_builtin(report_dir: Path | None, run=None, *, tolerance: float = TOL.suite) -> SuiteRun:
    """Every built-in case against its closed form and the engines; with ``report_dir``, the
    report files, the exported STEP files, and those files read back and validated like any
    user file (:func:`~propgeo_occ.batch.run.run_batch`) onto the same report page.

    Parameters
    ----------
    report_dir : where report.md/.json/.html and step/ go; None: compute and return only
    run : :class:`~propgeo_occ.settings.BatchSettings` of the batch part (eps is used for OCCT)
    tolerance : largest relative error of the RIM against a closed form
    """
    from dataclasses import replace

    from ..batch.run import run_batch
    from ..progress import progress_wanted
    from ..settings import BatchSettings

    from .sections import run_section_suite

    run = run or BatchSettings()
    sections = run_section_suite()
    rows = run_suite(report_dir, eps=run.eps, tolerance=tolerance, progress=run.progress, sections=sections)
    batch = None
    if report_dir is not None:  # progress only where it is wanted (a terminal): the suite prints its table
        batch = run_batch([Path(report_dir) / "step"],
                          replace(run, progress=run.progress and progress_wanted(), force=False, scheduler=None, units=None),
                          report_dir=report_dir, preface=suite_table(rows), batch_name="batch")
    return SuiteRun(rows, tolerance, Path(report_dir) if report_dir is not None else None, batch, tuple(sections))
