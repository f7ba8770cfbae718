"""A Cartesian gantry (2 or 3 prismatic axes) with squareness errors and an origin offset.

The tool point is ``origin + x·e_x + y·e_y + z·e_z`` where the unit axis
directions carry the squareness errors. Convention (the one used for the
PreXYT's ``leg1_angle``): the angle from +X to +Y is 90° + ``xy``, from +X to
+Z is 90° + ``xz`` and from +Y to +Z is 90° + ``yz``; X defines the frame's x
direction and X, Y its xy plane (ISO 230-1 describes squareness as the
deviation of two axes' angle from 90°). Per-axis scale errors are not here:
they are each axis drive's ``lead_error`` (:mod:`rewriter.robot.drive`), which is
where a lead-screw or encoder scale error physically is.

The map is affine, so the inverse is one 3x3 (or 2x2) solve, exact.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rewriter.robot.kinematics._base import JointKind, KinematicModel, ParamKey, VectorParameters

__all__ = ["CartesianModel", "CartesianParameters"]


@dataclass(frozen=True)
class CartesianParameters(VectorParameters):
    """Gantry geometry (SI: rad, m).

    Attributes
    ----------
    xy, xz, yz : float, rad
        Squareness errors: deviations from 90° of the angles between the axes.
    origin_x, origin_y, origin_z : float, m
        The tool point when every axis is at 0.
    axes : int
        2 (XY) or 3 (XYZ); with 2, ``xz``, ``yz`` and ``origin_z`` stay 0 and
        are not part of the vector.
    """

    xy: float = 0.0
    xz: float = 0.0
    yz: float = 0.0
    origin_x: float = 0.0
    origin_y: float = 0.0
    origin_z: float = 0.0
    axes: int = 3

    names: ClassVar[tuple[str, ...]] = ("xy", "xz", "yz", "origin_x", "origin_y", "origin_z")

    @property
    def vector_names(self) -> tuple[str, ...]:
        """The names in the vector for this number of axes."""
        return self.names if self.axes == 3 else ("xy", "origin_x", "origin_y")

    def to_vector(self) -> NDArray[np.float64]:
        """The parameters in :attr:`vector_names` order, SI."""
        return np.array([getattr(self, name) for name in self.vector_names], dtype=np.float64)

    def from_vector(self, vector: ArrayLike) -> CartesianParameters:
        """A copy with the values of ``vector`` (:attr:`vector_names` order, SI)."""
        values = np.asarray(vector, dtype=np.float64)
        if values.shape != (len(self.vector_names),):
            raise ValueError(f"expected a vector of shape ({len(self.vector_names)},), got {values.shape}")
        fields = {name: float(v) for name, v in zip(self.vector_names, values, strict=True)}
        return CartesianParameters(**{**self.__dict__, **fields})

    def axes2base(self) -> NDArray[np.float64]:
        """The axis directions as columns, shape (axes, axes): ``pose = origin + A @ joints``."""
        sxy, cxy = np.sin(self.xy), np.cos(self.xy)
        if self.axes == 2:
            return np.array([[1.0, -sxy], [0.0, cxy]])
        sxz, syz = np.sin(self.xz), np.sin(self.yz)
        # e_z · e_x = cos(90° + xz) = -sin xz; e_z · e_y = cos(90° + yz) = -sin yz.
        ez_y = -(syz + sxz * sxy) / cxy
        ez_z = np.sqrt(1.0 - sxz**2 - ez_y**2)
        return np.array([[1.0, -sxy, -sxz], [0.0, cxy, ez_y], [0.0, 0.0, ez_z]])

    def origin(self) -> NDArray[np.float64]:
        """The origin offset, shape (axes,), m."""
        return np.array([self.origin_x, self.origin_y, self.origin_z][: self.axes])


class CartesianModel(KinematicModel):
    """Cartesian gantry kinematics with ``axes`` = 2 or 3, batched."""

    name = "cartesian"
    parameter_type = CartesianParameters

    def __init__(self, axes: int = 3) -> None:
        if axes not in (2, 3):
            raise ValueError(f"a cartesian gantry has 2 or 3 axes, not {axes}")
        self.axes = axes
        self.joint_names = ("x", "y", "z")[:axes]
        self.pose_names = self.joint_names
        self.joint_kinds = (JointKind.PRISMATIC,) * axes
        self.pose_kinds = self.joint_kinds
        angles = (ParamKey("xy", "angle", 0.0, max_abs=np.pi / 4),)
        if axes == 3:
            angles += (ParamKey("xz", "angle", 0.0, max_abs=np.pi / 4), ParamKey("yz", "angle", 0.0, max_abs=np.pi / 4))
        self.parameter_keys = angles + (ParamKey("origin", "lengths", (0.0,) * axes, size=axes),)

    def parameters(self, values: Mapping[str, Any]) -> CartesianParameters:
        """Gantry parameters from SI values (``origin`` as a list of ``axes`` lengths)."""
        origin = list(values["origin"]) + [0.0] * (3 - self.axes)
        return CartesianParameters(
            xy=float(values["xy"]),
            xz=float(values.get("xz", 0.0)),
            yz=float(values.get("yz", 0.0)),
            origin_x=float(origin[0]),
            origin_y=float(origin[1]),
            origin_z=float(origin[2]),
            axes=self.axes,
        )

    def forward(self, params: CartesianParameters, joints: ArrayLike) -> NDArray[np.float64]:
        """Tool points from axis positions.

        Parameters
        ----------
        params : CartesianParameters
        joints : array, shape (..., axes), m

        Returns
        -------
        poses : array, shape (..., axes), m
        """
        q = self._check_last_axis(joints, self.axes, "joints")
        return params.origin() + q @ params.axes2base().T

    def affine_map(self, params: CartesianParameters) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(A, o)``: the gantry is ``pose = o + A @ joints`` exactly (squareness and origin, no tables)."""
        return params.axes2base(), params.origin()

    def _inverse_closed_form(self, params: CartesianParameters, poses: NDArray[np.float64]) -> NDArray[np.float64]:
        """Solve ``origin + A q = pose``; A is upper triangular with a positive diagonal."""
        inverse = np.linalg.inv(params.axes2base())
        return (poses - params.origin()) @ inverse.T
