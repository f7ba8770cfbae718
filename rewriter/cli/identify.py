"""``rewriter identify MEASUREMENTS.csv -s START.toml -o IDENTIFIED.toml``: a signature from measured poses."""

from __future__ import annotations

import argparse
from pathlib import Path


from rewriter.errors import RewriterError
from rewriter.text.files import write_atomically
from rewriter.robot.signature import Signature, load_signature


class UsageError(RewriterError):
    exit_code = 2


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "identify", help="identify a robot's signature from measured poses (least squares, with uncertainty)",
        description="Fit the start signature's geometric parameters and lead errors to measured poses. "
                    "The CSV names the joints as commanded (as 'signature show' lists them) and the measured "
                    "pose as measured_<component>, in the signature's units; for an arm or the 3-mPRS "
                    "also laser-tracker rows, the reflectors on the tool as measured_r1_x,...,measured_r3_z "
                    "(their tool-frame positions are identified too). Parameters the rows cannot "
                    "identify are named and left at their start values.")
    parser.add_argument("measurements", metavar="MEASUREMENTS.csv", nargs="?")
    parser.add_argument("-s", "--signature", required=True, metavar="START.toml",
                        help="the start signature (nominal values, drives, travels); its layout is kept")
    parser.add_argument("-o", "--output", required=True, metavar="IDENTIFIED.toml",
                        help="the identified signature; with --plan: POSES.ngc, POSES.dmc or POSES.csv")
    parser.add_argument("--plan", type=int, metavar="N",
                        help="instead of identifying, choose N poses that maximise the observability index O1 "
                             "(D-optimality) and write them as a measurement program plus a CSV template")
    parser.add_argument("--free", metavar="NAMES",
                        help="comma-separated parameters to fit (e.g. s,d1,d3,rho1.lead_error); "
                             "default: every parameter the rows can identify")
    parser.add_argument("--frame", choices=["robot", "free"], default="robot",
                        help="robot: the measurements are in the robot's frame (default); free: identify the "
                             "instrument's rigid transform with the parameters")
    parser.add_argument("--report", metavar="FILE.json", help="write parameters, std, correlations, residuals")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # The fit needs scipy.optimize: imported here, so that no other command's start-up pays for it.
    from rewriter.identify import IdentificationError, ParameterSpace, identify, problem_from_file
    from rewriter.identify._output import dump_report, report, write_signature

    signature = load_signature(args.signature)
    if args.plan is not None:
        return run_plan(args, signature)
    if args.measurements is None:
        raise UsageError("identify needs MEASUREMENTS.csv (or --plan N to choose the poses to measure)")
    space = ParameterSpace.of(signature)
    free = _free(args.free, space.names)
    problem, table = problem_from_file(signature, args.measurements, args.frame == "free")
    try:
        fit = identify(problem, free)
    except IdentificationError as error:
        raise IdentificationError(f"{args.measurements}: {error}") from None
    write_signature(args.signature, fit, args.output, args.measurements)
    data = report(fit, args.measurements, table.lines)
    if args.report:
        dump_report(data, args.report)
    print(summary(data, signature.length_unit))
    return 0


def run_plan(args: argparse.Namespace, signature: Signature) -> int:
    """``--plan N``: the poses, the program in the output's dialect, the CSV template beside it."""
    from rewriter.identify import ParameterSpace
    from rewriter.identify._output import dump_report
    from rewriter.identify._program import csv_template, galil_program, gcode_program, whole_counts
    from rewriter.identify.plan import plan_poses

    if args.measurements is not None:
        raise UsageError("--plan chooses poses: it takes no MEASUREMENTS.csv")
    space = ParameterSpace.of(signature)
    rows_per_pose = len(signature.kinematics.pose_names)
    if args.plan * rows_per_pose <= len(space.names) + (3 if args.frame == "free" else 0) or args.plan > 1000:
        raise UsageError(f"--plan {args.plan}: choose between {len(space.names) // rows_per_pose + 2} and 1000 poses "
                         f"for {len(space.names)} parameters")
    output = Path(args.output)
    suffix = output.suffix.lower()
    if suffix not in (".csv", ".dmc", *_GCODE_SUFFIXES):
        raise UsageError(f"--plan writes .csv, .dmc or a G-code file ({', '.join(_GCODE_SUFFIXES)}), not {output.name}")
    plan = plan_poses(signature, args.plan, frame_free=args.frame == "free")
    joints = whole_counts(signature, plan.joints)
    template = output.with_suffix(".csv")
    if suffix == ".dmc":
        write_atomically(output, galil_program(signature, joints, template.name).encode("utf-8"))
    elif suffix != ".csv":
        write_atomically(output, gcode_program(signature, joints, template.name).encode("utf-8"))
    write_atomically(template, csv_template(signature, joints, output.name).encode("utf-8"))
    indices = "  ".join(f"{k} {v:.4g} (random {plan.random_indices[k]:.4g})" for k, v in plan.indices.items())
    print(f"{args.plan} poses for {len(plan.parameters)} parameters, chosen to maximise O1 (D-optimality)")
    print(f"observability (Tan et al. eqs. 12-15, scaled Jacobian): {indices}")
    print(f"wrote {output}" + ("" if suffix == ".csv" else f" and {template}"))
    if args.report:
        dump_report({"poses": args.plan, "maximised": "O1", "parameters": list(plan.parameters),
                     "observability": plan.indices, "random_set_observability": plan.random_indices}, args.report)
    return 0


_GCODE_SUFFIXES = (".ngc", ".nc", ".gcode", ".tap", ".cnc")


def _free(text: str | None, names: tuple[str, ...]) -> list[str] | None:
    if text is None:
        return None
    chosen = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in chosen if n not in names]
    if unknown or not chosen:
        raise UsageError(f"--free: unknown parameter(s) {', '.join(unknown) or '(none given)'}; "
                         f"this signature has {', '.join(names)}")
    return list(dict.fromkeys(chosen))


def summary(data: dict, length_unit: str) -> str:
    """The table printed after a fit."""
    lines = [f"{data['measurements']}: {data['rows']} rows, frame {data['frame']}",
             f"{'parameter':<16} {'start':>16} {'identified':>16} {'1 sigma':>12}  unit"]
    for p in data["parameters"]:
        std = f"{p['std']:.3g}" if p["std"] is not None else "not fitted"
        lines.append(f"{p['name']:<16} {p['start']:>16.10g} {p['identified']:>16.10g} {std:>12}  {p['unit']}")
    for d in data["not_identifiable"]:
        lines.append(f"not identifiable: {d['message']}")
    for c in data["correlations"]:
        lines.append(f"correlated: {c['a']} and {c['b']} ({c['correlation']:+.3f})")
    before, after = data["before"], data["after"]
    lines.append(f"position residual: rms {before['residual_rms']:.6g} -> {after['residual_rms']:.6g} {length_unit}, "
                 f"max {before['residual_max']:.6g} -> {after['residual_max']:.6g} {length_unit}")
    if "residual_rms_angle" in after:
        lines.append(f"angle residual: rms {before['residual_rms_angle']:.6g} -> {after['residual_rms_angle']:.6g}, "
                     f"max {before['residual_max_angle']:.6g} -> {after['residual_max_angle']:.6g}")
    noise = ", ".join(f"{k.replace('_', ' ')} {v:.3g}" for k, v in data["noise"].items())
    lines.append(f"noise estimated from the residuals (1 sigma): {noise}")
    return "\n".join(lines)


__all__ = ["register", "run", "summary"]
