"""Segment interiors: the path a move means, the path the robot follows, splitting.

A controller interpolates between the commands it is given: straight lines
(or arcs) in its own space, Cartesian for a G-code program on a Cartesian
controller, joint space for Galil ``LI``/``VP`` and joint-space G-code. Fake
targets make the end points exact, but between them the identified robot
still bends away from the intended path (ROSY, Beyer and Wulfsberg §4.3: a
600 mm circle improved only from 440 to 210 µm although poses improved by
90%). This module measures that deviation and chooses where to split a
segment so that it stays within a tolerance.

Everything is in program units on the command side, so that linear
interpolation of commands is what the controller does; the caller supplies
the maps to poses (SI) as functions over batches.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: Samples per piece when measuring a deviation; the deviation of a compensated
#: move is smooth (a bulge), so this finds its peak to well under a percent.
SAMPLES = 24
#: The coarse first look of a screened measure: the samples at k/8, every third of the above.
COARSE_EVERY = 3
#: A screened piece whose coarse peak is below this share of the tolerance is within it
#: without its other samples (see :func:`peaks`).
SCREEN_SHARE = 0.25
#: Only a piece that turns at most this much (rad: an arc's sweep, a revolute coordinate's travel)
#: is screened. A deviation that repeats with the turn would alias at the coarse samples: over 8
#: turns all seven fall on one phase, and read ~0 however far the path strays in between.
SCREEN_TURN = np.pi / 2
#: Depth of bisection: 2**12 pieces per segment at the most.
MAX_DEPTH = 12

PoseMap = Callable[[np.ndarray], np.ndarray]  # (k, n) program values -> (k, p) SI poses
#: Per piece and parameter: the distances (rows, len(u)) of pieces ``rows`` at parameters ``u``.
Distance = Callable[[np.ndarray, np.ndarray], np.ndarray]
#: Rows per numpy pass when sampling paths: the kinematics' temporaries then stay in the cache.
#: Measured here: landing poses cost ~600 ns a row in one pass over 750k rows, ~80 ns in passes of 16k.
BLOCK_ROWS = 16384


def interior_samples() -> np.ndarray:
    """Parameters strictly inside a piece, ``k / SAMPLES`` for ``k = 1 .. SAMPLES - 1``.

    A piece's two ends are commanded exactly (fake targets, residual ~1e-12
    m), so they never hold its largest deviation: leaving them out changes
    no decision for a tolerance above the solver's residual, and saves two
    of every 25 kinematics evaluations.
    """
    return np.linspace(0.0, 1.0, SAMPLES + 1)[1:-1]


@dataclass(frozen=True)
class Screen:
    """How :func:`peaks` may screen a measure: under ``limit`` (SI) a coarse peak is within the
    tolerance; ``turn_scale`` gives radians per program unit of each coordinate (0 for lengths)."""

    limit: float
    turn_scale: np.ndarray

    @classmethod
    def for_tolerance(cls, tolerance: float, turn_scale: np.ndarray) -> Screen:
        return cls(SCREEN_SHARE * tolerance, turn_scale)

    def allows(self, starts: np.ndarray, ends: np.ndarray, span: np.ndarray | float,
               sweeps: np.ndarray | float = 0.0) -> np.ndarray:
        """Which pieces (k,) turn little enough to be screened: ``span`` of their segments from
        ``starts`` to ``ends`` (k, n), on arcs of ``sweeps`` (rad; 0 for lines)."""
        turning = np.maximum((np.abs(ends - starts) * self.turn_scale).max(axis=1, initial=0.0), np.abs(sweeps))
        return span * turning <= SCREEN_TURN


def peaks(distance: Distance, count: int, screen: Screen | None = None,
          allowed: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The largest sampled deviation of each of ``count`` pieces, and the parameter where it is.

    With a ``screen``, every piece it ``allowed`` (all by default) is first
    measured at its 7 coarse samples, which are among the 23: a piece whose
    coarse peak stays under ``screen.limit`` is decided within tolerance from
    them; every other piece is measured at all 23. For a smooth deviation
    that does not repeat within the piece (a model without lookup tables, a
    piece that turns at most :data:`SCREEN_TURN`) the peak cannot be several
    times the coarse samples' largest, so no decision against the tolerance
    changes. Most CAM segments are far inside the tolerance: this measures
    them at a third of the cost.
    """
    u = interior_samples()
    worst, at = np.zeros(count), np.zeros(count)
    full = np.arange(count)
    if screen is not None:
        screened = full if allowed is None else np.flatnonzero(allowed)
        coarse = u[COARSE_EVERY - 1 :: COARSE_EVERY]
        d = _in_row_blocks(distance, screened, coarse)
        if len(screened):
            worst[screened], at[screened] = d.max(axis=1), coarse[d.argmax(axis=1)]
        clear = np.zeros(count, dtype=bool)
        clear[screened[worst[screened] <= screen.limit]] = True
        full = np.flatnonzero(~clear)
    if len(full):
        d = _in_row_blocks(distance, full, u)
        worst[full], at[full] = d.max(axis=1), u[d.argmax(axis=1)]
    return worst, at


