"""The columnar lane: a G-code program rewritten chunk by chunk, in arrays.

Each chunk of lines is split once by :data:`rewriter.pipeline.columnar.shapes.TOKEN`
into text fragments and tokens (numbers after word letters, comments); each
line's skeleton names its :class:`~rewriter.pipeline.columnar.shapes.Transition`, so
the only per-line Python is one dictionary step of the modal state. Targets
become rows of arrays, and the rest is the whole-file pipeline's arithmetic
on those rows, batched per chunk:

- positions are forward-filled per coordinate (absolute programs only);
- :func:`rewriter.pipeline.correction.correct` corrects every target of the chunk;
- every G1 segment's deviation is measured as :mod:`rewriter.pipeline.interior` does
  (:func:`rewriter.robot.path.line_deviations`), and a program that would need a
  segment split is handed to the whole-file pipeline;
- numbers are quantised and spelled as :mod:`rewriter.pipeline.plan` does
  (:mod:`rewriter.pipeline.columnar.spelling`), robot words a line lacks are added;
- the edited tokens are joined back with the untouched fragments, and the
  output chunk is read again and its positions compared with the plan.

State that crosses chunks (modal state, last position, last command) is
small and fixed, so memory does not grow with the file. Anything the lane
does not reproduce raises :class:`~rewriter.pipeline.columnar.shapes.Declined`.
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

from rewriter.pipeline.options import ArcMode
from rewriter.pipeline.binding import Binding, binding_for
from rewriter.pipeline.columnar.shapes import (
    PLACEHOLDER,
    TOKEN,
    Declined,
    ShapeBook,
    shared_book,
)
from rewriter.pipeline.columnar.spelling import (
    SCALE_DECIMALS,
    NotSpellable,
    decimals_of,
    from_scaled,
    quantize_scaled,
    scaled_integers,
    spell,
    unspellable,
)
from rewriter.pipeline.correction import Correction, correct
from rewriter.errors import VerificationError
from rewriter.pipeline.interior import ArcBatch, PathMaps, keep_arcs
from rewriter.pipeline.tool_offsets import tool_length_note, z_gradient
from rewriter.ir import Dialect, Event, EventKind, ModalState
from rewriter.dialects.gcode.modal import TOOL_LENGTH_CODES
from rewriter.dialects.gcode.read import parse_gcode
from rewriter.text.limits import MAX_MAGNITUDE
from rewriter.text.source import SourceText
from rewriter.robot.path import (
    BLOCK_ROWS,
    arc_sweeps,
    centre_from_radius,
    centres_from_radius,
    line_deviations,
    radius_mismatches,
    written_radii,
)
from rewriter.pipeline.plan import decimals_for
from rewriter.robot.signature import Signature
from rewriter.pipeline.track import RADIUS_SHORTFALL, Continuation, Resume, written_arcs_refused

if TYPE_CHECKING:
    from rewriter.pipeline.columnar.parts import Part

_SCALE = 10.0**SCALE_DECIMALS
_NO_ROWS = np.zeros(0, dtype=np.int64)


@dataclass(slots=True)
class ChunkRead:
    """One chunk split into fragments and tokens, with each line's transition."""

    parts: list[str]  # TOKEN.split of the chunk: fragments at even indices, tokens at odd ones
    transitions: np.ndarray  # transition id per line
    first_token: np.ndarray  # index (among the chunk's tokens) of each line's first token
    modal_after: int  # modal state id after the chunk


class Tables:
    """The book's transitions as arrays indexed by transition id (rebuilt when the book grows)."""

    def __init__(self, book: ShapeBook) -> None:
        ts = book.transitions
        self.size = len(ts)
        self.declined = np.array([bool(t.declined) for t in ts], dtype=bool)
        self.noted = np.array([t.noted for t in ts], dtype=bool)
        self.point = np.array([t.point for t in ts], dtype=bool)
        self.line = np.array([t.line for t in ts], dtype=bool)
        self.barrier = np.array([t.barrier for t in ts], dtype=bool)
        self.tool_length = np.array([t.tool_length for t in ts], dtype=bool)
        self.ends = np.array([t.ends for t in ts], dtype=bool)
        self.relative = np.array([t.relative for t in ts], dtype=bool)
        self.units = np.array([t.units for t in ts], dtype=object)
        self.inch = np.array([t.units == "in" for t in ts], dtype=bool)  # else mm (or never set: read as mm)
        self.system = np.array([t.coordinate_system for t in ts], dtype=object)
        n = len(book.binding.letters)
        self.robot = np.array([t.robot if t.point else (-1,) * n for t in ts], dtype=np.int64).reshape(-1, n)
        self.last = np.array([t.last for t in ts], dtype=np.int64)
        self.glued = np.array([t.glued for t in ts], dtype=bool)
        self.lower = np.array([t.lower for t in ts], dtype=bool)
        # arc lines' geometry words, by transition id (see ArcShape)
        arcs = [t.arc for t in ts]
        self.is_arc = np.array([a is not None for a in arcs], dtype=bool)
        self.arc_plane = np.array([a.plane if a else (0, 1) for a in arcs], dtype=np.int64).reshape(-1, 2)
        self.arc_centre = np.array([a.centre if a else (-1, -1) for a in arcs], dtype=np.int64).reshape(-1, 2)
        self.arc_radius = np.array([a.radius if a else -1 for a in arcs], dtype=np.int64)
        self.arc_clockwise = np.array([bool(a and a.clockwise) for a in arcs], dtype=bool)
        self.arc_absolute = np.array([bool(a and a.absolute_centre) for a in arcs], dtype=bool)


