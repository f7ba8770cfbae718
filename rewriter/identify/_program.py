"""A planned measurement session as files: a program for the controller and the CSV template to fill in.

The joints are whole encoder counts, so the CSV's commanded joints are
exactly what the controller drives to. A G-code program names the poses the
signature's ``[gcode]`` table maps (Cartesian words: the nominal model's
pose of those joints, printed with 6 decimals, which the controller turns
back into the same counts; joint words: the joints), in millimetres (G21),
with ``M0`` after each move: the operator measures, then resumes. A Galil
program moves with ``PA``/``BG``/``AM`` and waits ``WT 5000`` ms at each pose.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rewriter.pipeline.binding import GALIL_ALIASES
from rewriter.errors import InputError
from rewriter.identify._measurements import MEASURED_PREFIX
from rewriter.identify._load import measurement_columns
from rewriter.robot.kinematics import JointKind, has_orientation
from rewriter.robot.signature import Signature

__all__ = ["csv_template", "galil_program", "gcode_program", "whole_counts"]

#: Milliseconds a Galil program waits at each pose for the measurement.
GALIL_WAIT_MS = 5000


def whole_counts(signature: Signature, joints: NDArray[np.float64]) -> NDArray[np.float64]:
    """The joints rounded to whole counts of the nominal drive (SI)."""
    per_count = np.array([a.joint_per_count for a in signature.actuators])
    return np.round(joints / per_count) * per_count


def _file_units(signature: Signature, kinds: tuple[JointKind, ...]) -> NDArray[np.float64]:
    return np.array([signature.angle_scale if k is JointKind.REVOLUTE else signature.length_scale for k in kinds])


def csv_template(signature: Signature, joints: NDArray[np.float64], source: str) -> str:
    """Header and one row per pose: the commanded joints filled in, the measured columns left empty."""
    required, optional = measurement_columns(signature)
    model = signature.kinematics
    measured = [c for c in required + optional if c.startswith(MEASURED_PREFIX)]
    values = joints / _file_units(signature, model.joint_kinds)
    # A 3-D orientation is three angles or none (identify refuses one of three); a tracker's rows
    # name reflectors instead (README, "Six-axis arms and the 3-mPRS").
    angles = ("the three angle columns may be dropped together, or the measured_ columns replaced by "
              "measured_r1_x,...,measured_r3_z for reflectors" if has_orientation(model)
              else "measured_ angle columns may be dropped")
    lines = [f"# measurement template for {signature.serial}: run {source}, measure each pose in",
             f"# {signature.length_unit} and {signature.angle_unit} and fill in the measured_ columns "
             f"({angles}), then: rewriter identify THIS.csv -s START.toml -o OUT.toml",
             ",".join(list(model.joint_names) + measured)]
    lines += [",".join([f"{v:.9g}" for v in row] + [""] * len(measured)) for row in values]
    return "\n".join(lines) + "\n"


def gcode_program(signature: Signature, joints: NDArray[np.float64], template: str) -> str:
    mapping = signature.gcode
    if mapping is None:
        raise InputError(f"{signature.path}: no [gcode] table: write the plan as .dmc or .csv")
    model = signature.kinematics
    if mapping.space == "cartesian":
        names, kinds = model.pose_names, model.pose_kinds
        values = model.forward(signature.nominal, joints)
    else:
        names, kinds = model.joint_names, model.joint_kinds
        values = joints
    missing = [n for n in names if n not in mapping.words]
    if missing:
        raise InputError(f"{signature.path}: [gcode] maps no word to {', '.join(missing)}: "
                         "the program could not command every pose; write .dmc or .csv")
    # G21: lengths in mm whatever the signature's unit; angles in the signature's angle unit (README).
    scales = np.array([signature.angle_scale if k is JointKind.REVOLUTE else 1e-3 for k in kinds])
    lines = ["%", f"(measurement poses for {signature.serial}, planned by rewriter identify --plan)",
             f"(at each M0 measure the pose and fill in its row of {template}, then resume)", "G21 G90"]
    for number, row in enumerate(values / scales, start=1):
        words = " ".join(f"{mapping.words[n]}{v:.6f}" for n, v in zip(names, row, strict=True))
        lines += [f"G0 {words} (pose {number})", "M0"]
    return "\n".join(lines + ["M2", "%"]) + "\n"


def galil_program(signature: Signature, joints: NDArray[np.float64], template: str) -> str:
    per_count = np.array([a.joint_per_count for a in signature.actuators])
    counts = np.round(joints / per_count).astype(np.int64)
    letters = [GALIL_ALIASES.get(a.axis, a.axis) for a in signature.actuators]
    slots = max(ord(c) - ord("A") for c in letters) + 1
    axes = "".join(sorted(letters))
    lines = [f"REM measurement poses for {signature.serial}, planned by rewriter identify --plan",
             f"REM at each pose measure and fill in its row of {template} ({GALIL_WAIT_MS} ms per pose)", "#PLAN"]
    for number, row in enumerate(counts, start=1):
        fields = [""] * slots
        for letter, value in zip(letters, row, strict=True):
            fields[ord(letter) - ord("A")] = str(int(value))
        lines += [f"'pose {number}", f"PA {','.join(fields)};BG {axes};AM {axes}", f"WT {GALIL_WAIT_MS}"]
    return "\n".join(lines + ["EN"]) + "\n"
