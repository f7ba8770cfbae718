"""G-code splines (G5 cubic, G5.1 quadratic, G5.2/G5.3 NURBS): their control words, kept or linearized.

What the words mean is LinuxCNC's (``interp_convert.cc`` ``convert_spline``
and ``convert_nurbs``, ``g-code.adoc`` G5, G5.1, G5.2): a G5 is the cubic
Bézier from the current point through ``start + (I, J)`` and ``end + (P, Q)``
to its end; a G5 without I J takes ``-(P, Q)`` of the G5 before it; a G5.1
is the quadratic Bézier through ``start + (I, J)``. A G5.2 block is a NURBS
whose first control point is the current point and whose others are its
lines' X Y with weight P; G5.3 runs it. Its knots are
``nurbs_G5_knot_vector_creator`` (``nurbs_additional_functions.cc``): the
order's worth of zeros, then 1, 2, ... up to ``n - k + 2`` repeated, a
clamped uniform vector (n + 1 control points, order k).

How a spline is compensated:

* every end point (and every G5.2 control point) is a target like any other;
* an AFFINE correction maps a Bézier or a NURBS exactly by mapping its
  control points (affine invariance; weights unchanged): the offsets I J P Q
  go through its linear part, and the G5.2 control points through the whole
  map, which is what the target correction already does;
* otherwise (PreXYT, XYΘ, arms) a G5/G5.1 keeps its shape to first order:
  each offset goes through the correction's Jacobian where it is measured
  from (the start for I J, the end for P Q), so the corrected curve leaves
  and arrives in the corrected directions. The real path (the written curve,
  run on the identified model) is then checked against ``--max-deviation``
  like an arc's, and a curve that fails, or that the correction would lift
  out of the XY plane, becomes G1 chords on the intended curve (tagged like a
  linearized arc, so ``--undo`` restores the line);
* a G5.2 block on a non-affine signature is refused: its control points are
  not on the curve, so mapping them through a non-linear correction has no
  first-order argument, and writing a whole block out as chords is not done.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import comb

import numpy as np

from rewriter.errors import LocatedError, UnsupportedConstruct
from rewriter.ir import Program
from rewriter.pipeline.affine import AffineCorrection, affine_correction
from rewriter.pipeline.binding import Binding
from rewriter.pipeline.interior import Interior, PathMaps
from rewriter.pipeline.options import ArcMode
from rewriter.pipeline.track import Point
from rewriter.robot.path import MAX_DEPTH
from rewriter.robot.signature import Signature
from rewriter.text.numbers import quantize

#: Points per curve (or per chord) at which a path is compared with the intended one.
SAMPLES = 33
#: The program-unit step of the Jacobian's central differences: small next to any curve, large next to the
#: float rounding of corrected values (a few 1e-13 at program magnitudes).
_STEP = 1e-3


@dataclass
class SplineInterior(Interior):
    """What the rewrite commands for one G5/G5.1: the curve kept with new control words, or chords.

    ``offsets`` are the new values (program units, unquantised) of the
    control words, by letter, I J always (a line may lack them: the
    planner writes them only where they are needed).
    """

    keep: bool = True
    offsets: dict[str, float] = field(default_factory=dict)
    deviation_after: float = 0.0  # SI: the kept curve (or its chords) on the identified robot
    why: str = ""  # why it was linearized


def bezier(control: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Points (len(u), n) of the Bézier curve with control points (m, n) at parameters u in [0, 1]."""
    degree = len(control) - 1
    u = np.asarray(u, dtype=float)[:, None]
    basis = [comb(degree, i) * u**i * (1 - u) ** (degree - i) for i in range(degree + 1)]
    return sum(b * c for b, c in zip(basis, control))


def control_polygon(point: Point) -> np.ndarray:
    """The intended (nominal) control points of a G5/G5.1, all robot coordinates: start, controls, end.

    The curve stays in the XY plane, so the other coordinates are the start's.
    """
    plane = list(point.spline.plane)
    rows = [point.start]
    for control in point.spline.controls:
        row = point.start.copy()
        row[plane] = control
        rows.append(row)
    return np.array(rows + [point.nominal], dtype=float)