class Reader:
    """Chunks of G-code text to :class:`ChunkRead`: the lane's parser, used for input and output."""

    def __init__(self, book: ShapeBook) -> None:
        self.book = book
        self._tables: Tables | None = None

    @property
    def tables(self) -> Tables:
        if self._tables is None or self._tables.size != len(self.book.transitions):
            self._tables = Tables(self.book)
        return self._tables

    def read(self, text: str, modal: int, first_line: int, parse_only: bool = False) -> ChunkRead:
        """Split and interpret a chunk; :class:`Declined` at the first line the lane cannot take.

        ``parse_only`` (identity signatures) declines only lines the
        whole-file parser would report on.
        """
        parts = TOKEN.split(text)
        skeletons = PLACEHOLDER.join(parts[0::2]).split("\n")
        if text.endswith("\n"):
            skeletons.pop()
        book = self.book
        ids = book.shape_ids(skeletons, text)
        transitions = [0] * len(ids)
        row = book.row(modal)
        for i, shape_id in enumerate(ids):  # the one per-line Python step: the modal state machine
            step = row[shape_id] or book.transition(shape_id, modal)
            transitions[i] = step.id
            if step.modal_after != modal:
                modal = step.modal_after
                row = book.row(modal)
        tids = np.array(transitions, dtype=np.int64)
        tables = self.tables
        declined = np.flatnonzero((tables.noted if parse_only else tables.declined)[tids])
        if len(declined):
            i = int(declined[0])
            raise Declined(book.transitions[transitions[i]].declined, first_line + i)
        counts = book.token_counts()[np.array(ids, dtype=np.int64)]
        first = np.cumsum(counts) - counts
        return ChunkRead(parts, tids, first, modal)


@dataclass(slots=True)
class Positions:
    """The robot targets of a chunk: where each is, and which words carry it."""

    lines: np.ndarray  # line index (in the chunk) of each target
    nominal: np.ndarray  # (k, n) absolute program values
    token: np.ndarray  # (k, n) global token index carrying each coordinate, -1 when not written
    first_token: np.ndarray  # (k,) global index of each target line's first token
    starts: np.ndarray  # (k, n) the position before each move (where ``has_start``)
    has_start: np.ndarray  # (k,) the position before the move is known


@dataclass(slots=True)
class Pending:
    """A chunk read and tracked, waiting for its corrected values."""

    text: str
    read: ChunkRead
    at: Positions | None
    rows: Rows | None
    before: ReadState | None = None  # the input reader's state before the chunk (nominal: as written)


class Tracker:
    """Absolute positions across chunks (absolute G0/G1 only; see :mod:`rewriter.pipeline.track`)."""

    def __init__(self, n: int) -> None:
        self.known = np.zeros(n, dtype=bool)
        self.nominal = np.zeros(n)
        self.has_start = False  # the last target's position is where the next move starts
        self.system_set = False  # the first target fixed the robot's work coordinate system
        self.system: str | None = None
        self.inch: bool | None = None  # the targets so far are in inches (the first target's; None before it)
        self.ended = False  # an M2 or M30 has ended the program: nothing after it runs

    def positions(self, read: ChunkRead, tables: Tables, tokens: list[str], first_line: int) -> Positions:
        tids = read.transitions
        barrier = tables.barrier[tids]
        before = np.cumsum(barrier) - barrier  # barriers strictly before each line
        lines = np.flatnonzero(tables.point[tids])
        self._check_end(tables.ends[tids], lines, first_line)
        k, n = len(lines), len(self.known)
        segment = before[lines]
        token = tables.robot[tids[lines]]
        token = np.where(token >= 0, read.first_token[lines, None] + token, -1)
        nominal = np.empty((k, n))
        relative = tables.relative[tids[lines]]
        for j in range(n):
            given = token[:, j] >= 0
            values = np.full(k, np.nan)
            values[given] = np.fromiter(map(float, map(tokens.__getitem__, token[given, j].tolist())), float)
            sets = given & ~relative  # an absolute number sets the coordinate; a G91 step moves it
            last = np.maximum.accumulate(np.where(sets, np.arange(k), -1)) if k else np.zeros(0, np.int64)
            in_chunk = (last >= 0) & (segment[np.maximum(last, 0)] == segment)
            carried = ~in_chunk & (segment == 0) & self.known[j]
            if not np.all(in_chunk | carried):
                i = int(np.flatnonzero(~(in_chunk | carried))[0])
                raise Declined("a target whose position is not known", first_line + int(lines[i]))
            nominal[:, j] = np.where(in_chunk, values[np.maximum(last, 0)], self.nominal[j])
            steps = given & relative
            if steps.any():
                nominal[:, j] = _stepped(nominal[:, j], np.where(steps, values, 0.0), sets)
        has_start = np.zeros(k, dtype=bool)
        starts = np.empty((k, n))
        if k:
            has_start[1:] = segment[1:] == segment[:-1]
            has_start[0] = self.has_start and segment[0] == 0
            starts[1:], starts[0] = nominal[:-1], self.nominal
        self._check_systems(tables.system[tids[lines]], lines, first_line)
        self._check_units(tables.inch[tids[lines]], lines, first_line)
        barriers = int(before[-1] + barrier[-1]) if len(tids) else 0
        self._advance(nominal, barriers > (int(segment[-1]) if k else 0))
        return Positions(lines, nominal, token, read.first_token[lines], starts, has_start)

    def _check_end(self, ends: np.ndarray, lines: np.ndarray, first_line: int) -> None:
        """A target after the program's M2 or M30 does not run: the whole-file path leaves it as written, with a
        warning."""
        end = -1 if self.ended else (int(np.flatnonzero(ends)[0]) if ends.any() else None)
        if end is None:
            return
        after = lines[lines > end]
        if len(after):
            raise Declined("a move after the program's end (M2, M30)", first_line + int(after[0]))
        self.ended = True

    def _check_systems(self, systems: np.ndarray, lines: np.ndarray, first_line: int) -> None:
        if not len(systems):
            return
        if not self.system_set:
            self.system, self.system_set = systems[0], True  # the robot's frame: the first target's
        other = np.flatnonzero(systems != self.system)
        if len(other):
            raise Declined("the work coordinate system changes", first_line + int(lines[other[0]]))

    def _check_units(self, inch: np.ndarray, lines: np.ndarray, first_line: int) -> None:
        """G20/G21 between targets re-express the carried position (rewriter.pipeline.track): the whole-file path's."""
        if not len(inch):
            return
        if self.inch is None:
            self.inch = bool(inch[0])
        other = np.flatnonzero(inch != self.inch)
        if len(other):
            raise Declined("the units change between targets", first_line + int(lines[other[0]]))

    def _advance(self, nominal: np.ndarray, barrier_after: bool) -> None:
        """Carry the chunk's last position; a barrier after it makes everything unknown."""
        if len(nominal):
            self.nominal = nominal[-1].copy()
            self.known[:] = True
            self.has_start = True
        if barrier_after:
            self.known[:] = False
            self.has_start = False


