"""``rewriter identify MEASUREMENTS.csv -s START.toml -o IDENTIFIED.toml``: a signature from measured poses."""

from __future__ import annotations

import argparse


from rewriter.errors import RewriterError
from rewriter.identify import IdentificationError, ParameterSpace, identify, problem_from_file
from rewriter.identify._output import dump_report, report, write_signature
from rewriter.signature import load_signature


class UsageError(RewriterError):
    exit_code = 2


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "identify", help="identify a robot's signature from measured poses (least squares, with uncertainty)",
        description="Fit the start signature's geometric parameters and lead errors to measured poses. "
                    "The CSV names the joints as commanded (as 'signature show' lists them) and the measured "
                    "pose as measured_<component>, in the signature's units. Parameters the rows cannot "
                    "identify are named and left at their start values.")
    parser.add_argument("measurements", metavar="MEASUREMENTS.csv")
    parser.add_argument("-s", "--signature", required=True, metavar="START.toml",
                        help="the start signature (nominal values, drives, travels); its layout is kept")
    parser.add_argument("-o", "--output", required=True, metavar="IDENTIFIED.toml")
    parser.add_argument("--free", metavar="NAMES",
                        help="comma-separated parameters to fit (e.g. s,d1,d3,rho1.lead_error); "
                             "default: every parameter the rows can identify")
    parser.add_argument("--frame", choices=["robot", "free"], default="robot",
                        help="robot: the measurements are in the robot's frame (default); free: identify the "
                             "instrument's rigid transform with the parameters")
    parser.add_argument("--report", metavar="FILE.json", help="write parameters, std, correlations, residuals")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    signature = load_signature(args.signature)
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
