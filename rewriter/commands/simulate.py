"""``rewriter simulate``: where the identified robot lands, before and after rewriting."""

from __future__ import annotations

import argparse
from pathlib import Path

from rewriter.commands._common import (
    add_dialect_argument,
    add_path_arguments,
    add_signature_arguments,
    dialect_of,
    internal_errors_name,
    load_signature_cached,
    max_deviation,
    signature_path,
)
from rewriter.files import read_program
from rewriter.report import target_report
from rewriter.rewrite import RewriteOptions, rewrite_text
from rewriter.signature import Signature
from rewriter.source import SourceText


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "simulate", help="landing errors of a program on the identified robot, as written and rewritten",
        description="Print, per target and in total, how far the identified robot lands from each "
                    "intended target when it runs the program as written, and after rewriting.")
    parser.add_argument("program", metavar="PROGRAM")
    add_signature_arguments(parser)
    parser.add_argument("--unresolved", choices=["error", "warn"], default="error")
    add_path_arguments(parser)
    add_dialect_argument(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    signature = load_signature_cached(signature_path(args))
    source = SourceText.from_bytes(read_program(Path(args.program)), args.program)
    # Even for an identity signature, simulate wants the per-target table.
    options = RewriteOptions(unresolved=args.unresolved, identity_shortcut=False, report=True,
                             max_deviation=max_deviation(args, signature), arcs=args.arcs)
    with internal_errors_name(args.program):
        result = rewrite_text(source, dialect_of(args.program, args.dialect), signature, options)
        pose_names = tuple(signature.kinematics.pose_names)
        table = simulation_table(args.program, signature, pose_names,
                                 target_report(signature, pose_names, result.targets))
    print(table)
    for warning in result.warnings:
        print(warning)
    return 0


def simulation_table(path: str, signature: Signature, pose_names: tuple[str, ...], report: dict) -> str:
    """The reviewer's table: per target, intended pose, landing error and path deviation before/after."""
    unit = report["error_unit"]
    header = ["target", "command"] + [f"{n} [{report['units'][n]}]" for n in pose_names] + [
        f"error as written [{unit}]", f"error rewritten [{unit}]", f"path as written [{unit}]",
        f"path rewritten [{unit}]", "lines added"]
    rows = [header]
    for t in report["targets"]:
        pose = [f"{t['intended_pose'][n]:.4f}" for n in pose_names]
        rows.append([f"{t['line']}:{t['column']}", t["command"], *pose,
                     f"{t['error_before']:.6f}", f"{t['error_after']:.6f}",
                     _path(t["path_deviation_before"], t["interior"]), _path(t["path_deviation_after"], t["interior"]),
                     str(t["lines_added"]) if t["interior"] != "none" else "-"])
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = [f"{path} on {signature.serial} ({signature.model}), {len(report['targets'])} targets"]
    for number, row in enumerate(rows):
        lines.append("  ".join(cell.rjust(w) if number else cell.ljust(w) for cell, w in zip(row, widths)))
    before, after = report["error_before"], report["error_after"]
    lines.append(f"end points as written: max {before['max']:.6f}  mean {before['mean']:.6f}  "
                 f"rms {before['rms']:.6f} {unit}")
    lines.append(f"end points rewritten:  max {after['max']:.6f}  mean {after['mean']:.6f}  "
                 f"rms {after['rms']:.6f} {unit}")
    lines.append(f"path deviation: max {report['path_deviation_before']:.6f} {unit} as written, "
                 f"{report['path_deviation_after']:.6f} {unit} rewritten; {report['lines_added']} lines added")
    if any(t["interior"] == "none" for t in report["targets"]):
        lines.append("(-: a rapid or an independent-axis move has no defined path; only its end point counts)")
    return "\n".join(lines)


def _path(value: float | None, interior: str) -> str:
    if value is None:
        return "-"
    return f"{value:.6f}" + (" (arc kept)" if interior == "arc kept" else
                             " (arc linearized)" if interior == "arc linearized" else "")
