"""Keeping segment interiors on the intended path (issue 5).

For every line or arc target whose start is known, this decides what the
rewritten program commands between the end points:

- a line (G1, Galil ``LI``/``VP``, joint-space G1) is split where the
  identified robot would leave the intended path by more than the
  tolerance (:func:`rewriter.path.subdivide`);
- an arc is kept as an arc (``--arcs keep``) when the correction is, along
  it, a rotation plus uniform scale within the tolerance: its centre is
  mapped with the same similarity and moved onto the chord's perpendicular
  bisector so the controller sees equal start and end radii. Otherwise (or
  with ``--arcs linearize``) it becomes chords on the intended arc, split the
  same way as a line.

Rapids and Galil's independent ``PA``/``PR`` moves have no defined interior
and are only end-point compensated.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rewriter import compensate
from rewriter.binding import Binding, Space
from rewriter.correction import correct, from_si, to_si
from rewriter.path import Arc, arc_sweep, bisector_centre, points_on, similarity_fit, subdivide
from rewriter.signature import Signature
from rewriter.track import ARC_KINDS, LINE_KINDS, Point

#: Points per arc for the similarity fit and the check of a kept arc.
ARC_SAMPLES = 33


@dataclass
class Interior:
    """What the rewrite commands inside one target's segment."""

    splits: list[float] = field(default_factory=list)  # parameters in (0, 1), sorted
    via: np.ndarray | None = None  # (len(splits), n) intended program values at the splits
    arc: Arc | None = None  # the intended arc, in program values
    keep_arc: bool = False
    centre: np.ndarray | None = None  # compensated centre (program values, the arc plane) of a kept arc
    deviation_before: float = 0.0  # SI: the program as written, run on the identified robot


class PathMaps:
    """Program values to SI poses, per unit system, for one program and signature."""

    def __init__(self, binding: Binding, signature: Signature) -> None:
        self.binding = binding
        self.signature = signature
        names = tuple(signature.kinematics.pose_names)
        self.lengths = [i for i, name in enumerate(names) if name != "theta"]

    def intended(self, values: np.ndarray, units: str | None) -> np.ndarray:
        """The pose the nominal robot takes for program values (what the program means)."""
        si = to_si(self.binding, values, [units] * len(values))
        if self.binding.space is Space.CARTESIAN:
            return si
        return compensate.intended_poses_from_counts(self.signature, self._counts(si))

    def command(self, values: np.ndarray, units: str | None) -> np.ndarray:
        """The compensated program values for intended program values."""
        return correct(self.binding, self.signature, values, [units] * len(values)).values

    def landing(self, commands: np.ndarray, units: str | None) -> np.ndarray:
        """Where the identified robot goes for program commands."""
        si = to_si(self.binding, commands, [units] * len(commands))
        if self.binding.space is Space.CARTESIAN:
            return compensate.landing_poses_from_commanded_poses(self.signature, si)
        return compensate.landing_poses_from_counts(self.signature, self._counts(si))

    def _counts(self, si: np.ndarray) -> np.ndarray:
        if self.binding.space is Space.COUNTS:
            return si
        from rewriter.drive import counts_from_joints

        return counts_from_joints(self.signature.actuators, si, real=False)

    def in_program_units(self, length: float, units: str | None) -> float:
        """A length in SI as program units of the first length coordinate."""
        index = next((i for i, r in enumerate(self.binding.revolute) if not r), 0)
        unit = np.ones((1, len(self.binding.letters)))
        return float(length / to_si(self.binding, unit, [units])[0, index])


def arc_of(point: Point) -> Arc | None:
    """The intended arc of an arc target, in program values."""
    if point.arc is None or point.start is None:
        return None
    words = point.arc
    start, end = point.start[list(words.plane)], point.nominal[list(words.plane)]
    return Arc(words.plane, words.centre, arc_sweep(start, end, words.centre, words.clockwise, words.turns))


def plan_interiors(points: list[Point], binding: Binding, signature: Signature, tolerance: float | None,
                   arcs: str = "keep") -> dict[int, Interior]:
    """The interior of every line and arc target whose start is known, by point index.

    ``tolerance`` is the largest deviation (SI) the rewritten path may have
    from the intended one; ``None`` checks nothing and splits nothing (arcs
    are then kept whenever the fit allows, or refused by the caller).
    """
    maps = PathMaps(binding, signature)
    interiors: dict[int, Interior] = {}
    by_units: dict[str | None, list[int]] = {}
    for index, point in enumerate(points):
        target = point.target
        if target is None or point.start is None:
            continue
        if target.kind in LINE_KINDS or target.kind in ARC_KINDS:
            by_units.setdefault(point.units, []).append(index)
    for units, indices in by_units.items():
        interiors.update(_plan_group(points, indices, units, maps, tolerance, arcs))
    return interiors


