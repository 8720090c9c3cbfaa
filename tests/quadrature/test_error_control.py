"""Error control on deliberately hard solids: strongly varying rational weights, tiny spans,
trims that cross many knot lines. The geometry stays that of a closed-form case, so the true
error is known; the estimate must bound it and the result must stay at round-off."""

import dataclasses

import numpy as np
import pytest

from propgeo_occ.nurbs import NurbsSurface, insert_knot_surface
from propgeo_occ.properties import mass_properties
from propgeo_occ.sections.shapes import circle
from propgeo_occ.brep import Solid
from propgeo_occ.solids import extrude
from propgeo_occ.suite import closed_form
from propgeo_occ.suite.cases import c_beam_section
from propgeo_occ.suite.compare import compare


def _check(solid, exact, tol=1e-13):
    props = mass_properties(solid)
    cmp = compare(props, exact, solid.size)
    assert cmp.estimate_holds(), (cmp.diff, cmp.estimate)
    assert cmp.worst() <= tol, cmp.diff
    return props


def _reweighted(surface: NurbsSurface, lam: float) -> NurbsSurface:
    """The same surface with every u-span reparametrised by t -> λt / (1 - t + λt): weights of
    span k scaled by c_k (1, λ, λ²), c_{k+1} = c_k λ² so shared end weights still agree."""
    w = surface.weights.copy()
    spans = (w.shape[0] - 1) // 2
    c = 1.0
    for k in range(spans):  # over the spans of one small test surface
        w[2 * k + 1] *= c * lam
        w[2 * k + 2] = w[2 * k + 2] * c * lam * lam
        c *= lam * lam
    return NurbsSurface(surface.degree_u, surface.degree_v, surface.knots_u, surface.knots_v, surface.ctrl, w)


def test_high_weight_ratios():
    section = circle(2.0, (1.0, 0.5))
    solid = extrude(section, 5.0)
    faces = tuple(dataclasses.replace(f, surface=_reweighted(f.surface, 8.0)) if not f.is_trimmed else f
                  for f in solid.faces)
    hard = Solid(faces, "reweighted cylinder")
    assert max(f.surface.weights.max() / f.surface.weights.min() for f in faces) > 1e3
    _check(hard, closed_form.extruded(section, 5.0))


def _c_beam_with(change, name):
    """The extruded C-beam with ``change(face) -> surface`` applied to every face (same geometry)."""
    solid = extrude(c_beam_section(), 10.0)
    return Solid(tuple(dataclasses.replace(f, surface=change(f)) for f in solid.faces), name)


def _tiny_spans(f):
    s = f.surface
    if not f.is_trimmed:
        (u0, u1), _ = s.domain
        for u in (u0 + 1e-9, u0 + 2e-9, 0.5 * (u0 + u1), 0.5 * (u0 + u1) + 3e-10):
            s = insert_knot_surface(s, u, 0)
    return s


def _many_knot_lines(f):
    s = f.surface
    if f.is_trimmed:  # the caps: 23 x 23 knot lines through the section
        (u0, u1), (v0, v1) = s.domain
        for u in np.linspace(u0, u1, 25)[1:-1]:
            s = insert_knot_surface(s, float(u), 0)
        for v in np.linspace(v0, v1, 25)[1:-1]:
            s = insert_knot_surface(s, float(v), 1)
    return s


def test_tiny_spans():
    _check(_c_beam_with(_tiny_spans, "tiny spans"), closed_form.extruded(c_beam_section(), 10.0))


def test_trims_crossing_many_knot_lines():
    props = _check(_c_beam_with(_many_knot_lines, "many knot lines"), closed_form.extruded(c_beam_section(), 10.0))
    # the corrected table's closed form (shared/NOTES.md; SolidWorks' Table 3 value)
    assert props.volume == pytest.approx(102.5106186954104, rel=1e-13)
