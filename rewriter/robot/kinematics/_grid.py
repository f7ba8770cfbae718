"""The ``grid`` model: a measured error map, interpolated on a rectilinear grid.

A survey (a laser tracker over a gantry, a probed bed, a site survey of a
mobile robot) measures where the machine really is when it is commanded a
point. The model says::

    reached = offset + R(rotation) · q + e(q)

with ``q`` the joint positions (the pose components ``x y [z]``: the machine's
own axes, as a Cartesian controller commands them), ``R`` a rotation about
``z`` by ``rotation`` (the machine's frame turned in the survey's), ``offset``
a translation, and ``e`` the map's error, multilinear (bilinear on an ``x y``
map, trilinear on an ``x y z`` one) between the measured nodes. Per-axis scale
errors are each actuator's ``lead_error``, as on the ``cartesian`` model
(:mod:`rewriter.robot.kinematics._cartesian`), where a scale error physically is.
A 2-D map on a 3-axis machine depends on ``x y`` only: a bed height map is
its ``ez`` alone.

The interpolation is :class:`scipy.interpolate.RegularGridInterpolator`
(``method="linear"``): exactly multilinear, vectorised over any batch, with
every error component interpolated in one call (trailing value axis). Its
``fill_value=None`` extrapolates each edge cell linearly; that is used only
inside the Newton solve, so that an iterate that strays past an edge comes
back. A solution outside the map is not converged: the map says nothing
there, and :meth:`GridModel.forward` gives NaN for points outside it.

There is no closed form: the fake target solves ``reached(q) = pose`` by the
batched damped Newton of :mod:`._newton`, started from one fixed-point step
``q = R⁻¹(pose - offset - e(pose))``. Within a cell the map is smooth
(polynomial) and Newton converges quadratically; across cell edges the
Jacobian changes by a step, and the damped steps still converge where the map
is monotone (``det(I + ∂e/∂q) > 0``, checked when the signature is loaded).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rewriter.robot.kinematics._base import InverseResult, JointKind, KinematicModel, ParamKey, VectorParameters
from rewriter.robot.kinematics._newton import DEFAULT_DAMPING, DEFAULT_MAX_ITER, DEFAULT_TOL, damped_newton, numeric_jacobian
from rewriter.robot.kinematics._table import readonly

__all__ = ["ErrorMap", "GridModel", "GridParameters"]

#: The grid axes in order, and the error components a map may hold.
AXES = ("x", "y", "z")
COMPONENTS = ("ex", "ey", "ez")


@dataclass(frozen=True, eq=False)
class ErrorMap:
    """Errors measured at the nodes of a rectilinear grid, SI.

    Parameters
    ----------
    lines : tuple of arrays
        The grid lines along ``x``, ``y`` and optionally ``z`` (m), each
        strictly increasing with at least 2 entries.
    errors : array, shape (len(x), len(y)[, len(z)], n)
        The error at every node, indexed ``[x, y(, z)]`` (the file's arrays
        are ``[y][x]``/``[z][y][x]``, transposed when read), one column per
        machine axis (``n`` = 2 or 3); a component the file does not give is 0.
    present : tuple of str
        The components the file gives (``ex``, ``ey``, ``ez``), for display and the hash.
    """

    lines: tuple[NDArray[np.float64], ...]
    errors: NDArray[np.float64]
    present: tuple[str, ...]

    #: ``signature.has_tables`` reads this: the map's error is only piecewise smooth.
    piecewise: ClassVar[bool] = True

    def __post_init__(self) -> None:
        lines = tuple(readonly(line) for line in self.lines)
        object.__setattr__(self, "lines", lines)
        object.__setattr__(self, "errors", readonly(self.errors))
        if self.errors.shape[:-1] != tuple(line.size for line in lines):
            raise ValueError("the errors must have one entry per grid node")
        # One interpolator for every component at once; ``extrapolating`` is the Newton solve's.
        # scipy.interpolate costs half a second to import: only a grid signature pays it.
        from scipy.interpolate import RegularGridInterpolator

        object.__setattr__(self, "_inside", RegularGridInterpolator(
            lines, self.errors, method="linear", bounds_error=False, fill_value=np.nan))
        object.__setattr__(self, "_extended", RegularGridInterpolator(
            lines, self.errors, method="linear", bounds_error=False, fill_value=None))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ErrorMap):
            return NotImplemented
        return (self.present == other.present and len(self.lines) == len(other.lines)
                and all(np.array_equal(a, b) for a, b in zip(self.lines, other.lines))
                and np.array_equal(self.errors, other.errors))

    def __hash__(self) -> int:
        return hash((tuple(line.tobytes() for line in self.lines), self.errors.tobytes(), self.present))

    @property
    def dimensions(self) -> int:
        """2 for an ``x y`` map, 3 for an ``x y z`` one."""
        return len(self.lines)

    def error(self, points: ArrayLike, extrapolate: bool = False) -> NDArray[np.float64]:
        """The interpolated error at points.

        Parameters
        ----------
        points : array, shape (..., n), m
            Machine positions; only the first :attr:`dimensions` components are looked up.
        extrapolate : bool
            Extend the edge cells linearly instead of giving NaN outside the grid.

        Returns
        -------
        errors : array, shape (..., n), m
        """
        q = np.asarray(points, dtype=np.float64)
        where = q[..., : self.dimensions]
        interpolator = self._extended if extrapolate else self._inside  # type: ignore[attr-defined]
        flat = interpolator(where.reshape(-1, self.dimensions))
        return flat.reshape(q.shape[:-1] + (self.errors.shape[-1],))

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether each point (..., n) lies on the grid (its edges included)."""
        q = np.asarray(points, dtype=np.float64)
        inside = np.ones(q.shape[:-1], dtype=bool)
        for axis, line in enumerate(self.lines):
            inside &= (q[..., axis] >= line[0]) & (q[..., axis] <= line[-1])
        return inside

    def outside_reason(self, point: ArrayLike, scale: float = 1.0, unit: str = "m") -> str | None:
        """Which coordinate of one point leaves the grid, in ``unit`` (``scale`` m per unit), or None."""
        q = np.asarray(point, dtype=np.float64)
        for axis, line in enumerate(self.lines):
            value = q[axis]
            if not line[0] <= value <= line[-1]:
                return (f"{AXES[axis]} = {value / scale:.6g} {unit} is outside the error map "
                        f"({AXES[axis]} lines {line[0] / scale:g} to {line[-1] / scale:g} {unit})")
        return None

    def describe(self, scale: float = 1.0, unit: str = "m") -> str:
        """One line for ``signature show``: extent, node count, components, largest error (``unit``)."""
        extent = ", ".join(f"{AXES[i]} {line[0] / scale:g}..{line[-1] / scale:g}" for i, line in enumerate(self.lines))
        nodes = " x ".join(str(line.size) for line in self.lines)
        peaks = ", ".join(f"max |{name}| {np.max(np.abs(self.errors[..., COMPONENTS.index(name)])) / scale:.6g}"
                          for name in self.present)
        return f"{extent} {unit}, {nodes} = {self.errors[..., 0].size} nodes; {peaks} {unit}"

    def canonical(self) -> dict[str, Any]:
        """The map as plain lists (SI) in the file's layout, for the signature hash."""
        content: dict[str, Any] = {AXES[i]: line.tolist() for i, line in enumerate(self.lines)}
        order = tuple(reversed(range(self.dimensions)))  # [x, y(, z)] -> [(z,) y, x]
        for name in self.present:
            column = self.errors[..., COMPONENTS.index(name)]
            content[name] = np.transpose(column, order).tolist()
        return content

    def peak(self) -> float:
        """The largest error magnitude at a node (m): the norm over the components."""
        return float(np.max(np.linalg.norm(self.errors, axis=-1)))

    def jacobian_determinants(self) -> NDArray[np.float64]:
        """``det(I + ∂e/∂q)`` at every corner of every cell, evaluated with that cell's slopes.

        Within a cell the multilinear map's derivative along an axis is the
        difference quotient along the cell's edges, linear in the other
        coordinates; its extremes are at the corners, so a map whose
        determinant is positive at every corner of every cell folds nowhere
        to first order (a fold makes two commanded points reach one place).

        Returns
        -------
        dets : array, flat, one per cell corner
        """
        d = self.dimensions
        n = self.errors.shape[-1]
        cells = tuple(line.size - 1 for line in self.lines)
        corner_dets = []
        for corner in np.ndindex(*(2,) * d):
            jac = np.zeros(cells + (n, n))
            for axis in range(d):
                lo = [slice(c, c + cells[k]) if k != axis else slice(0, cells[k]) for k, c in enumerate(corner)]
                hi = [slice(c, c + cells[k]) if k != axis else slice(1, cells[k] + 1) for k, c in enumerate(corner)]
                step = np.diff(self.lines[axis]).reshape([-1 if k == axis else 1 for k in range(d)] + [1])
                jac[..., :, axis] = (self.errors[tuple(hi)] - self.errors[tuple(lo)]) / step
            corner_dets.append(np.linalg.det(jac + np.eye(n)).ravel())
        return np.concatenate(corner_dets)


