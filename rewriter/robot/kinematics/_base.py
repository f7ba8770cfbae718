"""The interface every kinematic model implements, and what they share.

A model is constant data plus pure functions over arrays with a leading batch
dimension: ``joints[..., n] -> poses[..., p]`` and back. Parameters are a
frozen dataclass per model, SI inside (metres, radians), that flattens to one
vector for least-squares identification.
"""

from __future__ import annotations

import enum
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar, Literal, Protocol, Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rewriter.robot.kinematics._newton import DEFAULT_DAMPING, DEFAULT_MAX_ITER, DEFAULT_TOL, damped_newton, numeric_jacobian

__all__ = [
    "InverseResult",
    "JointKind",
    "KinematicModel",
    "ParamKey",
    "Parameters",
    "VectorParameters",
    "has_orientation",
    "wrap_angle",
]


class JointKind(enum.StrEnum):
    """Prismatic joints move in metres, revolute joints in radians.

    A string enum, so ``kind == "revolute"`` works for callers holding names.
    """

    PRISMATIC = "prismatic"
    REVOLUTE = "revolute"


#: How a signature key is read: a length, an angle, a list of lengths, or an
#: error table indexed by a length or by an angle (the error is always a length).
#: A ``frame`` is six numbers, ``x y z`` (lengths) then ``rx ry rz`` (angles): a fixed transform.
KeyKind = Literal["length", "angle", "lengths", "frame", "table_by_length", "table_by_angle"]

#: The suffixes of a ``lengths`` key's vector entries and of a ``frame`` key's.
_LENGTHS_SUFFIXES = ("x", "y", "z")
_FRAME_SUFFIXES = ("x", "y", "z", "rx", "ry", "rz")


@dataclass(frozen=True)
class ParamKey:
    """One geometric key of a model's ``[nominal]``/``[identified]`` tables.

    ``default`` is in SI; ``None`` means the key is required in ``[nominal]``,
    except for tables, which are always optional (absent means no error).
    ``size`` is the list length of a ``lengths`` key (6 for a ``frame``).

    The checks a model declares for its key, which the signature loader
    applies to both ``[nominal]`` and ``[identified]``: ``positive`` (a
    length or angle that must be > 0, like a link length), ``max_abs`` (SI:
    an error angle that must stay below it, like a squareness), ``monotone``
    (a position table whose error slope stays below 1, so the corrected axis
    stays monotone).
    """

    name: str
    kind: KeyKind
    default: Any = None
    size: int = 1
    positive: bool = False
    max_abs: float | None = None
    monotone: bool = False

    def entries(self) -> tuple[tuple[str, str], ...]:
        """The vector entries of this key and the kind of each (``length`` or ``angle``).

        A scalar key is one entry by its name; ``lengths`` are ``name_x``…;
        a ``frame`` ``name_x name_y name_z`` (lengths) and ``name_rx name_ry
        name_rz`` (angles); tables have none.
        """
        if self.kind in ("length", "angle"):
            return ((self.name, self.kind),)
        if self.kind == "lengths":
            return tuple((f"{self.name}_{s}", "length") for s in _LENGTHS_SUFFIXES[: self.size])
        if self.kind == "frame":
            return tuple((f"{self.name}_{s}", "length" if i < 3 else "angle") for i, s in enumerate(_FRAME_SUFFIXES))
        return ()


class Parameters(Protocol):
    """What a model's parameter dataclass provides (see :class:`VectorParameters`)."""

    names: ClassVar[tuple[str, ...]]

    def to_vector(self) -> NDArray[np.float64]: ...

    def from_vector(self, vector: ArrayLike) -> Self: ...


@dataclass(frozen=True)
class VectorParameters:
    """Base of the parameter dataclasses: the float fields named in ``names`` form the vector.

    Fields not in ``names`` (lookup tables) are carried along unchanged, which
    is why :meth:`from_vector` is a method of an instance: it returns a copy of
    ``self`` with the vector's values.
    """

    names: ClassVar[tuple[str, ...]] = ()

    @property
    def vector_names(self) -> tuple[str, ...]:
        """The names of the vector's entries for these parameters (``names`` unless a
        variant uses fewer, like a 2-axis gantry)."""
        return self.names

    def to_vector(self) -> NDArray[np.float64]:
        """The parameters in ``names`` order, shape (m,), SI."""
        return np.array([getattr(self, name) for name in self.names], dtype=np.float64)

    def from_vector(self, vector: ArrayLike) -> Self:
        """A copy with the values of ``vector`` (shape (m,), SI, ``names`` order)."""
        values = np.asarray(vector, dtype=np.float64)
        if values.shape != (len(self.names),):
            raise ValueError(f"expected a vector of shape ({len(self.names)},), got {values.shape}")
        return replace(self, **{name: float(v) for name, v in zip(self.names, values, strict=True)})

    def differs_from(self, other: VectorParameters) -> bool:
        """Whether any field (vector entry or table) differs."""
        return any(getattr(self, f.name) != getattr(other, f.name) for f in fields(self))


