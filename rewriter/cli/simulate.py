"""``rewriter simulate``: where the identified robot lands, before and after rewriting."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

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
from rewriter.pipeline.rewrite import RewriteOptions, rewrite_text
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
    signature = load_signature_cached(signature_path(args))
    source = SourceText.from_bytes(read_program(Path(args.program)), args.program)
    # Even for an identity signature, simulate wants the per-target table.
    options = RewriteOptions(unresolved=args.unresolved, identity_shortcut=False, report=True,
                             max_deviation=max_deviation(args, signature), arcs=args.arcs, start=args.start)
    with internal_errors_name(args.program):
        result = rewrite_text(source, dialect_of(args.program, args.dialect), signature, options)
        pose_names = tuple(signature.kinematics.pose_names)
        report = target_report(signature, pose_names, result.targets)
        if wants_rich(sys.stdout, args.quiet):
            header, rows, footer = _table_parts(signature, pose_names, report)
            print_table(_title(args.program, signature, report), header, rows, footer,
                        right=[True, False] + [True] * (len(header) - 2))
        else:
            print(simulation_table(args.program, signature, pose_names, report))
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


def simulation_table(path: str, signature: Signature, pose_names: tuple[str, ...], report: ProgramReport) -> str:
    """The reviewer's table: per target, intended pose, landing error and path deviation before/after."""
    header, rows, footer = _table_parts(signature, pose_names, report)
    rows = [header, *rows]
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = [_title(path, signature, report)]
    for number, row in enumerate(rows):
        lines.append("  ".join(cell.rjust(w) if number else cell.ljust(w) for cell, w in zip(row, widths)))
    return "\n".join(lines + footer)


def _title(path: str, signature: Signature, report: ProgramReport) -> str:
    return f"{path} on {signature.serial} ({signature.model}), {len(report.targets)} targets"


def _table_parts(signature: Signature, pose_names: tuple[str, ...], report: ProgramReport) -> tuple[list[str], list[list[str]], list[str]]:
    """The header, the formatted rows and the summary lines, shared by the plain and the rich table."""
    unit = report.error_unit
    sigmas = report_sigmas(signature, pose_names, report)  # the [uncertainty] propagated; None without one
    header = ["target", "command"] + [f"{n} [{report.units[n]}]" for n in pose_names] + [
        f"error as written [{unit}]", f"error rewritten [{unit}]",
        *([f"1 sigma rewritten [{unit}]"] if sigmas else []), f"path as written [{unit}]",
        f"path rewritten [{unit}]", "lines added"]
    rows = []
    for i, t in enumerate(report.targets):
        pose = [f"{t.intended_pose[n]:.4f}" for n in pose_names]
        rows.append([f"{t.line}:{t.column}", t.command, *pose,
                     f"{t.error_before:.6f}", f"{t.error_after:.6f}", *([f"{sigmas[i]:.6f}"] if sigmas else []),
                     _path(t.path_deviation_before, t.interior), _path(t.path_deviation_after, t.interior),
                     str(t.lines_added) if t.interior != "none" else "-"])
    before, after = report.error_before, report.error_after
    footer = [f"end points as written: max {before.max:.6f}  mean {before.mean:.6f}  "
              f"rms {before.rms:.6f} {unit}",
              f"end points rewritten:  max {after.max:.6f}  mean {after.mean:.6f}  "
              f"rms {after.rms:.6f} {unit}",
              f"path deviation: max {report.path_deviation_before:.6f} {unit} as written, "
              f"{report.path_deviation_after:.6f} {unit} rewritten; {report.lines_added} lines added"]
    if any(t.interior == "none" for t in report.targets):
        footer.append("(-: a rapid or an independent-axis move has no defined path; only its end point counts)")
    return header, rows, footer


def _path(value: float | None, interior: str) -> str:
    if value is None:
        return "-"
    return f"{value:.6f}" + (" (arc kept)" if interior == "arc kept" else
                             " (arc linearized)" if interior == "arc linearized" else "")
