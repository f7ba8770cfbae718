"""``rewriter simulate``: where the identified robot lands, before and after rewriting.

Per target: the landing position error as written and rewritten; for a pose
with a 3-D orientation (an arm's tool, the 3-mPRS platform) the orientation
error beside it, the angle of the rotation from the intended orientation to
the landed one (in the signature's angle unit); with ``--input-error E`` the
error joint errors of ±E alone can cause there (the worst corner of the
uncertainty zone at the target's joints on the identified robot, as
``rewriter sensitivity`` computes it over a workspace).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rewriter.cli._common import (
    add_dialect_argument,
    add_unresolved_argument,
    add_path_arguments,
    add_signature_arguments,
    dialect_of,
    internal_errors_name,
    load_signature_cached,
    max_deviation,
    signature_path,
)
from rewriter.text.files import read_program
from rewriter.identify.uncertainty import report_sigmas
from rewriter.pipeline.report import ProgramReport, target_report
from rewriter.pipeline.rewrite import RewriteOptions, TargetReport, rewrite_text
from rewriter.robot.kinematics import has_orientation
from rewriter.robot.signature import Signature
from rewriter.text.source import SourceText
from rewriter.cli.terminal import print_table, wants_rich


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "simulate", help="landing errors of a program on the identified robot, as written and rewritten",
        description="Print, per target and in total, how far the identified robot lands from each "
                    "intended target when it runs the program as written, and after rewriting.")
    parser.add_argument("program", metavar="PROGRAM")
    add_signature_arguments(parser)
    add_unresolved_argument(parser)
    add_path_arguments(parser)
    add_dialect_argument(parser)
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="plain fixed-width text even on a terminal (it always is when piped)")
    parser.add_argument("--plot", metavar="FILE.png|svg", type=_plot_path,
                        help="also write the path and landing-error plots (those of rewriter review)")
    parser.add_argument("--exaggerate", type=_positive, metavar="N", default=None,
                        help="with --plot: multiply the landing errors by N on the path plot (default: chosen)")
    parser.add_argument("--input-error", metavar="E", type=float,
                        help="also print per target the error joint input errors of ±E alone can cause (the "
                             "worst corner of the uncertainty zone, as rewriter sensitivity), E in the "
                             "signature's length unit (prismatic joints) or angle unit (revolute joints)")
    parser.add_argument("--angle-error", metavar="A", type=float,
                        help="with --input-error: the revolute joints' own ±A in the signature's angle unit "
                             "(required when the model has both kinds of joint)")
    parser.set_defaults(func=run)


def _plot_path(text: str) -> Path:
    path = Path(text)
    if path.suffix.lower() not in (".png", ".svg"):
        raise argparse.ArgumentTypeError(f"{text}: the plot is written as .png or .svg")
    return path


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = 0.0
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive number")
    return value


def run(args: argparse.Namespace) -> int:
    if args.plot is not None:
        from rewriter.review import require

        require("simulate --plot", ("matplotlib",))  # before the rewrite: say it at once
    if args.angle_error is not None and args.input_error is None:
        from rewriter.cli.sensitivity import SensitivityError

        raise SensitivityError("--angle-error gives the revolute joints' part of --input-error: give --input-error too")
    signature = load_signature_cached(signature_path(args))
    source = SourceText.from_bytes(read_program(Path(args.program)), args.program)
    # Even for an identity signature, simulate wants the per-target table.
    options = RewriteOptions(unresolved=args.unresolved, identity_shortcut=False, report=True,
                             max_deviation=max_deviation(args, signature), arcs=args.arcs, start=args.start)
    with internal_errors_name(args.program):
        result = rewrite_text(source, dialect_of(args.program, args.dialect), signature, options)
        pose_names = tuple(signature.kinematics.pose_names)
        report = target_report(signature, pose_names, result.targets)
        extra = figures(signature, result.targets, args.input_error, args.angle_error)
        if wants_rich(sys.stdout, args.quiet):
            header, rows, footer = _table_parts(signature, pose_names, report, extra)
            print_table(_title(args.program, signature, report), header, rows, footer,
                        right=[True, False] + [True] * (len(header) - 2))
        else:
            print(simulation_table(args.program, signature, pose_names, report, extra))
    for warning in result.warnings:
        print(warning)
    if args.plot is not None:
        _plot(args, source, signature, result)
    return 0


def _plot(args: argparse.Namespace, source: SourceText, signature: Signature, result) -> None:
    """The review page's two plots, side by side in one file."""
    from rewriter.review import plots
    from rewriter.review.model import geometry, review_of

    shape = geometry(review_of(source, result.dialect, signature, result))
    exaggerate = args.exaggerate if args.exaggerate is not None else plots.auto_exaggeration(shape)
    plots.save_plots(args.plot, shape, exaggerate, signature.length_unit)


