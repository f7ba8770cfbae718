"""The serial XYΘ micropositioning stage (Y stage, X stage on it, Θ stage on top).

Model from Tan et al., "Accuracy Quantification and Improvement of Serial
Micropositioning Robots for In-Plane Motions", §IV.B eq. (2) (forward) and
eq. (3) (inverse). Parameters ``x_r, y_r`` (rotation centre), ``xi``
(alignment of x_WF and x_2, 180° ideally) and ``alpha`` (X/Y perpendicularity
error, 0 ideally), plus optional lookup tables ``ex(X)``, ``ey(Y)``,
``hax(Θ)``, ``hay(Θ)``, linearly interpolated. Table I's Models I–V are just
which of these are present and non-nominal.

Decisions where the paper is silent:

* The pose's ``theta`` is the joint Θ itself: eq. (2) models no orientation
  error, only the position of the tool point.
* Eq. (3) approximates the effect of the tables by "inverse increments"
  ``g_ax, g_ay``. We solve eq. (2) exactly instead: Θ is known from the pose,
  so ``hax(Θ), hay(Θ)`` are known; the remaining system is linear in
  ``X - ex(X)`` and ``Y - ey(Y)`` (eq. (3) without tables), and each of
  those is a strictly increasing piecewise linear function whose inverse is
  exact (:meth:`Table.invert_with`). So every model I–V has a closed form.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rewriter.robot.kinematics._base import JointKind, KinematicModel, ParamKey, VectorParameters
from rewriter.robot.kinematics._table import Table

__all__ = ["XythetaModel", "XythetaParameters"]


@dataclass(frozen=True)
class XythetaParameters(VectorParameters):
    """XYΘ stage geometry of eq. (2) (SI: m, rad) and its optional lookup tables.

    Attributes
    ----------
    x_r, y_r : float, m
        Rotation centre O_3 with respect to F_3 (initially the world frame).
    xi : float, rad
        Angle between x_WF and x_2 (pi ideally).
    alpha : float, rad
        Perpendicularity error between the X and Y stages (0 ideally).
    ex, ey : Table or None
        Position-dependent errors (m) indexed by X and by Y (m).
    hax, hay : Table or None
        Angle-dependent errors (m) indexed by Θ (rad).
    """

    x_r: float
    y_r: float
    xi: float = np.pi
    alpha: float = 0.0
    ex: Table | None = None
    ey: Table | None = None
    hax: Table | None = None
    hay: Table | None = None

    # The tables are measured, not fitted by least squares: they stay out of the vector.
    names: ClassVar[tuple[str, ...]] = ("x_r", "y_r", "xi", "alpha")


def _lookup(table: Table | None, x: NDArray[np.float64]) -> NDArray[np.float64] | float:
    return 0.0 if table is None else table(x)


def _unwarp(table: Table | None, u: NDArray[np.float64]) -> NDArray[np.float64]:
    """Solve ``X - table(X) = u`` for X (exact, see the module docstring)."""
    return u if table is None else table.invert_with(u, gain=1.0, sign=-1.0)


class XythetaModel(KinematicModel):
    """XYΘ serial stage, eq. (2) forward and its exact inverse, batched."""

    name = "xytheta-serial"
    parameter_type = XythetaParameters
    joint_names = ("X", "Y", "theta")
    pose_names = ("x", "y", "theta")
    joint_kinds = (JointKind.PRISMATIC, JointKind.PRISMATIC, JointKind.REVOLUTE)
    pose_kinds = (JointKind.PRISMATIC, JointKind.PRISMATIC, JointKind.REVOLUTE)
    parameter_keys = (
        ParamKey("x_r", "length"),
        ParamKey("y_r", "length"),
        ParamKey("xi", "angle", np.pi),
        ParamKey("alpha", "angle", 0.0, max_abs=np.pi / 4),
        ParamKey("ex", "table_by_length", monotone=True),
        ParamKey("ey", "table_by_length", monotone=True),
        ParamKey("hax", "table_by_angle"),
        ParamKey("hay", "table_by_angle"),
    )

    def parameters(self, values: Mapping[str, Any]) -> XythetaParameters:
        """XYΘ parameters from SI values (tables as :class:`Table` or absent)."""
        tables = {k: values.get(k) for k in ("ex", "ey", "hax", "hay")}
        return XythetaParameters(
            x_r=float(values["x_r"]),
            y_r=float(values["y_r"]),
            xi=float(values["xi"]),
            alpha=float(values["alpha"]),
            **tables,
        )

    def forward(self, params: XythetaParameters, joints: ArrayLike) -> NDArray[np.float64]:
        """Tool point and orientation from the stage joints, eq. (2).

        Parameters
        ----------
        params : XythetaParameters
        joints : array, shape (..., 3)
            ``X, Y`` (m) and ``theta`` (rad).

        Returns
        -------
        poses : array, shape (..., 3)
            ``x, y`` (m) of the pattern origin in the world frame, ``theta`` (rad).
        """
        q = self._check_last_axis(joints, 3, "joints")
        big_x, big_y, theta = q[..., 0], q[..., 1], q[..., 2]
        u = big_x - _lookup(params.ex, big_x)
        v = big_y - _lookup(params.ey, big_y)
        xi, xa = params.xi, params.xi + params.alpha
        cos_t, sin_t = np.cos(theta), np.sin(theta)
        # Eq. (2), term by term.
        x = u * np.cos(xi) - v * np.sin(xa) + params.x_r + _lookup(params.hax, theta)
        x = x - params.x_r * cos_t - params.y_r * sin_t
        y = u * np.sin(xi) + v * np.cos(xa) + params.y_r + _lookup(params.hay, theta)
        y = y + params.x_r * sin_t - params.y_r * cos_t
        return np.stack([x, y, theta], axis=-1)

    def _inverse_closed_form(self, params: XythetaParameters, poses: NDArray[np.float64]) -> NDArray[np.float64]:
        """Eq. (3) without the approximate g terms, then the exact table inversion."""
        theta = poses[..., 2]
        cos_t, sin_t = np.cos(theta), np.sin(theta)
        # Move the known Θ-dependent terms of eq. (2) to the right-hand side.
        b1 = poses[..., 0] - params.x_r - _lookup(params.hax, theta) + params.x_r * cos_t + params.y_r * sin_t
        b2 = poses[..., 1] - params.y_r - _lookup(params.hay, theta) - params.x_r * sin_t + params.y_r * cos_t
        xi, xa = params.xi, params.xi + params.alpha
        # The 2x2 matrix [[cos ξ, -sin(ξ+α)], [sin ξ, cos(ξ+α)]] has determinant cos α (eq. (3)).
        det = np.cos(params.alpha)
        u = (np.cos(xa) * b1 + np.sin(xa) * b2) / det
        v = (-np.sin(xi) * b1 + np.cos(xi) * b2) / det
        return np.stack([_unwarp(params.ex, u), _unwarp(params.ey, v), theta], axis=-1)
