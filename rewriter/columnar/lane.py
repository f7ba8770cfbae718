"""The columnar lane: a G-code program rewritten chunk by chunk, in arrays.

Each chunk of lines is split once by :data:`rewriter.columnar.shapes.TOKEN`
into text fragments and tokens (numbers after word letters, comments); each
line's skeleton names its :class:`~rewriter.columnar.shapes.Transition`, so
the only per-line Python is one dictionary step of the modal state. Targets
become rows of arrays, and the rest is the whole-file pipeline's arithmetic
on those rows, batched per chunk:

- positions are forward-filled per coordinate (absolute programs only);
- :func:`rewriter.correction.correct` corrects every target of the chunk;
- every G1 segment's deviation is measured as :mod:`rewriter.interior` does
  (:func:`rewriter.path.line_deviations`), and a program that would need a
  segment split is handed to the whole-file pipeline;
- numbers are quantised and spelled as :mod:`rewriter.plan` does
  (:mod:`rewriter.columnar.spelling`), robot words a line lacks are added;
- the edited tokens are joined back with the untouched fragments, and the
  output chunk is read again and its positions compared with the plan.

State that crosses chunks (modal state, last position, last command) is
small and fixed, so memory does not grow with the file. Anything the lane
does not reproduce raises :class:`~rewriter.columnar.shapes.Declined`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from rewriter.binding import Binding
from rewriter.columnar.shapes import PLACEHOLDER, TOKEN, Declined, ShapeBook
from rewriter.columnar.spelling import SCALE_DECIMALS, NotSpellable, spell
from rewriter.correction import Correction, correct
from rewriter.errors import VerificationError
from rewriter.interior import PathMaps
from rewriter.ir import ModalState
from rewriter.path import line_deviations
from rewriter.signature import Signature

_SCALE = 10.0**SCALE_DECIMALS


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
        self.units = np.array([t.units for t in ts], dtype=object)
        self.system = np.array([t.coordinate_system for t in ts], dtype=object)
        n = len(book.binding.letters)
        self.robot = np.array([t.robot if t.point else (-1,) * n for t in ts], dtype=np.int64).reshape(-1, n)
        self.last = np.array([t.last for t in ts], dtype=np.int64)
        self.glued = np.array([t.glued for t in ts], dtype=bool)
        self.lower = np.array([t.lower for t in ts], dtype=bool)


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
        lines = text.split("\n")
        if text.endswith("\n"):
            skeletons.pop()
            lines.pop()
        book = self.book
        ids = book.shape_ids(skeletons, lines)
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


class Tracker:
    """Absolute positions across chunks (absolute G0/G1 only; see :mod:`rewriter.track`)."""

    def __init__(self, n: int) -> None:
        self.known = np.zeros(n, dtype=bool)
        self.nominal = np.zeros(n)
        self.has_start = False  # the last target's position is where the next move starts
        self.system: object = _UNSET

    def positions(self, read: ChunkRead, tables: Tables, tokens: list[str], first_line: int) -> Positions:
        tids = read.transitions
        barrier = tables.barrier[tids]
        before = np.cumsum(barrier) - barrier  # barriers strictly before each line
        lines = np.flatnonzero(tables.point[tids])
        k, n = len(lines), len(self.known)
        segment = before[lines]
        token = tables.robot[tids[lines]]
        token = np.where(token >= 0, read.first_token[lines, None] + token, -1)
        nominal = np.empty((k, n))
        for j in range(n):
            given = token[:, j] >= 0
            values = np.full(k, np.nan)
            values[given] = np.fromiter(map(float, map(tokens.__getitem__, token[given, j].tolist())), float)
            last = np.maximum.accumulate(np.where(given, np.arange(k), -1)) if k else np.zeros(0, np.int64)
            in_chunk = (last >= 0) & (segment[np.maximum(last, 0)] == segment)
            carried = ~in_chunk & (segment == 0) & self.known[j]
            if not np.all(in_chunk | carried):
                i = int(np.flatnonzero(~(in_chunk | carried))[0])
                raise Declined("a target whose position is not known", first_line + int(lines[i]))
            nominal[:, j] = np.where(in_chunk, values[np.maximum(last, 0)], self.nominal[j])
        has_start = np.zeros(k, dtype=bool)
        starts = np.empty((k, n))
        if k:
            has_start[1:] = segment[1:] == segment[:-1]
            has_start[0] = self.has_start and segment[0] == 0
            starts[1:], starts[0] = nominal[:-1], self.nominal
        self._check_systems(tables.system[tids[lines]], lines, first_line)
        barriers = int(before[-1] + barrier[-1]) if len(tids) else 0
        self._advance(nominal, barriers > (int(segment[-1]) if k else 0))
        return Positions(lines, nominal, token, read.first_token[lines], starts, has_start)

    def _check_systems(self, systems: np.ndarray, lines: np.ndarray, first_line: int) -> None:
        if not len(systems):
            return
        if self.system is _UNSET:
            self.system = systems[0]  # the robot's frame: the first target's work coordinate system
        other = np.flatnonzero(systems != self.system)
        if len(other):
            raise Declined("the work coordinate system changes", first_line + int(lines[other[0]]))

    def _advance(self, nominal: np.ndarray, barrier_after: bool) -> None:
        """Carry the chunk's last position; a barrier after it makes everything unknown."""
        if len(nominal):
            self.nominal = nominal[-1].copy()
            self.known[:] = True
            self.has_start = True
        if barrier_after:
            self.known[:] = False
            self.has_start = False