@dataclass(frozen=True)
class TargetFigures:
    """Per target, beside the landing position error, in the signature's units (None: not computed)."""

    orientation_before: NDArray[np.float64] | None = None  # angle of the landing's rotation error, as written
    orientation_after: NDArray[np.float64] | None = None  # and rewritten
    input_error: str = ""  # "±E mm" as given
    input_position: NDArray[np.float64] | None = None  # worst-corner position error (NaN: no configuration)
    input_orientation: NDArray[np.float64] | None = None  # and its orientation error


def figures(signature: Signature, targets: tuple[TargetReport, ...], input_error: float | None,
            angle_error: float | None) -> TargetFigures:
    """The orientation errors (for a 3-D orientation) and the input-error figures (with ``--input-error``)."""
    model = signature.kinematics
    out = TargetFigures()
    if not targets:
        return out
    intended = np.array([t.intended for t in targets])
    if has_orientation(model):
        wanted = model.rotations(intended)

        def turn(errors: list[tuple[float, ...]]) -> NDArray[np.float64]:
            # TargetReport's error is landing - intended (SI), so the landing is intended + error.
            return (model.rotations(intended + np.array(errors)) * wanted.inv()).magnitude() / signature.angle_scale

        out = TargetFigures(turn([t.error_before for t in targets]), turn([t.error_after for t in targets]))
    if input_error is None:
        return out
    return _with_input_errors(signature, intended, out, input_error, angle_error)


def _with_input_errors(signature: Signature, intended: NDArray[np.float64], out: TargetFigures,
                       input_error: float, angle_error: float | None) -> TargetFigures:
    """The worst corner of the ±E zone at each target's joints on the identified robot (the rewritten command's)."""
    from rewriter.cli.sensitivity import input_errors
    from rewriter.robot.kinematics.sensitivity import zone_errors

    model, params = signature.kinematics, signature.identified
    errors = input_errors(signature, input_error, angle_error)
    solved = model.inverse(params, intended)
    joints = np.where(np.asarray(solved.converged)[:, None], solved.joints, np.nan)
    zone = zone_errors(model, params, np.nan_to_num(joints), errors)
    missing = ~np.asarray(solved.converged)
    position = np.where(missing, np.nan, zone.position) / signature.length_scale
    orientation = None if zone.orientation is None else np.where(missing, np.nan, zone.orientation) / signature.angle_scale
    kinds = {k.value for k in model.joint_kinds}
    given = ", ".join(([f"±{input_error:g} {signature.length_unit}"] if "prismatic" in kinds else [])
                      + ([f"±{angle_error if angle_error is not None else input_error:g} {signature.angle_unit}"]
                         if "revolute" in kinds else []))
    return TargetFigures(out.orientation_before, out.orientation_after, given, position, orientation)


def simulation_table(path: str, signature: Signature, pose_names: tuple[str, ...], report: ProgramReport,
                     extra: TargetFigures | None = None) -> str:
    """The reviewer's table: per target, intended pose, landing error and path deviation before/after."""
    header, rows, footer = _table_parts(signature, pose_names, report, extra or TargetFigures())
    rows = [header, *rows]
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = [_title(path, signature, report)]
    for number, row in enumerate(rows):
        lines.append("  ".join(cell.rjust(w) if number else cell.ljust(w) for cell, w in zip(row, widths)))
    return "\n".join(lines + footer)


def _title(path: str, signature: Signature, report: ProgramReport) -> str:
    return f"{path} on {signature.serial} ({signature.model}), {len(report.targets)} targets"


