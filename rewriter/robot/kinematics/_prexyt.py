"""The PreXYT: a 3-DOF planar parallel XYΘ table (one PPR leg, two PRP legs).

Equations from Bonev et al., "A novel XY-Theta precision table and a geometric
procedure for its kinematic calibration" (2011), §2.1, generalised by two
parameters the paper leaves out:

* ``leg1_angle`` *a*: the two prismatic joints of leg 1 are at 90° + *a*
  (the paper's §8 names this orthogonality error as the next parameter to
  identify). The passive joint of leg 1 runs along ``u = (-sin a, cos a)``
  through actuator 1's carriage, whose reference point we put on the base x
  axis at ``x = rho1 + d1``. Another height ``h`` of that point only shifts
  ``d1`` by ``h tan a``, so ``h`` is not identifiable apart from ``d1`` and
  ``h = 0`` loses nothing.
* ``tool``: the programmed point in the mobile frame C x'y', so the programmed
  point is ``C + R(θ)·tool``.

With *a* ≠ 0 the forward map is coupled (x depends on all three joints, which
is why the paper left *a* out), but both directions remain closed form: C is
the intersection of two lines. No Newton solve is needed for any parameters.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rewriter.robot.kinematics._base import JointKind, KinematicModel, ParamKey, VectorParameters

__all__ = ["PrexytModel", "PrexytParameters"]


@dataclass(frozen=True)
class PrexytParameters(VectorParameters):
    """PreXYT geometry (SI: m, rad).

    Attributes
    ----------
    s : float, m
        Distance from the y axis to leg 3's revolute joint (§2.1).
    d1, d3 : float, m
        Offsets of actuators 1 and 3 (home switch positions, §2.1); leg 2 has none.
    leg1_angle : float, rad
        Deviation from 90° between leg 1's two prismatic joints, counterclockwise positive.
    tool_x, tool_y : float, m
        The programmed point in the mobile frame C x'y'.
    """

    s: float
    d1: float
    d3: float
    leg1_angle: float = 0.0
    tool_x: float = 0.0
    tool_y: float = 0.0

    names: ClassVar[tuple[str, ...]] = ("s", "d1", "d3", "leg1_angle", "tool_x", "tool_y")


class PrexytModel(KinematicModel):
    """PreXYT forward and inverse kinematics, closed form, batched."""

    name = "prexyt"
    parameter_type = PrexytParameters
    joint_names = ("rho1", "rho2", "rho3")
    pose_names = ("x", "y", "theta")
    joint_kinds = (JointKind.PRISMATIC,) * 3
    pose_kinds = (JointKind.PRISMATIC, JointKind.PRISMATIC, JointKind.REVOLUTE)
    parameter_keys = (
        ParamKey("s", "length", positive=True),
        ParamKey("d1", "length"),
        ParamKey("d3", "length"),
        # An orthogonality error of 45° or more is a wrong model, not a calibration result.
        ParamKey("leg1_angle", "angle", 0.0, max_abs=np.pi / 4),
        ParamKey("tool", "lengths", (0.0, 0.0), size=2),
    )

    def parameters(self, values: Mapping[str, Any]) -> PrexytParameters:
        """PreXYT parameters from SI values (``tool`` as a pair)."""
        tool_x, tool_y = values["tool"]
        return PrexytParameters(
            s=float(values["s"]),
            d1=float(values["d1"]),
            d3=float(values["d3"]),
            leg1_angle=float(values["leg1_angle"]),
            tool_x=float(tool_x),
            tool_y=float(tool_y),
        )

    def forward(self, params: PrexytParameters, joints: ArrayLike) -> NDArray[np.float64]:
        """Platform poses from actuator displacements.

        Parameters
        ----------
        params : PrexytParameters
        joints : array, shape (..., 3), m
            ``rho1, rho2, rho3`` from home.

        Returns
        -------
        poses : array, shape (..., 3)
            ``x, y`` (m) of the programmed point and ``theta`` (rad), the angle
            of the x' axis, counterclockwise.
        """
        q = self._check_last_axis(joints, 3, "joints")
        rho1, rho2, rho3 = q[..., 0], q[..., 1], q[..., 2]
        # §2.1 eq. (1): leg 2's joint (0, rho2) and leg 3's (s, rho3 + d3) lie on x'.
        theta = np.arctan2(rho3 + params.d3 - rho2, params.s)
        slope = np.tan(theta)
        tan_a = np.tan(params.leg1_angle)
        # C is on x' (y = rho2 + x tan θ) and on leg 1's passive joint line
        # (x = rho1 + d1 - y tan a). With a = 0 these are §2.1 eqs. (2) and (3).
        cx = (rho1 + params.d1 - rho2 * tan_a) / (1.0 + slope * tan_a)
        cy = rho2 + cx * slope
        return self._tool_from_c(params, cx, cy, theta)

    def _inverse_closed_form(self, params: PrexytParameters, poses: NDArray[np.float64]) -> NDArray[np.float64]:
        """§2.1 eqs. (4)–(6), applied to C = programmed point - R(θ)·tool."""
        theta = poses[..., 2]
        cos_t, sin_t = np.cos(theta), np.sin(theta)
        cx = poses[..., 0] - (cos_t * params.tool_x - sin_t * params.tool_y)
        cy = poses[..., 1] - (sin_t * params.tool_x + cos_t * params.tool_y)
        slope = np.tan(theta)
        # Eq. (4), generalised: leg 1's line through C crosses the x axis at rho1 + d1.
        rho1 = cx + cy * np.tan(params.leg1_angle) - params.d1
        rho2 = cy - cx * slope  # eq. (5)
        rho3 = cy + (params.s - cx) * slope - params.d3  # eq. (6)
        return np.stack([rho1, rho2, rho3], axis=-1)

    def _initial_guess(self, params: PrexytParameters, poses: NDArray[np.float64]) -> NDArray[np.float64]:
        """The closed form of the nominal-shaped model (a = 0, no tool) as the Newton start."""
        plain = PrexytParameters(s=params.s, d1=params.d1, d3=params.d3)
        return self._inverse_closed_form(plain, poses)

    @staticmethod
    def _tool_from_c(
        params: PrexytParameters, cx: NDArray[np.float64], cy: NDArray[np.float64], theta: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        cos_t, sin_t = np.cos(theta), np.sin(theta)
        x = cx + cos_t * params.tool_x - sin_t * params.tool_y
        y = cy + sin_t * params.tool_x + cos_t * params.tool_y
        return np.stack([x, y, theta], axis=-1)