@dataclass(frozen=True)
class InverseResult:
    """The joints for a batch of poses, with per-point convergence (pinocchio's ``success``).

    Attributes
    ----------
    joints : array, shape (..., n), m or rad
    converged : bool array, shape (...)
        ``residual <= tol`` of the solve.
    residual : array, shape (...)
        ``max |forward(joints) - poses|`` per point (m or rad, angles wrapped).
    reasons : object array of str or None, shape (...), optional
        Why a point did not converge, where the model can say (out of reach
        by how much, which joint is how close to a singularity, a branch
        change); ``None`` for the models that only report ``converged``.
    """

    joints: NDArray[np.float64]
    converged: NDArray[np.bool_]
    residual: NDArray[np.float64]
    reasons: NDArray[np.object_] | None = None


def has_orientation(model: KinematicModel) -> bool:
    """Whether the model's pose is ``x y z`` and a 3-D orientation it turns into rotations
    (``model.rotations(poses)``, a scipy ``Rotation``): an arm's tool, a parallel platform."""
    lengths = [k is JointKind.PRISMATIC for k in model.pose_kinds]
    return callable(getattr(model, "rotations", None)) and lengths == [True] * 3 + [False] * 3


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64]:
    """An angle difference wrapped to [-pi, pi)."""
    return (np.asarray(angle, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


class KinematicModel(ABC):
    """A kinematic model: names, kinds, parameter keys, forward and inverse maps.

    Subclasses set the class attributes and implement :meth:`forward`; a model
    with a closed-form inverse implements :meth:`_inverse_closed_form`,
    otherwise :meth:`inverse` falls back to the batched damped Newton solve.
    """

    name: ClassVar[str]
    parameter_type: ClassVar[type[VectorParameters]]
    joint_names: tuple[str, ...]
    pose_names: tuple[str, ...]
    joint_kinds: tuple[JointKind, ...]
    #: Which pose components are angles (their residuals are wrapped).
    pose_kinds: tuple[JointKind, ...]
    parameter_keys: tuple[ParamKey, ...]
    #: Convergence threshold of :meth:`inverse` (SI: m or rad).
    tol: float = DEFAULT_TOL
    #: Keys of a ``[structure]`` table the model reads (the joint kinds and axes of a serial chain);
    #: empty for a model whose structure is its name.
    structure_keys: tuple[str, ...] = ()
    #: Keys of its own the model reads from the ``[gcode]`` table (a serial chain's orientation convention).
    gcode_keys: tuple[str, ...] = ()
    #: Pose components a Cartesian program must state before a target is compensated (an arm's tool
    #: orientation: no value of it can be assumed); the others may be unstated at the start of a program.
    requires_stated: tuple[str, ...] = ()

    def with_structure(self, table: Mapping[str, Any] | None, reader: Any) -> KinematicModel:
        """The model for a signature's ``[structure]`` table (``None`` when absent).

        ``reader`` is the signature loader: ``reader.fail(key, message)`` makes
        the located error, ``reader.string``/``numbers``/``required``/``known_keys``
        read values. A model without structure keys refuses the table.
        """
        if table is not None:
            raise reader.fail("structure", f"model {self.name!r} has no [structure] table (its structure is its name)")
        return self

    def with_gcode(self, table: Mapping[str, Any], reader: Any) -> KinematicModel:
        """The model with its own ``[gcode]`` keys (:attr:`gcode_keys`) applied; itself by default."""
        return self

    def check_reference(self, params: VectorParameters, reader: Any) -> None:
        """Checks of the model's own G-code options against the nominal parameters (none by default)."""

    def structure_content(self) -> dict[str, Any] | None:
        """What the structure and the model's G-code options add to a signature's hash (None: nothing)."""
        return None

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(self.joint_names)})"

    @abstractmethod
    def parameters(self, values: Mapping[str, Any]) -> VectorParameters:
        """The parameter dataclass from SI values keyed like :attr:`parameter_keys`."""

    @abstractmethod
    def forward(self, params: VectorParameters, joints: ArrayLike) -> NDArray[np.float64]:
        """Poses ``(..., p)`` of joints ``(..., n)``; SI both sides."""

    def forward_near(self, params: VectorParameters, joints: ArrayLike, near: ArrayLike) -> NDArray[np.float64]:
        """:meth:`forward` for a robot close to one whose poses ``near`` (..., p) are known.

        A model whose forward map is a numerical solve (a parallel robot) starts it there and
        skips its own search; for the others it is :meth:`forward` (``near`` is ignored).
        """
        return self.forward(params, joints)

    def _inverse_closed_form(self, params: VectorParameters, poses: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """Closed-form joints ``(..., n)`` for poses ``(..., p)``, or ``None`` when there is none."""
        return None

    def _initial_guess(self, params: VectorParameters, poses: NDArray[np.float64]) -> NDArray[np.float64]:
        """Starting joints for the Newton solve: the pose components, by default."""
        return np.array(poses, dtype=np.float64, copy=True)

    def affine_map(self, params: VectorParameters) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """``(A, o)`` when the forward map is exactly ``pose = o + A @ joints`` for every joint value, else ``None``.

        A model whose kinematics are affine (a Cartesian gantry) says so here; a
        program's run-time targets can then be corrected in the controller's own
        arithmetic. The default, for every other model, is ``None``.
        """
        del params
        return None

    def pose_difference(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        """``a - b`` per pose component, angle components wrapped to [-pi, pi)."""
        d = np.subtract(a, b)
        angular = np.array([k is JointKind.REVOLUTE for k in self.pose_kinds])
        return np.where(angular, wrap_angle(d), d)

    def residual(self, params: VectorParameters, joints: ArrayLike, poses: ArrayLike) -> NDArray[np.float64]:
        """``max |forward(joints) - poses|`` per point, shape (...), SI."""
        d = self.pose_difference(self.forward(params, joints), np.asarray(poses, dtype=np.float64))
        return np.max(np.abs(d), axis=-1)

    def inverse(self, params: VectorParameters, poses: ArrayLike, initial: ArrayLike | None = None) -> InverseResult:
        """Joints for poses, closed form where the model has one, else :meth:`inverse_newton`.

        Parameters
        ----------
        params : the model's parameter dataclass (SI)
        poses : array, shape (..., p), m and rad
        initial : array, shape (..., n), optional
            Joints near the answer whose branch to keep (a joint-space program's
            commanded joints); the Newton solve starts there. A closed form
            keeps its own fixed branch and ignores it.

        Returns
        -------
        InverseResult
            joints shape (..., n); the residual is always checked by running
            :meth:`forward` on the result.
        """
        poses = self._check_last_axis(poses, len(self.pose_names), "poses")
        joints = self._inverse_closed_form(params, poses)
        if joints is None:
            return self.inverse_newton(params, poses, initial)
        residual = self.residual(params, joints, poses)
        return InverseResult(joints, residual <= self.tol, residual)

    def inverse_joints(self, params: VectorParameters, poses: ArrayLike) -> NDArray[np.float64]:
        """The joints of :meth:`inverse`, without the residual check a closed form gets there.

        For maps that only need the joints (where a commanded pose drives the
        robot), the check would double the cost: it runs :meth:`forward` again.
        """
        poses = self._check_last_axis(poses, len(self.pose_names), "poses")
        joints = self._inverse_closed_form(params, poses)
        return self.inverse_newton(params, poses).joints if joints is None else joints

    def inverse_newton(
        self,
        params: VectorParameters,
        poses: ArrayLike,
        initial: ArrayLike | None = None,
        *,
        tol: float = DEFAULT_TOL,
        max_iter: int = DEFAULT_MAX_ITER,
        damping: float = DEFAULT_DAMPING,
    ) -> InverseResult:
        """Joints for poses by the batched damped Newton solve of :mod:`._newton`.

        Works for every model (it only needs :meth:`forward`); the models with a
        closed form use it as an independent check. The joint Jacobian is
        computed numerically by central differences (step 1e-7 m or rad).
        """
        poses = self._check_last_axis(poses, len(self.pose_names), "poses")
        batch = poses.shape[:-1]
        flat = poses.reshape(-1, poses.shape[-1])
        if initial is None:
            x0 = self._initial_guess(params, flat)
        else:
            x0 = np.asarray(initial, np.float64).reshape(flat.shape[0], -1)
        joints, converged, residual = damped_newton(
            lambda q: self.forward(params, q),
            lambda q: self.joint_jacobian(params, q),
            flat,
            x0,
            difference=self.pose_difference,
            tol=tol,
            max_iter=max_iter,
            damping=damping,
        )
        n = len(self.joint_names)
        return InverseResult(joints.reshape(batch + (n,)), converged.reshape(batch), residual.reshape(batch))

    def joint_jacobian(self, params: VectorParameters, joints: ArrayLike) -> NDArray[np.float64]:
        """``d pose / d joints``, shape (..., p, n), by central differences (numerical)."""
        q = self._check_last_axis(joints, len(self.joint_names), "joints")
        return numeric_jacobian(lambda x: self.forward(params, x), q, np.full(q.shape[-1], 1e-7))

    def forward_jacobian(self, params: VectorParameters, joints: ArrayLike) -> NDArray[np.float64]:
        """``d pose / d parameter vector``, shape (..., p, m), for least-squares identification.

        Computed numerically by central differences on :meth:`VectorParameters.to_vector`
        with a step of 1e-7 (m or rad) per parameter: truncation error is
        ``O(step²)`` times the third derivative, far below measurement noise.
        """
        q = self._check_last_axis(joints, len(self.joint_names), "joints")
        v = params.to_vector()
        columns = []
        for j in range(v.size):  # a loop over parameters, not over points
            dv = np.zeros_like(v)
            dv[j] = 1e-7
            plus = self.forward(params.from_vector(v + dv), q)
            minus = self.forward(params.from_vector(v - dv), q)
            columns.append(self.pose_difference(plus, minus) / 2e-7)
        return np.stack(columns, axis=-1)

    @staticmethod
    def _check_last_axis(values: ArrayLike, size: int, what: str) -> NDArray[np.float64]:
        array = np.asarray(values, dtype=np.float64)
        if array.ndim == 0 or array.shape[-1] != size:
            raise ValueError(f"{what} must have shape (..., {size}), got {array.shape}")
        return array
