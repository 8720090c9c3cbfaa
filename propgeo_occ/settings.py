"""Every tolerance and default the library judges with, in one place (like trimesh's
``constants.tol``): :data:`TOL` holds the defaults, documented field by field, and every
function that uses one takes it as an explicit argument whose default is read from here.
:class:`BatchSettings` is the one settings object of a collection run (``propgeo validate``).

Relative tolerances are relative to the quantity itself unless the field says otherwise.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

EPS = 2.220446049250313e-16  # float64 machine epsilon


@dataclass(frozen=True, slots=True)
class Tolerances:
    """The library's tolerances and quadrature defaults.

    Quadrature
    ----------
    rtol : a block is refined while its two rules differ by more than this times the row's scale
        (area, volume, volume·L, volume·L², never less than the row's sum of |contributions|).
    roundoff : round-off bound in ulps of the sum of |contributions| (evaluation + summation).
    rational_order : Gauss points per span in a rational or curved direction (the second moments
        of 90° rational arcs reach round-off at 14-16).
    max_order : cap of the degree-based orders of high-degree CAD surfaces (the a-posteriori
        check decides beyond).
    start_order : points a trimming piece on a curved face tries first along the piece.
    max_refine : bisections of one block at most (2^max_refine per direction).
    on_line : a trimming piece this close to a knot line (times its loops' box) lies on it; it is
        round-off only, since anything it moves is lost from the integral.

    Closure of solids
    -----------------
    closure : |∮ n dS| / area below which a surface is closed to round-off (beyond it, a solid
        from a file may still be closed to its edge tolerances: see properties/closure.py).
    meaningful_volume : a surface whose gap leaves its volume uncertain by more than this
        (relative) gets area only.
    tolerance_dominated : largest edge/vertex tolerance per box diagonal beyond which a file's
        geometry is said to be tolerance-dominated.

    Comparisons and verdicts
    ------------------------
    occt_eps : OCCT ``BRepGProp`` adaptive-mode eps (its default mode takes none).
    occt_eps_tight : the eps OCCT is asked again at before a solid is said to differ.
    agree : RIM vs OCCT adaptive (volume, area) within this: the solid passes.
    file_values : RIM vs the validation properties a CAD system wrote into the file.
    file_box : a bounding box the file carries, inside our tight box, within this of the box
        diagonal (CAx-IF lets writers compute it from edges or a display tessellation, which
        fall short of the exact geometry's extremes); one reaching outside ours is judged by
        ``file_values``.
    suite : RIM vs the closed form, every quantity (the built-in suite).
    twins : build123d twin vs cadquery twin.

    Input geometry
    --------------
    section_join : section points closer than this (times the points' box diagonal) are one.
    dxf_join : DXF curve ends closer than this (times the drawing's size) are joined.
    approx : surfaces with no exact NURBS form are approximated to this (times the face's size).

    Plane figures
    -------------
    section_rtol : a boundary piece is bisected while its two rules differ by more than this.
    section_check_extra : points the check rule adds to a piece's rule.
    section_max_bisections : bisections of one piece at most.
    isotropy : |I11 − I22| below this (relative) leaves the principal axes undefined.
    """

    rtol: float = 1e-15
    roundoff: float = 16.0
    rational_order: int = 16
    max_order: int = 24
    start_order: int = 8
    max_refine: int = 8
    on_line: float = 64 * EPS
    closure: float = 1e-11
    meaningful_volume: float = 1e-3
    tolerance_dominated: float = 1e-5
    occt_eps: float = 1e-9
    occt_eps_tight: float = 1e-12
    agree: float = 1e-6
    file_values: float = 1e-4
    file_box: float = 1e-2
    suite: float = 1e-13
    twins: float = 1e-12
    section_join: float = 1e-9
    dxf_join: float = 1e-6
    approx: float = 1e-9
    section_rtol: float = 1e-15
    section_check_extra: int = 8
    section_max_bisections: int = 12
    isotropy: float = 1e-12


TOL = Tolerances()

@dataclass(frozen=True, slots=True)
class CompareSettings:
    """What ``propgeo compare`` / :func:`propgeo_occ.compare` call the same.

    Attributes
    ----------
    properties : largest relative difference of volume, area, centroid (to the body's size) and
        inertia (to its largest entry) between matched bodies that is still "within tolerance".
        Differences inside what the two results' own error estimates allow (quadrature and the
        files' closure gaps and edge tolerances) are "equal within the files' own precision",
        whatever this is.
    deviation : largest geometric deviation (distance between the two bodies' surfaces, both
        ways), relative to the body's box diagonal, still "within tolerance" (1e-6: 0.1 µm on a
        100 mm part; a translation that approximates surfaces to a modelling tolerance of 1e-3 mm
        shows as a deviation of that size).
    match : largest normalised difference of invariants (volume, area, principal moments,
        centroid to the assembly's size) for two bodies to be matched at all.
    budget : seconds of deviation sampling per body pair and direction (faces not reached are
        listed as not sampled).
    units : unit of the results (default: A's).
    """

    properties: float = 1e-6
    deviation: float = 1e-6
    match: float = 0.05
    budget: float = 60.0
    units: str | None = None


# length units by name: millimetres per unit (OCCT works in mm)
LENGTH_UNITS = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4, "inch": 25.4, "ft": 304.8, "um": 1e-3}


@dataclass(frozen=True, slots=True)
class BatchSettings:
    """One collection run (``propgeo validate PATH...``).

    What changes a result (and so keys the results store, with the code's fingerprint): eps,
    units, mesh, thumbnails. What only limits a run: timeout, max_memory_mb, workers, scheduler;
    force recomputes stored rows, retry (the default) recomputes stored environment failures.

    Attributes
    ----------
    eps : OCCT's adaptive-mode eps.
    units : unit of the results (mm, cm, m, in); None: each file's own.
    mesh : cross-check on OCCT tessellations (trimesh) at two deflections.
    thumbnails : a picture of every part on the report.
    timeout : seconds one file may take before its worker is killed.
    max_memory_mb : memory limit of a worker (address space); None: no limit.
    workers : local worker processes; None: the number of cores.
    scheduler : a Dask distributed scheduler address instead of local workers.
    force : recompute files already in the store.
    retry : recompute stored failures of the environment (timed out, crashed, out of memory,
        failed), which other limits or another machine may not meet; False keeps them.
    progress : a progress line on stderr.
    """

    eps: float = TOL.occt_eps
    units: str | None = None
    mesh: bool = True
    thumbnails: bool = True
    timeout: float = 900.0
    max_memory_mb: int | None = 8192
    workers: int | None = None
    scheduler: str | None = None
    force: bool = False
    retry: bool = True
    progress: bool = True

    def result_settings(self) -> dict:
        """The settings that change a file's result (what the store keys on)."""
        d = asdict(self)
        return {k: d[k] for k in ("eps", "units", "mesh", "thumbnails")}
