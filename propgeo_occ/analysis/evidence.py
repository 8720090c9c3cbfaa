"""What RIM's result needs from OCCT before it can be judged, and whether what OCCT gave
settles it: pure functions on the typed reports (no OCCT call), used by the references stage of
:mod:`~propgeo_occ.analysis.files` to decide what to ask for next and by the judge
(:mod:`~propgeo_occ.analysis.verdicts`) to decide.

A result agrees with an OCCT result when volume and area are within ``TOL.agree`` relative (or
twice RIM's own estimate, and what OCCT's open integration of the faces can do); OCCT's volume
is compared with the faces integrated open about its vertex barycentre (what OCCT computes) and,
where the closed solid is farther from it than the file's band allows, with the closed solid.
"""

from __future__ import annotations

from ..properties import MassProperties
from ..properties.compare import relative
from ..settings import TOL
from .reports import BodyReport

QUANTITIES = ("volume", "area")


def tolerances(rep: BodyReport) -> dict[str, float]:
    """The relative difference RIM and OCCT may have and still agree, per quantity."""
    rim = rep.rim
    assert rim is not None
    err = {"volume": rim.error.volume, "area": rim.error.area}
    tol = {q: max(TOL.agree, 2 * err[q] / abs(getattr(rim, q))) for q in err}
    # OCCT integrates the faces open (between faces and within their loops): what that can do
    tol["volume"] = max(tol["volume"], 2 * rep.occt_open_allowance / abs(rim.volume))
    return tol


def band(rep: BodyReport) -> dict[str, float]:
    """The file's precision band, relative, per quantity."""
    rim = rep.rim
    assert rim is not None
    return {"volume": rim.file_precision.volume / abs(rim.volume), "area": rim.file_precision.area / abs(rim.area)}


def differences(rep: BodyReport, occt: MassProperties) -> dict[str, float]:
    """RIM's relative differences from ``occt`` in volume (the open faces' volume about OCCT's
    vertex barycentre, or the closed solid's where that is farther than the band) and area."""
    rim = rep.rim
    assert rim is not None
    opened = rim.volume if rep.occt_open_volume is None else rep.occt_open_volume
    closed = relative(rim.volume, abs(occt.volume))
    volume = relative(opened, abs(occt.volume))
    tol, b = tolerances(rep), band(rep)
    if closed > tol["volume"] + b["volume"]:  # the closed solid's own distance, beyond what the file leaves open
        volume = max(volume, closed)
    return {"volume": volume, "area": relative(rim.area, occt.area)}


def agrees(rep: BodyReport, occt: MassProperties | None) -> bool:
    """RIM agrees with this OCCT result (see the module docstring)."""
    if occt is None:
        return False
    tol, diff = tolerances(rep), differences(rep, occt)
    return all(diff[q] <= tol[q] for q in QUANTITIES)


def closed_agrees(rep: BodyReport, occt: MassProperties) -> bool:
    """The closed solid itself (not only its faces integrated open) agrees with ``occt``."""
    rim = rep.rim
    assert rim is not None
    return relative(rim.volume, abs(occt.volume)) <= tolerances(rep)["volume"]


def within_band(rep: BodyReport, occt: MassProperties) -> bool:
    """RIM's closed solid and ``occt`` differ by no more than the tolerances and the file's band."""
    rim = rep.rim
    assert rim is not None
    tol, b = tolerances(rep), band(rep)
    closed = {"volume": relative(rim.volume, abs(occt.volume)), "area": relative(rim.area, occt.area)}
    return all(closed[q] <= tol[q] + b[q] for q in QUANTITIES)


def adaptive_eps(rep: BodyReport) -> float:
    """The eps to ask OCCT's adaptive rule for: a tenth of the agreement tolerance (what can
    confirm RIM), within [TOL.occt_eps_tight, 1e-7]: OCCT's cost grows fast as eps shrinks."""
    return min(1e-7, max(TOL.occt_eps_tight, 0.1 * min(tolerances(rep).values())))


PLAUSIBLE_DEFAULT = 1e-2  # how far OCCT's default rule can be off on faces it does not integrate exactly


def default_plausible(rep: BodyReport) -> bool:
    """RIM and OCCT's default rule differ by no more than that rule can be off on this body: its
    fixed Gauss rule per edge range, without knot splitting, is exact on analytic faces trimmed by
    lines and circles and off by up to ``PLAUSIBLE_DEFAULT`` on B-spline faces (measured: 1e-5 …
    3.7e-2 on the corpus's CAD-written parts)."""
    if rep.occt_analytic or rep.occt_default is None:
        return False
    return all(d <= PLAUSIBLE_DEFAULT for d in differences(rep, rep.occt_default).values())
