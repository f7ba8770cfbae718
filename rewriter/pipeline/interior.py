"""Keeping segment interiors on the intended path (issue 5).

For every line or arc target whose start is known, this decides what the
rewritten program commands between the end points:

- a line (G1, Galil ``LI``/``VP``, joint-space G1) is split where the
  identified robot would leave the intended path by more than the
  tolerance (:func:`rewriter.robot.path.subdivide`);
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

from rewriter.pipeline.options import ArcMode
from rewriter.pipeline.binding import Binding, Space, angular_poses
from rewriter.pipeline.correction import correct, intended_poses, landing_poses, to_si
from rewriter.robot.path import (
    Arc,
    Screen,
    arc_sweep,
    arc_sweeps,
    bisector_centres,
    points_on,
    radius_mismatches,
    sample_arcs,
    sample_paths,
    similarity_fits,
    subdivide,
)
from rewriter.robot.signature import Signature
from rewriter.pipeline.track import ARC_KINDS, LINE_KINDS, Point, arc_radii_refused

#: Points per arc for the similarity fit and the check of a kept arc.
ARC_SAMPLES = 33
#: How well a kept arc's start and end radii must agree, in program units: well inside LinuxCNC's check
#: (track.ARC_RADIUS_TOLERANCE), leaving room for the printed digits. A Galil CR states only its radius, so
#: the end follows from it; half a count keeps the end within the rounding of its whole-count radius.
RADIUS_AGREEMENT = {"mm": 0.001, "in": 0.0001, None: 0.001, "counts": 0.5}


@dataclass
class Interior:
    """What the rewrite commands inside one target's segment."""

    splits: list[float] = field(default_factory=list)  # parameters in (0, 1), sorted
    via: np.ndarray | None = None  # (len(splits), n) intended program values at the splits
    arc: Arc | None = None  # the intended arc, in program values
    keep_arc: bool = False
    centre: np.ndarray | None = None  # compensated centre (program values, the arc plane) of a kept arc
    turns: int = 1  # the P word of a kept arc (full turns the controller adds)
    deviation_before: float = 0.0  # SI: the program as written, run on the identified robot
    reached: bool = True  # its splits bring it within the tolerance (False: not with 2**MAX_DEPTH pieces)


class PathMaps:
    """Program values to SI poses, per unit system, for one program and signature."""

    def __init__(self, binding: Binding, signature: Signature, undo: bool = False) -> None:
        self.binding = binding
        self.signature = signature
        self.undo = undo  # command() maps a compensated program's values back to the nominal ones
        self.lengths = [i for i, angle in enumerate(angular_poses(signature)) if not angle]
        # no lookup table: deviations are smooth, and their measure may be screened (path.peaks)
        self.smooth = not signature.has_tables

    def turn_scale(self) -> np.ndarray:
        """Radians per program unit of each coordinate, 0 for lengths (see :class:`rewriter.robot.path.Screen`)."""
        if self.binding.space is Space.COUNTS:
            per_count = [a.joint_per_count for a in self.signature.actuators]
            return np.array([c if r else 0.0 for c, r in zip(per_count, self.binding.revolute)])
        return np.array([self.binding.angle_scale if r else 0.0 for r in self.binding.revolute])

    def screen(self, tolerance: float) -> Screen | None:
        """How a path measure may be screened for ``tolerance``: not at all for a model with tables."""
        return Screen.for_tolerance(tolerance, self.turn_scale()) if self.smooth else None

    def intended(self, values: np.ndarray, units: str | None) -> np.ndarray:
        """The pose the nominal robot takes for program values (what the program means)."""
        return intended_poses(self.binding, self.signature, values, units)

    def command(self, values: np.ndarray, units: str | None) -> np.ndarray:
        """The compensated program values for intended program values (``undo``: the other way)."""
        return correct(self.binding, self.signature, values, units, undo=self.undo).values

    def landing(self, commands: np.ndarray, units: str | None) -> np.ndarray:
        """Where the identified robot goes for program commands."""
        return landing_poses(self.binding, self.signature, commands, units)

    def deviation(self, commands: np.ndarray, wanted: np.ndarray, units: str | None) -> np.ndarray:
        """Distance (SI, position components) from where ``commands`` land to where ``wanted`` means."""
        error = self.landing(commands, units) - self.intended(wanted, units)
        return np.linalg.norm(error[:, self.lengths], axis=1)

    def in_program_units(self, length: float, units: str | None) -> float:
        """A length in SI as program units of the first length coordinate."""
        index = next((i for i, r in enumerate(self.binding.revolute) if not r), 0)
        if self.binding.space is Space.COUNTS:  # Galil: a count of the first linear drive (counts stay counts in SI)
            return float(length / self.signature.actuators[index].joint_per_count)
        unit = np.ones((1, len(self.binding.letters)))
        return float(length / to_si(self.binding, unit, [units])[0, index])