@dataclass(frozen=True, slots=True)
class Rows:
    """What the kinematics stage needs of a chunk's targets (a small, picklable message)."""

    lines: np.ndarray  # (k,) file line number of each target
    nominal: np.ndarray  # (k, n)
    starts: np.ndarray  # (k, n)
    checked: np.ndarray  # (k,) a G1 with a known start: its path is checked
    units: list
    arcs: ArcRows | None = None  # the chunk's arc targets


@dataclass(frozen=True, slots=True)
class ArcRows:
    """A chunk's arc targets, as :class:`rewriter.pipeline.track.ArcWords` reads them, in arrays."""

    rows: np.ndarray  # (a,) row (among the chunk's targets) of each arc
    planes: np.ndarray  # (a, 2) model coordinates of the arc plane
    centres: np.ndarray  # (a, 2) absolute centres in the plane
    clockwise: np.ndarray  # (a,)


@dataclass(frozen=True, slots=True)
class KeptArcRows:
    """A chunk's arcs, every one kept as an arc: compensated centres, intended sweeps."""

    rows: np.ndarray  # (a,)
    centres: np.ndarray  # (a, 2) program values in the arc plane
    sweeps: np.ndarray  # (a,) rad


@dataclass(frozen=True, slots=True)
class Corrected:
    """The kinematics stage's answer for a chunk: corrected values (k, n), its kept arcs, and the rows of the
    segments that must be split to stay on their paths (the whole-file pipeline's: :mod:`.parts`)."""

    values: np.ndarray
    arcs: KeptArcRows | None
    split: np.ndarray = field(default_factory=lambda: _NO_ROWS)


@dataclass(frozen=True, slots=True)
class Plan:
    """What a rewritten chunk commands: each target's position (scaled integers), each kept arc's sweep."""

    commanded: np.ndarray  # (k, n), units of 10**-SCALE_DECIMALS
    arc_rows: np.ndarray  # (a,) rows of the kept arcs
    sweeps: np.ndarray  # (a,) the intended arcs' sweeps (rad)
    added: int = 0  # lines the rewritten chunk has beyond the input's (the pieces of split moves)


class Kinematics:
    """Correction, reach and path checks of each chunk's targets, in file order.

    Carries the last target's corrected value and units across chunks: the
    start of a chunk's first segment.
    """

    def __init__(self, signature: Signature, binding: Binding, tolerance: float | None, arcs: ArcMode = ArcMode.KEEP) -> None:
        self.signature = signature
        self.binding = binding
        self.tolerance = tolerance
        self.arcs = arcs
        self.maps = PathMaps(binding, signature)
        self.screen = None if tolerance is None else self.maps.screen(tolerance)
        self.last_corrected = np.zeros(len(binding.letters))
        self.last_units: str | None = None

    def go_on_from(self, part: Part) -> None:
        """The first segment after a part starts at the part's corrected end, in the units the lane reads."""
        self.stand_at(np.array(part.end.corrected), part.modal.units)

    def stand_at(self, corrected: np.ndarray, units: str | None) -> None:
        """Go on from the last target's corrected value and units (a part, or where the lane stood before)."""
        self.last_corrected, self.last_units = corrected.copy(), units

    def run(self, rows: Rows) -> Corrected:
        """Corrected values in program units, kept arcs and the rows of moves to split; :class:`Declined` for
        what the lane does not do."""
        correction = self._correct(rows.nominal, rows.units)
        self._check_limits(correction, rows)
        arcs = self._keep_arcs(rows)
        split = _NO_ROWS if self.tolerance is None else self._check_interiors(rows, correction.values)
        self.last_corrected = correction.values[-1].copy()
        self.last_units = rows.units[-1]
        return Corrected(correction.values, arcs, split)

    def _keep_arcs(self, rows: Rows) -> KeptArcRows | None:
        """Each arc kept as an arc, as :func:`rewriter.pipeline.interior.plan_interiors` decides (one batch per unit
        system); an arc it would linearize, or give new turns, is the whole-file path's."""
        arcs = rows.arcs
        if arcs is None:
            return None
        if self.arcs is not ArcMode.KEEP:
            raise Declined("arcs with --arcs linearize", int(rows.lines[arcs.rows[0]]))
        starts, ends = rows.starts[arcs.rows], rows.nominal[arcs.rows]
        # the intended sweeps, as interior.arc_of gives them (the lane declines P words: one turn)
        sweeps = arc_sweeps(np.take_along_axis(starts, arcs.planes, axis=1),
                            np.take_along_axis(ends, arcs.planes, axis=1), arcs.centres, arcs.clockwise,
                            np.ones(len(arcs.rows), dtype=np.int64))
        centres = np.empty_like(arcs.centres)
        units = np.array(rows.units, dtype=object)[arcs.rows]
        for unit in set(units.tolist()):
            pick = np.flatnonzero(units == unit)
            batch = ArcBatch(starts[pick], ends[pick], arcs.planes[pick], arcs.centres[pick], arcs.clockwise[pick],
                             sweeps[pick])
            kept = keep_arcs(batch, unit, self.maps, self.tolerance)
            lost = np.flatnonzero(~kept.keep | (kept.turns != 1))
            if len(lost):
                raise Declined("an arc that would be linearized", int(rows.lines[arcs.rows[pick[lost[0]]]]))
            centres[pick] = kept.centres
        return KeptArcRows(arcs.rows, centres, sweeps)

    def _correct(self, nominal: np.ndarray, units: list) -> Correction:
        """:func:`rewriter.pipeline.correction.correct` a block of rows at a time (rows are independent here:
        no direction-dependent tables), so the kinematics' temporaries stay in the cache."""
        distinct = set(units)
        one = next(iter(distinct)) if len(distinct) == 1 else None
        blocks = [correct(self.binding, self.signature, nominal[i : i + BLOCK_ROWS],
                          one if len(distinct) == 1 else units[i : i + BLOCK_ROWS])
                  for i in range(0, len(nominal), BLOCK_ROWS)]
        if len(blocks) == 1:
            return blocks[0]
        lengths = [len(b.converged) for b in blocks]
        return Correction(*(_joined([getattr(b, f.name) for b in blocks], lengths) for f in fields(Correction)))

    def _check_limits(self, correction: Correction, rows: Rows) -> None:
        bad = ~correction.converged
        for actuator, joints in zip(self.signature.actuators, correction.real_joints.T):
            low, high = actuator.travel
            bad |= (joints < low - 1e-12) | (joints > high + 1e-12)
        if np.any(bad):
            raise Declined("a target the identified robot cannot reach", int(rows.lines[np.flatnonzero(bad)[0]]))

    def _check_interiors(self, rows: Rows, corrected: np.ndarray) -> np.ndarray:
        """The rows of the G1s with a known start that do not stay within the tolerance unsplit (ascending)."""
        checked = np.flatnonzero(rows.checked)
        if not len(checked):
            return _NO_ROWS
        start_commands = np.where((checked > 0)[:, None], corrected[checked - 1], self.last_corrected)
        all_units = np.array([self.last_units, *rows.units], dtype=object)
        units = all_units[checked + 1]
        changed = np.flatnonzero(units != all_units[checked])
        if len(changed):
            # The whole-file path corrects a segment's start in the segment's units: not the batch's value.
            raise Declined("a move right after a change of units", int(rows.lines[checked[changed[0]]]))
        split = []
        for unit in set(units.tolist()):
            pick = units == unit
            group = checked[pick]
            worst = line_deviations(
                rows.starts[group], rows.nominal[group], start_commands[pick], corrected[group],
                functools.partial(self.maps.intended, units=unit), functools.partial(self.maps.landing, units=unit),
                self.maps.lengths, self.screen)
            split.append(group[worst > self.tolerance])
        return np.sort(np.concatenate(split))


