"""A bed height map from a probe log: ``rewriter signature from-probe``.

The logs read are the ones LinuxCNC and bCNC write: one probed point a line,
``x y z`` first. LinuxCNC's ``(PROBEOPEN file)`` logs each successful straight
probe (``G38.2``) as the nine coordinates ``X Y Z A B C U V W`` (the
``#5061``–``#5069`` results, in the program's coordinate system); bCNC's
exported probe points are ``x y z``. Columns are separated by blanks (or
commas); blank lines and lines starting with ``#``, ``;`` or ``(`` are
skipped, every other line must hold at least three finite numbers.

When the points lie on a grid (every combination of their distinct x and y
positions probed at least once; repeats are averaged), that grid is the map.
Otherwise the heights are fitted on a regular grid over the points' bounding
box with :class:`scipy.interpolate.RBFInterpolator` (thin-plate spline):
it passes through every probed point, is smooth between them, and, unlike
``griddata``'s linear or cubic modes, gives a value at nodes outside the
points' convex hull (the bounding box's corners), which a rectilinear map
needs; those nodes are extrapolated and counted in the report.

The map's error is ``ez = -z``: a bed that is ``z`` higher than the work
zero under the tool leaves the tool ``z`` deeper in it, so the tool must be
commanded ``z`` higher (the autolevel of bCNC, OpenCNCPilot and Candle).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rewriter.errors import InputError, LocatedError, Location

__all__ = ["BedGrid", "ProbeLogError", "bed_grid", "bed_signature_text", "parse_probe_log", "read_probe_log"]

#: Lines that are not points: blank, or a comment as the tools write them.
_COMMENT = re.compile(r"^\s*(?:[#;(].*)?$")
_FIELD = re.compile(r"[^\s,]+")
#: The largest height a bed map holds, in metres (the signature loader's bound on an error).
MAX_HEIGHT = 0.01


class ProbeLogError(LocatedError):
    """A line of a probe log that is not a probed point."""

    kind = "probe log error"


def read_probe_log(path: Path) -> NDArray[np.float64]:
    """The probed points (N, 3) of a log file; see :func:`parse_probe_log`."""
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as error:
        raise InputError(f"{path}: cannot read: {error.strerror or error}") from None
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file (a probe log is lines of x y z)") from None
    return parse_probe_log(text, str(path))


def parse_probe_log(text: str, path: str = "<string>") -> NDArray[np.float64]:
    """The ``x y z`` of every point line, shape (N, 3), in the log's units.

    Raises :class:`ProbeLogError` at the first bad line and column, and
    :class:`~rewriter.errors.InputError` for a log without points.
    """
    points = []
    for number, line in enumerate(text.splitlines(), start=1):
        if _COMMENT.match(line):
            continue
        fields = list(_FIELD.finditer(line))
        values = [_finite(path, number, line, field) for field in fields]
        if len(values) < 3:
            raise ProbeLogError(Location(path, number, len(line) + 1, line),
                                f"has {len(values)} number(s); a probed point is x y z",
                                "LinuxCNC logs X Y Z A B C U V W, bCNC x y z; comments start with # ; or (")
        points.append(values[:3])
    if not points:
        raise InputError(f"{path}: no probed points (expected lines of x y z)")
    return np.array(points, dtype=np.float64)


def _finite(path: str, number: int, line: str, field: re.Match[str]) -> float:
    try:
        value = float(field.group())
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise ProbeLogError(Location(path, number, field.start() + 1, line),
                            f"{field.group()!r} is not a finite number", "a probed point is x y z")
    return value


@dataclass(frozen=True)
class BedGrid:
    """Bed heights on a rectilinear grid, in the log's units.

    Attributes
    ----------
    x, y : arrays, shape (nx,), (ny,)
        Strictly increasing grid lines.
    z : array, shape (ny, nx)
        The height at each node, indexed ``[y][x]`` as the signature is.
    fitted : bool
        False: the points lay on this grid; True: fitted by a thin-plate spline.
    points : int
        Probed points read.
    extrapolated : int
        Nodes outside the points' convex hull (fitted grids only).
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    z: NDArray[np.float64]
    fitted: bool
    points: int
    extrapolated: int = 0


def _clusters(values: NDArray[np.float64], snap: float) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Distinct positions (values within ``snap`` of their neighbour are one) and each value's index."""
    order = np.argsort(values)
    starts = np.concatenate([[True], np.diff(values[order]) > snap])
    label_sorted = np.cumsum(starts) - 1
    labels = np.empty_like(label_sorted)
    labels[order] = label_sorted
    centres = np.bincount(labels, weights=values) / np.bincount(labels)
    # The probe trips within a few digits of the commanded position (X0 logged as -0.000001): a grid line
    # is put on the nearest tenth of ``snap``, which moves it by far less than any map changes over.
    step = snap / 10.0
    return np.round(centres / step) * step + 0.0, labels


