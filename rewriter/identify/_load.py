"""From a measurement file and a start signature to an identification :class:`Problem` (SI).

Two layouts (README, "The measurement file"): the measured pose, one
``measured_<component>`` column per pose component; or, for a model whose
pose has a 3-D orientation, the positions of reflectors on the tool,
``measured_r1_x,measured_r1_y,measured_r1_z,measured_r2_x,…`` (a laser
tracker). The header says which: a ``measured_r1_x`` column selects the
reflector layout, and then every reflector up to the highest numbered one
must have its three columns.
"""

from __future__ import annotations

import re

import numpy as np

from rewriter.identify._fit import Problem
from rewriter.identify._measurements import MEASURED_PREFIX, Table, read_header, read_table
from rewriter.identify._observation import observation_for
from rewriter.identify._parameters import ParameterSpace
from rewriter.robot.kinematics import JointKind, has_orientation
from rewriter.robot.signature import Signature

__all__ = ["measurement_columns", "problem_from_file", "problem_from_table", "reflector_count"]

_REFLECTOR = re.compile(re.escape(MEASURED_PREFIX) + r"r([1-9][0-9]?)_[xyz]")


def reflector_count(signature: Signature, header: list[str]) -> int:
    """How many reflectors a header names (0: the pose layout)."""
    if not has_orientation(signature.kinematics):
        return 0
    numbers = [int(m[1]) for m in map(_REFLECTOR.fullmatch, header) if m]
    return max(numbers, default=0)


def measurement_columns(signature: Signature, reflectors: int = 0) -> tuple[list[str], list[str]]:
    """Required columns (joints, measured lengths or reflectors) and optional ones (measured angles)."""
    model = signature.kinematics
    if reflectors:
        return list(model.joint_names) + [f"{MEASURED_PREFIX}r{j}_{c}" for j in range(1, reflectors + 1)
                                          for c in "xyz"], []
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
    reflectors = reflector_count(signature, list(table.columns))
    if reflectors:
        measured = table.stack(measurement_columns(signature, reflectors)[0][len(model.joint_names):])
        observation = observation_for(model, (), frame_free, reflectors)
        return Problem(ParameterSpace.of(signature), commanded, measured * signature.length_scale, observation)
    measured = np.full((len(table), len(model.pose_names)), np.nan)
    present = []
    for i, name in enumerate(model.pose_names):
        column = MEASURED_PREFIX + name
        if column in table.columns:
            measured[:, i] = table.columns[column] * _scales(signature, (model.pose_kinds[i],))[0]
            present.append(i)
    return Problem(ParameterSpace.of(signature), commanded, measured,
                   observation_for(model, tuple(present), frame_free))


def problem_from_file(signature: Signature, path: str, frame_free: bool) -> tuple[Problem, Table]:
    required, optional = measurement_columns(signature, reflector_count(signature, read_header(path)))
    table = read_table(path, required, optional)
    if has_orientation(signature.kinematics):
        _check_orientation_columns(signature, table)
    return problem_from_table(signature, table, frame_free), table


def _check_orientation_columns(signature: Signature, table: Table) -> None:
    """A 3-D orientation is measured whole or not at all: one angle of three is no rotation."""
    angles = [MEASURED_PREFIX + n for n, k in zip(signature.kinematics.pose_names, signature.kinematics.pose_kinds,
                                                   strict=True) if k is JointKind.REVOLUTE]
    present = [a for a in angles if a in table.columns]
    if present and len(present) != len(angles):
        missing = [a for a in angles if a not in table.columns]
        raise table.header_error(f"missing column(s) {', '.join(missing)}",
                                 f"the orientation is three angles ({', '.join(angles)}) or none")
