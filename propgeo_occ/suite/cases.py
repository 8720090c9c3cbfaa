"""The built-in validation suite: sections, how they become solids, and their closed forms."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from typing import Callable


from ..sections import Section
from ..sections.shapes import annulus, circle, filleted_polygons, rectangle
from ..brep import Solid
from ..solids import extrude, revolve
from . import closed_form
from .closed_form import ClosedForm


@dataclass(frozen=True)
class Case:
    """One validation case.

    ``operation`` is ``("extrude", length)`` or ``("revolve", axis_point, axis_direction,
    angle_deg)``; ``textbook`` optionally gives an independent formula for volume and area
    (and principal moments), used in tests to check the closed-form module itself.
    """

    name: str
    description: str
    section: Section
    operation: tuple
    closed_form_source: str
    textbook: Callable[[], dict] | None = field(default=None, compare=False)

    def solid(self) -> Solid:
        if self.operation[0] == "extrude":
            return extrude(self.section, self.operation[1])
        _, point, direction, angle = self.operation
        return revolve(self.section, point, direction, angle)

    def exact(self) -> ClosedForm:
        if self.operation[0] == "extrude":
            return closed_form.extruded(self.section, self.operation[1])
        _, point, direction, angle = self.operation
        return closed_form.revolved(self.section, point, direction, angle)

    def describe_operation(self) -> str:
        if self.operation[0] == "extrude":
            return f"extrude {self.operation[1]:g}"
        _, p, d, a = self.operation
        return f"revolve {a:g}° about ({p[0]:g}, {p[1]:g}) + t({d[0]:g}, {d[1]:g})"


def c_beam_section() -> Section:
    """The paper's C-beam section (Tables 1-2 with P26 = (2.0, 1.7))."""
    path = resources.files("propgeo_occ.suite") / "data" / "c_beam.json"
    with resources.as_file(path) as p:
        return Section.from_json(p)


def wheel_section() -> Section:
    """A wheel-like section (hub, web, rim, filleted) above the axis y = -5, as in the paper."""
    outline = [[-6, -3], [6, -3], [6, 1], [1.5, 1], [1.5, 13], [5, 13], [5, 17], [-5, 17],
               [-5, 13], [-1.5, 13], [-1.5, 1], [-6, 1]]
    radii = [0.5, 0.5, 0.5, 1.0, 1.0, 0.5, 0.5, 0.5, 0.5, 1.0, 1.0, 0.5]
    return filleted_polygons([outline], [radii])


def ipe200_section() -> Section:
    """IPE 200 (h 200, b 100, tw 5.6, tf 8.5, root radius 12, mm), centred at the origin."""
    h, b, tw, tf = 200.0, 100.0, 5.6, 8.5
    y1, x1, xw = h / 2 - tf, b / 2, tw / 2
    outline = [[-x1, -h / 2], [x1, -h / 2], [x1, -y1], [xw, -y1], [xw, y1], [x1, y1], [x1, h / 2],
               [-x1, h / 2], [-x1, y1], [-xw, y1], [-xw, -y1], [-x1, -y1]]
    radii = [0, 0, 0, 12, 12, 0, 0, 0, 0, 12, 12, 0]
    return filleted_polygons([outline], [radii], units="mm")


def rounded_tube_section() -> Section:
    """A 40 × 40 square tube, wall 3, outer corner radius 6, inner 3."""
    return filleted_polygons([rectangle(40, 40), rectangle(34, 34)[::-1]], [6.0, 3.0])


