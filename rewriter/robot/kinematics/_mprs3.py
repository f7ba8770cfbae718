"""The 3-mPRS mobile parallel robot of Lin et al. (ACMPR), §2.1-2.2.

Three omnidirectional mobile bases carry the prismatic joints of three limbs
along rails joined at a bottom plate, 120° apart; on each base a revolute
joint B_i, whose axis ``u_i`` is horizontal and perpendicular to the rail,
carries a limb of length ``l_i`` to a spherical joint A_i on the platform.
Eq. 1's constraints per limb are the limb's length,
``|A_i - B_i| = l_i``, and the spherical joint moving in the plane normal to
the revolute axis, ``(A_i - B_i) · u_i = 0``.

Joints (the three bases together move the bottom plate, each along its rail):
``x_b y_b`` and ``yaw_b``, where the bottom plate's centre O_b is and its
heading (``p_1`` and ``R_z`` of eq. 1), and ``d1 d2 d3``, each base's distance
along its rail. Pose: the platform centre ``x y z`` and its orientation
``R = R_z(yaw) · R_xy(tilt)`` (the paper's split into a heading and a
two-degree-of-freedom rotation about ``x_b`` and ``y_b``), with the tilt as a
*horizontal rotation vector* ``(tilt_x, tilt_y)`` in the base's axes: the
platform turned by ``|tilt|`` about the horizontal axis ``tilt / |tilt|``.
That is the paper's ``R_xy`` without a torsion about z; a symmetric 3-PRS of
this kind has none (a zero-torsion mechanism), so on the nominal robot
``yaw = yaw_b``, and on an identified one yaw and yaw_b differ by its small
torsion.

Parameters: the limb lengths ``l1 l2 l3``; the platform joint positions
``a1 a2 a3`` (``[x, y, z]`` in the platform frame: ``a_i`` of eq. 1); the rail
angles ``rail1 rail2 rail3`` from the base's x axis (nominally 0°, 120°,
240°); and the base joint offsets ``b1 b2 b3``, where B_i is at ``d_i = 0`` in
its rail's frame (``x`` along the rail: the zero of ``d_i``; ``y`` along
``-u_i``… across it; ``z`` its height above the plate).

The inverse is eq. 2: per limb, B_i is where the line of the rail's height in
the plane of A_i normal to ``u_i`` meets the sphere of radius ``l_i`` about
A_i, the root with the base outside A_i along its rail (the feasible solution
for continuous motion); ``p_1`` is then the point the three rails' planes
share (least squares) and ``d_i`` each base's place along its rail. A damped
Newton solve on eq. 1's six constraints makes it exact where an identified
robot is not symmetric. The forward model solves the same six constraints for
the pose, numerically from the pose of the same legs' nominal height.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rewriter.robot.kinematics._base import InverseResult, JointKind, KinematicModel, ParamKey, VectorParameters, wrap_angle

__all__ = ["Mprs3Model", "Mprs3Parameters"]

Array = NDArray[np.float64]
_LIMBS = (1, 2, 3)


def _rotation() -> Any:
    """scipy's ``Rotation``, imported on first use: scipy.spatial costs 0.2 s of start-up that only a
    signature of this model should pay."""
    from scipy.spatial.transform import Rotation

    return Rotation


@dataclass(frozen=True)
class Mprs3Parameters(VectorParameters):
    """3-mPRS geometry (SI: m, rad); see the module docstring for each name."""

    l1: float
    l2: float
    l3: float
    a1_x: float
    a1_y: float
    a1_z: float
    a2_x: float
    a2_y: float
    a2_z: float
    a3_x: float
    a3_y: float
    a3_z: float
    rail1: float
    rail2: float
    rail3: float
    b1_x: float = 0.0
    b1_y: float = 0.0
    b1_z: float = 0.0
    b2_x: float = 0.0
    b2_y: float = 0.0
    b2_z: float = 0.0
    b3_x: float = 0.0
    b3_y: float = 0.0
    b3_z: float = 0.0

    names: ClassVar[tuple[str, ...]] = (
        "l1", "l2", "l3", "a1_x", "a1_y", "a1_z", "a2_x", "a2_y", "a2_z", "a3_x", "a3_y", "a3_z",
        "rail1", "rail2", "rail3", "b1_x", "b1_y", "b1_z", "b2_x", "b2_y", "b2_z", "b3_x", "b3_y", "b3_z")

    def lengths(self) -> Array:
        return np.array([self.l1, self.l2, self.l3])

    def platform_joints(self) -> Array:
        """``a_i`` in the platform frame, shape (3, 3)."""
        return np.array([[getattr(self, f"a{i}_{c}") for c in "xyz"] for i in _LIMBS])

    def base_offsets(self) -> Array:
        """B_i at ``d_i = 0`` in its rail's frame (along, across, up), shape (3, 3)."""
        return np.array([[getattr(self, f"b{i}_{c}") for c in "xyz"] for i in _LIMBS])

    def rails(self) -> tuple[Array, Array]:
        """Per limb the rail direction ``t_i`` and the revolute axis ``u_i`` in the base frame, (3, 3) each."""
        angles = np.array([self.rail1, self.rail2, self.rail3])
        zero = np.zeros(3)
        # Eq. 1: t_i = Rz(θ_i) [1 0 0], u_i = Rz(θ_i) [0 -1 0].
        return (np.stack([np.cos(angles), np.sin(angles), zero], axis=1),
                np.stack([np.sin(angles), -np.cos(angles), zero], axis=1))