def arc_of(point: Point) -> Arc | None:
    """The intended arc of an arc target, in program values."""
    if point.arc is None or point.start is None:
        return None
    words = point.arc
    if words.sweep is not None:
        return Arc(words.plane, words.centre, words.sweep)
    start, end = point.start[list(words.plane)], point.nominal[list(words.plane)]
    return Arc(words.plane, words.centre, arc_sweep(start, end, words.centre, words.clockwise, words.turns))


def plan_interiors(points: list[Point], binding: Binding, signature: Signature, tolerance: float | None,
                   arcs: ArcMode = ArcMode.KEEP, measure: bool = False) -> dict[int, Interior]:
    """The interior of every line and arc target whose start is known, by point index.

    ``tolerance`` is the largest deviation (SI) the rewritten path may have
    from the intended one; ``None`` checks nothing and splits nothing (arcs
    are then kept whenever the fit allows). ``measure`` also records each
    segment's deviation as written, for a report.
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
        interiors.update(_plan_group(points, indices, units, maps, tolerance, arcs, measure))
    return interiors


def undo_interiors(points: list[Point], binding: Binding, signature: Signature) -> dict[int, Interior]:
    """``--undo``: every arc of the compensated program stays an arc, with the centre its commanded one maps
    back to (the similarity fit of :func:`keep_arcs` on the undoing map, radii made to agree).

    Nothing is split or checked against a tolerance: the nominal program is what the machine was meant to
    run, so its arcs are written as arcs whatever the identified robot makes of them.
    """
    maps = PathMaps(binding, signature, undo=True)
    by_units: dict[str | None, list[int]] = {}
    for index, point in enumerate(points):
        target = point.target
        if target is not None and target.kind in ARC_KINDS and point.start is not None and point.arc is not None \
                and point.arc.sweep is None:
            by_units.setdefault(point.units, []).append(index)
    interiors: dict[int, Interior] = {}
    for units, indices in by_units.items():
        group = [Interior(arc=arc_of(points[i])) for i in indices]
        try_keep_arcs([points[i] for i in indices], group, units, maps, None)
        interiors.update(zip(indices, group))
    return interiors


def _plan_group(points: list[Point], indices: list[int], units: str | None, maps: PathMaps,
                tolerance: float | None, arcs: str, measure: bool) -> dict[int, Interior]:
    interiors = {i: Interior(arc=arc_of(points[i])) for i in indices}
    if measure:
        before = _as_written([points[i] for i in indices], [interiors[i].arc for i in indices], units, maps)
        for index, deviation in zip(indices, before):
            interiors[index].deviation_before = float(deviation)
    if arcs is ArcMode.KEEP:  # Galil CR arcs too: their r, θ0 and Δθ are rewritten (rewriter.dialects.galil.arcs)
        keepable = [i for i in indices if interiors[i].arc is not None]
        try_keep_arcs([points[i] for i in keepable], [interiors[i] for i in keepable], units, maps, tolerance)
    if tolerance is None:
        return interiors
    open_ = [i for i in indices if not interiors[i].keep_arc]
    if not open_:
        return interiors
    starts = np.array([points[i].start for i in open_]).reshape(len(open_), -1)
    ends = np.array([points[i].nominal for i in open_]).reshape(len(open_), -1)
    subdivision = subdivide(starts, ends, [interiors[i].arc for i in open_], tolerance,
                       lambda v: maps.intended(v, units), lambda v: maps.command(v, units),
                       lambda c: maps.landing(c, units), maps.lengths, maps.turn_scale() if maps.smooth else None)
    for k in subdivision.unreached:
        interiors[open_[k]].reached = False
    for k, index in enumerate(open_):
        interior = interiors[index]
        interior.splits = subdivision.splits[k]
        if interior.splits:
            interior.via = points_on(starts[k], ends[k], interior.arc, np.array(interior.splits))
    return interiors


def _as_written(points: list[Point], arcs: list[Arc | None], units: str | None, maps: PathMaps) -> np.ndarray:
    """Largest deviation of each segment from its intended path when the program runs as written."""
    starts = np.array([p.start for p in points])
    ends = np.array([p.nominal for p in points])
    s = np.broadcast_to(np.linspace(0.0, 1.0, ARC_SAMPLES), (len(points), ARC_SAMPLES))
    wanted = sample_paths(starts, ends, arcs, s).reshape(-1, starts.shape[1])
    return maps.deviation(wanted, wanted, units).reshape(len(points), -1).max(axis=1)


@dataclass(frozen=True)
class ArcBatch:
    """Arcs of one unit system as arrays of program values: what deciding to keep them needs."""

    starts: np.ndarray  # (k, n)
    ends: np.ndarray  # (k, n)
    planes: np.ndarray  # (k, 2) model coordinates of each arc's plane
    centres: np.ndarray  # (k, 2) absolute intended centres, in the plane
    clockwise: np.ndarray  # (k,)
    sweeps: np.ndarray  # (k,) intended sweeps (rad), full turns included

    @classmethod
    def of(cls, points: list[Point], arcs: list[Arc]) -> ArcBatch:
        return cls(np.array([p.start for p in points]), np.array([p.nominal for p in points]),
                   np.array([a.plane for a in arcs], dtype=np.int64).reshape(-1, 2),
                   np.array([a.centre for a in arcs], dtype=float).reshape(-1, 2),
                   np.array([p.arc.clockwise for p in points], dtype=bool), np.array([a.sweep for a in arcs]))


@dataclass(frozen=True)
class KeptArcs:
    """Which arcs of an :class:`ArcBatch` stay arcs, with their compensated centres and P words."""

    keep: np.ndarray  # (k,)
    centres: np.ndarray  # (k, 2), meaningful where ``keep``
    turns: np.ndarray  # (k,)


def try_keep_arcs(points: list[Point], interiors: list[Interior], units: str | None, maps: PathMaps,
                  tolerance: float | None) -> None:
    """:func:`keep_arcs` for arc targets, recorded in their interiors."""
    if not points:
        return
    kept = keep_arcs(ArcBatch.of(points, [i.arc for i in interiors]), units, maps, tolerance)
    for k in np.flatnonzero(kept.keep).tolist():
        interiors[k].keep_arc, interiors[k].centre, interiors[k].turns = True, kept.centres[k], int(kept.turns[k])


def keep_arcs(batch: ArcBatch, units: str | None, maps: PathMaps, tolerance: float | None) -> KeptArcs:
    """Keep arcs whose correction is a similarity within tolerance and whose kept path stays on path.

    All arcs go through the kinematics in two batches: the corrected samples
    for the fits, then the real paths of the candidate arcs.
    """
    k = len(batch.sweeps)
    if not k:
        return KeptArcs(np.zeros(0, dtype=bool), np.zeros((0, 2)), np.zeros(0, dtype=np.int64))
    s = np.broadcast_to(np.linspace(0.0, 1.0, ARC_SAMPLES), (k, ARC_SAMPLES))
    wanted = sample_arcs(batch.starts, batch.ends, batch.planes, batch.centres, batch.sweeps, s)
    n = batch.starts.shape[1]
    commanded = maps.command(wanted.reshape(-1, n), units).reshape(wanted.shape)
    limit = maps.in_program_units(tolerance, units) if tolerance is not None else np.inf
    centres, turns, sweeps, candidate = _kept_arcs(batch, wanted, commanded, units, limit)
    keep = np.zeros(k, dtype=bool)
    chosen = np.flatnonzero(candidate)
    if len(chosen):
        paths = sample_arcs(commanded[chosen, 0], commanded[chosen, -1], batch.planes[chosen], centres[chosen],
                            sweeps[chosen], s[: len(chosen)]).reshape(-1, n)
        worst = maps.deviation(paths, wanted[chosen].reshape(-1, n), units).reshape(len(chosen), -1).max(axis=1)
        keep[chosen] = True if tolerance is None else worst <= tolerance
    return KeptArcs(keep, centres, turns)


def _kept_arcs(batch: ArcBatch, wanted: np.ndarray, commanded: np.ndarray, units: str | None,
               limit: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The arcs a controller would run for the corrected samples, where the correction is a similarity:
    their centres, P words and sweeps, and which arcs qualify."""
    axes = batch.planes[:, None, :]
    scale, rotation, translation, residual = similarity_fits(np.take_along_axis(wanted, axes, axis=2),
                                                             np.take_along_axis(commanded, axes, axis=2))
    start = np.take_along_axis(commanded[:, 0], batch.planes, axis=1)
    end = np.take_along_axis(commanded[:, -1], batch.planes, axis=1)
    mapped = ((scale[:, None, None] * rotation) @ batch.centres[:, :, None])[..., 0] + translation
    spirals = radius_mismatches(np.take_along_axis(batch.starts, batch.planes, axis=1),
                                np.take_along_axis(batch.ends, batch.planes, axis=1),
                                batch.centres) > RADIUS_AGREEMENT[units]
    centres, near = consistent_centres(start, end, mapped, RADIUS_AGREEMENT[units], limit, spirals)
    turns = turns_for(start, end, centres, batch.clockwise, batch.sweeps)
    sweeps = arc_sweeps(start, end, centres, batch.clockwise, turns)
    accepted = ~arc_radii_refused(start, end, centres, [units] * len(centres))
    return centres, turns, sweeps, (residual <= limit) & near & accepted & (turns >= 1)


