"""The fake-target core: what to command so the real robot lands on the intended pose.

ROSY's "fake target method" (Beyer & Wulfsberg, §3.5): merge the robot's
signature into the program so that "wrong" commands guide the "wrong" robot
to the "right" place, by computing the error at each pose rather than
interpolating a correction map. For a robot with nominal and identified
kinematics and a nominal and a real drive:

1. ``real_joints`` = identified inverse kinematics of the intended poses;
2. ``counts`` = those joints through the inverse of the *real* drive — the
   controller units that make the real robot reach them (joint-space
   controllers take these);
3. ``fake_poses`` = nominal forward kinematics of the *nominal* drive's joints
   for those counts — the Cartesian target to give a controller that runs the
   nominal model itself (it will compute exactly ``counts`` from it).

The three other functions are the simulations the rewrite command's report
uses. Everything is SI (m, rad) and batched over leading dimensions; counts
are floats, unquantised.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rewriter.robot.drive import counts_from_joints, joints_from_counts
from rewriter.robot.signature import Signature

__all__ = [
    "AffineCounts",
    "affine_counts",
    "FakeTargets",
    "fake_targets",
    "intended_poses_from_counts",
    "landing_poses_from_commanded_poses",
    "landing_poses_from_counts",
]


@dataclass(frozen=True)
class FakeTargets:
    """The fake-target solution for a batch of intended poses.

    Attributes
    ----------
    real_joints : array, shape (..., n), m or rad
        The joints the identified robot needs.
    counts : array, shape (..., n)
        Controller units that put the real drive at ``real_joints`` (float).
    fake_poses : array, shape (..., p), m and rad
        The nominal model's pose for ``counts``: the Cartesian target to command.
    converged : bool array, shape (...)
        Whether the identified inverse solve converged.
    residual : array, shape (...)
        Its residual (max over pose components, m or rad).
    reasons : object array of str or None, shape (...), optional
        Why a target has no solution, where the model says (see :class:`InverseResult`).
    """

    real_joints: NDArray[np.float64]
    counts: NDArray[np.float64]
    fake_poses: NDArray[np.float64]
    converged: NDArray[np.bool_]
    residual: NDArray[np.float64]
    reasons: NDArray[np.object_] | None = None


def fake_targets(signature: Signature, poses: ArrayLike, direction: ArrayLike | None = None,
                 initial: ArrayLike | None = None) -> FakeTargets:
    """Compensated commands for intended poses.

    Parameters
    ----------
    signature : Signature
    poses : array, shape (..., p), m and rad
        Intended tool poses (the program's targets), in the model's pose order.
    direction : array, shape (..., n) or broadcastable, optional
        +1 / -1 per point and joint, the direction of arrival (picks the
        reverse error tables). Default +1.
    initial : array, shape (..., n), optional
        The joints the program commands (joint space): the identified inverse
        starts there and keeps their branch (models with a numeric inverse).

    Returns
    -------
    FakeTargets
    """
    model = signature.kinematics
    poses = np.asarray(poses, dtype=np.float64)
    solved = model.inverse(signature.identified, poses, initial)
    counts = counts_from_joints(signature.actuators, solved.joints, real=True, direction=direction)
    nominal_joints = joints_from_counts(signature.actuators, counts, real=False)
    fake = model.forward(signature.nominal, nominal_joints)
    # An angle of the fake pose is written next to the program's own: C179.9999 for C180, not C-180.0001.
    angular = np.array([kind == "revolute" for kind in model.pose_kinds])
    if np.any(angular):
        wrapped = angular & (np.abs(fake - poses) > np.pi)
        fake = np.where(wrapped, poses + model.pose_difference(fake, poses), fake)
    return FakeTargets(solved.joints, counts, fake, solved.converged, solved.residual, solved.reasons)


def intended_poses_from_counts(
    signature: Signature, counts: ArrayLike, direction: ArrayLike | None = None
) -> NDArray[np.float64]:
    """What a joint-space program means: nominal drive, then nominal forward kinematics.

    ``direction`` is accepted for symmetry with the other functions; the
    nominal drive has no direction-dependent tables, so it is unused.

    Parameters
    ----------
    counts : array, shape (..., n)

    Returns
    -------
    poses : array, shape (..., p), m and rad
    """
    del direction
    joints = joints_from_counts(signature.actuators, counts, real=False)
    return signature.kinematics.forward(signature.nominal, joints)


def landing_poses_from_counts(
    signature: Signature, counts: ArrayLike, direction: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Where the real robot goes for counts: real drive, then identified forward kinematics.

    Parameters
    ----------
    counts : array, shape (..., n)
    direction : array, shape (..., n) or broadcastable, optional

    Returns
    -------
    poses : array, shape (..., p), m and rad
    """
    joints = joints_from_counts(signature.actuators, counts, real=True, direction=direction)
    return signature.kinematics.forward(signature.identified, joints)


def landing_poses_from_commanded_poses(
    signature: Signature, poses: ArrayLike, direction: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Where the real robot goes when a Cartesian controller running the nominal model is given poses.

    Nominal inverse kinematics, nominal drive's counts, real drive, identified
    forward kinematics.

    Parameters
    ----------
    poses : array, shape (..., p), m and rad
        Commanded poses (e.g. the program as written, or ``fake_poses``).
    direction : array, shape (..., n) or broadcastable, optional

    Returns
    -------
    poses : array, shape (..., p), m and rad
    """
    joints = signature.kinematics.inverse_joints(signature.nominal, poses)
    counts = counts_from_joints(signature.actuators, joints, real=False)
    return landing_poses_from_counts(signature, counts, direction)


@dataclass(frozen=True)
class AffineCounts:
    """The whole correction in controller counts when it is exactly affine: ``c' = M @ c + b``.

    Attributes
    ----------
    matrix : array, shape (n, n)
        ``M``: compensated counts per program count (1 + a lead error on the
        diagonal, squareness terms off it).
    offset : array, shape (n,), counts
        ``b``: what an absolute target gains besides (the origin error).
    travel : array, shape (n,), counts
        The largest ``|c|`` each axis reaches within its actuator's travel:
        the range over which the controller arithmetic's rounding is bounded.
    """

    matrix: NDArray[np.float64]
    offset: NDArray[np.float64]
    travel: NDArray[np.float64]


def affine_counts(signature: Signature) -> AffineCounts | None:
    """The correction as an affine map of counts, or ``None`` when it is not exactly affine.

    It is when the model says its forward map is affine for both parameter
    sets (:meth:`KinematicModel.affine_map`) and no drive has a lookup table
    (a lead error alone is a scale, PreXYT paper §5). Then, with ``S`` the
    nominal metres per count and ``G = 1 + lead_error`` per drive, the pose a
    program means is ``o_n + A_n S c`` and the real robot reaches
    ``o_i + A_i G S c'``; equating them gives
    ``c' = (G S)^-1 A_i^-1 (A_n S c + o_n - o_i)``.
    """
    model = signature.kinematics
    nominal, identified = model.affine_map(signature.nominal), model.affine_map(signature.identified)
    if nominal is None or identified is None or signature.has_tables:
        return None
    (a_n, o_n), (a_i, o_i) = nominal, identified
    scale = np.array([a.joint_per_count for a in signature.actuators])
    gain = 1.0 + np.array([a.lead_error for a in signature.actuators])
    inverse = np.linalg.inv(a_i)
    matrix = (inverse @ a_n * scale[None, :]) / (gain * scale)[:, None]
    offset = (inverse @ (o_n - o_i)) / (gain * scale)
    travel = np.array([max(abs(lo), abs(hi)) for lo, hi in (a.travel for a in signature.actuators)]) / scale
    return AffineCounts(matrix, offset, travel)
