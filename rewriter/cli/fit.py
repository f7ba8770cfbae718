"""``rewriter fit sphere|circle|line POINTS.csv``: the 3-mPRS identification fits (Lin et al. eqs. 3-7).

The points are a CSV with a header ``x,y,z`` (``z`` optional for a circle or a
line in the plane) and optionally ``group``: each group is fitted on its own
(one marker's track each), and for lines the angle between consecutive
groups' rails is printed (eq. 6). Numbers in any one length unit; the results
are in the same unit.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from rewriter.errors import InputError
from rewriter.text.files import write_atomically
from rewriter.identify import fits
from rewriter.identify._measurements import read_table

SHAPES = ("sphere", "circle", "line")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "fit", help="least-squares sphere, circle or line through measured points, with residuals",
        description="Fit a sphere (a marker on a limb about its ball joint), a circle (about a revolute joint) "
                    "or a line (a slider along its rail) to points, as the 3-mPRS identification does "
                    "(Lin et al. eqs. 3-7). POINTS.csv has the columns x,y,z (z optional for circle and line) "
                    "and optionally group: each group is fitted on its own, and for lines the angles between "
                    "consecutive groups are printed.")
    parser.add_argument("shape", choices=SHAPES)
    parser.add_argument("points", metavar="POINTS.csv")
    parser.add_argument("--json", metavar="FILE.json", help="write the fits as JSON too")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    required = ("x", "y", "z") if args.shape == "sphere" else ("x", "y")
    optional = ("group",) if args.shape == "sphere" else ("z", "group")
    table = read_table(args.points, required, optional)
    if not len(table):
        raise InputError(f"{args.points}: no points after the header")
    points = table.stack([c for c in ("x", "y", "z") if c in table.columns])
    groups = table.columns.get("group", np.zeros(len(table)))
    results = []
    lines = [f"{args.points}: {len(table)} points, {args.shape}" + (
        f", {len(np.unique(groups))} groups" if "group" in table.columns else "")]
    for group in _ordered(groups):
        chosen = groups == group
        try:
            result = _fit(args.shape, points[chosen])
        except ValueError as error:
            where = f" (group {group:g})" if "group" in table.columns else ""
            raise InputError(f"{args.points}: cannot fit a {args.shape}{where}: {error}") from None
        result["group"] = float(group) if "group" in table.columns else None
        result["points"] = int(np.count_nonzero(chosen))
        results.append(result)
        lines += _text(result, "group" in table.columns)
    if args.shape == "line" and len(results) > 1:
        lines += _angles(results)
    print("\n".join(lines))
    if args.json:
        write_atomically(Path(args.json), (json.dumps({"shape": args.shape, "fits": results}, indent=2)
                                           + "\n").encode("utf-8"))
    return 0


def _ordered(groups: np.ndarray) -> list[float]:
    """The groups in the order they first appear."""
    _, first = np.unique(groups, return_index=True)
    return [float(groups[i]) for i in sorted(first)]


def _statistics(residuals: np.ndarray) -> dict[str, float]:
    return {"rms": float(np.sqrt(np.mean(residuals**2))), "max": float(np.max(np.abs(residuals)))}


def _fit(shape: str, points: np.ndarray) -> dict:
    if shape == "sphere":
        sphere = fits.fit_sphere(points)
        return {"centre": sphere.centre.tolist(), "radius": sphere.radius,
                "residual": _statistics(sphere.residuals), "residuals": sphere.residuals.tolist()}
    if shape == "circle":
        circle = fits.fit_circle(points)
        return {"centre": circle.centre.tolist(), "radius": circle.radius, "normal": circle.normal.tolist(),
                "residual": _statistics(circle.residuals), "out_of_plane": _statistics(circle.out_of_plane),
                "residuals": circle.residuals.tolist()}
    line = fits.fit_line(points)
    return {"point": line.point.tolist(), "direction": line.direction.tolist(),
            "residual": _statistics(line.residuals), "residuals": line.residuals.tolist()}


def _vector(values) -> str:
    return " ".join(f"{axis} {v:.6g}" for axis, v in zip("xyz", values))


def _text(result: dict, grouped: bool) -> list[str]:
    head = f"group {result['group']:g} ({result['points']} points): " if grouped else ""
    residual = result["residual"]
    if "radius" in result:
        lines = [f"{head}centre {_vector(result['centre'])}  radius {result['radius']:.6g}"]
        what = "distance from the sphere" if "normal" not in result else "radial, in the circle's plane"
        lines.append(f"  residual ({what}): rms {residual['rms']:.4g}  max {residual['max']:.4g}")
        if "normal" in result:
            plane = result["out_of_plane"]
            lines.append(f"  plane normal {_vector(result['normal'])}; distance from the plane: "
                         f"rms {plane['rms']:.4g}  max {plane['max']:.4g}")
        return lines
    return [f"{head}through {_vector(result['point'])}  direction {_vector(result['direction'])}",
            f"  residual (distance from the line): rms {residual['rms']:.4g}  max {residual['max']:.4g}"]


def _angles(results: list[dict]) -> list[str]:
    """Eq. 6: the angle between each line and the next (the last with the first, for three rails)."""
    pairs = list(zip(results, results[1:] + results[:1])) if len(results) > 2 else [(results[0], results[1])]
    lines = []
    for a, b in pairs:
        angle = np.degrees(fits.angle_between(a["direction"], b["direction"]))
        a["angle_to_next_deg"] = float(angle)
        lines.append(f"angle between group {a['group']:g} and group {b['group']:g}: {angle:.4f} deg")
    return lines
