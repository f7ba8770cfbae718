"""From a measurement file and a start signature to an identification :class:`Problem` (SI)."""

from __future__ import annotations

import numpy as np

from rewriter.identify._fit import Problem
from rewriter.identify._measurements import MEASURED_PREFIX, Table, read_table
from rewriter.identify._parameters import ParameterSpace
from rewriter.robot.kinematics import JointKind
from rewriter.robot.signature import Signature

__all__ = ["measurement_columns", "problem_from_file"]


def measurement_columns(signature: Signature) -> tuple[list[str], list[str]]:
    """Required columns (joints, measured lengths) and optional ones (measured angles)."""
    model = signature.kinematics
    required = list(model.joint_names) + [MEASURED_PREFIX + n for n, k in zip(model.pose_names, model.pose_kinds,
                                                                              strict=True)
                                          if k is JointKind.PRISMATIC]
    optional = [MEASURED_PREFIX + n for n, k in zip(model.pose_names, model.pose_kinds, strict=True)
                if k is JointKind.REVOLUTE]
    return required, optional


def _scales(signature: Signature, kinds: tuple[JointKind, ...]) -> np.ndarray:
    return np.array([signature.angle_scale if k is JointKind.REVOLUTE else signature.length_scale for k in kinds])


def problem_from_table(signature: Signature, table: Table, frame_free: bool) -> Problem:
    model = signature.kinematics
    commanded = table.stack(model.joint_names) * _scales(signature, model.joint_kinds)
    measured = np.full((len(table), len(model.pose_names)), np.nan)
    present = []
    for i, name in enumerate(model.pose_names):
        column = MEASURED_PREFIX + name
        if column in table.columns:
            measured[:, i] = table.columns[column] * _scales(signature, (model.pose_kinds[i],))[0]
            present.append(i)
    return Problem(ParameterSpace.of(signature), commanded, measured, tuple(present), frame_free)


def problem_from_file(signature: Signature, path: str, frame_free: bool) -> tuple[Problem, Table]:
    required, optional = measurement_columns(signature)
    table = read_table(path, required, optional)
    return problem_from_table(signature, table, frame_free), table