def builtin_cases() -> list[Case]:
    pi = math.pi
    box = filleted_polygons([rectangle(3.0, 2.0, center=(4.5, -1.0))])
    cyl = circle(2.0, center=(1.0, 0.5))
    sphere = Section.from_table([[0.0, -3.0], [0.0, 3.0]], [[1, 2, 3.0], [2, 1, 0.0]])
    cone = Section.from_table([[0.0, 0.0], [2.0, 0.0], [0.0, 5.0]], [[1, 2, 0.0], [2, 3, 0.0], [3, 1, 0.0]])
    torus = circle(1.5, center=(5.0, 0.0))
    hollow = filleted_polygons([rectangle(2.0, 6.0, center=(3.0, 0.0))])
    return [
        Case("c_beam", "the paper's C-beam (Tables 1-2, P26 = (2.0, 1.7)), length 10", c_beam_section(),
             ("extrude", 10.0), "polygon + circular-segment integrals, times the length",
             lambda: {"volume": 102.5106186954104, "area": 431.6171621180576}),
        Case("wheel", "wheel-like filleted section revolved about y = -5, as in the paper", wheel_section(),
             ("revolve", (0.0, -5.0), (1.0, 0.0), 360.0), "Pappus-Guldinus with exact section integrals"),
        Case("box", "rectangle 3 × 2 centred at (4.5, -1), extruded 5", box, ("extrude", 5.0),
             "prism", lambda: {"volume": 30.0, "area": 2 * 6 + 10 * 5}),
        Case("cylinder", "circle r = 2 centred at (1, 0.5), extruded 5", cyl, ("extrude", 5.0),
             "cylinder", lambda: {"volume": pi * 4 * 5, "area": 2 * pi * 4 + 2 * pi * 2 * 5,
                                  "principal_moments": sorted([pi * 20 * 2, pi * 20 * (3 * 4 + 25) / 12, pi * 20 * (3 * 4 + 25) / 12])}),
        Case("sphere", "half disc r = 3 on the y axis, revolved about it", sphere,
             ("revolve", (0.0, 0.0), (0.0, 1.0), 360.0), "sphere",
             lambda: {"volume": 4 / 3 * pi * 27, "area": 4 * pi * 9, "principal_moments": [0.4 * 4 / 3 * pi * 27 * 9] * 3}),
        Case("cone", "right triangle (base 2, height 5) revolved about the y axis", cone,
             ("revolve", (0.0, 0.0), (0.0, 1.0), 360.0), "cone",
             lambda: {"volume": pi * 4 * 5 / 3, "area": pi * 4 + pi * 2 * math.hypot(2, 5)}),
        Case("torus", "circle r = 1.5 at distance 5 revolved about the y axis", torus,
             ("revolve", (0.0, 0.0), (0.0, 1.0), 360.0), "torus",
             lambda: {"volume": 2 * pi**2 * 5 * 1.5**2, "area": 4 * pi**2 * 5 * 1.5,
                      "principal_moments": sorted([2 * pi**2 * 5 * 2.25 * (25 / 2 + 5 / 8 * 2.25)] * 2 + [2 * pi**2 * 5 * 2.25 * (25 + 0.75 * 2.25)])}),
        Case("hollow_cylinder", "rectangle x in [2, 4] revolved about the y axis", hollow,
             ("revolve", (0.0, 0.0), (0.0, 1.0), 360.0), "hollow cylinder",
             lambda: {"volume": pi * (16 - 4) * 6, "area": 2 * pi * (16 - 4) + 2 * pi * (4 + 2) * 6}),
        Case("pipe", "annulus r 2 / 1.6 extruded 8 (a hole through the caps)", annulus(2.0, 1.6, (0.3, -0.2)),
             ("extrude", 8.0), "tube", lambda: {"volume": pi * (4 - 2.56) * 8, "area": 2 * pi * (4 - 2.56) + 2 * pi * 3.6 * 8}),
        Case("ipe200", "IPE 200 with root fillets r = 12, extruded 500 mm", ipe200_section(), ("extrude", 500.0),
             "polygon + circular-segment integrals (published table: A 28.48 cm², Iy 1943 cm⁴, Iz 142.4 cm⁴)"),
        Case("rounded_tube", "40 × 40 × 3 square tube with rounded corners, extruded 100", rounded_tube_section(),
             ("extrude", 100.0), "polygon + circular-segment integrals"),
        Case("elbow", "circle r = 1 at (4, 1) revolved 90° about the axis through (0, -1) along (1, 2)",
             circle(1.0, center=(4.0, 1.0)), ("revolve", (0.0, -1.0), (1.0, 2.0), 90.0),
             "Pappus-Guldinus over 90° with exact section integrals"),
        Case("wheel_sector", "the wheel section revolved 135° about y = -5", wheel_section(),
             ("revolve", (0.0, -5.0), (1.0, 0.0), 135.0), "Pappus-Guldinus over 135° with exact section integrals"),
    ]