@dataclass(frozen=True)
class LaneState:
    """What the lane carries from one line to the next (:meth:`Lane.standing`): enough to read on from there."""

    modal: int
    line: int
    tracker: Tracker
    last_commanded: np.ndarray
    changed: bool
    tool: ToolLengths


@dataclass(frozen=True, slots=True)
class ReadState:
    """Where a reader of the output stands between two chunks (small and picklable).

    Each chunk's read-back starts from one and ends in another; the chunks'
    states must chain (see :func:`chained`), so the checks may run in any
    process and still read the output as one reader would.
    """

    modal: ModalState
    line: int
    known: tuple[bool, ...]
    nominal: tuple[float, ...]
    has_start: bool
    system_set: bool
    system: str | None
    inch: bool | None  # the targets read so far are in inches (None: no target yet)


def chained(end: ReadState, start: ReadState) -> bool:
    """Whether a chunk's read-back ended where the next one's began."""
    known = np.array(end.known)
    return (end.modal == start.modal and end.line == start.line and end.known == start.known
            and end.has_start == start.has_start and (end.system_set, end.system) == (start.system_set, start.system)
            and end.inch == start.inch
            and np.allclose(np.array(end.nominal)[known], np.array(start.nominal)[known], rtol=0, atol=1e-9))


class Checker:
    """Reads a rewritten chunk back and compares it with the plan.

    As :func:`rewriter.pipeline.rewrite._verify`: the same number of targets, each at
    its planned position (to 1e-9 of the larger of 1 and its magnitude). It
    reads the output with the lane's reader and shapes (a shape's meaning is
    the grammar's and the extractor's, whoever asked first).
    """

    def __init__(self, binding: Binding, path: str) -> None:
        self.book = shared_book(binding)
        self.reader = Reader(self.book)
        self.n = len(binding.letters)
        self.path = path

    def check(self, out: str, plan: Plan, start: ReadState) -> ReadState:
        """Check one chunk read from ``start``; where the reader stands after it."""
        commanded = plan.commanded
        tracker = Tracker(self.n)
        tracker.known[:], tracker.nominal[:] = start.known, start.nominal
        tracker.has_start, tracker.system_set, tracker.system = start.has_start, start.system_set, start.system
        tracker.inch = start.inch
        try:
            read = self.reader.read(out, self.book.modal_id(start.modal), start.line)
            at = tracker.positions(read, self.reader.tables, read.parts[1::2], start.line)
        except Declined as error:
            # The output's skeletons are the input's (plus added words), which the lane took: a line
            # it cannot read back as the grammar reads it is the lane's own mistake, never passed on.
            raise VerificationError(self.path, f"the output cannot be read back as the grammar reads it: "
                                               f"{error}") from None
        if len(at.lines) != len(commanded):
            raise VerificationError(self.path, f"{len(commanded)} targets planned, {len(at.lines)} read back")
        expected = commanded / _SCALE
        tolerance = 1e-9 * np.maximum(1.0, np.abs(expected).max(axis=1, initial=0.0))
        off = np.flatnonzero(np.any(np.abs(at.nominal - expected) > tolerance[:, None], axis=1))
        if len(off):
            i = int(off[0])
            raise VerificationError(self.path, f"line {start.line + int(at.lines[i])}: read back "
                                               f"{at.nominal[i].tolist()}, planned {expected[i].tolist()}")
        self._check_arcs(at, read, plan, start.line)
        return _state(self.book.modals[read.modal_after], start.line + len(read.transitions) - plan.added, tracker)


    def _check_arcs(self, at: Positions, read: ChunkRead, plan: Plan, first_line: int) -> None:
        """As :func:`rewriter.pipeline.rewrite._check_arc_radius` and ``_check_arc_sweep``: every arc read back
        passes a controller's radius check and turns as far as the intended one."""
        tids = read.transitions[at.lines]
        tables = self.reader.tables
        try:
            arcs = arc_rows(at, tables, tids, read.parts[1::2], first_line)
        except Declined as error:
            raise VerificationError(self.path, f"an arc read back is not an arc: {error}") from None
        if arcs is None:
            if len(plan.arc_rows):
                raise VerificationError(self.path, f"{len(plan.arc_rows)} arcs planned, none read back")
            return
        if not np.array_equal(arcs.rows, plan.arc_rows):
            raise VerificationError(self.path, f"{len(plan.arc_rows)} arcs planned, {len(arcs.rows)} read back")
        start = np.take_along_axis(at.starts[arcs.rows], arcs.planes, axis=1)
        end = np.take_along_axis(at.nominal[arcs.rows], arcs.planes, axis=1)
        refused = written_arcs_refused(start, end, arcs.centres, tables.units[tids[arcs.rows]].tolist())
        sweep = arc_sweeps(start, end, arcs.centres, arcs.clockwise)
        for k in np.flatnonzero(refused | (np.abs(sweep - plan.sweeps) > np.pi / 2))[:1].tolist():
            line = first_line + int(at.lines[arcs.rows[k]])
            if refused[k]:
                mismatch = radius_mismatches(start[k:k + 1], end[k:k + 1], arcs.centres[k:k + 1])[0]
                raise VerificationError(self.path, f"line {line}: the arc's start and end radii differ by "
                                                   f"{mismatch:.6g}, more than a controller accepts")
            raise VerificationError(self.path, f"line {line}: the kept arc would turn {np.degrees(sweep[k]):.1f}°, "
                                               f"the program means {np.degrees(plan.sweeps[k]):.1f}°")


