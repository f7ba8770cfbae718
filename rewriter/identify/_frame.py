"""The measuring instrument's frame: a rigid transform identified with the robot (``--frame free``).

A FaroArm, a laser tracker or a camera measures in its own frame. With
``--frame free`` the measured pose is modelled as ``T(pose)`` for an unknown
rigid transform ``T``: for a planar robot a rotation ``frame_theta`` about z
and a shift ``frame_x, frame_y`` (the pose's angle, if any, turns by
``frame_theta`` too); for a 3-axis gantry a rotation vector
``frame_rx, frame_ry, frame_rz`` and a shift ``frame_x, frame_y, frame_z``
(for a pose with a 3-D orientation, the rotation also turns the orientation:
:mod:`._observation`).
The start value is the best rigid fit of the start model's positions to the
measured ones (Kabsch), so the solver starts near the answer even when the
instrument stands far from the robot's origin or turned by a large angle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from rewriter.robot.kinematics import JointKind, KinematicModel

__all__ = ["InstrumentFrame", "kabsch"]


@dataclass(frozen=True)
class InstrumentFrame:
    """The transform's parameterisation for one model's pose."""

    names: tuple[str, ...]
    kinds: tuple[str, ...]  # "length" or "angle" per name
    lengths: tuple[int, ...]  # indices of the pose's length components
    angle: int | None  # index of the pose's angle component (planar robots)

    @classmethod
    def for_model(cls, model: KinematicModel) -> InstrumentFrame:
        lengths = tuple(i for i, k in enumerate(model.pose_kinds) if k is JointKind.PRISMATIC)
        angles = [i for i, k in enumerate(model.pose_kinds) if k is JointKind.REVOLUTE]
        if len(lengths) == 3:
            return cls(("frame_x", "frame_y", "frame_z", "frame_rx", "frame_ry", "frame_rz"),
                       ("length",) * 3 + ("angle",) * 3, lengths, None)
        return cls(("frame_x", "frame_y", "frame_theta"), ("length", "length", "angle"), lengths,
                   angles[0] if angles else None)

    @property
    def spatial(self) -> bool:
        return len(self.lengths) == 3

    def apply(self, vector: NDArray[np.float64], poses: NDArray[np.float64]) -> NDArray[np.float64]:
        """Poses (k, p) in the instrument's frame."""
        out = np.array(poses, dtype=np.float64, copy=True)
        positions = poses[:, list(self.lengths)]
        if self.spatial:
            rotated = Rotation.from_rotvec(vector[3:6]).apply(positions)
            out[:, list(self.lengths)] = rotated + vector[:3]
            return out
        c, s = np.cos(vector[2]), np.sin(vector[2])
        x, y = positions[:, 0], positions[:, 1]
        out[:, self.lengths[0]] = c * x - s * y + vector[0]
        out[:, self.lengths[1]] = s * x + c * y + vector[1]
        if self.angle is not None:
            out[:, self.angle] = poses[:, self.angle] + vector[2]
        return out

    def initial(self, predicted: NDArray[np.float64], measured: NDArray[np.float64]) -> NDArray[np.float64]:
        """The rigid transform that best maps predicted positions onto measured ones (Kabsch)."""
        rotation, shift = kabsch(predicted[:, list(self.lengths)], measured[:, list(self.lengths)])
        if self.spatial:
            return np.concatenate([shift, Rotation.from_matrix(rotation).as_rotvec()])
        return np.array([shift[0], shift[1], np.arctan2(rotation[1, 0], rotation[0, 0])])


def kabsch(a: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The rotation ``R`` and shift ``t`` minimising ``sum |R a_i + t - b_i|²`` (points (k, d), d = 2 or 3).

    Kabsch's SVD solution, with the sign correction that keeps ``R`` a rotation, not a reflection.
    """
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    correction = np.diag([1.0] * (a.shape[1] - 1) + [d])
    rotation = vt.T @ correction @ u.T
    return rotation, cb - rotation @ ca