@dataclass(frozen=True)
class GridParameters(VectorParameters):
    """The affine part and the map (SI: rad, m).

    Attributes
    ----------
    rotation : float, rad
        The machine's frame turned about z in the survey's (counter-clockwise from +x).
    offset_x, offset_y, offset_z : float, m
        Where the machine is when commanded 0, before the map's error.
    axes : int
        2 (``x y``) or 3 (``x y z``); with 2, ``offset_z`` stays 0 and is not in the vector.
    map : ErrorMap or None
        The measured errors; None is no error anywhere (and no bounds).
    """

    rotation: float = 0.0
    offset_x: float = 0.0
    offset_y: float = 0.0
    offset_z: float = 0.0
    axes: int = 3
    map: ErrorMap | None = None

    names: ClassVar[tuple[str, ...]] = ("rotation", "offset_x", "offset_y", "offset_z")

    @property
    def vector_names(self) -> tuple[str, ...]:
        """The names in the vector for this number of axes (the map is not fitted)."""
        return self.names if self.axes == 3 else self.names[:3]

    def to_vector(self) -> NDArray[np.float64]:
        """The parameters in :attr:`vector_names` order, SI."""
        return np.array([getattr(self, name) for name in self.vector_names], dtype=np.float64)

    def from_vector(self, vector: ArrayLike) -> GridParameters:
        """A copy with the values of ``vector`` (:attr:`vector_names` order, SI)."""
        values = np.asarray(vector, dtype=np.float64)
        if values.shape != (len(self.vector_names),):
            raise ValueError(f"expected a vector of shape ({len(self.vector_names)},), got {values.shape}")
        fields = {name: float(v) for name, v in zip(self.vector_names, values, strict=True)}
        return GridParameters(**{**self.__dict__, **fields})

    def rotation_matrix(self) -> NDArray[np.float64]:
        """``R``, shape (axes, axes): a turn about z."""
        c, s = np.cos(self.rotation), np.sin(self.rotation)
        planar = np.array([[c, -s], [s, c]])
        if self.axes == 2:
            return planar
        return np.block([[planar, np.zeros((2, 1))], [np.zeros((1, 2)), np.ones((1, 1))]])

    def offset(self) -> NDArray[np.float64]:
        """The offset, shape (axes,), m."""
        return np.array([self.offset_x, self.offset_y, self.offset_z][: self.axes])