def _plan_group(points: list[Point], indices: list[int], units: str | None, maps: PathMaps,
                tolerance: float | None, arcs: str) -> dict[int, Interior]:
    interiors = {i: Interior(arc=arc_of(points[i])) for i in indices}
    for index, interior in interiors.items():
        interior.deviation_before = _as_written(points[index], interior.arc, units, maps)
        if interior.arc is not None and arcs == "keep":
            _try_keep(points[index], interior, units, maps, tolerance)
    if tolerance is None:
        return interiors
    open_ = [i for i in indices if not interiors[i].keep_arc]
    starts = np.array([points[i].start for i in open_]).reshape(len(open_), -1)
    ends = np.array([points[i].nominal for i in open_]).reshape(len(open_), -1)
    splits = subdivide(starts, ends, [interiors[i].arc for i in open_], tolerance,
                       lambda v: maps.intended(v, units), lambda v: maps.command(v, units),
                       lambda c: maps.landing(c, units), maps.lengths)
    for k, index in enumerate(open_):
        interior = interiors[index]
        interior.splits = splits[k]
        if interior.splits:
            interior.via = points_on(starts[k], ends[k], interior.arc, np.array(interior.splits))
    return interiors


def _as_written(point: Point, arc: Arc | None, units: str | None, maps: PathMaps) -> float:
    """Largest deviation from the intended path when the program runs as written."""
    s = np.linspace(0.0, 1.0, ARC_SAMPLES)
    wanted = points_on(point.start, point.nominal, arc, s)
    error = (maps.landing(wanted, units) - maps.intended(wanted, units))[:, maps.lengths]
    return float(np.linalg.norm(error, axis=1).max())


def _try_keep(point: Point, interior: Interior, units: str | None, maps: PathMaps,
              tolerance: float | None) -> None:
    """Keep an arc when its correction is a similarity within tolerance, and the kept arc stays on path."""
    arc = interior.arc
    s = np.linspace(0.0, 1.0, ARC_SAMPLES)
    wanted = points_on(point.start, point.nominal, arc, s)
    commanded = maps.command(wanted, units)
    plane = list(arc.plane)
    scale, rotation, translation, residual = similarity_fit(wanted[:, plane], commanded[:, plane])
    limit = maps.in_program_units(tolerance, units) if tolerance is not None else np.inf
    if residual > limit:
        return
    start, end = commanded[0], commanded[-1]
    centre = bisector_centre(start[plane], end[plane], scale * rotation @ arc.centre + translation)
    kept = Arc(arc.plane, centre, arc_sweep(start[plane], end[plane], centre, point.arc.clockwise,
                                            point.arc.turns))
    real = maps.landing(points_on(start, end, kept, s), units)
    deviation = np.linalg.norm((real - maps.intended(wanted, units))[:, maps.lengths], axis=1).max()
    if tolerance is None or deviation <= tolerance:
        interior.keep_arc = True
        interior.centre = centre


def commanded_deviation(start: np.ndarray, commands: np.ndarray, point: Point, interior: Interior,
                        centre: np.ndarray | None, maps: PathMaps) -> float:
    """Largest deviation of the path the rewritten commands make the identified robot follow.

    ``start`` is the commanded position before the move and ``commands`` the
    commanded end points of the pieces in order (program values, as written
    in the output); a kept arc is one piece interpolated around ``centre``.
    """
    units = point.units
    cuts = [0.0, *interior.splits, 1.0]
    worst = 0.0
    u = np.linspace(0.0, 1.0, ARC_SAMPLES)
    previous = start
    for k, command in enumerate(commands):
        s = cuts[k] + (cuts[k + 1] - cuts[k]) * u
        wanted = points_on(point.start, point.nominal, interior.arc, s)
        if interior.keep_arc:
            plane = list(interior.arc.plane)
            kept = Arc(interior.arc.plane, centre, arc_sweep(previous[plane], command[plane], centre,
                                                             point.arc.clockwise, point.arc.turns))
            path = points_on(previous, command, kept, u)
        else:
            path = previous + np.outer(u, command - previous)
        error = (maps.landing(path, units) - maps.intended(wanted, units))[:, maps.lengths]
        worst = max(worst, float(np.linalg.norm(error, axis=1).max()))
        previous = command
    return worst


__all__ = ["Interior", "PathMaps", "commanded_deviation", "from_si", "plan_interiors"]