def bed_grid(points: NDArray[np.float64], snap: float, nodes: tuple[int, int] | None = None) -> BedGrid:
    """The bed map of probed points (N, 3): their own grid, or a fitted regular one.

    Parameters
    ----------
    points : array, shape (N, 3)
    snap : float
        Positions closer than this (log units) are one grid line (probe
        positions are logged where the probe tripped, within a few digits).
    nodes : (nx, ny), optional
        Fit a regular grid of this many nodes even when the points lie on a grid.
    """
    xs, ix = _clusters(points[:, 0], snap)
    ys, iy = _clusters(points[:, 1], snap)
    counts = np.zeros((ys.size, xs.size))
    np.add.at(counts, (iy, ix), 1.0)
    if nodes is None and xs.size >= 2 and ys.size >= 2 and np.all(counts > 0):
        sums = np.zeros_like(counts)
        np.add.at(sums, (iy, ix), points[:, 2])
        return BedGrid(xs, ys, sums / counts, fitted=False, points=len(points))
    return _fitted(points, snap, nodes)


def _fitted(points: NDArray[np.float64], snap: float, nodes: tuple[int, int] | None) -> BedGrid:
    """A thin-plate spline through the (deduplicated) points, sampled on a regular grid."""
    from scipy.interpolate import RBFInterpolator
    from scipy.spatial import Delaunay, QhullError

    # Repeated probes of one place are averaged: the spline goes through every point, so two
    # different heights at one place would make its system singular.
    keys = np.round(points[:, :2] / snap).astype(np.int64)
    _, where, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.ravel()
    xy = points[where, :2]
    z = np.bincount(inverse, weights=points[:, 2]) / np.bincount(inverse)
    try:
        hull = Delaunay(xy)
    except (QhullError, ValueError):
        raise InputError("the probed points lie on a line (or are fewer than 3): they do not span a bed") from None
    if nodes is None:
        side = max(2, math.ceil(math.sqrt(len(xy))))
        nodes = (side, side)
    gx = np.linspace(xy[:, 0].min(), xy[:, 0].max(), nodes[0])
    gy = np.linspace(xy[:, 1].min(), xy[:, 1].max(), nodes[1])
    mesh = np.stack(np.meshgrid(gx, gy), axis=-1).reshape(-1, 2)  # [y][x] order
    heights = RBFInterpolator(xy, z, kernel="thin_plate_spline")(mesh).reshape(gy.size, gx.size)
    outside = int(np.count_nonzero(hull.find_simplex(mesh) < 0))
    return BedGrid(gx, gy, heights, fitted=True, points=len(points), extrapolated=outside)


def _numbers(values: NDArray[np.float64]) -> str:
    return "[" + ", ".join(f"{float(v):.10g}" for v in values) + "]"


def bed_signature_text(grid: BedGrid, source: str, unit: str, serial: str) -> str:
    """A complete ``grid`` signature (TOML) holding the bed map ``ez = -z``."""
    how = ("fitted on a regular grid by a thin-plate spline (scipy RBFInterpolator)"
           f"; {grid.extrapolated} node(s) outside the probed area are extrapolated") if grid.fitted else \
        "on the grid the points were probed on"
    rows = ",\n    ".join(_numbers(-row + 0.0) for row in grid.z)  # + 0.0: no "-0" in the file
    travel = [(grid.x[0], grid.x[-1]), (grid.y[0], grid.y[-1])]
    depth = 100.0 * 1e-3 / {"mm": 1e-3, "um": 1e-6, "in": 0.0254}[unit]  # 100 mm of z travel either way
    actuators = "".join(
        f'\n[[actuator]]\njoint = "{joint}"\naxis = "{joint.upper()}"\nlead = 1.0\ncounts_per_rev = 1000\n'
        f"travel = [{low:.10g}, {high:.10g}]\n"
        for joint, (low, high) in zip("xyz", [*travel, (-depth, depth)]))
    return f'''# A bed height map made by `rewriter signature from-probe` from {source}:
# {grid.points} probed point(s), {how}.
# The error is ez = -(probed height): where the bed is higher the tool is commanded higher.
# Travel: x and y span the map (outside it a target is an error); z is +-100 mm, edit it to the machine's.
# The drives (lead, counts) matter only to joint-space programs, not to G-code in X Y Z.
schema = "rewriter-signature/1"

[robot]
serial = {json.dumps(serial)}
model = "grid"
description = "Bed height map probed {grid.z.shape[1]} x {grid.z.shape[0]}"
length_unit = "{unit}"
angle_unit = "deg"

[provenance]
method = "rewriter signature from-probe"
probe_log = {json.dumps(Path(source).name)}
points = {grid.points}
grid = "{'fitted (thin-plate spline)' if grid.fitted else 'as probed'}"

[nominal]

[identified.map]
x = {_numbers(grid.x)}
y = {_numbers(grid.y)}
ez = [
    {rows},
]
{actuators}
[gcode]
x = "X"
y = "Y"
z = "Z"
space = "cartesian"
'''
