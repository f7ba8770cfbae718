"""Serial arms as a chain of frames (ROSY, Beyer and Wulfsberg, §3.3).

ROSY models six-axis arms "six-dimensional with RPY angles in frame
notation" rather than with Denavit–Hartenberg parameters, which are unsteady
in identification, and solves the inverse numerically so that no controller's
configuration convention enters the model. Here the chain is::

    T(q) = Base · F_1 · M_1(q_1) · F_2 · M_2(q_2) ··· F_n · M_n(q_n) · Tool

where every ``F`` (and ``Base``, ``Tool``) is a fixed transform
``Trans(x, y, z) · Rot(rx, ry, rz)`` with the roll–pitch–yaw angles about the
fixed axes (``R = Rz(rz) Ry(ry) Rx(rx)``, as URDF's ``rpy``), and ``M_i`` turns
about (revolute) or slides along (prismatic) the joint's unit axis, one of
``±x ±y ±z`` of its frame. A joint's zero offset is its frame's angle about that
axis, so it needs no key of its own.

The pose is the tool's position ``x y z`` and its orientation as three angles
``a b c`` in the signature's convention (``[gcode] orientation``, a
``scipy.spatial.transform.Rotation`` Euler sequence; ``"ZYX"``, the default,
is KUKA's A B C: ``R = Rz(a) Ry(b) Rx(c)``).

The inverse is a damped Newton solve on the position error and the rotation
vector of the orientation error, with the chain's geometric Jacobian. It keeps
a *branch*: started at given joints (a joint-space program's own), or carried
by continuation from the reference ``configuration`` of the ``[gcode]`` table
(a Cartesian program). The branch is the sign of the Jacobian's determinant,
which changes exactly where the arm passes a singularity; a solution on
another branch, a near-singular solution and an unreachable pose are each
reported as not converged with the reason, never returned as a silent flip.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rewriter.robot.kinematics._base import InverseResult, JointKind, KinematicModel, ParamKey, VectorParameters, wrap_angle

__all__ = ["AXES", "SerialChainModel", "SerialChainParameters"]

Array = NDArray[np.float64]

#: A joint's axis in its own frame.
AXES: Mapping[str, tuple[float, float, float]] = {
    "x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0),
    "y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0),
    "z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0),
}
#: The six numbers of a frame key, in order: three lengths, then three angles.
FRAME_ENTRIES = ("x", "y", "z", "rx", "ry", "rz")
#: A solution whose nearest singularity is closer than this (one joint's motion, rad) is refused:
#: compensating there would turn micrometres of error into large joint motions.
SINGULAR_ANGLE = np.radians(0.1)
#: The same for a prismatic joint (m).
SINGULAR_LENGTH = 1e-4
#: Continuation steps from the reference configuration to a Cartesian target.
CONTINUATION_STEPS = 12
#: The largest joint step of one Newton iteration (rad or m): keeps the solve on its branch.
MAX_STEP = 0.3
#: A joint that moves more than this in one continuation step (a twelfth of the way) has jumped branch.
MAX_JUMP = 0.5


def _rotation() -> Any:
    """scipy's ``Rotation``, imported on first use: scipy.spatial costs 0.2 s of start-up that only a
    signature of this model should pay."""
    from scipy.spatial.transform import Rotation

    return Rotation


@dataclass(frozen=True)
class SerialChainParameters(VectorParameters):
    """The frames of a serial chain, SI (m, rad).

    Attributes
    ----------
    frames : tuple of tuples of 6 floats
        ``base``, one frame per joint (``a1``…) and ``tool``, each
        ``(x, y, z, rx, ry, rz)``: the fixed transform from the previous frame
        (after the previous joint's motion) to this joint's frame.
    frame_names : tuple of str
        ``("base", "a1", ..., "tool")``.
    """

    frames: tuple[tuple[float, ...], ...]
    frame_names: tuple[str, ...]

    @property
    def vector_names(self) -> tuple[str, ...]:
        """``base_x``…``base_rz``, ``a1_x``…, ``tool_rz``: six entries per frame."""
        return tuple(f"{frame}_{entry}" for frame in self.frame_names for entry in FRAME_ENTRIES)

    def __getattr__(self, name: str) -> float:
        # Entries by vector name (``a2_z``), as the other models' dataclass fields are read.
        frame, _, entry = name.rpartition("_")
        names = self.__dict__.get("frame_names", ())
        if frame in names and entry in FRAME_ENTRIES:
            return self.frames[names.index(frame)][FRAME_ENTRIES.index(entry)]
        raise AttributeError(name)

    def to_vector(self) -> Array:
        """All frames' entries in :attr:`vector_names` order, shape (6 (n + 2),), SI."""
        return np.array([v for frame in self.frames for v in frame], dtype=np.float64)

    def from_vector(self, vector: ArrayLike) -> SerialChainParameters:
        """A copy with the values of ``vector`` (:attr:`vector_names` order, SI)."""
        values = np.asarray(vector, dtype=np.float64)
        if values.shape != (6 * len(self.frames),):
            raise ValueError(f"expected a vector of shape ({6 * len(self.frames)},), got {values.shape}")
        frames = tuple(tuple(float(v) for v in values[6 * i: 6 * i + 6]) for i in range(len(self.frames)))
        return SerialChainParameters(frames, self.frame_names)

    def differs_from(self, other: VectorParameters) -> bool:
        return self != other


def _fixed_transforms(frames: Sequence[Sequence[float]]) -> Array:
    """4x4 homogeneous transforms ``Trans(x, y, z) · Rot(rx, ry, rz)`` of frames, shape (f, 4, 4)."""
    values = np.asarray(frames, dtype=np.float64).reshape(-1, 6)
    transforms = np.tile(np.eye(4), (len(values), 1, 1))
    # Lower-case "xyz" is scipy's extrinsic sequence: Rz(rz) Ry(ry) Rx(rx), roll-pitch-yaw about fixed axes.
    transforms[:, :3, :3] = _rotation().from_euler("xyz", values[:, 3:]).as_matrix()
    transforms[:, :3, 3] = values[:, :3]
    return transforms


def _joint_motions(q: Array, axis: Array, kind: JointKind) -> Array:
    """The motion ``M(q)`` of one joint for a batch of values ``q`` (k,), shape (k, 4, 4)."""
    motion = np.tile(np.eye(4), (len(q), 1, 1))
    if kind is JointKind.PRISMATIC:
        motion[:, :3, 3] = q[:, None] * axis
        return motion
    # Rodrigues' formula about a fixed unit axis: R = I + sin q K + (1 - cos q) K².
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
    motion[:, :3, :3] = np.eye(3) + s * k + (1.0 - c) * (k @ k)
    return motion


class SerialChainModel(KinematicModel):
    """A serial arm of ``n`` joints as frames (module docstring); joints ``a1``…``an``, pose ``x y z a b c``.

    One instance per structure: the joint kinds and axes (``[structure]``), the
    orientation convention and the reference configuration (``[gcode]``) are
    part of the model, set by :meth:`with_structure` and :meth:`with_gcode`.
    """

    name = "serial-chain"
    parameter_type = SerialChainParameters
    pose_names = ("x", "y", "z", "a", "b", "c")
    pose_kinds = (JointKind.PRISMATIC,) * 3 + (JointKind.REVOLUTE,) * 3
    structure_keys = ("kinds", "axes")
    gcode_keys = ("orientation", "configuration")
    # Every component: an arm couples them all, and a guessed orientation would turn the tool.
    requires_stated = pose_names

    def __init__(self, n_joints: int = 6, kinds: Sequence[JointKind] | None = None,
                 axes: Sequence[str] | None = None, orientation: str = "ZYX",
                 configuration: Sequence[float] | None = None) -> None:
        self.n = n_joints
        self.joint_names = tuple(f"a{i + 1}" for i in range(n_joints))
        self.joint_kinds = tuple(kinds) if kinds is not None else (JointKind.REVOLUTE,) * n_joints
        self.axes = tuple(axes) if axes is not None else ("z",) * n_joints
        self.orientation = orientation
        self.configuration = None if configuration is None else np.array(configuration, dtype=np.float64)
        self.parameter_keys = tuple(ParamKey(name, "frame", (0.0,) * 6, size=6)
                                    for name in ("base", *self.joint_names, "tool"))
        self._axis_vectors = np.array([AXES[a] for a in self.axes])

    def __repr__(self) -> str:
        joints = " ".join(f"{k.value[0].upper()}{a}" for k, a in zip(self.joint_kinds, self.axes))
        return f"SerialChainModel({joints}, orientation={self.orientation!r})"

    def __eq__(self, other: object) -> bool:
        return (isinstance(other, SerialChainModel) and self.joint_kinds == other.joint_kinds
                and self.axes == other.axes and self.orientation == other.orientation
                and _same(self.configuration, other.configuration))

    __hash__ = None  # type: ignore[assignment]

    # -- configuration from the signature ---------------------------------------------------------

    def with_structure(self, table: Mapping[str, Any] | None, reader: Any) -> SerialChainModel:
        """The model for a ``[structure]`` table: ``kinds`` and ``axes``, one per joint (required)."""
        if table is None:
            raise reader.fail("structure", f"missing: model {self.name!r} needs a [structure] table with the "
                                           "kinds and axes of its joints, e.g. kinds = [\"revolute\", ...], "
                                           "axes = [\"-z\", \"y\", ...]")
        reader.known_keys(table, self.structure_keys, "structure")
        kinds = self._strings(reader, table, "kinds", tuple(k.value for k in JointKind))
        axes = self._strings(reader, table, "axes", tuple(AXES))
        return SerialChainModel(self.n, [JointKind(k) for k in kinds], axes, self.orientation, self.configuration)

    def _strings(self, reader: Any, table: Mapping[str, Any], name: str, choices: tuple[str, ...]) -> list[str]:
        key = f"structure.{name}"
        values = reader.required(table, name, "structure")
        if not isinstance(values, list) or len(values) != self.n:
            raise reader.fail(key, f"must be an array of {self.n} strings, one per joint ({', '.join(self.joint_names)})")
        return [reader.string(v, f"{key}[{i}]", choices) for i, v in enumerate(values)]

    def with_gcode(self, table: Mapping[str, Any], reader: Any) -> SerialChainModel:
        """The model with the ``[gcode]`` table's ``orientation`` and ``configuration`` (in the file's units)."""
        orientation = self.orientation
        if "orientation" in table:
            orientation = reader.string(table["orientation"], "gcode.orientation")
            if not _valid_sequence(orientation):
                raise reader.fail("gcode.orientation", f"{orientation!r} is not an Euler sequence: three of X Y Z "
                                                       "(intrinsic, e.g. \"ZYX\" for KUKA's A B C) or of x y z "
                                                       "(extrinsic), no two neighbours alike")
        configuration = self.configuration
        if "configuration" in table:
            raw = reader.numbers(table["configuration"], "gcode.configuration", self.n)
            configuration = [v * reader.scale_for(kind) for v, kind in zip(raw, self.joint_kinds)]
        return SerialChainModel(self.n, self.joint_kinds, self.axes, orientation, configuration)

    def check_reference(self, params: SerialChainParameters, reader: Any) -> None:
        """The reference configuration must be clear of singularities: it is the branch programs keep."""
        if self.configuration is None:
            return
        message = self._singular(params, self.configuration[None])[0]
        if message is not None:
            raise reader.fail("gcode.configuration", f"is at a singularity: {message}; give the joints of a "
                                                     "regular configuration on the branch the programs use")

    def structure_content(self) -> dict[str, Any]:
        """What the structure and the G-code options add to a signature's hash."""
        content: dict[str, Any] = {"kinds": [k.value for k in self.joint_kinds], "axes": list(self.axes),
                                   "orientation": self.orientation}
        if self.configuration is not None:
            content["configuration"] = [float(v) for v in self.configuration]
        return content

    # -- parameters ---------------------------------------------------------------------------

    def parameters(self, values: Mapping[str, Any]) -> SerialChainParameters:
        names = tuple(key.name for key in self.parameter_keys)
        return SerialChainParameters(tuple(tuple(float(v) for v in values[n]) for n in names), names)

    # -- forward and Jacobian -------------------------------------------------------------------

    def _frames(self, params: SerialChainParameters, q: Array) -> tuple[Array, list[Array]]:
        """The tool transforms (k, 4, 4) and the world transform of each joint's frame before its motion."""
        fixed = _fixed_transforms(params.frames)
        k = len(q)
        current = np.broadcast_to(fixed[0], (k, 4, 4))
        joint_frames = []
        for i in range(self.n):
            current = current @ fixed[i + 1]
            joint_frames.append(current)
            current = current @ _joint_motions(q[:, i], self._axis_vectors[i], self.joint_kinds[i])
        return current @ fixed[-1], joint_frames

    def _flat(self, joints: ArrayLike) -> tuple[Array, tuple[int, ...]]:
        q = self._check_last_axis(joints, self.n, "joints")
        return q.reshape(-1, self.n), q.shape[:-1]

    def tool_transforms(self, params: SerialChainParameters, joints: ArrayLike) -> Array:
        """The tool frame in the world, shape (..., 4, 4)."""
        q, batch = self._flat(joints)
        return self._frames(params, q)[0].reshape(batch + (4, 4))

    def forward(self, params: SerialChainParameters, joints: ArrayLike) -> Array:
        """Poses ``(..., 6)``: the tool point (m) and its orientation angles (rad) for joints ``(..., n)``."""
        q, batch = self._flat(joints)
        tool = self._frames(params, q)[0]
        return self._poses(tool).reshape(batch + (6,))

    def _poses(self, tool: Array) -> Array:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # gimbal lock: scipy still returns one valid set of angles
            angles = _rotation().from_matrix(tool[:, :3, :3]).as_euler(self.orientation)
        return np.concatenate([tool[:, :3, 3], angles], axis=1)

    def rotations(self, poses: ArrayLike) -> Any:
        """The orientations of poses ``(k, 6)`` as one scipy ``Rotation``."""
        return _rotation().from_euler(self.orientation, np.asarray(poses, dtype=np.float64).reshape(-1, 6)[:, 3:])

    def geometric_jacobian(self, params: SerialChainParameters, joints: ArrayLike) -> Array:
        """``[v; ω]`` of the tool per joint velocity, world frame, shape (..., 6, n).

        Revolute joint i about world axis ``z_i`` through ``o_i``: ``v = z_i × (p - o_i)``, ``ω = z_i``;
        prismatic: ``v = z_i``, ``ω = 0``.
        """
        q, batch = self._flat(joints)
        tool, frames = self._frames(params, q)
        p = tool[:, :3, 3]
        columns = []
        for i, frame in enumerate(frames):
            z = frame[:, :3, :3] @ self._axis_vectors[i]
            if self.joint_kinds[i] is JointKind.PRISMATIC:
                columns.append(np.concatenate([z, np.zeros_like(z)], axis=1))
            else:
                columns.append(np.concatenate([np.cross(z, p - frame[:, :3, 3]), z], axis=1))
        return np.stack(columns, axis=-1).reshape(batch + (6, self.n))

    def joint_jacobian(self, params: SerialChainParameters, joints: ArrayLike) -> Array:
        """``d pose / d joints`` in the pose's own components (angles as Euler rates), (..., 6, n)."""
        q, batch = self._flat(joints)
        columns = []
        for j in range(self.n):
            dq = np.zeros(self.n)
            dq[j] = 1e-7
            columns.append(self.pose_difference(self.forward(params, q + dq), self.forward(params, q - dq)) / 2e-7)
        return np.stack(columns, axis=-1).reshape(batch + (6, self.n))

    def error_twist(self, params: SerialChainParameters, joints: Array, poses: Array) -> Array:
        """From where ``joints`` put the tool to ``poses``: position difference and rotation vector, (k, 6)."""
        tool = self._frames(params, joints)[0]
        target = self.rotations(poses)
        rotation = (target * _rotation().from_matrix(tool[:, :3, :3]).inv()).as_rotvec()
        return np.concatenate([poses[:, :3] - tool[:, :3, 3], rotation], axis=1)

    # -- inverse -------------------------------------------------------------------------------

    def inverse(self, params: SerialChainParameters, poses: ArrayLike,
                initial: ArrayLike | None = None, diagnose: bool = True) -> InverseResult:
        """Joints for poses ``(..., 6)`` on one branch, with the reason where there are none.

        Parameters
        ----------
        params : SerialChainParameters
        poses : array, shape (..., 6), m and rad
        initial : array, shape (..., n), optional
            Joints to start from and whose branch to keep (a joint-space program's commanded joints).
            Without it, every pose is reached by continuation from the reference ``configuration``
            (zero joints when the signature gives none) and keeps its branch.
        diagnose : bool
            Check every solution for singularities and branch changes and say why one fails (the
            default); without, only the solve's own convergence and the continuation's branch count.

        Returns
        -------
        InverseResult
            ``converged`` is false, with ``reasons`` saying why, for a pose out of reach, a solution
            within :data:`SINGULAR_ANGLE` of a singularity, or one on another branch than the start's.
        """
        poses = self._check_last_axis(poses, 6, "poses")
        batch = poses.shape[:-1]
        flat = poses.reshape(-1, 6)
        lost = np.zeros(len(flat), dtype=bool)
        where = np.zeros((0, self.n))
        if initial is None:
            start = self._reference(len(flat))
            joints, lost, where = self._continuation(params, start, flat)
        else:
            start = np.asarray(initial, dtype=np.float64).reshape(-1, self.n)
            joints = start.copy()
        joints, residual = self._newton(params, joints, flat, max_iter=50)
        if initial is None:
            joints = self._nearest_turns(joints, start[0])
        if not diagnose:
            converged = (residual <= self.tol) & ~lost
            return InverseResult(joints.reshape(batch + (self.n,)), converged.reshape(batch), residual.reshape(batch))
        origin = "the reference configuration" if initial is None else "the commanded joints"
        reasons = self._diagnose(params, flat, joints, start, residual, origin)
        branch = np.flatnonzero(lost & (residual <= self.tol))  # reached, but on another branch
        for i, near in zip(branch, self._singular(params, where[branch])):
            reasons[i] = ("a branch change: on the way from the reference configuration the arm passes a "
                          f"singularity ({near or 'near joints ' + self._joint_text(where[i])}), so these joints "
                          "would not be the program's configuration")
        converged = np.array([r is None for r in reasons], dtype=bool)
        return InverseResult(joints.reshape(batch + (self.n,)), converged.reshape(batch),
                             residual.reshape(batch), np.array(reasons, dtype=object).reshape(batch))

    def inverse_joints(self, params: SerialChainParameters, poses: ArrayLike) -> Array:
        """The joints of :meth:`inverse` without its diagnosis (where a commanded pose drives the robot)."""
        return self.inverse(params, poses, diagnose=False).joints

    def inverse_newton(self, params: SerialChainParameters, poses: ArrayLike, initial: ArrayLike | None = None,
                       **_: Any) -> InverseResult:
        return self.inverse(params, poses, initial)

    def _reference(self, k: int) -> Array:
        reference = self.configuration if self.configuration is not None else np.zeros(self.n)
        return np.tile(reference, (k, 1))

    def _continuation(self, params: SerialChainParameters, start: Array,
                      poses: Array) -> tuple[Array, NDArray[np.bool_], Array]:
        """Joints near ``poses`` reached from ``start`` along a straight line and a slerp, (k, n).

        Each step moves the target a twelfth of the way and takes a few Newton
        iterations from the last step's joints, so the solve follows its branch.
        Also returns which points lost it (the determinant changed sign, or a
        joint jumped by more than :data:`MAX_JUMP` in one step: the path passed
        a singularity) and the joints just before.
        """
        sign = np.sign(self._measure(params, start))
        lost = np.zeros(len(poses), dtype=bool)
        where = start.copy()
        begin = self.forward(params, start)
        rotation = self.rotations(poses) * self.rotations(begin).inv()
        turn = rotation.as_rotvec()
        joints = start.copy()
        for s in np.linspace(0.0, 1.0, CONTINUATION_STEPS + 1)[1:]:
            orientation = _rotation().from_rotvec(s * turn) * self.rotations(begin)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                angles = orientation.as_euler(self.orientation)
            step = np.concatenate([begin[:, :3] + s * (poses[:, :3] - begin[:, :3]), angles], axis=1)
            previous = joints
            joints, _ = self._newton(params, joints, step, max_iter=6)
            jumped = np.max(np.abs(joints - previous), axis=1) > MAX_JUMP
            now = (jumped | (np.sign(self._measure(params, joints)) != sign)) & ~lost
            where[now] = previous[now]
            lost |= now
        return joints, lost, where

    def _nearest_turns(self, joints: Array, reference: Array) -> Array:
        """Each revolute joint on the turn nearest the previous target's (the first: the reference's).

        A joint that can go round more than once (A4, A6) reaches a pose at q
        and at q ± 360°; with a lead error those are different counts, so the
        choice must be the controller's: LinuxCNC's genserkins starts its
        solve at the current joints, i.e. the nearest turn to where the arm is.
        """
        revolute = np.array([k is JointKind.REVOLUTE for k in self.joint_kinds])
        out = joints.copy()
        previous = reference
        for k in range(len(out)):  # sequential by definition; a few numpy scalars per target
            if not np.all(np.isfinite(out[k])):
                continue
            turns = np.round((previous - out[k]) / (2 * np.pi))
            out[k] = np.where(revolute, out[k] + 2 * np.pi * turns, out[k])
            previous = out[k]
        return out

    def _newton(self, params: SerialChainParameters, joints: Array, poses: Array,
                max_iter: int) -> tuple[Array, Array]:
        """Damped Newton steps on the error twist, each at most :data:`MAX_STEP`; returns joints and residual."""
        q = joints.copy()
        for _ in range(max_iter):
            error = self.error_twist(params, q, poses)
            # A tenth of the tolerance, so that what is reported as converged is so with margin.
            active = ~(np.max(np.abs(error), axis=1) <= 0.1 * self.tol)
            if not np.any(active):
                break
            jac = self.geometric_jacobian(params, q[active])
            jt = np.swapaxes(jac, 1, 2)
            lhs = jt @ jac + 1e-12 * np.eye(self.n)
            step = np.linalg.solve(lhs, jt @ error[active][..., None])[..., 0]
            largest = np.max(np.abs(step), axis=1, keepdims=True)
            q[active] += step * np.minimum(1.0, MAX_STEP / np.maximum(largest, 1e-300))
        residual = np.max(np.abs(self.error_twist(params, q, poses)), axis=1)
        return q, residual

    # -- why a solution is refused --------------------------------------------------------------

    def _diagnose(self, params: SerialChainParameters, poses: Array, joints: Array, start: Array,
                  residual: Array, origin: str) -> list[str | None]:
        reasons: list[str | None] = [None] * len(poses)
        unreached = ~(residual <= self.tol) | ~np.all(np.isfinite(joints), axis=1)
        singular = self._singular(params, joints)
        if self.n == 6:
            sign_start = np.sign(np.linalg.det(self.geometric_jacobian(params, start)))
            sign_end = np.sign(np.linalg.det(self.geometric_jacobian(params, np.nan_to_num(joints))))
        else:
            sign_start = sign_end = np.zeros(len(poses))
        failing = np.flatnonzero(unreached | (sign_start != sign_end) | np.array([m is not None for m in singular]))
        twists = self.error_twist(params, np.nan_to_num(joints[failing]), poses[failing]) if len(failing) else None
        for n, i in enumerate(failing):
            if singular[i] is not None:  # first: near a singularity the solve also fails to reach
                reasons[i] = f"singular configuration: {singular[i]}"
            elif unreached[i]:
                twist = twists[n]
                reasons[i] = (f"out of reach: the nearest the arm gets is {np.linalg.norm(twist[:3]) * 1e3:.4g} mm "
                              f"and {np.degrees(np.linalg.norm(twist[3:])):.4g}° away")
            elif sign_start[i] != sign_end[i]:
                reasons[i] = ("a branch change: the arm would have to pass a singularity to get there from "
                              f"{origin} (joints {self._joint_text(joints[i])}; the determinant of the Jacobian changes sign)")
        return reasons

    def _singular(self, params: SerialChainParameters, joints: Array) -> list[str | None]:
        """Per configuration: the joint whose motion reaches a singularity soonest, when closer than the limits.

        ``m(q) = det(J)`` (for six joints, else the product of the singular values) vanishes at
        singularities; ``|m / (∂m/∂q_j)|`` is how far joint j moves to get there, to first order.
        """
        q = np.nan_to_num(np.asarray(joints, dtype=np.float64).reshape(-1, self.n))
        if not len(q):
            return []
        measure = self._measure(params, q)
        steps = np.array([1e-6 if k is JointKind.REVOLUTE else 1e-7 for k in self.joint_kinds])
        gradient = np.stack([(self._measure(params, q + np.eye(self.n)[j] * steps[j])
                              - self._measure(params, q - np.eye(self.n)[j] * steps[j])) / (2 * steps[j])
                             for j in range(self.n)], axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            distance = np.abs(measure[:, None] / gradient)
        limit = np.array([SINGULAR_ANGLE if k is JointKind.REVOLUTE else SINGULAR_LENGTH for k in self.joint_kinds])
        result: list[str | None] = []
        for row, d in zip(q, np.where(np.isfinite(distance), distance / limit, np.inf)):
            j = int(np.argmin(d))
            if not d[j] < 1.0:
                result.append(None)
                continue
            far = d[j] * limit[j]
            how = f"{np.degrees(far):.3g}°" if self.joint_kinds[j] is JointKind.REVOLUTE else f"{far * 1e3:.3g} mm"
            result.append(f"joint {self.joint_names[j]} is {how} from a singularity (joints {self._joint_text(row)}), "
                          "where the arm loses a direction of motion")
        return result

    def _measure(self, params: SerialChainParameters, q: Array) -> Array:
        jac = self.geometric_jacobian(params, q)
        if self.n == 6:
            return np.linalg.det(jac)
        return np.prod(np.linalg.svd(jac, compute_uv=False), axis=1)

    def _joint_text(self, q: Array) -> str:
        return ", ".join(f"{name}={np.degrees(v):.4g}°" if kind is JointKind.REVOLUTE else f"{name}={v * 1e3:.4g} mm"
                         for name, v, kind in zip(self.joint_names, q, self.joint_kinds))

    def pose_difference(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        d = np.subtract(a, b)
        return np.concatenate([d[..., :3], wrap_angle(d[..., 3:])], axis=-1)


def _valid_sequence(sequence: str) -> bool:
    return (len(sequence) == 3 and (set(sequence) <= set("XYZ") or set(sequence) <= set("xyz"))
            and sequence[0] != sequence[1] and sequence[1] != sequence[2])


def _same(a: Array | None, b: Array | None) -> bool:
    return (a is None and b is None) or (a is not None and b is not None and np.array_equal(a, b))