def plan_splines(program: Program, points: list[Point], binding: Binding, signature: Signature,
                 tolerance: float | None, arcs: ArcMode, undo: bool = False,
                 ) -> tuple[dict[int, SplineInterior], list[tuple[int, LocatedError | None]]]:
    """The interior of every G5/G5.1 target by point index, and the spline targets the rewrite refuses.

    A refusal comes with its point index, so that ``--unresolved warn`` can leave that statement as written;
    the later control points of a refused NURBS block come with ``None`` (one error a block is enough).
    """
    maps = PathMaps(binding, signature, undo=undo)
    affine: dict[str | None, AffineCorrection | None] = {}  # per unit system
    interiors: dict[int, SplineInterior] = {}
    refused: list[tuple[int, LocatedError | None]] = []
    for index, point in enumerate(points):
        if point.spline is None or point.start is None or point.target is None:
            continue
        location = program.source.location(point.target.span.start)
        if point.spline.code == "G5.2":
            why = _nurbs_refusal(point, binding, signature, maps)
            same_block = bool(refused) and refused[-1][0] == index - 1 and points[index - 1].spline is not None \
                and points[index - 1].spline.code == "G5.2"
            if why:
                refused.append((index, None if same_block else UnsupportedConstruct(
                    location, f"G5.2: {why}", "or pass --unresolved warn to leave it as written")))
            continue
        if point.units not in affine:
            affine[point.units] = None if undo else affine_correction(binding, signature, point.units)
        interior = _plan_curve(point, binding, maps, affine[point.units], tolerance, arcs, undo)
        if not interior.keep and tolerance is None:
            refused.append((index, UnsupportedConstruct(
                location, f"{point.target.command}: {interior.why}; it would have to become G1 chords, which "
                "need a deviation tolerance to choose them, and --max-deviation none gives none",
                "give --max-deviation a length")))
            continue
        interiors[index] = interior
    return interiors, refused


def _nurbs_refusal(point: Point, binding: Binding, signature: Signature, maps: PathMaps) -> str:
    """Why a G5.2 control point cannot be compensated exactly by mapping it, or ''."""
    exact = affine_correction(binding, signature, point.units) is not None
    if not exact:
        return ("a NURBS block is compensated by mapping its control points, which is exact only for an "
                "affine correction; this signature's is not (its control points are off the curve, so no "
                "local correction applies to them); write the curve as G5 cubics or G1 segments")
    start, end = maps.command(np.array([point.start, point.nominal]), point.units)
    if _lifted(binding, point, start, end):
        return ("on this robot the correction moves the axes outside the XY plane along the block, which a "
                "NURBS block cannot command")
    return ""


def _lifted(binding: Binding, point: Point, *commanded: np.ndarray) -> bool:
    """Whether commanded rows would be written differently from the first outside the XY plane.

    Written, not merely different: two values a hair apart on either side of a rounding boundary would
    give the spline's line a word (a C, a Z) that LinuxCNC refuses on it.
    """
    from rewriter.pipeline.plan import decimals_for  # plan writes the splines this module plans

    plane = set(point.spline.plane)
    frame = point.frame if point.frame is not None else np.zeros(len(commanded[0]))
    for i in range(len(commanded[0])):
        if i in plane or binding.letters[i] is None:
            continue
        places = decimals_for(binding, i, point.units)
        written = {quantize(float(row[i] - frame[i]), places) for row in commanded}
        if len(written) > 1:
            return True
    return False


