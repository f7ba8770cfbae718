"""Input-error sensitivity: the largest pose error that joint errors of ±E can cause.

Briot and Bonev, "Are parallel robots more accurate than serial robots?" (2007),
§3: with every joint's sensor wrong by at most ±E_i, the set of joint values
the robot may really be at is a box around the nominal joints, and its image
through the forward kinematics is the *uncertainty zone*. For the planar
mechanisms of the paper the largest distance from the nominal pose is reached
at one of the box's corners, so the maximal position error at a configuration
is the worst of the 2^n corner poses.

Why the corners suffice, and how far that holds: write the error at a joint
offset δ as ``f(q + δ) - f(q) = J δ + r(δ)``. The norm of the linear part,
``|J δ|``, is convex in δ, so over a box it is largest at a vertex: for a
linear map (a Cartesian gantry) the corner value is exact. What is not linear
is ``r``, of second order in E. :func:`zone_errors` measures it at the corners
(``linearisation_gap``: their departure from ``J δ``), so the exact maximum
over the zone is the worst corner to within about twice that figure; a gap that
is not small beside the error itself means the zone is not small beside the
curvature (near a singularity), which :func:`zone_errors` reports as singular.

Everything here is SI (m, rad) and batched over configurations.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rewriter.robot.kinematics._base import JointKind, KinematicModel, VectorParameters, has_orientation

__all__ = [
    "SINGULAR_GAP_RATIO",
    "ZoneErrors",
    "corner_signs",
    "describe_singularity",
    "zone_errors",
]

#: A configuration whose corners depart from the linear map by more than this
#: fraction of the error is treated as singular: the corner method's premise
#: (a zone small beside the mechanism's curvature) no longer holds there.
SINGULAR_GAP_RATIO = 0.1


@dataclass(frozen=True)
class ZoneErrors:
    """Worst-corner errors of a batch of configurations.

    Attributes
    ----------
    position : array, shape (...), m
        Largest distance of a corner pose's position components from the nominal one
        (NaN where a corner has no pose).
    orientation : array, shape (...), rad, or None
        Largest angle change of a corner (None when the pose has no angle); for a 3-D
        orientation, the angle of the rotation from the nominal orientation to the corner's.
    worst_corner : int array, shape (..., n)
        The signs (+1/-1) of the corner with the largest position error.
    linearisation_gap : array, shape (...), m
        Largest distance of a corner's position from the linear prediction ``J δ``.
    singular : bool array, shape (...)
        A corner has no pose, or the gap exceeds :data:`SINGULAR_GAP_RATIO` of the error.
    """

    position: NDArray[np.float64]
    orientation: NDArray[np.float64] | None
    worst_corner: NDArray[np.int8]
    linearisation_gap: NDArray[np.float64]
    singular: NDArray[np.bool_]


def corner_signs(n: int) -> NDArray[np.int8]:
    """The 2^n sign combinations of ±1, shape (2^n, n), first joint varying slowest."""
    return np.array(list(itertools.product((1, -1), repeat=n)), dtype=np.int8)


def zone_errors(
    model: KinematicModel, params: VectorParameters, joints: ArrayLike, input_errors: ArrayLike
) -> ZoneErrors:
    """The worst corner of the uncertainty zone at each configuration.

    Parameters
    ----------
    model, params : the kinematic model and its parameters (SI)
    joints : array, shape (..., n), m or rad
        Nominal configurations.
    input_errors : array, shape (n,), m or rad
        The half-width E_i of each joint's error (all positive).

    Returns
    -------
    ZoneErrors
    """
    q = np.asarray(joints, dtype=np.float64)
    deltas = np.asarray(input_errors, dtype=np.float64)
    signs = corner_signs(q.shape[-1])
    offsets = signs * deltas  # (2^n, n)
    nominal = model.forward(params, q)
    corners = model.forward(params, q[..., None, :] + offsets)  # (..., 2^n, p)
    moved = model.pose_difference(corners, nominal[..., None, :])
    linear = np.einsum("...pn,cn->...cp", model.joint_jacobian(params, q), offsets)
    positional = np.array([k is JointKind.PRISMATIC for k in model.pose_kinds])
    distances = np.linalg.norm(moved[..., positional], axis=-1)  # (..., 2^n)
    gaps = np.linalg.norm((moved - linear)[..., positional], axis=-1)
    no_pose = np.any(~np.isfinite(moved), axis=(-1, -2))
    position = np.where(no_pose, np.nan, np.max(np.where(np.isfinite(distances), distances, -1.0), axis=-1))
    worst = signs[np.argmax(np.where(np.isfinite(distances), distances, -1.0), axis=-1)]
    gap = np.where(no_pose, np.nan, np.max(np.where(np.isfinite(gaps), gaps, 0.0), axis=-1))
    orientation = None
    if has_orientation(model):
        orientation = np.where(no_pose, np.nan, np.max(_turns(model, corners, nominal), axis=-1))
    elif not np.all(positional):
        orientation = np.where(no_pose, np.nan, np.max(np.abs(moved[..., ~positional]), axis=(-1, -2)))
    with np.errstate(invalid="ignore"):
        singular = no_pose | ~(gap <= SINGULAR_GAP_RATIO * position)
    return ZoneErrors(position, orientation, worst, gap, singular)


def _turns(model: KinematicModel, corners: NDArray[np.float64], nominal: NDArray[np.float64]) -> NDArray[np.float64]:
    """The angle (rad) of the rotation from each nominal orientation to its corners', shape (..., 2^n).

    Of a 3-D orientation the figure is that one angle, not the change of its three Euler angles, which
    near the middle angle's ±90° say nothing about how far the tool turned.
    """
    p = corners.shape[-1]
    flat = np.nan_to_num(corners.reshape(-1, p))
    centre = np.repeat(np.nan_to_num(nominal.reshape(-1, p)), corners.shape[-2], axis=0)
    angles = (model.rotations(flat) * model.rotations(centre).inv()).magnitude()
    return angles.reshape(corners.shape[:-1])


def describe_singularity(model: KinematicModel, params: VectorParameters, joints: ArrayLike) -> str:
    """Which singularity a configuration is near and how near, in words.

    A model that knows its singularities names them (``singularity(params,
    joints) -> str``); otherwise the joint Jacobian's singular values say how
    close it is to losing rank.
    """
    q = np.asarray(joints, dtype=np.float64)
    named = getattr(model, "singularity", None)
    if named is not None:
        return str(named(params, q))
    jacobian = model.joint_jacobian(params, q)
    if not np.all(np.isfinite(jacobian)):
        return "the forward kinematics has no solution at or next to this configuration"
    values = np.linalg.svd(jacobian, compute_uv=False)
    return (f"the joint Jacobian d pose/d joints has singular values {values.max():.3g} to {values.min():.3g} "
            f"(ratio {values.min() / values.max():.2g})")
