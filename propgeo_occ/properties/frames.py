"""Mass properties with a density, and the inertia in any frame.

:func:`with_density` turns the properties of unit density (mass = volume) into those of a body
of density ρ (mass, inertia and their estimates and bands × ρ). :func:`inertia_about` gives the
inertia tensor about any point in any right-handed axes (parallel-axis theorem, then R I Rᵀ), and
:func:`moment_about_axis` the moment about a line, each with a bound on its error from the
estimates of the mass, the centroid and the inertia about the centroid."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError
from .mass import MassProperties, _frozen, principal_frame

_EPS = np.finfo(float).eps


def with_density(props: MassProperties, density: float) -> MassProperties:
    """The same body with density ``density`` (mass per volume, in the units the caller keeps);
    ``props`` at any density (its mass, inertia and their estimates are rescaled)."""
    rho = float(density)
    if not np.isfinite(rho) or rho <= 0:
        raise GeometryError(f"a density must be a positive finite number, got {density!r}")
    k = rho / props.density if props.density else rho
    e, b = props.error, props.file_precision
    err = dataclasses.replace(e, mass=e.mass * k + abs(props.mass * k) * 2 * _EPS,
                              inertia=_frozen(np.asarray(e.inertia) * k), principal_moments=_frozen(np.asarray(e.principal_moments) * k))
    band = dataclasses.replace(b, mass=b.mass * k, inertia=_frozen(np.asarray(b.inertia) * k),
                               principal_moments=_frozen(np.asarray(b.principal_moments) * k))
    return dataclasses.replace(props, mass=props.mass * k, inertia=_frozen(np.asarray(props.inertia) * k),
                               inertia_origin=_frozen(np.asarray(props.inertia_origin) * k),
                               principal_moments=_frozen(np.asarray(props.principal_moments) * k),
                               density=rho, error=err, file_precision=band)


@dataclass(frozen=True, slots=True)
class FrameInertia:
    """The inertia tensor about ``point``, in the axes ``axes`` (rows: unit x, y, z of the frame,
    right-handed), OCCT's convention (diagonal ∫(y² + z²) dm, off-diagonal −∫xy dm); ``error``:
    a bound per entry; principal moments and axes (rows, in the global frame) of that tensor."""

    point: np.ndarray
    axes: np.ndarray
    tensor: np.ndarray
    error: np.ndarray
    principal_moments: np.ndarray
    principal_axes: np.ndarray

    def to_dict(self) -> dict:
        return {"point": self.point.tolist(), "axes": self.axes.tolist(), "tensor": self.tensor.tolist(),
                "error": self.error.tolist(), "principal_moments": self.principal_moments.tolist(),
                "principal_axes": self.principal_axes.tolist()}


def _axes(axes) -> np.ndarray:
    if axes is None:
        return np.eye(3)
    a = np.asarray(axes, dtype=float)
    if a.shape == (2, 3):  # x and y given: z completes them
        x = a[0] / np.linalg.norm(a[0])
        y = a[1] - (a[1] @ x) * x
        if np.linalg.norm(y) < 1e-12:
            raise GeometryError("the frame's x and y axes are parallel")
        y /= np.linalg.norm(y)
        a = np.array([x, y, np.cross(x, y)])
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise GeometryError("axes: three (or two) finite direction vectors, one per row")
    if not (np.allclose(a @ a.T, np.eye(3), atol=1e-9) and np.linalg.det(a) > 0):
        raise GeometryError("axes must be orthonormal and right-handed (rows x, y, z)")
    return a


def inertia_about(props: MassProperties, point=(0.0, 0.0, 0.0), axes=None) -> FrameInertia:
    """The inertia about ``point`` in ``axes`` (rows x, y, z, or x and y; default the global
    axes), with a bound on each entry's error."""
    p = np.asarray(point, dtype=float).reshape(3)
    R = _axes(axes)
    d = np.asarray(props.centroid) - p
    m = props.mass
    shift = m * ((d @ d) * np.eye(3) - np.outer(d, d))
    tensor_g = np.asarray(props.inertia) + shift
    tensor = R @ tensor_g @ R.T
    tensor = 0.5 * (tensor + tensor.T)
    e, b = props.error, props.file_precision
    dn = float(np.linalg.norm(d))
    dc = float(np.linalg.norm(np.asarray(e.centroid) + np.asarray(b.centroid)))
    dm = e.mass + b.mass
    shift_err = 2 * dm * dn * dn + 4 * m * dn * dc + 8 * _EPS * abs(m) * dn * dn
    A = np.abs(R)
    err_g = np.asarray(e.inertia) + np.asarray(b.inertia) + shift_err
    err = A @ err_g @ A.T + 8 * _EPS * (A @ np.abs(tensor_g) @ A.T)
    vals, vecs = principal_frame(tensor)
    return FrameInertia(_frozen(p), _frozen(R), _frozen(tensor), _frozen(err), _frozen(vals), _frozen(vecs @ R))


def moment_about_axis(props: MassProperties, point, direction) -> tuple[float, float]:
    """(moment, error bound) of the body about the line through ``point`` along ``direction``."""
    n = np.asarray(direction, dtype=float).reshape(3)
    if not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
        raise GeometryError("the axis needs a non-zero finite direction")
    n = n / np.linalg.norm(n)
    f = inertia_about(props, point)
    value = float(n @ f.tensor @ n)
    return value, float(np.abs(n) @ f.error @ np.abs(n))