def _in_row_blocks(distance: Distance, rows: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``distance(rows, u)`` for blocks of rows of about :data:`BLOCK_ROWS` evaluations each."""
    step = max(1, BLOCK_ROWS // len(u))
    if not len(rows):
        return np.zeros((0, len(u)))
    if len(rows) <= step:
        return distance(rows, u)
    return np.concatenate([distance(rows[i : i + step], u) for i in range(0, len(rows), step)])


@dataclass(frozen=True)
class Arc:
    """A circular (or helical) move in program coordinates.

    ``plane`` holds the two coordinate indices of the arc plane, oriented so
    that a positive sweep is counterclockwise seen from the plane's normal
    (G17 X,Y; G18 Z,X; G19 Y,Z). ``centre`` is absolute, in those two
    coordinates. ``sweep`` is signed, in radians, full turns included; other
    coordinates move linearly (a helix).
    """

    plane: tuple[int, int]
    centre: np.ndarray
    sweep: float


def arc_sweep(start: np.ndarray, end: np.ndarray, centre: np.ndarray, clockwise: bool, turns: int = 1) -> float:
    """The signed sweep of an arc from ``start`` to ``end`` about ``centre`` (plane points).

    Coincident start and end mean a full circle, as in RS-274/NGC; ``turns``
    is the G2/G3 ``P`` word. (One arc of :func:`arc_sweeps`.)
    """
    return float(arc_sweeps(start[None], end[None], centre[None], np.array([clockwise]), np.array([turns]))[0])


def arc_sweeps(start: np.ndarray, end: np.ndarray, centre: np.ndarray, clockwise: np.ndarray,
               turns: np.ndarray | None = None) -> np.ndarray:
    """Signed sweeps of k arcs: plane points (k, 2), ``clockwise`` (k,), ``turns`` (k,) or one turn each."""
    a0 = np.arctan2(start[:, 1] - centre[:, 1], start[:, 0] - centre[:, 0])
    a1 = np.arctan2(end[:, 1] - centre[:, 1], end[:, 0] - centre[:, 0])
    delta = (a1 - a0) % (2 * np.pi)
    one = np.where(clockwise, np.where(delta > 0, delta - 2 * np.pi, -2 * np.pi),
                   np.where(delta > 1e-12, delta, 2 * np.pi))
    if turns is None:
        return one
    extra = 2 * np.pi * (turns - 1)
    return np.where(clockwise, one - extra, one + extra)


def centre_from_radius(start: np.ndarray, end: np.ndarray, radius: float, clockwise: bool,
                       shortfall: float = 0.0) -> np.ndarray:
    """The centre of an R-form arc; a negative R asks for the arc over 180° (RS-274/NGC §3.5.3)."""
    centre, ok = centres_from_radius(start[None], end[None], np.array([radius]), np.array([clockwise]), shortfall)
    if not ok[0]:
        raise ValueError(f"no arc of radius {abs(radius):g} joins points {float(np.hypot(*(end - start))):g} apart")
    return centre[0]


def centres_from_radius(start: np.ndarray, end: np.ndarray, radius: np.ndarray, clockwise: np.ndarray,
                        shortfall: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Centres of k R-form arcs (plane points (k, 2)), and which radii can join their end points.

    An R short of half the chord by up to ``shortfall`` makes the half circle on
    the chord, as a controller does (LinuxCNC ``arc_data_r``); a shorter one
    joins nothing.
    """
    chord = end - start
    length = np.hypot(chord[:, 0], chord[:, 1])
    half = length / 2
    ok = (length != 0) & (np.abs(radius) >= half - 1e-9 - shortfall)
    offset = np.sqrt(np.maximum(radius * radius - half * half, 0.0))
    normal = np.column_stack([-chord[:, 1], chord[:, 0]]) / np.where(ok, length, 1.0)[:, None]  # left of the chord
    # A small counterclockwise arc has its centre on the left of the chord.
    side = np.where((radius > 0) != clockwise, 1.0, -1.0)
    return start + chord / 2 + (side * offset)[:, None] * normal, ok


def written_radii(start: np.ndarray, end: np.ndarray, centre: np.ndarray, clockwise: np.ndarray,
                  negative: np.ndarray, step: np.ndarray, shortfall: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The R words to write for k R-form arcs commanded from ``start`` to ``end`` around the planned ``centre``
    (plane points (k, 2)), on grids of ``step``, and the centres a controller makes of them.

    Of the two grid values beside the planned radius, the one whose centre
    lies nearer the planned one: near a half circle an R written δ above the
    half chord moves the centre off the chord by √(2·r·δ), microns for a
    rounding of 0.05 µm, while an R short of it by up to ``shortfall`` is the
    exact half circle on the chord (:func:`centres_from_radius`).
    """
    exact = np.hypot(*(centre - start).T)
    low = np.floor(exact / step) * step
    sign = np.where(negative, -1.0, 1.0)
    choices = []
    for radius in (low, low + step):
        made, ok = centres_from_radius(start, end, sign * radius, clockwise, shortfall)
        choices.append((sign * radius, made, np.where(ok, np.hypot(*(made - centre).T), np.inf)))
    (r0, c0, d0), (r1, c1, d1) = choices
    lower = d0 <= d1
    return np.where(lower, r0, r1), np.where(lower[:, None], c0, c1)


def radius_mismatches(start: np.ndarray, end: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """How far apart the start and end radii of k arcs are (plane points (k, 2)): what a controller checks."""
    r0 = np.hypot(start[:, 0] - centre[:, 0], start[:, 1] - centre[:, 1])
    r1 = np.hypot(end[:, 0] - centre[:, 0], end[:, 1] - centre[:, 1])
    return np.abs(r0 - r1)


def points_on(start: np.ndarray, end: np.ndarray, arc: Arc | None, s: np.ndarray) -> np.ndarray:
    """Program values at parameters ``s`` (m,) of a line or arc: shape (m, n)."""
    return sample_paths(start[None], end[None], [arc], s[None])[0]


def sample_paths(starts: np.ndarray, ends: np.ndarray, arcs: list[Arc | None], s: np.ndarray) -> np.ndarray:
    """Points of many lines and arcs at parameters ``s`` (k, m): shape (k, m, n)."""
    values = starts[:, None, :] + s[:, :, None] * (ends - starts)[:, None, :]
    for plane in {arc.plane for arc in arcs if arc is not None}:
        rows = np.array([k for k, arc in enumerate(arcs) if arc is not None and arc.plane == plane])
        centre = np.array([arcs[k].centre for k in rows])
        sweep = np.array([arcs[k].sweep for k in rows])
        _arc_points(values, rows, plane, starts, ends, centre, sweep, s)
    return values


def sample_arcs(starts: np.ndarray, ends: np.ndarray, planes: np.ndarray, centres: np.ndarray, sweeps: np.ndarray,
                s: np.ndarray) -> np.ndarray:
    """:func:`sample_paths` of k arcs given as arrays: ``planes`` (k, 2), ``centres`` (k, 2), ``sweeps`` (k,)."""
    values = starts[:, None, :] + s[:, :, None] * (ends - starts)[:, None, :]
    for plane in {tuple(p) for p in np.unique(planes, axis=0).tolist()}:
        rows = np.flatnonzero((planes[:, 0] == plane[0]) & (planes[:, 1] == plane[1]))
        _arc_points(values, rows, plane, starts, ends, centres[rows], sweeps[rows], s)
    return values


def _arc_points(values: np.ndarray, rows: np.ndarray, plane: tuple[int, int], starts: np.ndarray,
                ends: np.ndarray, centre: np.ndarray, sweep: np.ndarray, s: np.ndarray) -> None:
    """Overwrite the plane coordinates of ``values[rows]`` with points on the arcs.

    Where the end radius differs from the start's (a spiral the controller
    accepts), the radius changes evenly with the angle, as LinuxCNC moves
    it (posemath ``pmCirclePoint``); so every sampled arc ends on its end point.
    """
    i, j = plane
    r0 = np.hypot(starts[rows, i] - centre[:, 0], starts[rows, j] - centre[:, 1])
    r1 = np.hypot(ends[rows, i] - centre[:, 0], ends[rows, j] - centre[:, 1])
    a0 = np.arctan2(starts[rows, j] - centre[:, 1], starts[rows, i] - centre[:, 0])
    angle = a0[:, None] + sweep[:, None] * s[rows]
    radius = r0[:, None] + (r1 - r0)[:, None] * s[rows]
    values[rows, :, i] = centre[:, :1] + radius * np.cos(angle)
    values[rows, :, j] = centre[:, 1:] + radius * np.sin(angle)


@dataclass(frozen=True)
class Piece:
    """The part ``[s0, s1]`` of segment ``segment``."""

    segment: int
    s0: float
    s1: float


def deviations(pieces: list[Piece], starts: np.ndarray, ends: np.ndarray, arcs: list[Arc | None],
               intended: PoseMap, command: PoseMap, landing: PoseMap, lengths: list[int],
               screen: Screen | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Largest deviation of each piece when its compensated end points are commanded.

    For every piece, the controller interpolates linearly between the
    commands of its two end points; the robot lands at ``landing`` of that;
    the deviation is the distance (position components ``lengths``) from
    where the program meant the robot to be at the same parameter.
    Returns the max deviation (SI) and the parameter where it occurs, both
    (len(pieces),), sampled as :func:`peaks` does with ``screen``.
    """
    if not pieces:
        return np.zeros(0), np.zeros(0)
    segment = np.array([p.segment for p in pieces])
    s0, s1 = np.array([p.s0 for p in pieces]), np.array([p.s1 for p in pieces])
    piece_starts, piece_ends, piece_arcs = starts[segment], ends[segment], [arcs[i] for i in segment]
    n = starts.shape[1]
    ends_cmd = sample_paths(piece_starts, piece_ends, piece_arcs, np.column_stack([s0, s1]))
    commands = command(ends_cmd.reshape(-1, n)).reshape(len(pieces), 2, -1)

    def distance(rows: np.ndarray, u: np.ndarray) -> np.ndarray:
        wanted = sample_paths(piece_starts[rows], piece_ends[rows], [piece_arcs[r] for r in rows.tolist()],
                              s0[rows, None] + (s1 - s0)[rows, None] * u)
        ends_of = commands[rows]
        interpolated = ends_of[:, :1] + u[None, :, None] * (ends_of[:, 1:] - ends_of[:, :1])
        error = (landing(interpolated.reshape(-1, n)) - intended(wanted.reshape(-1, n)))[:, lengths]
        return np.linalg.norm(error, axis=1).reshape(len(rows), -1)

    allowed = None
    if screen is not None:
        sweeps = np.array([0.0 if arc is None else arc.sweep for arc in piece_arcs])
        allowed = screen.allows(piece_starts, piece_ends, s1 - s0, sweeps)
    worst, at = peaks(distance, len(pieces), screen, allowed)
    return worst, s0 + (s1 - s0) * at


def line_deviations(starts: np.ndarray, ends: np.ndarray, start_commands: np.ndarray, end_commands: np.ndarray,
                    intended: PoseMap, landing: PoseMap, lengths: list[int], screen: Screen | None = None) -> np.ndarray:
    """Largest deviation (SI) of whole line segments whose end commands are already known.

    The same measure as :func:`deviations` on the pieces ``[0, 1]``, for the
    columnar lane, which has corrected every end point in one batch already.
    """
    n = starts.shape[1]

    def distance(rows: np.ndarray, u: np.ndarray) -> np.ndarray:
        wanted = starts[rows, None, :] + u[None, :, None] * (ends[rows] - starts[rows])[:, None, :]
        first = start_commands[rows]
        interpolated = first[:, None] + u[None, :, None] * (end_commands[rows] - first)[:, None]
        error = (landing(interpolated.reshape(-1, n)) - intended(wanted.reshape(-1, n)))[:, lengths]
        return np.linalg.norm(error, axis=1).reshape(len(rows), -1)

    allowed = None if screen is None else screen.allows(starts, ends, 1.0)
    return peaks(distance, len(starts), screen, allowed)[0]


@dataclass(frozen=True)
class Subdivision:
    """Split points (parameters in (0, 1), sorted) per segment, and the segments that still exceed the
    tolerance after :data:`MAX_DEPTH` levels of splitting."""

    splits: list[list[float]]
    unreached: list[int]


def subdivide(starts: np.ndarray, ends: np.ndarray, arcs: list[Arc | None], tolerance: float,
              intended: PoseMap, command: PoseMap, landing: PoseMap, lengths: list[int],
              turn_scale: np.ndarray | None = None) -> Subdivision:
    """Split points per segment that keep it within ``tolerance``.

    Greedy bisection at the worst point: a piece whose deviation exceeds the
    tolerance is split where its deviation peaks, which is where a split
    removes the most deviation; all pieces of all segments are measured in
    one batch per level. With ``turn_scale`` (radians per program unit of
    each coordinate, for a smooth model) pieces are measured as :func:`peaks`
    does with a :class:`Screen` for the tolerance. The pieces of the last
    level are measured too, so a segment that cannot be brought within the
    tolerance is named, never passed over.
    """
    splits: list[list[float]] = [[] for _ in range(len(starts))]
    pieces = [Piece(i, 0.0, 1.0) for i in range(len(starts))]
    screen = None if turn_scale is None else Screen.for_tolerance(tolerance, turn_scale)
    for depth in range(MAX_DEPTH + 1):
        worst, at = deviations(pieces, starts, ends, arcs, intended, command, landing, lengths, screen)
        over = [(p, s) for p, w, s in zip(pieces, worst, at) if w > tolerance]
        if not over or depth == MAX_DEPTH:
            break
        pieces = []
        for piece, s in over:
            # Keep the split away from the ends so both halves shrink.
            s = float(np.clip(s, piece.s0 + 0.2 * (piece.s1 - piece.s0), piece.s1 - 0.2 * (piece.s1 - piece.s0)))
            splits[piece.segment].append(s)
            pieces += [Piece(piece.segment, piece.s0, s), Piece(piece.segment, s, piece.s1)]
    return Subdivision([sorted(s) for s in splits], sorted({piece.segment for piece, _ in over}))


def similarity_fits(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The rotation, uniform scale and translation that best map each 2-D ``source`` onto its ``target``.

    Umeyama's closed form (reflection excluded), for k point sets at once:
    ``source``, ``target`` of shape (k, m, 2). Returns scales (k,),
    rotations (k, 2, 2), translations (k, 2) and worst residuals (k,).
    """
    m = source.shape[1]
    mu_s, mu_t = source.mean(axis=1), target.mean(axis=1)
    a, b = source - mu_s[:, None], target - mu_t[:, None]
    u, sigma, vt = np.linalg.svd(np.swapaxes(b, 1, 2) @ a / m)
    d = np.ones((len(source), 2))
    d[:, 1] = np.sign(np.linalg.det(u @ vt))
    rotation = u @ (d[:, :, None] * vt)
    variance = (a**2).sum(axis=(1, 2)) / m
    scale = np.where(variance > 0, (sigma * d).sum(axis=1) / np.where(variance > 0, variance, 1.0), 1.0)
    translation = mu_t - scale[:, None] * (rotation @ mu_s[:, :, None])[..., 0]
    fitted = scale[:, None, None] * (source @ np.swapaxes(rotation, 1, 2)) + translation[:, None]
    return scale, rotation, translation, np.linalg.norm(target - fitted, axis=2).max(axis=1)


def bisector_centres(start: np.ndarray, end: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """The points nearest ``centre`` (k, 2) that are equally far from ``start`` and ``end``.

    A controller checks that an arc's start and end radii agree (LinuxCNC:
    within 0.002 mm); moving the centre onto the chord's perpendicular
    bisector makes them agree exactly. For a full circle (start == end) the
    centre is kept.
    """
    chord = end - start
    length = np.hypot(chord[:, 0], chord[:, 1])
    circle = length < 1e-12
    direction = chord / np.where(circle, 1.0, length)[:, None]
    middle = (start + end) / 2
    along = (centre - middle) * direction
    moved = centre - direction * (along[:, 0] + along[:, 1])[:, None]
    return np.where(circle[:, None], centre, moved)
