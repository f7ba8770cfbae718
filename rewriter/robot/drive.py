"""The drive layer: controller units (counts) <-> joint displacement, nominal and real.

An actuator turns ``counts`` into a joint displacement through its screw (or,
for a revolute joint, its gearing): nominally ``joint = counts / counts_per_rev
* lead``. The real drive differs by a scale error and an optional table
(PreXYT paper §5: the lead errors are a linear regression of the measured
travel, ``real = nominal * (1 + lead_error)``):

    real = nominal * (1 + lead_error) + error_table(nominal)

where ``error_table_reverse`` replaces ``error_table`` for a joint moving in
the negative direction (a backlash / hysteresis table). Everything is SI
(m for prismatic, rad for revolute joints), vectorised over a leading batch
dimension, and exact in both directions: the real drive is piecewise linear
in the nominal position, so its inverse is interpolation through the table's
knots (:meth:`rewriter.robot.kinematics.Table.invert_with`), not an iteration.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rewriter.robot.kinematics import Table

__all__ = [
    "Actuator",
    "counts_from_joints",
    "joints_from_counts",
    "travel_violations",
]


@dataclass(frozen=True)
class Actuator:
    """One joint's drive, SI inside.

    Attributes
    ----------
    joint : str
        The model's joint name (``rho1``, ``X``, ``x``, …).
    axis : str
        The controller's axis letter for this joint.
    lead : float
        Joint travel per motor revolution: m (prismatic) or rad (revolute).
    counts_per_rev : int
        Controller units per motor revolution.
    lead_error : float
        Relative scale error: real travel = nominal travel * (1 + lead_error).
    travel : tuple of float
        Allowed joint range ``(lo, hi)`` (m or rad), ``lo < hi``.
    error_table, error_table_reverse : Table or None
        Position-dependent error (m or rad) indexed by the nominal joint
        position; the reverse table applies when moving in the negative direction.
    """

    joint: str
    axis: str
    lead: float
    counts_per_rev: int
    lead_error: float = 0.0
    travel: tuple[float, float] = (-np.inf, np.inf)
    error_table: Table | None = None
    error_table_reverse: Table | None = None

    @property
    def joint_per_count(self) -> float:
        """Nominal joint displacement per count (m or rad)."""
        return self.lead / self.counts_per_rev

    @property
    def is_ideal(self) -> bool:
        """No lead error and no tables: the real drive equals the nominal one."""
        return self.lead_error == 0.0 and self.error_table is None and self.error_table_reverse is None

    def table_for(self, reverse: bool) -> Table | None:
        """The error table for a direction (the forward one when there is no reverse table)."""
        if reverse and self.error_table_reverse is not None:
            return self.error_table_reverse
        return self.error_table


def _directions(direction: ArrayLike | None, shape: tuple[int, ...]) -> NDArray[np.bool_]:
    """``True`` where a joint moves in the negative direction, broadcast to ``shape``."""
    if direction is None:
        return np.zeros(shape, dtype=bool)
    return np.broadcast_to(np.asarray(direction) < 0, shape)


def _check(actuators: Sequence[Actuator], values: ArrayLike, what: str) -> NDArray[np.float64]:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim == 0 or array.shape[-1] != len(actuators):
        raise ValueError(f"{what} must have shape (..., {len(actuators)}), got {array.shape}")
    return array


def joints_from_counts(
    actuators: Sequence[Actuator], counts: ArrayLike, real: bool, direction: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Joint displacements for controller counts.

    Parameters
    ----------
    actuators : sequence of Actuator, length n
    counts : array, shape (..., n), counts (float; not necessarily integers)
    real : bool
        ``False``: the nominal drive (what the controller assumes);
        ``True``: the real drive (lead error and tables).
    direction : array, shape (..., n) or broadcastable, optional
        +1 / -1 per point and joint: the direction of motion on arrival,
        which picks ``error_table_reverse`` where negative. Default +1.

    Returns
    -------
    joints : array, shape (..., n), m or rad
    """
    c = _check(actuators, counts, "counts")
    nominal = c * np.array([a.joint_per_count for a in actuators])
    if not real:
        return nominal
    reverse = _directions(direction, c.shape)
    joints = np.empty_like(nominal)
    for j, actuator in enumerate(actuators):  # a loop over joints, not points
        joints[..., j] = _real_from_nominal(actuator, nominal[..., j], reverse[..., j])
    return joints


def counts_from_joints(
    actuators: Sequence[Actuator], joints: ArrayLike, real: bool, direction: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Controller counts that put the (nominal or real) drive at joint displacements.

    The exact inverse of :func:`joints_from_counts` with the same ``real`` and
    ``direction``. Counts come back as floats, unquantised.

    Parameters
    ----------
    actuators : sequence of Actuator, length n
    joints : array, shape (..., n), m or rad
    real : bool
    direction : array, shape (..., n) or broadcastable, optional

    Returns
    -------
    counts : array, shape (..., n)
    """
    q = _check(actuators, joints, "joints")
    if real:
        reverse = _directions(direction, q.shape)
        nominal = np.empty_like(q)
        for j, actuator in enumerate(actuators):
            nominal[..., j] = _nominal_from_real(actuator, q[..., j], reverse[..., j])
    else:
        nominal = q
    return nominal / np.array([a.joint_per_count for a in actuators])


def _real_from_nominal(
    actuator: Actuator, nominal: NDArray[np.float64], reverse: NDArray[np.bool_]
) -> NDArray[np.float64]:
    real = nominal * (1.0 + actuator.lead_error)
    forward_table, reverse_table = actuator.table_for(False), actuator.table_for(True)
    if forward_table is not None:
        real = real + forward_table(nominal)
    if reverse_table is not forward_table and reverse_table is not None and np.any(reverse):
        correction = reverse_table(nominal) - (forward_table(nominal) if forward_table else 0.0)
        real = np.where(reverse, real + correction, real)
    return real


def _nominal_from_real(
    actuator: Actuator, real: NDArray[np.float64], reverse: NDArray[np.bool_]
) -> NDArray[np.float64]:
    gain = 1.0 + actuator.lead_error
    forward_table, reverse_table = actuator.table_for(False), actuator.table_for(True)
    nominal = real / gain if forward_table is None else forward_table.invert_with(real, gain, 1.0)
    if reverse_table is not forward_table and reverse_table is not None and np.any(reverse):
        nominal = np.where(reverse, reverse_table.invert_with(real, gain, 1.0), nominal)
    return nominal


def travel_violations(actuators: Sequence[Actuator], joints: ArrayLike) -> NDArray[np.bool_]:
    """Where joints are outside their actuator's travel, shape (..., n).

    Parameters
    ----------
    actuators : sequence of Actuator, length n
    joints : array, shape (..., n), m or rad
        Real joint displacements (e.g. :attr:`FakeTargets.real_joints`).
    """
    q = _check(actuators, joints, "joints")
    lo = np.array([a.travel[0] for a in actuators])
    hi = np.array([a.travel[1] for a in actuators])
    return ~((q >= lo) & (q <= hi))
