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
KeyKind = Literal["length", "angle", "lengths", "table_by_length", "table_by_angle"]


@dataclass(frozen=True)
class ParamKey:
    """One geometric key of a model's ``[nominal]``/``[identified]`` tables.

    ``default`` is in SI; ``None`` means the key is required in ``[nominal]``,
    except for tables, which are always optional (absent means no error).
    ``size`` is the list length of a ``lengths`` key.
    """

    name: str
    kind: KeyKind
    default: Any = None
    size: int = 1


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
    """

    joints: NDArray[np.float64]
    converged: NDArray[np.bool_]
    residual: NDArray[np.float64]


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

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(self.joint_names)})"

    @abstractmethod
    def parameters(self, values: Mapping[str, Any]) -> VectorParameters:
        """The parameter dataclass from SI values keyed like :attr:`parameter_keys`."""

    @abstractmethod
    def forward(self, params: VectorParameters, joints: ArrayLike) -> NDArray[np.float64]:
        """Poses ``(..., p)`` of joints ``(..., n)``; SI both sides."""

    def _inverse_closed_form(self, params: VectorParameters, poses: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """Closed-form joints ``(..., n)`` for poses ``(..., p)``, or ``None`` when there is none."""
        return None

    def _initial_guess(self, params: VectorParameters, poses: NDArray[np.float64]) -> NDArray[np.float64]:
        """Starting joints for the Newton solve: the pose components, by default."""
        return np.array(poses, dtype=np.float64, copy=True)

    def pose_difference(self, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
        """``a - b`` per pose component, angle components wrapped to [-pi, pi)."""
        d = np.subtract(a, b)
        angular = np.array([k is JointKind.REVOLUTE for k in self.pose_kinds])
        return np.where(angular, wrap_angle(d), d)

    def residual(self, params: VectorParameters, joints: ArrayLike, poses: ArrayLike) -> NDArray[np.float64]:
        """``max |forward(joints) - poses|`` per point, shape (...), SI."""
        d = self.pose_difference(self.forward(params, joints), np.asarray(poses, dtype=np.float64))
        return np.max(np.abs(d), axis=-1)

    def inverse(self, params: VectorParameters, poses: ArrayLike) -> InverseResult:
        """Joints for poses, closed form where the model has one, else :meth:`inverse_newton`.

        Parameters
        ----------
        params : the model's parameter dataclass (SI)
        poses : array, shape (..., p), m and rad

        Returns
        -------
        InverseResult
            joints shape (..., n); the residual is always checked by running
            :meth:`forward` on the result.
        """
        poses = self._check_last_axis(poses, len(self.pose_names), "poses")
        joints = self._inverse_closed_form(params, poses)
        if joints is None:
            return self.inverse_newton(params, poses)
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