def _stepped(held: np.ndarray, steps: np.ndarray, sets: np.ndarray) -> np.ndarray:
    """Positions of one coordinate along a chunk with G91 steps.

    ``held`` is where the last absolute number (or the chunk's start) put the coordinate at each row;
    ``steps`` the G91 steps (0 elsewhere). After each setting row (and from the chunk's start) the steps
    are added one at a time, in order, as the whole-file tracker adds them, so the floats agree to the bit.
    """
    out = held.copy()
    begins = [0, *np.flatnonzero(sets).tolist()]
    ends = [*begins[1:], len(held)]
    for begin, end in zip(begins, ends):
        first = begin + 1 if sets[begin] else begin  # a setting row is its own value
        if first < end:
            out[first:end] = np.add.accumulate(np.concatenate([[held[begin]], steps[first:end]]))[1:]
    return out


def _unspellable_line(at: Positions, rows: Rows, corrected: np.ndarray, tokens: np.ndarray) -> int:
    """The line of the first target whose numbers :func:`~.spelling.quantize_scaled` refuses (not finite, too
    large, a word with more decimals than the lane compares): a part handed over starts there, not before."""
    given = at.token >= 0
    decimals = np.zeros(at.token.shape, dtype=np.int64)
    decimals[given] = decimals_of(tokens[at.token[given]].tolist())[0]
    rows_bad = np.flatnonzero(np.any(unspellable(corrected, decimals), axis=1))
    return int(rows.lines[rows_bad[0] if len(rows_bad) else 0])


def modal_after(signature: Signature, text: str, start: ModalState | None = None) -> ModalState:
    """The modal state in force after ``text``, lines of a program read from ``start`` (None: its first
    lines), as the lane reads it."""
    book = shared_book(binding_for(signature, Dialect.GCODE))
    read = Reader(book).read(text, book.modal_id(start or ModalState()), 1, parse_only=True)
    return book.modals[read.modal_after]


def _state(modal: ModalState, line: int, tracker: Tracker) -> ReadState:
    return ReadState(modal, line, tuple(tracker.known.tolist()), tuple(tracker.nominal.tolist()), tracker.has_start,
                     tracker.system_set, tracker.system, tracker.inch)


def arc_rows(at: Positions, tables: Tables, tids: np.ndarray, tokens: list[str], first_line: int) -> ArcRows | None:
    """The chunk's arc targets (None when it has none), as ``Tracker._arc_words`` reads them.

    The centre is absolute, from I/J/K (from the start unless G90.1) or from
    R; an arc must start where every axis is known.
    """
    rows = np.flatnonzero(tables.is_arc[tids])
    if not len(rows):
        return None
    unknown = np.flatnonzero(~at.has_start[rows])
    if len(unknown):
        raise Declined("an arc whose start is not known", first_line + int(at.lines[rows[unknown[0]]]))
    arc = tids[rows]
    planes, clockwise = tables.arc_plane[arc], tables.arc_clockwise[arc]
    start = np.take_along_axis(at.starts[rows], planes, axis=1)
    end = np.take_along_axis(at.nominal[rows], planes, axis=1)
    first = at.first_token[rows]
    centres = np.empty((len(rows), 2))
    radius_token = tables.arc_radius[arc]
    by_radius = np.flatnonzero(radius_token >= 0)
    if len(by_radius):
        radius = _floats(tokens, first[by_radius] + radius_token[by_radius])
        _within_magnitude(radius, first_line + at.lines[rows[by_radius]])
        shortfall = _shortfalls(tables.inch[arc[by_radius]])
        centres[by_radius], ok = centres_from_radius(start[by_radius], end[by_radius], radius, clockwise[by_radius],
                                                     shortfall)
        for k in np.flatnonzero(~ok)[:1].tolist():
            i = by_radius[k]
            try:  # for its message
                centre_from_radius(start[i], end[i], float(radius[k]), bool(clockwise[i]), float(shortfall[k]))
            except ValueError as error:
                raise Declined(str(error), first_line + int(at.lines[rows[i]])) from None
    by_centre = np.flatnonzero(radius_token < 0)
    if len(by_centre):
        offsets = np.zeros((len(by_centre), 2))
        for m in range(2):
            token = tables.arc_centre[arc[by_centre], m]
            given = token >= 0
            offsets[given, m] = _floats(tokens, first[by_centre[given]] + token[given])
        _within_magnitude(offsets, first_line + at.lines[rows[by_centre]])
        absolute = tables.arc_absolute[arc[by_centre]]
        centres[by_centre] = np.where(absolute[:, None], offsets, start[by_centre] + offsets)
        _check_radii(start[by_centre], end[by_centre], centres[by_centre], tables.units[arc[by_centre]],
                     first_line + at.lines[rows[by_centre]])
    return ArcRows(rows, planes, centres, clockwise)


def _shortfalls(inch: np.ndarray) -> np.ndarray:
    """Per R-form arc, :data:`rewriter.pipeline.track.RADIUS_SHORTFALL` in its units."""
    return np.where(inch, RADIUS_SHORTFALL["in"], RADIUS_SHORTFALL["mm"])


def _within_magnitude(values: np.ndarray, lines: np.ndarray) -> None:
    """Arc words beyond :data:`rewriter.text.limits.MAX_MAGNITUDE` are the whole-file path's to report, located."""
    inside = np.abs(values) <= MAX_MAGNITUDE
    if not np.all(inside):
        bad = np.flatnonzero(~inside.reshape(len(lines), -1).all(axis=1))[0]
        raise Declined("an arc word beyond the rewriter's magnitude limit", int(lines[bad]))


def _check_radii(start: np.ndarray, end: np.ndarray, centre: np.ndarray, units: np.ndarray, lines: np.ndarray) -> None:
    """An arc the program gives with radii a controller rejects is the whole-file path's to report, and
    so is a spiral (radii that differ by more than the printed digits), which its read-back allows for."""
    bad = np.flatnonzero(written_arcs_refused(start, end, centre, units.tolist()))
    if len(bad):
        raise Declined("an arc whose start and end radii differ", int(lines[bad[0]]))