def consistent_centres(start: np.ndarray, end: np.ndarray, centre: np.ndarray, agreement: float,
                       limit: float, spirals: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Centres (k, 2) whose start and end radii agree, near the corrected ones, and which exist.

    A corrected centre is kept when its radii already agree, or when the
    intended arc is a spiral (``spirals``: the corrected spiral is what is
    meant); otherwise it moves onto the chord's perpendicular bisector, if
    that is a move of at most ``limit``. (For a nearly full circle the chord
    is tiny and the bisector far away: such an arc is linearized rather than
    bent.)
    """
    agree = radius_mismatches(start, end, centre) <= agreement
    if spirals is not None:
        agree |= spirals
    moved = bisector_centres(start, end, centre)
    near = agree | (np.hypot(moved[:, 0] - centre[:, 0], moved[:, 1] - centre[:, 1]) <= limit)
    return np.where(agree[:, None], centre, moved), near


def turns_for(start: np.ndarray, end: np.ndarray, centre: np.ndarray, clockwise: np.ndarray,
              sweep: np.ndarray) -> np.ndarray:
    """The P words (k,) that make a controller sweep closest to ``sweep`` from ``start`` to ``end``.

    A full circle whose corrected end no longer meets its start (a helix on a
    machine with a tilted Z, say) is read by a controller as a short arc plus
    P-1 turns: without a new P it would lose a turn.
    """
    one = arc_sweeps(start, end, centre, clockwise)
    turns = np.rint((np.abs(sweep) - np.abs(one)) / (2 * np.pi))
    return np.where(np.isfinite(turns), turns, 0).astype(np.int64) + 1


@dataclass(frozen=True)
class Commanded:
    """What the rewritten program commands for one segment, as written in the output."""

    point: Point
    interior: Interior
    start: np.ndarray  # commanded position before the move (program values)
    pieces: np.ndarray  # (j, n) commanded end points of its statements, in order
    centre: np.ndarray | None  # a kept arc's commanded centre


def commanded_deviations(segments: list[Commanded], maps: PathMaps) -> list[float]:
    """Largest deviation (SI) of the path the rewritten commands make the identified robot follow.

    Each statement is interpolated as the controller does (a line, or the
    kept arc around its commanded centre) and compared, parameter by
    parameter, with the intended path; all segments of one unit system are
    evaluated in one batch.
    """
    worst = [0.0] * len(segments)
    by_units: dict[str | None, list[int]] = {}
    for k, segment in enumerate(segments):
        by_units.setdefault(segment.point.units, []).append(k)
    u = np.linspace(0.0, 1.0, ARC_SAMPLES)
    for units, members in by_units.items():
        owners, wanted_s, paths = [], [], []
        for k in members:
            segment = segments[k]
            cuts = [0.0, *segment.interior.splits, 1.0]
            previous = segment.start
            for j, command in enumerate(segment.pieces):
                owners.append(k)
                wanted_s.append(cuts[j] + (cuts[j + 1] - cuts[j]) * u)
                paths.append(_controller_path(segment, previous, command, u))
                previous = command
        points = [segments[k].point for k in owners]
        starts = np.array([p.start for p in points])
        ends = np.array([p.nominal for p in points])
        wanted = sample_paths(starts, ends, [segments[k].interior.arc for k in owners], np.array(wanted_s))
        n = starts.shape[1]
        distance = maps.deviation(np.concatenate(paths), wanted.reshape(-1, n), units).reshape(len(owners), -1)
        for k, d in zip(owners, distance.max(axis=1)):
            worst[k] = max(worst[k], float(d))
    return worst


def _controller_path(segment: Commanded, previous: np.ndarray, command: np.ndarray, u: np.ndarray) -> np.ndarray:
    interior = segment.interior
    if not interior.keep_arc:
        return previous + np.outer(u, command - previous)
    plane = list(interior.arc.plane)
    sweep = arc_sweep(previous[plane], command[plane], segment.centre, segment.point.arc.clockwise, interior.turns)
    return points_on(previous, command, Arc(interior.arc.plane, segment.centre, sweep), u)


__all__ = ["ArcBatch", "Commanded", "Interior", "KeptArcs", "PathMaps", "commanded_deviations", "keep_arcs",
           "plan_interiors", "try_keep_arcs"]