_UNSET = object()


class Lane:
    """Rewrites one G-code program chunk by chunk; state carried between chunks."""

    def __init__(self, signature: Signature, binding: Binding, tolerance: float | None, path: str,
                 parse_only: bool = False) -> None:
        if any(letter is None for letter in binding.letters):
            raise Declined("a model coordinate without a program word")
        if any(a.error_table_reverse is not None for a in signature.actuators):
            raise Declined("direction-dependent error tables (read along the whole program)")
        self.signature = signature
        self.binding = binding
        self.path = path
        self.parse_only = parse_only  # an identity signature: the program is only read
        self.tolerance = tolerance
        self.maps = PathMaps(binding, signature)
        n = len(binding.letters)
        self.book = ShapeBook(binding)
        self.reader = Reader(self.book)
        self.tracker, self.check_tracker = Tracker(n), Tracker(n)
        self.modal = self.book.modal_id(ModalState())  # LinuxCNC's start: G90, G17, units unknown
        self.line = 1  # number of the chunk's first line
        self.last_corrected = np.zeros(n)
        self.last_units: str | None = None
        self.last_commanded = np.zeros(n, dtype=np.int64)
        self.changed = False

    def rewrite(self, text: str) -> str:
        """The rewritten chunk (whole lines); raises :class:`Declined`."""
        read = self.reader.read(text, self.modal, self.line, self.parse_only)
        if self.parse_only:
            self.modal = read.modal_after
            self.line += len(read.transitions)
            return text
        tables = self.reader.tables
        parts = read.parts
        tokens = parts[1::2]
        at = self.tracker.positions(read, tables, tokens, self.line)
        if len(at.lines):
            commanded = self._compensate(at, read, tables, tokens, parts)
        else:
            commanded = np.zeros((0, len(self.binding.letters)), dtype=np.int64)
        out = "".join(parts)
        self._verify(out, commanded)
        self.modal = read.modal_after
        self.line += len(read.transitions)
        return out

    # --- compensation -------------------------------------------------------

    def _compensate(self, at: Positions, read: ChunkRead, tables: Tables, tokens: list[str],
                    parts: list[str]) -> np.ndarray:
        tids = read.transitions[at.lines]
        units = tables.units[tids].tolist()
        correction = correct(self.binding, self.signature, at.nominal, units)
        self._check_limits(correction, at)
        if self.tolerance is not None:
            self._check_interiors(at, correction.values, tables.line[tids], units)
        commanded = self._spell(at, correction.values, units, tables, tids, tokens, parts)
        self.last_corrected = correction.values[-1].copy()
        self.last_units = units[-1]
        self.last_commanded = commanded[-1].copy()
        return commanded

    def _check_limits(self, correction: Correction, at: Positions) -> None:
        bad = ~correction.converged
        for actuator, joints in zip(self.signature.actuators, correction.real_joints.T):
            low, high = actuator.travel
            bad |= (joints < low - 1e-12) | (joints > high + 1e-12)
        if np.any(bad):
            line = self.line + int(at.lines[np.flatnonzero(bad)[0]])
            raise Declined("a target the identified robot cannot reach", line)

    def _check_interiors(self, at: Positions, corrected: np.ndarray, is_line: np.ndarray, units: list) -> None:
        """Every G1 with a known start must stay within the tolerance unsplit (else: whole-file path)."""
        rows = np.flatnonzero(is_line & at.has_start)
        if not len(rows):
            return
        starts = at.starts[rows]
        start_commands = np.where((rows > 0)[:, None], corrected[rows - 1], self.last_corrected)
        all_units = np.array([self.last_units, *units], dtype=object)
        row_units = all_units[rows + 1]
        changed = np.flatnonzero(row_units != all_units[rows])
        if len(changed):
            # The whole-file path corrects a segment's start in the segment's units: not the batch's value.
            raise Declined("a move right after a change of units", self.line + int(at.lines[rows[changed[0]]]))
        for unit in set(row_units.tolist()):
            pick = row_units == unit
            group = rows[pick]
            worst = line_deviations(
                starts[pick], at.nominal[group], start_commands[pick], corrected[group],
                functools.partial(self.maps.intended, units=unit), functools.partial(self.maps.landing, units=unit),
                self.maps.lengths)
            over = np.flatnonzero(worst > self.tolerance)
            if len(over):
                raise Declined("a segment that must be split to stay on its path",
                               self.line + int(at.lines[group[over[0]]]))

    # --- quantising and spelling --------------------------------------------

    def _spell(self, at: Positions, corrected: np.ndarray, units: list, tables: Tables, tids: np.ndarray,
               tokens: list[str], parts: list[str]) -> np.ndarray:
        k, n = corrected.shape
        inch = np.array([u == "in" for u in units])
        commanded = np.empty((k, n), dtype=np.int64)
        appended: list[tuple[np.ndarray, np.ndarray, list[str]]] = []
        try:
            for j in range(n):
                minimum = self._min_decimals(j, inch)
                given = at.token[:, j] >= 0
                where = at.token[given, j]
                texts = [tokens[g] for g in where.tolist()]
                spelled, values = spell(corrected[given, j], texts, minimum[given])
                commanded[given, j] = values
                for g, old, new in zip(where.tolist(), texts, spelled):
                    if new is not old:
                        parts[2 * g + 1] = new
                        self.changed = True
                missing = np.flatnonzero(~given)
                if len(missing):
                    words, values = spell(corrected[missing, j], ["0"] * len(missing), minimum[missing])
                    commanded[missing, j] = values
                    before = np.where(missing > 0, commanded[np.maximum(missing - 1, 0), j], self.last_commanded[j])
                    moves = values != before
                    appended.append((missing[moves], np.full(moves.sum(), j), [w for w, m in zip(words, moves) if m]))
        except NotSpellable as error:
            raise Declined(str(error), self.line + int(at.lines[0])) from None
        if appended:
            self._append_words(at, tables, tids, parts, appended)
        return commanded

    def _min_decimals(self, j: int, inch: np.ndarray) -> np.ndarray:
        """As :func:`rewriter.plan.decimals_for`: 0.1 µm in mm, 0.25 µm in inch, 1e-4 degree."""
        if self.binding.revolute[j]:
            return np.full(len(inch), 4 if self.binding.angle_scale != 1.0 else 6)
        return np.where(inch, 5, 4)

    def _append_words(self, at: Positions, tables: Tables, tids: np.ndarray, parts: list[str],
                      appended: list[tuple[np.ndarray, np.ndarray, list[str]]]) -> None:
        """Robot words a line lacks but must now carry, after its last number, in coordinate order."""
        rows = np.concatenate([a[0] for a in appended])
        coords = np.concatenate([a[1] for a in appended])
        words = [w for a in appended for w in a[2]]
        order = np.lexsort((coords, rows))
        letters = self.binding.letters
        for i in order.tolist():
            row, j = int(rows[i]), int(coords[i])
            tid = int(tids[row])
            letter = letters[j].lower() if tables.lower[tid] else letters[j]
            g = int(at.first_token[row] + tables.last[tid])
            parts[2 * g + 1] += ("" if tables.glued[tid] else " ") + letter + words[i]
        self.changed = True

    # --- verification ---------------------------------------------------------

    def _verify(self, out: str, commanded: np.ndarray) -> None:
        """Read the output chunk back; it must command exactly the planned positions.

        As :func:`rewriter.rewrite._verify`: the same number of targets, each at
        its planned position (to 1e-9 of the larger of 1 and its magnitude).
        """
        read = self.reader.read(out, self.modal, self.line)
        at = self.check_tracker.positions(read, self.reader.tables, read.parts[1::2], self.line)
        if len(at.lines) != len(commanded):
            raise VerificationError(self.path, f"{len(commanded)} targets planned, {len(at.lines)} read back")
        expected = commanded / _SCALE
        tolerance = 1e-9 * np.maximum(1.0, np.abs(expected).max(axis=1, initial=0.0))
        off = np.flatnonzero(np.any(np.abs(at.nominal - expected) > tolerance[:, None], axis=1))
        if len(off):
            i = int(off[0])
            raise VerificationError(self.path, f"line {self.line + int(at.lines[i])}: read back "
                                               f"{at.nominal[i].tolist()}, planned {expected[i].tolist()}")