def _table_parts(signature: Signature, pose_names: tuple[str, ...], report: ProgramReport,
                 extra: TargetFigures) -> tuple[list[str], list[list[str]], list[str]]:
    """The header, the formatted rows and the summary lines, shared by the plain and the rich table."""
    unit, angle = report.error_unit, signature.angle_unit
    sigmas = report_sigmas(signature, pose_names, report)  # the [uncertainty] propagated; None without one
    columns = _extra_columns(extra, unit, angle)
    header = ["target", "command"] + [f"{n} [{report.units[n]}]" for n in pose_names] + [
        f"error as written [{unit}]", f"error rewritten [{unit}]", *columns[:2],
        *([f"1 sigma rewritten [{unit}]"] if sigmas else []), *columns[2:], f"path as written [{unit}]",
        f"path rewritten [{unit}]", "lines added"]
    rows = []
    for i, t in enumerate(report.targets):
        pose = [f"{t.intended_pose[n]:.4f}" for n in pose_names]
        cells = _extra_cells(extra, i)
        rows.append([f"{t.line}:{t.column}", t.command, *pose,
                     f"{t.error_before:.6f}", f"{t.error_after:.6f}", *cells[:2],
                     *([f"{sigmas[i]:.6f}"] if sigmas else []), *cells[2:],
                     _path(t.path_deviation_before, t.interior), _path(t.path_deviation_after, t.interior),
                     str(t.lines_added) if t.interior != "none" else "-"])
    before, after = report.error_before, report.error_after
    footer = [f"end points as written: max {before.max:.6f}  mean {before.mean:.6f}  "
              f"rms {before.rms:.6f} {unit}",
              f"end points rewritten:  max {after.max:.6f}  mean {after.mean:.6f}  "
              f"rms {after.rms:.6f} {unit}",
              f"path deviation: max {report.path_deviation_before:.6f} {unit} as written, "
              f"{report.path_deviation_after:.6f} {unit} rewritten; {report.lines_added} lines added"]
    footer += _extra_footer(extra, unit, angle)
    if any(t.interior == "none" for t in report.targets):
        footer.append("(-: a rapid or an independent-axis move has no defined path; only its end point counts)")
    return header, rows, footer


def _extra_columns(extra: TargetFigures, unit: str, angle: str) -> list[str]:
    """Headers of the orientation columns (first two) and the input-error ones (after the sigma)."""
    out = []
    if extra.orientation_before is not None:
        out += [f"orientation as written [{angle}]", f"orientation rewritten [{angle}]"]
    if extra.input_position is not None:
        out += [f"{extra.input_error} input: position [{unit}]"]
        if extra.input_orientation is not None:
            out += [f"{extra.input_error} input: orientation [{angle}]"]
    return out


def _extra_cells(extra: TargetFigures, i: int) -> list[str]:
    values = [a[i] for a in (extra.orientation_before, extra.orientation_after, extra.input_position,
                             extra.input_orientation) if a is not None]
    return ["-" if not np.isfinite(v) else f"{v:.6f}" for v in values]


def _extra_footer(extra: TargetFigures, unit: str, angle: str) -> list[str]:
    lines = []
    if extra.orientation_before is not None:
        before, after = extra.orientation_before, extra.orientation_after
        lines.append(f"orientation (angle of the rotation error): max {before.max():.6f}  mean {before.mean():.6f} "
                     f"{angle} as written, max {after.max():.6f}  mean {after.mean():.6f} {angle} rewritten")
    if extra.input_position is not None:
        position = extra.input_position[np.isfinite(extra.input_position)]
        text = (f"input errors {extra.input_error} alone (worst corner of the uncertainty zone at each target): "
                f"position max {position.max():.6f} {unit}" if position.size else
                f"input errors {extra.input_error}: no target has a configuration on the identified robot")
        if extra.input_orientation is not None and position.size:
            text += f", orientation max {np.nanmax(extra.input_orientation):.6f} {angle}"
        lines.append(text)
    return lines


def _path(value: float | None, interior: str) -> str:
    if value is None:
        return "-"
    # "arc kept", "arc linearized", "spline kept", "spline linearized" are shown; a line's is the default.
    return f"{value:.6f}" + (f" ({interior})" if interior not in ("line", "none") else "")
