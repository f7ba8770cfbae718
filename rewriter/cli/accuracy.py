"""``rewriter accuracy MEASUREMENTS.csv [AFTER.csv] -s SIG.toml``: ISO 9283 AP and RP per pose."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rewriter.text.files import write_atomically
from rewriter.identify.accuracy import PoseAccuracy, accuracy, read_accuracy_file
from rewriter.robot.kinematics import JointKind
from rewriter.robot.signature import Signature, load_signature


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "accuracy", help="ISO 9283 pose accuracy (AP) and repeatability (RP) from repeated measurements",
        description="Group the rows by commanded pose (target_<component> columns, or the joints as commanded) "
                    "and print AP and RP per pose and overall (Bonev et al. eqs. 7-10). With a second file, "
                    "before and after side by side, matched by commanded pose.")
    parser.add_argument("measurements", metavar="MEASUREMENTS.csv")
    parser.add_argument("after", metavar="AFTER.csv", nargs="?", help="the same poses measured after a rewrite")
    parser.add_argument("-s", "--signature", required=True, metavar="SIG.toml", help="for the model and units")
    parser.add_argument("--json", metavar="FILE.json", help="write the figures as JSON too")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    signature = load_signature(args.signature)
    results = {"before" if args.after else "measured": _figures(signature, args.measurements)}
    if args.after:
        results["after"] = _figures(signature, args.after)
    print(table(signature, results))
    if args.json:
        data = {k: [vars(p) for p in v] for k, v in results.items()}
        write_atomically(Path(args.json), (json.dumps(data, indent=2) + "\n").encode("utf-8"))
    return 0


def _figures(signature: Signature, path: str) -> list[PoseAccuracy]:
    commanded, measured, _ = read_accuracy_file(signature, path)
    return accuracy(signature, commanded, measured)


def table(signature: Signature, results: dict[str, list[PoseAccuracy]]) -> str:
    """Per pose: commanded pose, rows, AP, RP (and the angle's) for each file; then the worst of each."""
    model = signature.kinematics
    lu, au = signature.length_unit, signature.angle_unit
    has_angle = any(p.rp_angle is not None or any(
        v == v for v, k in zip(p.ap_components, model.pose_kinds, strict=True) if k is JointKind.REVOLUTE)
        for ps in results.values() for p in ps)
    header = [f"{n} [{au if k is JointKind.REVOLUTE else lu}]" for n, k in zip(model.pose_names, model.pose_kinds,
                                                                              strict=True)]
    for label in results:
        header += [f"{label} n", f"AP [{lu}]", f"RP [{lu}]"] + ([f"AP angle [{au}]", f"RP angle [{au}]"]
                                                                  if has_angle else [])
    keyed = {label: {tuple(round(v, 6) for v in p.commanded): p for p in ps} for label, ps in results.items()}
    order = list(dict.fromkeys(k for ps in keyed.values() for k in ps))
    rows = [header]
    angle_index = [i for i, k in enumerate(model.pose_kinds) if k is JointKind.REVOLUTE]
    for key in order:
        row = [f"{v:.4f}" for v in key]
        for label in results:
            p = keyed[label].get(key)
            if p is None:
                row += ["-"] * (5 if has_angle else 3)
                continue
            row += [str(p.rows), f"{p.ap:.6f}", _maybe(p.rp)]
            if has_angle:
                row += [_maybe(p.ap_components[angle_index[0]] if angle_index else None), _maybe(p.rp_angle)]
        rows.append(row)
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    for label, ps in results.items():
        rps = [p.rp for p in ps if p.rp is not None]
        lines.append(f"{label}: {len(ps)} poses, AP max {max(p.ap for p in ps):.6f} mean "
                     f"{sum(p.ap for p in ps) / len(ps):.6f} {lu}; RP max {_maybe(max(rps) if rps else None)} {lu}")
    return "\n".join(lines)


def _maybe(value: float | None) -> str:
    return "-" if value is None or value != value else f"{value:.6f}"
