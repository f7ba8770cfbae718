"""What a measurement row observes, and the unknowns that carry the robot's pose to it.

``identify`` compares every row with the candidate robot through one of three
observations (README, "From measurements to a signature"):

* :class:`PoseObservation`: the pose components as the model writes them
  (planar robots, stages, gantries), through an :class:`InstrumentFrame`
  with ``--frame free``; the residual is the model's ``pose_difference``.
* :class:`OrientedObservation`: a pose with a 3-D orientation (the models
  with ``rotations(poses)``: ``serial-chain``, ``mprs3``), measured as
  ``x y z`` and, optionally, the three angles in the signature's convention.
  The instrument's rotation turns the positions and composes with the
  orientation (``p' = R_F p + t_F``, ``R' = R_F R``). The orientation residual
  is the rotation vector of ``R_measured · R_predicted⁻¹``, not the
  difference of the three angles: Euler angles are singular where the middle
  one is ±90° (an arm's tool pointing down, in some conventions), and there a
  tiny turn changes the outer two by any amount.
* :class:`ReflectorObservation`: a laser tracker measures the positions of
  ``n`` reflectors on the tool and no orientation: ``p_j = T_F · T(q) · r_j``
  with ``T(q)`` the pose as a rigid transform and ``r_j`` each reflector's
  position in the tool frame, identified with the rest (with three or more
  reflectors the rows also fix the tool's orientation). ``r_j`` and the tool
  frame's own offset cannot be told apart (moving the tool frame moves every
  reflector with it), which the identifiability step reports, naming the
  tool frame's entries.

Residual columns carry names (for the report), kinds (a length or an angle:
their noise is estimated apart) and the groups of length columns that make
one measured point (for distances).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from rewriter.identify._frame import InstrumentFrame, kabsch
from rewriter.robot.kinematics import JointKind, KinematicModel, has_orientation

__all__ = ["Observation", "OrientedObservation", "PoseObservation", "ReflectorObservation", "observation_for"]

Array = NDArray[np.float64]
#: Block-coordinate passes for the reflectors' start values (frame by Kabsch, reflectors by least squares).
_START_PASSES = 30


@dataclass(frozen=True)
class Observation(ABC):
    """The residual columns of one row and the extra unknowns (instrument frame, reflectors)."""

    model: KinematicModel
    names: tuple[str, ...]  # residual columns
    lengths: tuple[bool, ...]  # per column: a length (else an angle)
    points: tuple[tuple[int, ...], ...]  # the length columns of each measured point
    frame: InstrumentFrame | None  # the instrument's transform, with --frame free
    extra_names: tuple[str, ...]
    extra_kinds: tuple[str, ...]  # "length" or "angle" per extra name

    @property
    def angles(self) -> tuple[int, ...]:
        return tuple(i for i, length in enumerate(self.lengths) if not length)

    @abstractmethod
    def start(self, poses: Array, measured: Array) -> Array:
        """Start values of the extra unknowns (SI) from the start model's poses (k, p) and the rows."""

    @abstractmethod
    def residual(self, extra: Array, poses: Array, measured: Array) -> Array:
        """Measured minus predicted per residual column, (k, c), SI."""

    def point_errors(self, residual: Array) -> Array:
        """Distances of the measured points from the predicted ones, (k, number of points)."""
        return np.stack([np.linalg.norm(residual[:, list(p)], axis=1) for p in self.points], axis=1)

    def angle_errors(self, residual: Array) -> Array | None:
        """Per row the orientation error (rad), or None when no angle is measured."""
        if not self.angles:
            return None
        return np.abs(residual[:, self.angles[0]])


@dataclass(frozen=True)
class PoseObservation(Observation):
    """Measured pose components, compared with the model's own ``pose_difference``."""

    components: tuple[int, ...] = ()  # the pose components the rows measure

    def start(self, poses: Array, measured: Array) -> Array:
        return np.zeros(0) if self.frame is None else self.frame.initial(poses, measured)

    def residual(self, extra: Array, poses: Array, measured: Array) -> Array:
        if self.frame is not None:
            poses = self.frame.apply(extra, poses)
        return self.model.pose_difference(np.nan_to_num(measured), poses)[:, list(self.components)]


