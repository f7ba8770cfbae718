"""ISO 9283 pose accuracy (AP) and repeatability (RP) from repeated measurements of commanded poses.

Rows are grouped by their commanded pose. Per pose, with the barycentre
``p̄`` of its n measured positions (Bonev et al. 2011 §4, eqs. 7–10, after
ISO 9283):

* ``AP = |p̄ - p_commanded|``: the position accuracy, and per component
  ``p̄_i - p_i`` (for an angle, ``AP_theta = θ̄ - θ_commanded``, wrapped);
* ``RP = l̄ + 3 S_l`` with ``l_i = |p_i - p̄|`` (eq. 10), ``l̄`` their mean
  (eq. 8) and ``S_l`` their sample standard deviation (eq. 9); for the angle,
  ``RP_theta = 3 S_θ``.

A pose measured once has an AP but no RP (``None``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rewriter.identify._measurements import MEASURED_PREFIX, MeasurementError, Table, read_table
from rewriter.errors import Location
from rewriter.robot.kinematics import JointKind, wrap_angle
from rewriter.robot.signature import Signature

__all__ = ["TARGET_PREFIX", "PoseAccuracy", "accuracy", "read_accuracy_file"]

TARGET_PREFIX = "target_"


@dataclass(frozen=True)
class PoseAccuracy:
    """AP and RP of one commanded pose, in the file's units."""

    commanded: tuple[float, ...]
    rows: int
    ap: float
    ap_components: tuple[float, ...]  # per pose component (NaN where not measured)
    rp: float | None
    rp_angle: float | None


def _columns(signature: Signature) -> tuple[list[str], list[str]]:
    model = signature.kinematics
    required = [MEASURED_PREFIX + n for n, k in zip(model.pose_names, model.pose_kinds, strict=True)
                if k is JointKind.PRISMATIC]
    optional = ([MEASURED_PREFIX + n for n, k in zip(model.pose_names, model.pose_kinds, strict=True)
                 if k is JointKind.REVOLUTE] + list(model.joint_names) + [TARGET_PREFIX + n for n in model.pose_names])
    return required, optional


def read_accuracy_file(signature: Signature, path: str) -> tuple[NDArray[np.float64], NDArray[np.float64], Table]:
    """Commanded and measured poses (k, p) in the file's units (unmeasured angle: NaN).

    The commanded pose is given as ``target_<component>`` columns, or as the
    joints as commanded, which mean the nominal model's pose of them.
    """
    model = signature.kinematics
    required, optional = _columns(signature)
    table = read_table(path, required, optional)
    targets = [TARGET_PREFIX + n for n in model.pose_names]
    scales = np.array([signature.angle_scale if k is JointKind.REVOLUTE else signature.length_scale
                       for k in model.pose_kinds])
    if all(t in table.columns for t in targets):
        commanded = table.stack(targets)
    elif all(j in table.columns for j in model.joint_names):
        joint_scales = np.array([signature.angle_scale if k is JointKind.REVOLUTE else signature.length_scale
                                 for k in model.joint_kinds])
        commanded = model.forward(signature.nominal, table.stack(model.joint_names) * joint_scales) / scales
    else:
        raise MeasurementError(Location(path, 1, 1), "no commanded pose: give the columns "
                               f"{','.join(targets)} or the joints {','.join(model.joint_names)}")
    measured = np.full(commanded.shape, np.nan)
    for i, name in enumerate(model.pose_names):
        if MEASURED_PREFIX + name in table.columns:
            measured[:, i] = table.columns[MEASURED_PREFIX + name]
    return commanded, measured, table


def accuracy(signature: Signature, commanded: NDArray[np.float64], measured: NDArray[np.float64]) -> list[PoseAccuracy]:
    """AP and RP per commanded pose (rows grouped by their commanded pose, in order of first appearance)."""
    kinds = signature.kinematics.pose_kinds
    lengths = [i for i, k in enumerate(kinds) if k is JointKind.PRISMATIC]
    angles = [i for i, k in enumerate(kinds) if k is JointKind.REVOLUTE and not np.all(np.isnan(measured[:, i]))]
    keys = np.round(commanded, 9)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    out = []
    for group in np.argsort(first):
        rows = np.flatnonzero(inverse.ravel() == group)
        out.append(_pose(commanded[rows[0]], measured[rows], lengths, angles, signature))
    return out


def _pose(commanded: NDArray[np.float64], measured: NDArray[np.float64], lengths: list[int], angles: list[int],
          signature: Signature) -> PoseAccuracy:
    n = len(measured)
    components = np.full(commanded.shape, np.nan)
    positions = measured[:, lengths]
    barycentre = positions.mean(axis=0)
    components[lengths] = barycentre - commanded[lengths]
    ap = float(np.linalg.norm(components[lengths]))  # ISO 9283 AP_p (eq. 7's barycentre)
    rp = rp_angle = None
    if n > 1:
        distance = np.linalg.norm(positions - barycentre, axis=1)  # eq. 10
        rp = float(distance.mean() + 3 * distance.std(ddof=1))  # eqs. 7-9: l̄ + 3 S_l
    for i in angles:
        scale = signature.angle_scale
        deviation = wrap_angle((measured[:, i] - commanded[i]) * scale) / scale
        components[i] = float(deviation.mean())
        if n > 1:
            rp_angle = float(3 * deviation.std(ddof=1))
    return PoseAccuracy(tuple(float(v) for v in commanded), n, ap, tuple(float(v) for v in components), rp, rp_angle)