def _floats(tokens: list[str], where: np.ndarray) -> np.ndarray:
    """The numbers of the tokens at ``where``."""
    return np.fromiter(map(float, map(tokens.__getitem__, where.tolist())), float, len(where))


class ToolLengths:
    """Where a program first sets a tool length after its first robot target, and targets after it.

    The whole-file pipeline notes what that implies with the correction's
    gradient along Z over the targets after the line
    (:mod:`rewriter.pipeline.tool_offsets`); the lane keeps the first
    :data:`SAMPLE` of them (flat memory) to measure it on.
    """

    SAMPLE = 4096

    def __init__(self) -> None:
        self.targets_seen = False
        self.noted = False  # a head already said it
        self.line: tuple[int, str] | None = None  # the line's number and text
        self.rows: list[np.ndarray] = []
        self.units: list = []

    def after_part(self, noted: bool) -> None:
        self.targets_seen, self.noted = True, self.noted or noted  # a part ends at a target

    def chunk(self, text: str, first: int, tool_lines: np.ndarray, at: Positions,
              units: Callable[[], np.ndarray]) -> None:
        """A chunk's tool length lines (indices in the chunk) and targets; ``units`` gives the targets' units
        (only worked out when they are kept: most chunks have no such line)."""
        if self.line is None and len(tool_lines) and not self.noted:
            earlier = at.lines[0] if len(at.lines) else len(text)
            after_target = tool_lines[tool_lines > earlier] if not self.targets_seen else tool_lines
            if len(after_target):
                i = int(after_target[0])
                self.line = (first + i, text.split("\n", i + 1)[i])
                keep = at.lines >= i  # a target on the line itself comes after its G43 (read.py)
                self._sample(at.nominal[keep], units()[keep])
        elif self.line is not None and self._room() and len(at.lines):
            self._sample(at.nominal, units())
        self.targets_seen |= bool(len(at.lines))

    def _room(self) -> int:
        return self.SAMPLE - sum(len(r) for r in self.rows)

    def _sample(self, rows: np.ndarray, units: np.ndarray) -> None:
        room = self._room()
        if room > 0 and len(rows):
            self.rows.append(rows[:room])
            self.units += units[:room].tolist()

    def note(self, path: str, binding: Binding, signature: Signature) -> tuple[str, ...]:
        """The whole-file pipeline's note, for the line found (none if there is none, or no target after it)."""
        if self.line is None or not self.rows:
            return ()
        gradient = z_gradient(np.vstack(self.rows), self.units, binding, signature)
        if gradient is None:
            return ()
        number, text = self.line
        # The event's column and name, as the whole-file pipeline reads them.
        event = next(item for item in parse_gcode(SourceText(text, path)).items if isinstance(item, Event)
                     and item.kind is EventKind.FRAME and item.command.upper() in TOOL_LENGTH_CODES)
        return (tool_length_note(path, number, event.column, event.command, gradient),)


