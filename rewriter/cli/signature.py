"""``rewriter signature show|check SIG``: print or validate a robot signature."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from rewriter.cli import from_probe
from rewriter.robot.drive import Actuator
from rewriter.robot.kinematics import JointKind, Table
from rewriter.robot.signature import Signature, load_signature


def register(subparsers: Any) -> None:
    """Add the ``signature`` parser with its ``show`` and ``check`` sub-commands."""
    parser = subparsers.add_parser(
        "signature",
        help="show or check a robot signature file",
        description="Show or validate a robot signature (TOML, schema rewriter-signature/1). "
        "Exit code 3 means the file is invalid.",
    )
    commands = parser.add_subparsers(dest="signature_command", metavar="ACTION", required=True)
    show = commands.add_parser("show", help="print nominal vs identified parameters, actuators and the hash")
    show.add_argument("signature", metavar="SIG", help="the signature file")
    show.set_defaults(func=run_show)
    check = commands.add_parser("check", help="validate the file only")
    check.add_argument("signature", metavar="SIG", help="the signature file")
    check.set_defaults(func=run_check)
    from_probe.register(commands)


def run_check(args: argparse.Namespace) -> int:
    """Validate; a bad file raises :class:`~rewriter.errors.SignatureError` (exit code 3)."""
    signature = load_signature(args.signature)
    print(f"{args.signature}: ok (hash {signature.hash})")
    return 0


def run_show(args: argparse.Namespace) -> int:
    """Print the signature as readable tables."""
    print(render(load_signature(args.signature)))
    return 0


def render(signature: Signature) -> str:
    """The text ``signature show`` prints."""
    model = signature.kinematics
    lines = [
        f"signature    {signature.path}",
        f"serial       {signature.serial}",
        f"model        {signature.model} (joints {' '.join(model.joint_names)}; pose {' '.join(model.pose_names)})",
        f"description  {signature.description}",
        f"units        length {signature.length_unit}, angle {signature.angle_unit}",
        f"hash         {signature.hash}",
        f"identity     {'yes: rewriting with it changes nothing' if signature.is_identity else 'no'}",
        "",
        "provenance",
        *(f"  {key:<12} {value}" for key, value in signature.provenance.items()),
        "",
        *_parameter_table(signature),
        "",
        *_actuator_table(signature),
    ]
    if signature.gcode is not None:
        words = ", ".join(f"{name} -> {word}" for name, word in signature.gcode.words.items())
        lines += ["", f"gcode        {signature.gcode.space}: {words}"]
    if signature.mission is not None:  # [mavlink] and [site]: how missions map onto the pose
        from rewriter.dialects.mavlink.show import mission_lines

        lines += ["", *mission_lines(signature.mission)]
    return "\n".join(lines)


def _number(value: float) -> str:
    # 12 significant digits show the file's numbers back after the SI round trip.
    return f"{value:.12g}"


def _parameter_units(signature: Signature) -> dict[str, tuple[str, float]]:
    """Display unit and its SI scale per parameter-vector entry and table."""
    units: dict[str, tuple[str, float]] = {}
    length = (signature.length_unit, signature.length_scale)
    angle = (signature.angle_unit, signature.angle_scale)
    for key in signature.kinematics.parameter_keys:
        if key.kind.startswith("table"):
            units[key.name] = length
        units.update({entry: angle if kind == "angle" else length for entry, kind in key.entries()})
    return units


def _parameter_table(signature: Signature) -> list[str]:
    units = _parameter_units(signature)
    nominal, identified = signature.nominal, signature.identified
    names = nominal.vector_names
    rows = [f"{'parameter':<12} {'nominal':>16} {'identified':>16} {'difference':>14}  unit"]
    for name in names:
        unit, scale = units[name]
        a, b = getattr(nominal, name) / scale, getattr(identified, name) / scale
        rows.append(f"{name:<12} {_number(a):>16} {_number(b):>16} {(b - a):>+14.6g}  {unit}")
    for key in signature.kinematics.parameter_keys:
        if key.kind == "map":  # a grid model's error map: extent, nodes, largest error
            rows += [f"{f'{key.name} ({side})':<16} {_map_summary(getattr(params, key.name), signature)}"
                     for side, params in (("nominal", nominal), ("identified", identified))]
        if key.kind.startswith("table"):
            rows.append(f"{key.name:<12} {_table_summary(getattr(nominal, key.name), signature, key.kind):>16} "
                        f"{_table_summary(getattr(identified, key.name), signature, key.kind):>16}")
    return rows


def _map_summary(error_map: Any, signature: Signature) -> str:
    if error_map is None:
        return "none"
    return error_map.describe(signature.length_scale, signature.length_unit)


def _table_summary(table: Table | None, signature: Signature, kind: str) -> str:
    if table is None:
        return "none"
    scale = signature.angle_scale if kind == "table_by_angle" else signature.length_scale
    peak = np.max(np.abs(table.error)) / signature.length_scale
    span = f"[{_number(table.at[0] / scale)}, {_number(table.at[-1] / scale)}]"
    return f"{table.at.size} pts, max {peak:.3g} {signature.length_unit} over {span}"


def _actuator_table(signature: Signature) -> list[str]:
    rows = [f"{'joint':<6} {'axis':<4} {'lead':>10} {'counts/rev':>11} {'lead error':>11} {'travel':>22}  tables"]
    for actuator, kind in zip(signature.actuators, signature.kinematics.joint_kinds, strict=True):
        unit, scale = (
            (signature.angle_unit, signature.angle_scale)
            if kind is JointKind.REVOLUTE
            else (signature.length_unit, signature.length_scale)
        )
        travel = f"[{_number(actuator.travel[0] / scale)}, {_number(actuator.travel[1] / scale)}] {unit}"
        rows.append(
            f"{actuator.joint:<6} {actuator.axis:<4} {_number(actuator.lead / scale):>10} "
            f"{actuator.counts_per_rev:>11} {actuator.lead_error:>11.4g} {travel:>22}  {_tables(actuator)}"
        )
    return rows


def _tables(actuator: Actuator) -> str:
    tables = (("error_table", actuator.error_table), ("error_table_reverse", actuator.error_table_reverse))
    present = [f"{name} ({table.at.size} pts)" for name, table in tables if table is not None]
    return ", ".join(present) or "none"