def _plan_curve(point: Point, binding: Binding, maps: PathMaps, affine: AffineCorrection | None,
                tolerance: float | None, arcs: ArcMode, undo: bool) -> SplineInterior:
    """Keep a G5/G5.1 with mapped control words when its real path allows, else chords on the intended curve."""
    units = point.units
    nominal = control_polygon(point)
    start, end = maps.command(np.array([point.start, point.nominal]), units)
    linear_start, linear_end = (np.repeat(affine.matrix[None], 2, axis=0) if affine is not None
                                else _jacobians(maps, np.array([point.start, point.nominal]), units))
    plane = list(point.spline.plane)
    # Each offset through the linear map where it is measured from (Section "How a spline is compensated").
    first = linear_start[:, plane] @ (nominal[1, plane] - point.start[plane])
    last = linear_end[:, plane] @ (nominal[-2, plane] - point.nominal[plane])
    offsets = {}
    words = point.spline.slots
    for letter, k, vector in (("I", 0, first), ("J", 1, first), ("P", 0, last), ("Q", 1, last)):
        # Every I J: a G5.1 may omit one that is now needed, and a G5 that mirrors a G5 which becomes
        # chords must write its own (rewriter.pipeline.plan decides which are written).
        if letter in words or letter in "IJ":
            offsets[letter] = float(vector[plane[k]])
    commanded = np.array([start, start + first, *([end + last] if point.spline.code == "G5" else []), end])
    # A G5 without I J: the controller mirrors the P Q written on the G5 before, which went through the
    # Jacobian at that G5's end, this one's start: ``first`` is its mirror.
    offplane = [i for i in range(len(start)) if i not in plane]
    commanded[:, offplane] = start[offplane]  # a spline commands X and Y only
    interior = SplineInterior(offsets=offsets)
    u = np.linspace(0.0, 1.0, SAMPLES)
    wanted = bezier(nominal, u)
    interior.deviation_before = float(maps.deviation(wanted, wanted, units).max())  # the curve as written
    if _lifted(binding, point, start, end, *(start + first, end + last)):
        interior.keep, interior.why = False, "the correction moves the axes outside the XY plane along this curve"
    elif arcs is ArcMode.LINEARIZE and not undo:
        interior.keep, interior.why = False, "--arcs linearize"
    elif tolerance is not None and not undo:
        interior.deviation_after = float(maps.deviation(bezier(commanded, u), wanted, units).max())
        if interior.deviation_after > tolerance:
            interior.keep = False
            interior.why = "the corrected curve is off its path by more than --max-deviation"
    if not interior.keep and tolerance is not None:
        _chords(interior, nominal, maps, units, tolerance)
    return interior


def _jacobians(maps: PathMaps, at: np.ndarray, units: str | None) -> np.ndarray:
    """d corrected / d nominal at each row of ``at`` (k, n), by central differences: (k, n, n)."""
    k, n = at.shape
    steps = _STEP * np.eye(n)
    probes = np.concatenate([at[:, None, :] + steps[None], at[:, None, :] - steps[None]], axis=1)
    values = maps.command(probes.reshape(-1, n), units).reshape(k, 2 * n, n)
    return np.transpose((values[:, :n] - values[:, n:]) / (2 * _STEP), (0, 2, 1))


def _chords(interior: SplineInterior, nominal: np.ndarray, maps: PathMaps, units: str | None,
            tolerance: float) -> None:
    """Chords on the intended curve at evenly spaced parameters, doubled until their real path is within
    ``tolerance`` of the curve (compared parameter by parameter, as arcs' chords are) or MAX_DEPTH says stop."""
    t = np.linspace(0.0, 1.0, 9)
    for depth in range(MAX_DEPTH + 1):
        pieces = 2**depth
        cuts = np.linspace(0.0, 1.0, pieces + 1)
        stops = bezier(nominal, cuts)
        commanded = maps.command(stops, units)
        paths = (commanded[:-1, None, :] + t[None, :, None] * (commanded[1:] - commanded[:-1])[:, None, :])
        wanted = bezier(nominal, (cuts[:-1, None] + t[None, :] / pieces).ravel())
        worst = float(maps.deviation(paths.reshape(-1, nominal.shape[1]), wanted, units).max())
        if worst <= tolerance or depth == MAX_DEPTH:
            break
    interior.splits = cuts[1:-1].tolist()
    interior.via = stops[1:-1] if pieces > 1 else None
    interior.deviation_after = worst
    interior.reached = worst <= tolerance


__all__ = ["SplineInterior", "bezier", "control_polygon", "plan_splines"]