class Lane:
    """Rewrites one G-code program chunk by chunk: read, track and spell here; kinematics and checks
    through ``stages`` (in this process, or a worker's, see :mod:`rewriter.pipeline.columnar.stream`)."""

    def __init__(self, signature: Signature, binding: Binding, path: str, parse_only: bool = False) -> None:
        if any(letter is None for letter in binding.letters):
            raise Declined("a model coordinate without a program word")
        if any(a.error_table_reverse is not None for a in signature.actuators):
            raise Declined("direction-dependent error tables (read along the whole program)")
        self.binding = binding
        self.parse_only = parse_only  # an identity signature: the program is only read
        n = len(binding.letters)
        self.book = shared_book(binding)
        self.reader = Reader(self.book)
        self.tracker = Tracker(n)
        self.modal = self.book.modal_id(ModalState())  # LinuxCNC's start: G90, G17, units unknown
        self.line = 1  # number of the chunk's first line
        self.last_commanded = np.zeros(n, dtype=np.int64)
        self.changed = False
        self.tool = ToolLengths()
        # decimals_for by coordinate, for mm (column 0) and inch (column 1)
        self._decimals = np.array([[decimals_for(binding, j, u) for u in ("mm", "in")] for j in range(n)],
                                  dtype=np.int64)

    def go_on_from(self, part: Part) -> None:
        """Continue after a part the whole-file pipeline rewrote: its modal state, position and last command."""
        end = part.end
        self.modal = self.book.modal_id(part.modal)
        self.line = part.last_line + 1
        tracker = self.tracker
        tracker.known[:], tracker.nominal[:] = True, end.nominal
        tracker.has_start = True
        if not tracker.system_set:  # a head: the robot's frame is its first target's
            tracker.system_set, tracker.system = True, part.modal.coordinate_system
        tracker.inch = part.modal.units == "in"
        scaled = scaled_integers(end.commanded)
        if scaled is None:
            raise Declined("a part that ends on a number with more decimals than the lane spells", part.last_line)
        self.last_commanded = scaled
        self.changed = self.changed or part.changed
        self.tool.after_part(part.tool_length_noted)

    def standing(self) -> LaneState:
        """Where the lane stands now, to come back to (:meth:`stand_at`)."""
        return LaneState(self.modal, self.line, copy.deepcopy(self.tracker), self.last_commanded.copy(),
                         self.changed, copy.deepcopy(self.tool))

    def stand_at(self, state: LaneState) -> None:
        self.modal, self.line, self.changed = state.modal, state.line, state.changed
        self.tracker, self.tool = copy.deepcopy(state.tracker), copy.deepcopy(state.tool)
        self.last_commanded = state.last_commanded.copy()

    def resume(self, corrected: np.ndarray, units: str | None) -> Resume | None:
        """Where a part that starts at the next line starts (``corrected``, ``units``: the kinematics' last
        target), or None where only the whole program says (see :meth:`resume_at`)."""
        tracker = self.tracker
        if not (tracker.known.all() and tracker.has_start) or tracker.ended:
            return None
        return self.resume_at(self.book.modals[self.modal], tracker.nominal, self.last_commanded, corrected, units)

    def resume_at(self, modal: ModalState, nominal: np.ndarray, commanded: np.ndarray, corrected: np.ndarray,
                  units: str | None) -> Resume | None:
        """Where a part starts after a target at ``nominal``, commanded as ``commanded`` (scaled integers),
        corrected to ``corrected``; None while a tool length or cutter compensation is in force (their notes
        read along the whole program)."""
        if self.tool.line is not None or modal.cutter is not None:
            return None
        end = Continuation(tuple(nominal.tolist()), tuple(corrected.tolist()), from_scaled(commanded), units)
        return Resume(modal, end, self.tracker.system)

    def modal_before(self, pending: Pending, index: int) -> ModalState:
        """The modal state in force before the chunk's line ``index`` (0-based)."""
        if index == 0:
            return pending.before.modal
        return self.book.modals[self.book.transitions[int(pending.read.transitions[index - 1])].modal_after]

    def read(self, text: str) -> Pending:
        """Read and track a chunk: what its kinematics need (``rows``; None when it has no target)."""
        before = None if self.parse_only else _state(self.book.modals[self.modal], self.line, self.tracker)
        read = self.reader.read(text, self.modal, self.line, self.parse_only)
        first = self.line
        self.modal = read.modal_after
        self.line += len(read.transitions)
        if self.parse_only:
            return Pending(text, read, None, None)
        tables = self.reader.tables
        at = self.tracker.positions(read, tables, read.parts[1::2], first)
        self.tool.chunk(text, first, np.flatnonzero(tables.tool_length[read.transitions]), at,
                        lambda: tables.units[read.transitions[at.lines]])
        if not len(at.lines):
            return Pending(text, read, at, None, before)
        beyond = np.flatnonzero(~np.all(np.abs(at.nominal) <= MAX_MAGNITUDE, axis=1))
        if len(beyond):  # the whole-file path reports it, located (rewriter.text.limits)
            raise Declined("a number beyond the rewriter's magnitude limit", first + int(at.lines[beyond[0]]))
        tids = read.transitions[at.lines]
        rows = Rows(at.lines + first, at.nominal, at.starts, tables.line[tids] & at.has_start,
                    tables.units[tids].tolist(), arc_rows(at, tables, tids, read.parts[1::2], first))
        return Pending(text, read, at, rows, before)

    def check_start(self, pending: Pending) -> ReadState:
        """Where a reader of the output stands before this chunk: as the input's reader, at the
        positions the previous chunks command (call before :meth:`spell` of this chunk)."""
        before = pending.before
        assert before is not None
        return ReadState(before.modal, before.line, before.known, tuple((self.last_commanded / _SCALE).tolist()),
                         before.has_start, before.system_set, before.system, before.inch)

    def spell(self, pending: Pending, corrected: Corrected | None) -> tuple[str, Plan]:
        """The rewritten chunk and what it commands, from its corrected values."""
        at, rows = pending.at, pending.rows
        if rows is None or corrected is None:
            return pending.text, Plan(np.zeros((0, len(self.binding.letters)), dtype=np.int64), _NO_ROWS, np.zeros(0))
        parts = np.array(pending.read.parts, dtype=object)
        tables = self.reader.tables
        tids = pending.read.transitions[at.lines]
        commanded, appended = self._spell(at, rows, corrected.values, tables, tids, parts)
        arcs = corrected.arcs
        if arcs is not None:  # the planner's order: numbers, arc words, added words
            self._arc_words(at, rows, arcs, commanded, tables, tids, parts[1::2])
        if any(len(added) for added, _, _ in appended):
            self._append_words(at, tables, tids, parts[1::2], appended)
        self.last_commanded = commanded[-1].copy()
        if arcs is None:
            return "".join(parts.tolist()), Plan(commanded, _NO_ROWS, np.zeros(0))
        return "".join(parts.tolist()), Plan(commanded, arcs.rows, arcs.sweeps)

    def _arc_words(self, at: Positions, rows: Rows, arcs: KeptArcRows, commanded: np.ndarray,
                   tables: Tables, tids: np.ndarray, tokens: np.ndarray) -> None:
        """Kept arcs' centre words, as :meth:`rewriter.pipeline.plan.Planner._arc_words` writes them: the
        quantised centre, relative to the quantised start (unless G90.1), or the R whose centre lies nearest
        it (:func:`rewriter.robot.path.written_radii`). All arcs of the chunk are quantised and spelled in one batch."""
        r, arc = arcs.rows, tids[arcs.rows]
        planes = tables.arc_plane[arc]
        inch = tables.inch[arc].astype(np.int64)
        places = self._decimals[planes, inch[:, None]]
        try:
            centre = quantize_scaled(arcs.centres.ravel(), places.ravel()).reshape(-1, 2)
        except NotSpellable as error:
            bad = np.flatnonzero(np.any(unspellable(arcs.centres, places), axis=1))
            raise Declined(str(error), int(rows.lines[r[bad[0] if len(bad) else 0]])) from None
        centre *= 10 ** (SCALE_DECIMALS - places)
        before = np.where((r > 0)[:, None], commanded[np.maximum(r - 1, 0)], self.last_commanded)
        relative = centre - np.take_along_axis(before, planes, axis=1)
        first = at.first_token[r]
        radius_token = tables.arc_radius[arc]
        by_radius = np.flatnonzero(radius_token >= 0)
        where = [first[by_radius] + radius_token[by_radius]]
        negative = np.array([float(t) < 0 for t in tokens[where[0]].tolist()], dtype=bool)
        minimum = [places[by_radius].max(axis=1, initial=0)]
        ends = np.take_along_axis(commanded[r[by_radius]], planes[by_radius], axis=1) / _SCALE
        radius, _ = written_radii(np.take_along_axis(before[by_radius], planes[by_radius], axis=1) / _SCALE, ends,
                                  centre[by_radius] / _SCALE, tables.arc_clockwise[arc[by_radius]], negative,
                                  10.0 ** -minimum[0], _shortfalls(tables.inch[arc[by_radius]]))
        values = [radius]
        by_centre = np.flatnonzero(radius_token < 0)
        token = tables.arc_centre[arc[by_centre]]
        offset = np.where(tables.arc_absolute[arc[by_centre], None], centre[by_centre], relative[by_centre])
        lacking = np.flatnonzero(np.any((token < 0) & (offset != 0), axis=1))
        if len(lacking):
            raise Declined("an arc whose centre needs a word it lacks", int(rows.lines[r[by_centre[lacking[0]]]]))
        given = token >= 0
        where.append((first[by_centre, None] + token)[given])
        values.append(offset[given] / _SCALE)
        minimum.append(places[by_centre][given])
        where_all = np.concatenate(where)
        try:
            changed, spelled, _ = spell(np.concatenate(values), tokens[where_all].tolist(), np.concatenate(minimum))
        except NotSpellable as error:
            # the arc whose radius or centre word the lane cannot spell: a part handed over starts there
            owners = np.concatenate([r[by_radius], np.broadcast_to(r[by_centre, None], given.shape)[given]])
            bad = np.flatnonzero(unspellable(np.concatenate(values), decimals_of(tokens[where_all].tolist())[0]))
            raise Declined(str(error), int(rows.lines[owners[bad[0]] if len(bad) else r[0]])) from None
        tokens[where_all[changed]] = spelled
        self.changed = self.changed or bool(len(changed))

    # --- quantising and spelling --------------------------------------------

    def _spell(self, at: Positions, rows: Rows, corrected: np.ndarray, tables: Tables, tids: np.ndarray,
               parts: np.ndarray) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray, list[str]]]]:
        """Quantise and spell the chunk's corrected values into ``parts``: the commanded values
        (scaled), and the robot words lines lack, to be added after the arcs' words."""
        k, n = corrected.shape
        inch = tables.inch[tids]
        tokens = parts[1::2]  # a view: assigning a token edits the chunk
        commanded = np.empty((k, n), dtype=np.int64)
        appended: list[tuple[np.ndarray, np.ndarray, list[str]]] = []
        relative = tables.relative[tids]
        try:
            for j in range(n):
                minimum = self._min_decimals(j, inch)
                given = at.token[:, j] >= 0
                if relative.any():
                    appended.append(self._spell_steps(j, at, rows, corrected[:, j], tokens, given, relative,
                                                      minimum, commanded))
                    continue
                where = at.token[given, j]
                changed, spelled, commanded[given, j] = spell(corrected[given, j], tokens[where].tolist(),
                                                              minimum[given], at.nominal[given, j])
                tokens[where[changed]] = spelled
                self.changed = self.changed or bool(len(changed))
                missing = np.flatnonzero(~given)
                if len(missing):
                    appended.append(self._missing(j, missing, corrected[missing, j], minimum[missing], commanded))
        except NotSpellable as error:
            raise Declined(str(error), _unspellable_line(at, rows, corrected, tokens)) from None
        return commanded, appended

    def _spell_steps(self, j: int, at: Positions, rows: Rows, corrected: np.ndarray, tokens: np.ndarray,
                     given: np.ndarray, relative: np.ndarray, minimum: np.ndarray,
                     commanded: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """Coordinate ``j`` of a chunk with G91 lines, as the planner writes it: every target quantised to
        its literal's resolution (the coordinate's where the line lacks it); an absolute line writes that,
        a G91 line the step from where the target before left the robot. Returns the words to add.

        The planner adds the steps one at a time and carries what a step's spelling drops; the lane
        writes the steps it can spell exactly (a commanded position on the grid of the step after it,
        which the same resolution throughout gives) and leaves any other program to the whole-file path.
        """
        texts = tokens[at.token[given, j]].tolist()
        places = minimum.copy()
        places[given] = np.maximum(decimals_of(texts)[0], minimum[given])
        q = quantize_scaled(corrected, places)  # first: NotSpellable for more decimals than the lane compares
        scale = 10 ** (SCALE_DECIMALS - places)
        q = q * scale
        before = np.concatenate([[self.last_commanded[j]], q[:-1]])
        step = q - before
        if np.any(relative & (step % scale != 0)):
            row = int(np.flatnonzero(relative & (step % scale != 0))[0])
            raise Declined("a G91 step after a position written with more decimals than it", int(rows.lines[row]))
        commanded[:, j] = q
        written = np.where(relative, step, q) / _SCALE  # exact: a scaled integer below 2**53 over a power of ten
        where = at.token[given, j]
        originals = at.nominal[given, j]
        originals = np.where(relative[given], np.fromiter(map(float, texts), float, len(texts)), originals)
        changed, spelled, _ = spell(written[given], texts, minimum[given], originals)
        tokens[where[changed]] = spelled
        self.changed = self.changed or bool(len(changed))
        missing = np.flatnonzero(~given & (q != before))  # a line that lacks the word, where the robot must move
        nonzero, spelled, _ = spell(written[missing], ["0"] * len(missing), minimum[missing])
        words = np.full(len(missing), "0", dtype=object)
        words[nonzero] = spelled
        return missing, np.full(len(missing), j), words.tolist()

    def _missing(self, j: int, rows: np.ndarray, values: np.ndarray, minimum: np.ndarray,
                 commanded: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """Coordinate ``j`` of targets that do not write it: the rows where it must now be written.

        As the planner: quantised to the coordinate's resolution, and written
        when that differs from where the previous target left it.
        """
        nonzero, spelled, commanded[rows, j] = spell(values, ["0"] * len(rows), minimum)
        words = np.full(len(rows), "0", dtype=object)  # a zero keeps the template's spelling
        words[nonzero] = spelled
        before = np.where(rows > 0, commanded[np.maximum(rows - 1, 0), j], self.last_commanded[j])
        moves = commanded[rows, j] != before
        return rows[moves], np.full(int(moves.sum()), j), words[moves].tolist()

    def _min_decimals(self, j: int, inch: np.ndarray) -> np.ndarray:
        """:func:`rewriter.pipeline.plan.decimals_for` per row: the resolution coordinate ``j`` is written to."""
        return self._decimals[j, inch.astype(np.int64)]

    def _append_words(self, at: Positions, tables: Tables, tids: np.ndarray, tokens: np.ndarray,
                      appended: list[tuple[np.ndarray, np.ndarray, list[str]]]) -> None:
        """Robot words a line lacks but must now carry, after its last number, in coordinate order."""
        rows = np.concatenate([a[0] for a in appended])
        coords = np.concatenate([a[1] for a in appended])
        words = [w for a in appended for w in a[2]]
        letters = self.binding.letters
        for i in np.lexsort((coords, rows)).tolist():
            row, j = int(rows[i]), int(coords[i])
            tid = int(tids[row])
            letter = letters[j].lower() if tables.lower[tid] else letters[j]
            g = int(at.first_token[row] + tables.last[tid])
            tokens[g] += ("" if tables.glued[tid] else " ") + letter + words[i]
        self.changed = True


def _joined(parts: list, lengths: list[int]) -> np.ndarray | None:
    """The blocks' arrays end to end; ``None`` for a field no block has (a model that gives no reasons)."""
    if all(p is None for p in parts):
        return None
    return np.concatenate([p if p is not None else np.full(n, None, dtype=object) for p, n in zip(parts, lengths)])
