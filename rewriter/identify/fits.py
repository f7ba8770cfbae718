"""Least-squares fits of spheres, circles and lines to measured points (Lin et al., 3-mPRS, §3, eqs. 3-7).

The 3-mPRS is identified from marker tracks: a marker on a limb moves on a
sphere about the platform's ball joint (its centre is the joint, its radius
the marker's distance from it), on a circle about a base's revolute joint,
and a base's slider moves on a line along its rail (the angles between the
rails, eq. 6). These are the fits, with their residuals.

- **Sphere** (eqs. 3-5): ``x² + y² + z² = a x + b y + c z + d`` is linear in
  ``(a, b, c, d)``; least squares gives the centre ``(a, b, c) / 2`` and the
  radius ``sqrt(4d + a² + b² + c²) / 2``.
- **Circle**: the points' best plane (the smallest singular vector of the
  centred points), then the same algebraic fit in that plane (eq. 3 in two
  dimensions), the centre taken back to 3-D.
- **Line**: the total-least-squares line through the centroid along the
  largest singular vector. Eq. 6 fits ``y = m x + c`` with ``polyfit``, which
  fails for a rail along y; the direction fitted here is the same line
  without that blind spot, and the angle between two rails is the angle
  between their directions.

The algebraic fits minimise a residual of squared distances, not of
distances; for points spread over an arc of tens of degrees with noise far
below the radius they agree with the geometric fit to well below the noise,
which is what the measurements of the paper are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["CircleFit", "LineFit", "SphereFit", "angle_between", "fit_circle", "fit_line", "fit_sphere"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SphereFit:
    """Centre (3,), radius, and each point's distance from the sphere (signed, outward positive)."""

    centre: Array
    radius: float
    residuals: Array


@dataclass(frozen=True)
class CircleFit:
    """Centre (3,), radius, the plane's unit normal (3,), and per point the in-plane radial residual
    and the distance from the plane."""

    centre: Array
    radius: float
    normal: Array
    residuals: Array
    out_of_plane: Array


@dataclass(frozen=True)
class LineFit:
    """A point on the line (the centroid), its unit direction, and each point's distance from it."""

    point: Array
    direction: Array
    residuals: Array


def _points(points: ArrayLike, least: int, what: str) -> Array:
    values = np.asarray(points, dtype=np.float64)
    if values.ndim != 2 or values.shape[1] not in (2, 3):
        raise ValueError(f"points must have shape (k, 2) or (k, 3), got {values.shape}")
    if len(values) < least:
        raise ValueError(f"a {what} needs at least {least} points, got {len(values)}")
    return values if values.shape[1] == 3 else np.column_stack([values, np.zeros(len(values))])


def _algebraic_fit(points: Array) -> tuple[Array, float]:
    """Eqs. 3-5: ``a x + b y (+ c z) + d = |p|²`` by least squares; the centre and radius."""
    design = np.column_stack([points, np.ones(len(points))])
    solution, _, rank, _ = np.linalg.lstsq(design, np.sum(points**2, axis=1), rcond=None)
    if rank < design.shape[1]:
        raise ValueError("the points do not determine it (they lie on a lower-dimensional set: "
                         "too few, collinear or coplanar)")
    centre = solution[:-1] / 2.0
    radius = float(np.sqrt(4.0 * solution[-1] + np.sum(solution[:-1] ** 2)) / 2.0)
    return centre, radius


def fit_sphere(points: ArrayLike) -> SphereFit:
    """The least-squares sphere of eqs. 3-5 through 3-D points ``(k, 3)``, k >= 4, not coplanar."""
    p = _points(points, 4, "sphere")
    centre, radius = _algebraic_fit(p)
    return SphereFit(centre, radius, np.linalg.norm(p - centre, axis=1) - radius)


def _plane(points: Array) -> tuple[Array, Array]:
    """The centroid and the right singular vectors (largest spread first) of the centred points."""
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid)
    return centroid, vt


def fit_circle(points: ArrayLike) -> CircleFit:
    """The least-squares circle through points ``(k, 2)`` or ``(k, 3)``, k >= 3, not collinear."""
    p = _points(points, 3, "circle")
    centroid, axes = _plane(p)
    in_plane = (p - centroid) @ axes[:2].T
    centre_2d, radius = _algebraic_fit(in_plane)
    centre = centroid + centre_2d @ axes[:2]
    normal = axes[2]
    return CircleFit(centre, radius, normal, np.linalg.norm(in_plane - centre_2d, axis=1) - radius,
                     (p - centroid) @ normal)


def fit_line(points: ArrayLike) -> LineFit:
    """The total-least-squares line through points ``(k, 2)`` or ``(k, 3)``, k >= 2, not all equal."""
    p = _points(points, 2, "line")
    centroid, axes = _plane(p)
    direction = axes[0]
    if not np.any(np.abs(p - centroid) > 0):
        raise ValueError("the points are all the same point: they determine no direction")
    # Oriented along the points' order: the direction the slider moved in.
    if (p[-1] - p[0]) @ direction < 0:
        direction = -direction
    offsets = p - centroid
    perpendicular = offsets - np.outer(offsets @ direction, direction)
    return LineFit(centroid, direction, np.linalg.norm(perpendicular, axis=1))


def angle_between(a: ArrayLike, b: ArrayLike) -> float:
    """Eq. 6: the angle (rad, 0..π) between two directions."""
    u, v = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    cosine = float(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)))
    return float(np.arccos(np.clip(cosine, -1.0, 1.0)))