@dataclass(frozen=True)
class OrientedObservation(Observation):
    """Position and (optionally) orientation of a pose with a 3-D orientation."""

    with_angles: bool = True

    def start(self, poses: Array, measured: Array) -> Array:
        return np.zeros(0) if self.frame is None else self.frame.initial(poses, measured)

    def residual(self, extra: Array, poses: Array, measured: Array) -> Array:
        positions, rotations = poses[:, :3], self.model.rotations(poses)
        if self.frame is not None:
            turn = Rotation.from_rotvec(extra[3:6])
            positions, rotations = turn.apply(positions) + extra[:3], turn * rotations
        out = [measured[:, :3] - positions]
        if self.with_angles:
            out.append((self.model.rotations(measured) * rotations.inv()).as_rotvec())
        return np.concatenate(out, axis=1)

    def angle_errors(self, residual: Array) -> Array | None:
        return np.linalg.norm(residual[:, 3:6], axis=1) if self.with_angles else None


@dataclass(frozen=True)
class ReflectorObservation(Observation):
    """Positions of ``n`` reflectors fixed to the tool: ``T_F · T(q) · r_j``."""

    reflectors: int = 3

    def _split(self, extra: Array) -> tuple[Any, Array, Array]:
        n_frame = 6 if self.frame is not None else 0
        turn = Rotation.from_rotvec(extra[3:6]) if n_frame else Rotation.identity()
        shift = extra[:3] if n_frame else np.zeros(3)
        return turn, shift, extra[n_frame:].reshape(self.reflectors, 3)

    def predicted(self, extra: Array, poses: Array) -> Array:
        """Reflector positions in the instrument's frame, (k, n, 3)."""
        turn, shift, local = self._split(extra)
        matrices = (turn * self.model.rotations(poses)).as_matrix()  # (k, 3, 3)
        origins = turn.apply(poses[:, :3]) + shift
        return origins[:, None, :] + local @ np.swapaxes(matrices, 1, 2)

    def residual(self, extra: Array, poses: Array, measured: Array) -> Array:
        return measured - self.predicted(extra, poses).reshape(len(poses), -1)

    def start(self, poses: Array, measured: Array) -> Array:
        """Alternate the frame (Kabsch, given the reflectors) and the reflectors (least squares, given the frame).

        From reflectors at the tool point, each pass lowers the same sum of squares (each step is
        the exact minimum over its own unknowns), so the fit starts near the answer whatever the
        tracker's place and heading; the solver then finishes with the robot's parameters free.
        """
        rotations = self.model.rotations(poses)
        points = measured.reshape(len(poses), self.reflectors, 3)
        local = np.zeros((self.reflectors, 3))
        frame = np.zeros(6 if self.frame is not None else 0)
        for _ in range(_START_PASSES if self.frame is not None else 1):
            if self.frame is not None:
                predicted = self.predicted(np.concatenate([np.zeros(6), local.ravel()]), poses)
                rotation, shift = kabsch(predicted.reshape(-1, 3), points.reshape(-1, 3))
                frame = np.concatenate([shift, Rotation.from_matrix(rotation).as_rotvec()])
            turn, shift, _ = self._split(np.concatenate([frame, local.ravel()]))
            # r_j = mean over rows of R_i⁻¹ (T_F⁻¹ p_ij - t_i): the exact least-squares reflector given the frame.
            in_robot = turn.inv().apply((points - shift).reshape(-1, 3)).reshape(points.shape)
            local = np.stack([rotations.inv().apply(in_robot[:, j] - poses[:, :3]).mean(axis=0)
                              for j in range(self.reflectors)])
        return np.concatenate([frame, local.ravel()])


def observation_for(model: KinematicModel, components: tuple[int, ...], frame_free: bool,
                    reflectors: int = 0) -> Observation:
    """The observation of rows measuring pose ``components`` (or ``reflectors`` points) of ``model``."""
    frame = InstrumentFrame.for_model(model) if frame_free else None
    frame_names = frame.names if frame else ()
    frame_kinds = frame.kinds if frame else ()
    if reflectors:
        names = tuple(f"r{j}_{c}" for j in range(1, reflectors + 1) for c in "xyz")
        return ReflectorObservation(model, names, (True,) * len(names),
                                    tuple(tuple(range(3 * j, 3 * j + 3)) for j in range(reflectors)), frame,
                                    frame_names + names, frame_kinds + ("length",) * len(names), reflectors)
    if has_orientation(model):
        with_angles = any(i >= 3 for i in components)
        names = ("x", "y", "z") + (("rot_x", "rot_y", "rot_z") if with_angles else ())
        return OrientedObservation(model, names, (True,) * 3 + (False,) * (len(names) - 3), ((0, 1, 2),), frame,
                                   frame_names, frame_kinds, with_angles)
    lengths = tuple(model.pose_kinds[i] is JointKind.PRISMATIC for i in components)
    points = (tuple(k for k, length in enumerate(lengths) if length),)
    return PoseObservation(model, tuple(model.pose_names[i] for i in components), lengths, points, frame,
                           frame_names, frame_kinds, components)
