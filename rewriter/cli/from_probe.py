"""``rewriter signature from-probe PROBE.txt -o MAP.toml``: a bed height map from a probe log."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from rewriter.errors import InputError, UsageError
from rewriter.text.files import write_atomically
from rewriter.robot.signature import LENGTH_UNITS, parse_signature
from rewriter.robot.signature._probe import MAX_HEIGHT, bed_grid, bed_signature_text, read_probe_log


def register(commands: Any) -> None:
    """Add ``from-probe`` to the ``signature`` sub-commands."""
    parser = commands.add_parser(
        "from-probe", help="make a bed height map signature (grid model) from a probe log",
        description="Read a probe log (LinuxCNC PROBEOPEN: X Y Z A B C U V W per line; bCNC: x y z) and write "
                    "a grid signature whose map is the bed's height (ez = -z). Points on a grid give that grid; "
                    "scattered points are fitted on a regular grid by a thin-plate spline.")
    parser.add_argument("probe_log", metavar="PROBE.txt", help="the probe log")
    parser.add_argument("-o", "--output", required=True, metavar="MAP.toml", help="the signature to write")
    parser.add_argument("--length-unit", choices=tuple(LENGTH_UNITS), default="mm",
                        help="the log's length unit, and the signature's (default mm)")
    parser.add_argument("--serial", default="BED-MAP", help="the signature's serial (default BED-MAP)")
    parser.add_argument("--snap", type=float, default=None, metavar="D",
                        help="positions closer than D are one grid line (default 0.01 mm, in the log's unit)")
    parser.add_argument("--nodes", metavar="NX,NY", default=None,
                        help="fit a regular grid of NX by NY nodes (default: the probed grid, or about "
                             "sqrt(points) a side for scattered points)")
    parser.set_defaults(func=run_from_probe)


def run_from_probe(args: argparse.Namespace) -> int:
    """Read, grid, check by loading, write atomically; print one summary line."""
    unit = args.length_unit
    snap = args.snap if args.snap is not None else 1e-5 / LENGTH_UNITS[unit]
    if not snap > 0:
        raise UsageError(f"--snap must be positive, not {args.snap}")
    path = Path(args.probe_log)
    points = read_probe_log(path)
    grid = bed_grid(points, snap, _nodes(args.nodes))
    peak = float(np.max(np.abs(grid.z)))
    limit = MAX_HEIGHT / LENGTH_UNITS[unit]
    if not peak <= limit:
        raise InputError(f"{path}: probed heights reach {peak:g} {unit}; a bed map holds at most {limit:g} "
                         f"{unit}: probe in the work coordinates, with Z0 touched off on the bed")
    text = bed_signature_text(grid, str(path), unit, args.serial)
    parse_signature(text, args.output)  # the file must load: a SignatureError (exit 3) if not
    write_atomically(Path(args.output), text.encode("utf-8"))
    how = f"fitted on {grid.x.size} x {grid.y.size} nodes" if grid.fitted else \
        f"on their {grid.x.size} x {grid.y.size} grid"
    extra = f", {grid.extrapolated} node(s) extrapolated beyond the probed area" if grid.extrapolated else ""
    print(f"{path}: {grid.points} points {how} (x {grid.x[0]:g}..{grid.x[-1]:g}, y {grid.y[0]:g}..{grid.y[-1]:g} "
          f"{unit}); heights {grid.z.min():g}..{grid.z.max():g} {unit}{extra} -> {args.output}")
    return 0


def _nodes(text: str | None) -> tuple[int, int] | None:
    if text is None:
        return None
    try:
        nx, ny = (int(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"--nodes takes NX,NY (two whole numbers), not {text!r}") from None
    if nx < 2 or ny < 2 or nx * ny > 1_000_000:
        raise UsageError(f"--nodes {text}: each side needs at least 2 nodes, and at most 1,000,000 in all")
    return nx, ny