class GridModel(KinematicModel):
    """A machine whose error is a measured map (see the module docstring), batched."""

    name = "grid"
    parameter_type = GridParameters

    def __init__(self, axes: int = 3) -> None:
        if axes not in (2, 3):
            raise ValueError(f"a grid model has 2 or 3 axes, not {axes}")
        self.axes = axes
        self.joint_names = AXES[:axes]
        self.pose_names = self.joint_names
        self.joint_kinds = (JointKind.PRISMATIC,) * axes
        self.pose_kinds = self.joint_kinds
        self.parameter_keys = (
            ParamKey("rotation", "angle", 0.0),
            ParamKey("offset", "lengths", (0.0,) * axes, size=axes),
            # Read by rewriter.robot.signature._map (kind "map"); size is the machine's axis count.
            ParamKey("map", "map", None, size=axes),
        )

    def parameters(self, values: Mapping[str, Any]) -> GridParameters:
        """Grid parameters from SI values (``offset`` as a list of ``axes`` lengths)."""
        offset = list(values["offset"]) + [0.0] * (3 - self.axes)
        return GridParameters(rotation=float(values["rotation"]), offset_x=float(offset[0]),
                              offset_y=float(offset[1]), offset_z=float(offset[2]), axes=self.axes,
                              map=values.get("map"))

    def forward(self, params: GridParameters, joints: ArrayLike) -> NDArray[np.float64]:
        """Where the machine is for joint positions; NaN where the map does not reach.

        Parameters
        ----------
        params : GridParameters
        joints : array, shape (..., axes), m

        Returns
        -------
        poses : array, shape (..., axes), m
        """
        q = self._check_last_axis(joints, self.axes, "joints")
        return self._reached(params, q, extrapolate=False)

    def _reached(self, params: GridParameters, q: NDArray[np.float64], extrapolate: bool) -> NDArray[np.float64]:
        affine = params.offset() + q @ params.rotation_matrix().T
        return affine if params.map is None else affine + params.map.error(q, extrapolate)

    def _initial_guess(self, params: GridParameters, poses: NDArray[np.float64]) -> NDArray[np.float64]:
        """One fixed-point step: the affine inverse of the pose less the map's error there."""
        unrotated = (poses - params.offset()) @ params.rotation_matrix()  # R⁻¹ = Rᵀ
        if params.map is None:
            return unrotated
        return unrotated - params.map.error(unrotated, extrapolate=True) @ params.rotation_matrix()

    def inverse_newton(
        self,
        params: GridParameters,
        poses: ArrayLike,
        initial: ArrayLike | None = None,
        *,
        tol: float = DEFAULT_TOL,
        max_iter: int = DEFAULT_MAX_ITER,
        damping: float = DEFAULT_DAMPING,
    ) -> InverseResult:
        """Joints for poses: damped Newton on the (edge-extrapolated) interpolant.

        A solution off the grid is reported as not converged (the map is not
        known there), whatever its residual; see :meth:`outside_reason`.
        """
        poses = self._check_last_axis(poses, self.axes, "poses")
        batch = poses.shape[:-1]
        flat = poses.reshape(-1, self.axes)
        x0 = self._initial_guess(params, flat) if initial is None else np.asarray(initial, np.float64).reshape(
            flat.shape)
        step = np.full(self.axes, 1e-7)  # m: exact for the multilinear cell except within 1e-7 m of a grid line

        def reached(q: NDArray[np.float64]) -> NDArray[np.float64]:
            return self._reached(params, q, extrapolate=True)

        joints, converged, residual = damped_newton(
            reached, lambda q: numeric_jacobian(reached, q, step), flat, x0,
            tol=tol, max_iter=max_iter, damping=damping)
        if params.map is not None:
            converged &= params.map.contains(joints)
        return InverseResult(joints.reshape(batch + (self.axes,)), converged.reshape(batch), residual.reshape(batch))

    def outside_reason(self, params: GridParameters, joints: ArrayLike, scale: float = 1.0,
                       unit: str = "m") -> str | None:
        """Why one joint vector (axes,) has no known error: the coordinate off the map, or None."""
        if params.map is None:
            return None
        return params.map.outside_reason(joints, scale, unit)