def _rz(angle: Array) -> Array:
    """z rotations for a batch of angles, shape (k, 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    one, zero = np.ones_like(angle), np.zeros_like(angle)
    return np.stack([np.stack([c, -s, zero], -1), np.stack([s, c, zero], -1), np.stack([zero, zero, one], -1)], -2)


def platform_rotations(poses: Array) -> Array:
    """``R = Rz(yaw) · R_xy(tilt)`` for poses ``(k, 6)``: the tilt a horizontal rotation vector, (k, 3, 3)."""
    tilt = np.column_stack([poses[:, 3], poses[:, 4], np.zeros(len(poses))])
    return _rz(poses[:, 5]) @ _rotation().from_rotvec(tilt).as_matrix()


class Mprs3Model(KinematicModel):
    """The 3-mPRS (module docstring): joints ``x_b y_b yaw_b d1 d2 d3``, pose ``x y z tilt_x tilt_y yaw``."""

    name = "mprs3"
    parameter_type = Mprs3Parameters
    joint_names = ("x_b", "y_b", "yaw_b", "d1", "d2", "d3")
    joint_kinds = (JointKind.PRISMATIC, JointKind.PRISMATIC, JointKind.REVOLUTE) + (JointKind.PRISMATIC,) * 3
    pose_names = ("x", "y", "z", "tilt_x", "tilt_y", "yaw")
    pose_kinds = (JointKind.PRISMATIC,) * 3 + (JointKind.REVOLUTE,) * 3
    parameter_keys = (
        *(ParamKey(f"l{i}", "length", positive=True) for i in _LIMBS),
        *(ParamKey(f"a{i}", "lengths", size=3) for i in _LIMBS),
        *(ParamKey(f"rail{i}", "angle") for i in _LIMBS),
        *(ParamKey(f"b{i}", "lengths", (0.0, 0.0, 0.0), size=3) for i in _LIMBS),
    )

    def parameters(self, values: Mapping[str, Any]) -> Mprs3Parameters:
        fields: dict[str, float] = {}
        for i in _LIMBS:
            fields[f"l{i}"] = float(values[f"l{i}"])
            fields[f"rail{i}"] = float(values[f"rail{i}"])
            for key in ("a", "b"):
                fields.update({f"{key}{i}_{c}": float(v) for c, v in zip("xyz", values[f"{key}{i}"])})
        return Mprs3Parameters(**fields)

    def rotations(self, poses: ArrayLike) -> Any:
        """The platform orientations of poses ``(k, 6)`` as one scipy ``Rotation`` (``Rz(yaw) · R_xy(tilt)``).

        What ``identify`` composes with an instrument's rotation and ``simulate`` measures orientation
        errors with: the angle between two orientations, not the difference of their pose components.
        """
        return _rotation().from_matrix(platform_rotations(np.asarray(poses, dtype=np.float64).reshape(-1, 6)))

    # -- eq. 1: the six constraints -------------------------------------------------------------

    def _joints_b(self, params: Mprs3Parameters, joints: Array) -> tuple[Array, Array]:
        """B_i in the world, (k, 3, 3), and the revolute axes ``u_i`` there."""
        t, u = params.rails()
        offsets = params.base_offsets()
        base_frame = _rz(joints[:, 2])
        local = ((joints[:, 3:, None] + offsets[None, :, 0:1]) * t[None] + offsets[None, :, 1:2] * (-u[None])
                 + offsets[None, :, 2:3] * np.array([0.0, 0.0, 1.0]))
        origin = np.column_stack([joints[:, 0], joints[:, 1], np.zeros(len(joints))])
        return origin[:, None, :] + local @ np.swapaxes(base_frame, 1, 2), u[None] @ np.swapaxes(base_frame, 1, 2)

    def _joints_a(self, params: Mprs3Parameters, poses: Array) -> Array:
        """A_i in the world, (k, 3, 3)."""
        rotation = platform_rotations(poses)
        return poses[:, None, :3] + params.platform_joints()[None] @ np.swapaxes(rotation, 1, 2)

    def constraints(self, params: Mprs3Parameters, joints: ArrayLike, poses: ArrayLike) -> Array:
        """Eq. 1 per limb: ``|A_i - B_i| - l_i`` and ``(A_i - B_i)·u_i`` (m), shape (k, 6); zero where they close."""
        q = np.asarray(joints, dtype=np.float64).reshape(-1, 6)
        p = np.asarray(poses, dtype=np.float64).reshape(-1, 6)
        # One side stacked m times over (the Newton solve's difference steps): the other repeats with it.
        if len(p) > len(q):
            q = np.tile(q, (len(p) // len(q), 1))
        elif len(q) > len(p):
            p = np.tile(p, (len(q) // len(p), 1))
        b, u = self._joints_b(params, q)
        limb = self._joints_a(params, p) - b
        return np.concatenate([np.linalg.norm(limb, axis=2) - params.lengths(), np.sum(limb * u, axis=2)], axis=1)

    def _solve(self, residual, x0: Array, max_iter: int = 40) -> tuple[Array, Array]:
        """Damped Newton on ``residual(x) = 0`` (k, 6) from ``x0``, numerical Jacobian; returns x and max |residual|.

        Each step is at most 0.2 (m or rad) in any unknown, so a far start does not jump to the other root.
        """
        x = x0.copy()
        for _ in range(max_iter):
            r = residual(x)
            active = ~(np.max(np.abs(r), axis=1) <= 0.1 * self.tol)
            if not np.any(active):
                break
            # The twelve difference steps in one evaluation of the constraints (each row's own).
            steps = np.eye(6) * 1e-7
            values = residual(np.concatenate([x + h for h in steps] + [x - h for h in steps])).reshape(12, len(x), 6)
            jac = np.stack([(values[j] - values[6 + j]) / 2e-7 for j in range(6)], axis=-1)
            jt = np.swapaxes(jac, 1, 2)
            with np.errstate(invalid="ignore"):
                step = np.linalg.solve(jt @ jac + 1e-18 * np.eye(6), jt @ r[..., None])[..., 0]
            largest = np.max(np.abs(step), axis=1, keepdims=True)
            x -= np.where(active[:, None], step * np.minimum(1.0, 0.2 / np.maximum(largest, 1e-300)), 0.0)
        return x, np.max(np.abs(residual(x)), axis=1)

    # -- forward -------------------------------------------------------------------------------

    def forward(self, params: Mprs3Parameters, joints: ArrayLike) -> Array:
        """Poses ``(..., 6)`` for joints ``(..., 6)``: eq. 1 solved for the platform; NaN where the legs cannot close."""
        q = self._check_last_axis(joints, 6, "joints")
        batch = q.shape[:-1]
        flat = q.reshape(-1, 6)
        # Continuation from the bases at their mean distance (the platform about level) to the joints:
        # the legs stay on their assembly mode on the way.
        mean = flat.copy()
        mean[:, 3:] = flat[:, 3:].mean(axis=1, keepdims=True)
        x = self._start_pose(params, mean)
        for s in (0.25, 0.5, 0.75):
            step = mean + s * (flat - mean)
            x, _ = self._solve(lambda pose, q=step: self.constraints(params, q, pose), x, max_iter=8)
        return self._closed(params, flat, x).reshape(batch + (6,))

    def _closed(self, params: Mprs3Parameters, joints: Array, start: Array) -> Array:
        """Eq. 1 solved for the platform from ``start`` poses (k, 6); NaN where it does not close on the branch."""
        x, residual = self._solve(lambda pose: self.constraints(params, joints, pose), start)
        platform_below = x[:, 2] <= np.max(params.base_offsets()[:, 2])
        bad = ~(residual <= self.tol) | platform_below | ~self._outside(params, joints, x)
        x[:, 5] = wrap_angle(x[:, 5])
        return np.where(bad[:, None], np.nan, x)

    def forward_near(self, params: Mprs3Parameters, joints: ArrayLike, near: ArrayLike) -> Array:
        """:meth:`forward` started at poses ``near`` (k, 6) of nearly the same robot, without the continuation.

        ``identify`` evaluates the forward model thousands of times for parameters a few millimetres
        from the start: from the start robot's poses Newton needs two or three steps where the
        continuation takes thirty. Rows with no start pose (NaN) get the full :meth:`forward`.
        """
        q = self._check_last_axis(joints, 6, "joints").reshape(-1, 6)
        start = np.asarray(near, dtype=np.float64).reshape(-1, 6)
        known = np.all(np.isfinite(start), axis=1)
        out = np.full_like(q, np.nan)
        if np.any(known):
            out[known] = self._closed(params, q[known], start[known])
        if not np.all(known):
            out[~known] = self.forward(params, q[~known])
        return out

    def _start_pose(self, params: Mprs3Parameters, joints: Array) -> Array:
        """The platform level, yawed with the base, at the height the legs reach on average."""
        a = params.platform_joints()
        reach = np.abs(joints[:, 3:] + params.base_offsets()[None, :, 0] - np.linalg.norm(a[:, :2], axis=1))
        heights = np.sqrt(np.maximum(params.lengths() ** 2 - reach**2, 0.0)) + params.base_offsets()[:, 2] - a[:, 2]
        zero = np.zeros(len(joints))
        return np.column_stack([joints[:, 0], joints[:, 1], heights.mean(axis=1), zero, zero, joints[:, 2]])

    def _outside(self, params: Mprs3Parameters, joints: Array, poses: Array) -> NDArray[np.bool_]:
        """The branch: every base outside its ball joint along its rail (the paper's feasible root)."""
        b, _ = self._joints_b(params, joints)
        t, _ = params.rails()
        along = np.sum((b - self._joints_a(params, poses)) * (t[None] @ np.swapaxes(_rz(joints[:, 2]), 1, 2)), axis=2)
        with np.errstate(invalid="ignore"):
            return np.all(along > 0.0, axis=1)

    # -- inverse (eq. 2) ------------------------------------------------------------------------

    def eq2_joints(self, params: Mprs3Parameters, poses: Array) -> Array:
        """Eq. 2 in closed form (module docstring): exact for a torsion-free robot, a start otherwise."""
        a_world = self._joints_a(params, poses)
        t, u = params.rails()
        heading = _rz(poses[:, 5])
        t_w, u_w = t[None] @ np.swapaxes(heading, 1, 2), u[None] @ np.swapaxes(heading, 1, 2)
        offsets = params.base_offsets()
        # On the rail's vertical plane through A_i at the joint's height: B = c + s t.
        across = np.sum(a_world * u_w, axis=2, keepdims=True)
        c = across * u_w + np.array([0.0, 0.0, 1.0]) * offsets[None, :, 2:3]
        rel = a_world - c
        s_foot = np.sum(rel * t_w, axis=2)
        squared = params.lengths() ** 2 - np.sum((rel - s_foot[..., None] * t_w) ** 2, axis=2)
        with np.errstate(invalid="ignore"):
            b_world = c + (s_foot + np.sqrt(squared))[..., None] * t_w  # + : the base outside A_i
        # p1 from the rails' planes: B_i·u_i = p1·u_i - b_iy (the joint is b_iy across, along -u_i).
        rhs = np.sum(b_world * u_w, axis=2) + offsets[None, :, 1]
        normal = u_w[..., :2]
        with np.errstate(invalid="ignore"):
            p1 = np.linalg.solve(np.swapaxes(normal, 1, 2) @ normal, np.swapaxes(normal, 1, 2) @ rhs[..., None])[..., 0]
        origin = np.column_stack([p1, np.zeros(len(poses))])
        d = np.sum((b_world - origin[:, None, :]) * t_w, axis=2) - offsets[None, :, 0]
        return np.column_stack([p1, poses[:, 5], d])

    def inverse(self, params: Mprs3Parameters, poses: ArrayLike, initial: ArrayLike | None = None) -> InverseResult:
        """Joints for poses ``(..., 6)`` by eq. 2, made exact by Newton on eq. 1; reasons where there are none."""
        p = self._check_last_axis(poses, 6, "poses")
        batch = p.shape[:-1]
        flat = p.reshape(-1, 6)
        start = self.eq2_joints(params, flat)
        reachable = np.all(np.isfinite(start), axis=1)
        seed = np.where(reachable[:, None], start, 0.0) if initial is None else \
            np.asarray(initial, dtype=np.float64).reshape(-1, 6)
        joints, residual = self._solve(lambda q: self.constraints(params, q, flat), seed)
        ok = reachable & (residual <= self.tol) & self._outside(params, joints, flat)
        reasons = np.array([None if good else self._why(params, flat[i], start[i], joints[i])
                            for i, good in enumerate(ok)], dtype=object)
        return InverseResult(joints.reshape(batch + (6,)), ok.reshape(batch), residual.reshape(batch),
                             reasons.reshape(batch))

    def inverse_joints(self, params: Mprs3Parameters, poses: ArrayLike) -> Array:
        return self.inverse(params, poses).joints

    def inverse_newton(self, params: Mprs3Parameters, poses: ArrayLike, initial: ArrayLike | None = None,
                       **_: Any) -> InverseResult:
        return self.inverse(params, poses, initial)

    def _why(self, params: Mprs3Parameters, pose: Array, start: Array, joints: Array) -> str:
        a_world = self._joints_a(params, pose[None])[0]
        if not np.all(np.isfinite(start)):
            t, u = params.rails()
            heading = _rz(np.array([pose[5]]))[0]
            i = int(np.flatnonzero(~np.isfinite(start[3:]))[0]) if not np.all(np.isfinite(start[3:])) else 0
            t_w, u_w = heading @ t[i], heading @ u[i]
            c = (a_world[i] @ u_w) * u_w + np.array([0.0, 0.0, params.base_offsets()[i, 2]])
            rel = a_world[i] - c
            gap = np.linalg.norm(rel - (rel @ t_w) * t_w)
            return (f"out of reach: limb {i + 1} is {params.lengths()[i] * 1e3:.6g} mm long, but its ball joint "
                    f"A{i + 1} is {gap * 1e3:.6g} mm from the line its base joint moves on")
        if not self._outside(params, joints[None], pose[None])[0]:
            return "a branch change: a base would have to pass under its ball joint (the other root of eq. 2)"
        return "the legs' constraints (eq. 1) do not close at this pose: it is not a pose of this mechanism"

