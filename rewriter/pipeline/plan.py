"""From corrected absolute values to text edits, quantised with carry.

Each target's corrected absolute position is quantised to what its literal
can hold (Galil: integer counts; G-code: the literal's decimals, at least
4 in mm, 5 in inch). A relative number becomes the difference of quantised
absolute positions, so rounding errors never add up along a program. A
robot coordinate the statement does not carry must stay where it was: in
G-code a word is added when it must move; a Galil ``BG`` group gets a ``PAm=``
setting for an axis its ``BG`` starts (``rewriter.dialects.galil.plan``).

A target split for path fidelity becomes *pieces*: the original statement
commands the first piece, and new statements after it (new lines in G-code,
``LI``/``VP`` statements in Galil) command the others, each with only the
words it needs; the modal state of the original line carries over to them.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from decimal import Decimal

import numpy as np

from rewriter.pipeline.binding import PROGRAM_LENGTH_SCALE, Binding, Space
from rewriter.text.edits import Edit, merged_insertions
from rewriter.dialects.gcode.read import ends_program_at
from rewriter.errors import CompensationError, LocatedError
from rewriter.pipeline.interior import Interior, arc_of, turns_for
from rewriter.pipeline.linearized import galil_tag
from rewriter.pipeline.linearized import tag as linearized_tag
from rewriter.ir import Computed, Dialect, MotionKind, NumberLiteral, Program, Reference, Role, Slot, Target
from rewriter.text.numbers import GALIL_MAX, GALIL_MIN, format_like, quantize, style_of
from rewriter.text.source import Span
from rewriter.pipeline.polar import polar_end, spell
from rewriter.pipeline.track import ARC_KINDS, RADIUS_SHORTFALL, Point
from rewriter.robot.path import written_radii
from rewriter.text.words import (
    appended_words,
    block_delete_prefix,
    delete_word,
    has_motion_code,
    line_end,
    motion_code_edit,
    statement_is_last_on_line,
)

#: Galil LI segments are limited to this many counts per axis (DMC-4103 ref., LI).
GALIL_SEGMENT_MAX = 8_388_607
_CENTRE_WORD = {"X": "I", "Y": "J", "Z": "K"}


@dataclass(frozen=True)
class PlannedTarget:
    """One compensated target: what it now commands (absolute, program units) and its edits.

    ``pieces`` are the commanded end points of the statements that now carry
    the move, in order (one unless the move was split); ``centre`` is the
    commanded centre of a kept arc.
    """

    point: Point
    pieces: tuple[tuple[Decimal, ...], ...]
    edits: tuple[Edit, ...]
    start: tuple[Decimal, ...] | None = None
    centre: tuple[Decimal, Decimal] | None = None
    interior: Interior | None = None
    added: int = 0  # lines written for it besides its pieces' (a G91 cycle's hole written out as a block)

    @property
    def target(self) -> Target:
        return self.point.target

    @property
    def nominal(self) -> np.ndarray:
        return self.point.nominal

    @property
    def commanded(self) -> tuple[Decimal, ...]:
        """Where the target's statements leave the robot (the last piece)."""
        return self.pieces[-1]

    @property
    def lines_added(self) -> int:
        return len(self.pieces) - 1 + self.added


def decimals_for(binding: Binding, index: int, units: str | None) -> int:
    """Decimal places a G-code value needs: 0.1 µm in mm, 0.25 µm in inch, 1e-4 degree, or one count if finer.

    A drive that steps finer than that (the XYΘ stage's 0.05 µm screws and
    1 µ° rotation stage) gets as many places as one of its counts needs.
    """
    if binding.space is Space.COUNTS:
        return 0
    if binding.revolute[index]:
        places, unit = (4 if binding.angle_scale != 1.0 else 6), binding.angle_scale
    else:
        places, unit = (5 if units == "in" else 4), PROGRAM_LENGTH_SCALE[units or "mm"]
    step = binding.steps[index] if index < len(binding.steps) else None
    if step:
        places = max(places, math.ceil(-math.log10(step / unit) - 1e-9))
    return places


class Planner:
    """Quantises corrected values along a track and produces the edits."""

    def __init__(self, program: Program, binding: Binding, points: list[Point], corrected: np.ndarray,
                 vias: dict[int, np.ndarray], interiors: dict[int, Interior], undo: bool = False,
                 as_written: frozenset[int] = frozenset(), expressions: dict | None = None) -> None:
        self.program = program
        # Lines that run with different values, written as one affine expression (rewriter.pipeline.repeated).
        self.expressions = expressions or {}
        self.as_written = as_written  # point indices whose statements are left as they are
        self.source = program.source
        self.binding = binding
        self.points = points
        self.corrected = corrected  # (len(points), n): targets' corrected values, defined points' nominal
        self.vias = vias  # point index -> (k, n) corrected values of the split points
        self.interiors = interiors
        self.undo = undo
        self.commanded: list[tuple[Decimal, ...]] = []
        self.errors: list[LocatedError] = []
        # The G-code motion mode the rewritten program has where it differs from the original's.
        self.override: str | None = None
        self.override_end = 0
        self.cycles: dict[int, PlannedTarget] = {}  # the plans of a G91 canned cycle's later points
        self.cycle_words: tuple[Decimal, Decimal] | None = None  # the Z and R the last G91 cycle block wrote
        self.spline_kept = True  # the last G5 stays a G5 (so a G5 after it may still omit I J)

    def run(self) -> list[PlannedTarget]:
        planned = []
        for index, point in enumerate(self.points):
            if point.target is None:
                self.commanded.append(self._defined(point))
                continue
            if point.repeat is not None:  # a G91 canned cycle: its L holes are planned together
                if index not in self.cycles:
                    from rewriter.pipeline.cycles import plan_cycle

                    self.cycles.update(plan_cycle(self, index))
                plan = self.cycles.pop(index)
            elif point.rebase:
                plan = self._rebased(point)
            elif point.retract is not None:
                plan = self._retracted(point, self.corrected[index])
            elif index in self.as_written:
                plan = self._left_as_written(point)
            elif self.expressions and point.polar is None \
                    and (point.target.span.start, point.target.span.end) in self.expressions:
                # Not a polar line: its X Y are no affine function of its @ ^, so no expression serves its runs.
                plan = self._expression(point, self.expressions[(point.target.span.start, point.target.span.end)])
            else:
                plan = self._target(point, self.corrected[index], self.vias.get(index), self.interiors.get(index))
            self.commanded.append(plan.commanded)
            planned.append(plan)
        return planned

    @staticmethod
    def _frame(point: Point) -> tuple[Decimal, ...]:
        """robot - program for the point's statement (G-code work offsets), exact; zeros without one."""
        if point.frame is None:
            return (Decimal(0),) * len(point.nominal)
        return tuple(Decimal(repr(float(f))) for f in point.frame)

    def _on_grid(self, value: float, places: int, frame: Decimal) -> Decimal:
        """A robot-frame value quantised where the program writes it: on its own frame's grid."""
        return quantize(value - float(frame), places) + frame

    def _base(self, point: Point, index: int) -> Decimal:
        return self.commanded[point.base[index]][index] if point.base[index] >= 0 else Decimal(0)

    def _defined(self, point: Point) -> tuple[Decimal, ...]:
        if point.commanded is not None:  # where the text before a part of a program left the machine
            return point.commanded
        if point.rescale is not None or point.shift is not None:  # G20/G21, a move left as written
            scale = point.rescale if point.rescale is not None else np.ones(len(point.nominal))
            shift = point.shift if point.shift is not None else np.zeros(len(point.nominal))
            return tuple(self._base(point, i) * Decimal(repr(float(f))) + Decimal(repr(float(d)))
                         for i, (f, d) in enumerate(zip(scale, shift)))
        return tuple(
            Decimal(repr(float(point.nominal[i]))) if i in point.defines else self._base(point, i)
            for i in range(len(point.nominal))
        )

    # --- one target ----------------------------------------------------------

    def _target(self, point: Point, values: np.ndarray, via: np.ndarray | None,
                interior: Interior | None) -> PlannedTarget:
        ends = [*(via if via is not None else []), values]
        # Where the robot is before the move (for a VP this is not the sequence start its numbers use).
        start = tuple(self.commanded[point.before[i]][i] if point.before[i] >= 0 else Decimal(0)
                      for i in range(len(values)))
        if point.target.kind is MotionKind.CIRCLE:
            return self._circle(point, ends, start, interior)
        edits, first = self._first_piece(point, ends[0])
        pieces = [first]
        for end in ends[1:]:
            pieces.append(self._quantised(point, end, pieces[-1]))
        gcode_arc = point.target.kind in ARC_KINDS and self.program.dialect is Dialect.GCODE
        # A G5/G5.1 kept or linearized as rewriter.pipeline.splines decided (a G5.2 control point is a target).
        spline = point.spline is not None and point.spline.code != "G5.2"
        if spline:
            keep = interior is None or interior.keep
        else:
            keep = interior is not None and interior.keep_arc
        if (gcode_arc or spline) and not keep and not self.undo:
            at = line_end(self.source, point.target.line)  # after added words, before added lines
            edits.append(Edit(Span(at, at), "", linearized_tag(len(pieces), self.source.line_text(point.target.line))))
        if len(pieces) > 1:
            edits.append(self._insert_pieces(point, pieces))
            self._check_pieces_run(point)
        centre = None
        if gcode_arc:
            centre, arc_edits = self._arc_words(point, start, pieces[-1], interior) if keep else (None, [])
            edits += arc_edits + self._motion_mode(point, keep)
        elif spline:
            edits += (self._spline_words(point, interior) if keep and interior is not None else [])
            edits += self._motion_mode(point, keep)
            self.spline_kept = keep
        elif self.program.dialect is Dialect.GCODE:
            edits += self._motion_mode(point, keep=True)
        edits = _merge_insertions(edits)
        return PlannedTarget(point, tuple(pieces), tuple(edits), start, centre, interior)

    def _check_pieces_run(self, point: Point) -> None:
        """The pieces of a split move are new lines after its own: on a line that ends the program, they
        would never run."""
        if self.program.dialect is Dialect.GCODE and ends_program_at(self.source, point.target.line):
            self.errors.append(CompensationError(
                self.source.location(point.target.span.start),
                f"{point.target.command}: this move must be split to stay on its path, but its line ends the "
                "program (M2 or M30), so the pieces written after it would not run",
                "put the M2 or M30 on a line of its own, or pass --max-deviation none"))

    def _expression(self, point: Point, line) -> PlannedTarget:
        """A run of a line whose words are one affine expression for every run: it commands what they compute."""
        from rewriter.pipeline.repeated import commanded_centre  # repeated.py imports this module

        n = len(point.nominal)
        start = tuple(self.commanded[point.before[i]][i] if point.before[i] >= 0 else Decimal(0) for i in range(n))
        frame = self._frame(point)
        commanded = [Decimal(repr(float(point.nominal[i]))) if i in point.free else self._base(point, i)
                     for i in range(n)]
        for index, word in line.positions.items():
            commanded[index] = (commanded[index] if point.relative else frame[index]) + Decimal(repr(word.value(point)))
        centre, interior, edits = None, None, list(line.edits)
        if point.arc is not None:
            plane = list(point.arc.plane)
            plane_centre = commanded_centre(point, line, np.array([float(v) for v in start]),
                                            np.array([float(v) for v in commanded]))
            centre = tuple(Decimal(repr(float(c))) for c in plane_centre)
            arc = arc_of(point)
            ends = [np.array([[float(v[i]) for i in plane]]) for v in (start, commanded)]
            turns = int(turns_for(ends[0], ends[1], plane_centre[None], np.array([point.arc.clockwise]),
                                  np.array([arc.sweep]))[0])
            interior = Interior(arc=arc, keep_arc=True, centre=plane_centre, turns=turns)
            edits = merged_insertions(edits + self._turns_word(point, turns))  # P after the added words
        edits += self._motion_mode(point, keep=True)
        return PlannedTarget(point, (tuple(commanded),), tuple(edits), start, centre, interior)

    def _rebased(self, point: Point) -> PlannedTarget:
        """G92 / G10 L20: each number moves by as much as the compensated machine is off its nominal place.

        The statement says "the machine is here, call it v". After the
        rewrite the machine is at the compensated point p' instead of p, so
        ``v + (p' - p)`` gives the frame the original meant.
        """
        edits = []
        commanded = tuple(Decimal(repr(float(point.nominal[i]))) if i in point.free else self._base(point, i)
                          for i in range(len(point.nominal)))
        for index, slot in point.given.items():
            moved = commanded[index] - Decimal(repr(float(point.nominal[index])))
            places = self._places(_template(slot), index, point.units)
            value = _written_value(slot) + moved
            if quantize(float(value), places) != value:
                # Only after polar words: they leave the machine off the written grid (rewriter.pipeline.polar),
                # and a rounded number here would shift every later target by its rounding.
                places = max(places, -value.normalize().as_tuple().exponent)
            edits += self._written(slot, value, places)[0]
        return PlannedTarget(point, (commanded,), tuple(edits))

    def _retracted(self, point: Point, values: np.ndarray) -> PlannedTarget:
        """A canned cycle's R level: the depth axis's correction at the hole; the rest stays at the hole."""
        commanded = [self._base(point, i) for i in range(len(values))]
        edits = []
        frame = self._frame(point)
        for index, slot in point.given.items():  # the R word, on the depth axis
            places = self._places(_template(slot), index, point.units)
            level = self._on_grid(values[index], places, frame[index])
            slot_edits, executed = self._written(slot, level - frame[index], places)
            edits += slot_edits
            commanded[index] = frame[index] + executed
        depth = point.retract
        if depth not in point.given:  # R from the block before: right only if this hole needs the same
            places = decimals_for(self.binding, depth, point.units)
            if self._on_grid(values[depth], places, frame[depth]) != commanded[depth]:
                self.errors.append(CompensationError(
                    self.source.location(point.target.span.start),
                    f"{point.target.command}: the R level carried from the block before needs another "
                    "correction at this hole", "write the R word on this block too"))
        return PlannedTarget(point, (tuple(commanded),), tuple(edits))

    def _written(self, slot: Slot, value: Decimal, places: int, scale: int = 1) -> tuple[list[Edit], Decimal]:
        """A slot's new number and what its text then says: a literal respelled in its own style, or an
        expression that keeps its parameters and gains the correction (see corrected_expression). ``scale``:
        the word says ``scale`` times its value (an X diameter under G7)."""
        literal = slot.value
        if isinstance(literal, Computed):
            edit, executed = corrected_expression(literal, value, places)
            return ([edit] if edit is not None else []), executed
        text = format_like(float(value * scale), literal.text, **self._style(places))
        return [Edit(literal.span, literal.text, text)], Decimal(text.replace(" ", "")) / scale

    def _word_scale(self, point: Point, index: int) -> int:
        """2 for the X word of a G-code line in lathe diameter mode (G7: it is a diameter), else 1; the
        reader gives its value as the radius (rewriter.dialects.gcode.read)."""
        target = point.target
        return 2 if target is not None and target.modal.diameter and self.binding.letters[index] == "X" else 1

    def _left_as_written(self, point: Point) -> PlannedTarget:
        """A statement that keeps its numbers: it commands what it says, other coordinates stay."""
        def as_written(i: int) -> Decimal:
            if i in point.given and point.relative:  # it moves by its number from where the machine is
                return self._base(point, i) + Decimal(repr(float(point.given[i].value.value)))
            if i in point.given or i in point.free:
                return Decimal(repr(float(point.nominal[i])))
            return self._base(point, i)

        commanded = tuple(as_written(i) for i in range(len(point.nominal)))
        edits = self._motion_mode(point, keep=True) if self.program.dialect is Dialect.GCODE else []
        return PlannedTarget(point, (commanded,), tuple(edits))

    def _first_piece(self, point: Point, values: np.ndarray) -> tuple[list[Edit], tuple[Decimal, ...]]:
        """Edits of the statement's own numbers, and where it now leaves the robot."""
        if point.group is not None:
            from rewriter.dialects.galil.plan import plan_group  # a Galil BG group: settings in several statements

            return plan_group(self, point, values)
        edits: list[Edit] = []
        commanded = []
        missing: list[tuple[int, Decimal]] = []
        frame = self._frame(point)
        polar = self._polar_words(point, values, edits) if point.polar is not None else {}
        for index, value in enumerate(values):
            slot = point.given.get(index)
            base = self._base(point, index)
            if index in polar:
                commanded.append(polar[index])
                continue
            if index in point.free:  # not stated yet: the move leaves it where it is, whatever that is
                commanded.append(Decimal(repr(float(point.nominal[index]))))
                continue
            if slot is None:
                places = decimals_for(self.binding, index, point.units)
                quantised = self._on_grid(value, places, frame[index])
                if point.relative and quantised != base:
                    # The added word says the step at this resolution; a base written with more
                    # decimals (X-80.00000000000000000000000001) would otherwise leave a step that
                    # spells as 0 while the plan counted it.
                    step = quantize(float(quantised - base), places)
                    quantised = base + step
                if quantised != base:
                    missing.append((index, quantised - base if point.relative else quantised - frame[index]))
                    commanded.append(quantised)
                else:
                    commanded.append(base)
                continue
            places = self._places(_template(slot), index, point.units)
            quantised = self._on_grid(value, places, frame[index])
            written = quantised - base if point.relative else quantised - frame[index]
            if isinstance(slot.value, NumberLiteral):
                self._check_range(point.target, slot.word or slot.axis, slot.value.span.start, written)
            slot_edits, executed = self._written(slot, written, places, self._word_scale(point, index))
            edits += slot_edits
            # What the controller will really execute is what the text says.
            commanded.append((base if point.relative else frame[index]) + executed)
        if missing:
            edits.extend(self._insert_words(point, missing))
        return edits, tuple(commanded)

    def _polar_words(self, point: Point, values: np.ndarray, edits: list[Edit]) -> dict[int, Decimal]:
        """A polar target's corrected X Y written back as its ``@`` ``^`` words (rewriter.pipeline.polar).

        G90 writes the corrected point's distance and angle, G91 their steps from where the rewritten
        program leaves the tool; a word the line lacks is added only where the value LinuxCNC would take
        without it is not the corrected one. Returns the robot-frame X and Y the written words execute.
        """
        ix, iy = self.binding.index("X"), self.binding.index("Y")
        start, target = self.polar_frame_points(point, point.base, values)
        relative = point.polar.relative
        spelled, written = self.polar_spelling(point, start, target)
        edits += written
        end = polar_end(start[0], start[1], *(None if v is None else float(v) for v in spelled), relative)
        frame = self._frame(point)
        return {ix: frame[ix] + Decimal(repr(end[0])), iy: frame[iy] + Decimal(repr(end[1]))}

    def polar_frame_points(self, point: Point, base: tuple[int, ...] | tuple[Decimal, ...],
                           values: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
        """Program-frame XY of where the tool is (``base``: point indices, or commanded values) and of ``values``."""
        ix, iy = self.binding.index("X"), self.binding.index("Y")
        frame = self._frame(point)

        def here(i: int) -> Decimal:
            if isinstance(base[i], Decimal):
                return base[i]
            return self.commanded[base[i]][i] if base[i] >= 0 else Decimal(0)

        start = (float(here(ix) - frame[ix]), float(here(iy) - frame[iy]))
        target = (float(values[ix]) - float(frame[ix]), float(values[iy]) - float(frame[iy]))
        return start, target

    def polar_spelling(self, point: Point, start: tuple[float, float], target: tuple[float, float],
                       ) -> tuple[tuple[Decimal | None, Decimal | None], list[Edit]]:
        """The ``@`` ``^`` numbers as written (None: absent) and their edits, for the tool going start -> target."""
        ix = self.binding.index("X")
        words = point.polar
        length = self._places(_template(words.radius), ix, point.units)
        angle_min = style_of(words.angle.value.text).decimals if isinstance(
            getattr(words.angle, "value", None), NumberLiteral) else 0
        written_angle = float(words.angle.value.value) if words.angle is not None else None
        spelling = spell(start, target, words, length, length, angle_min, written_angle)
        edits: list[Edit] = []
        executed: list[Decimal | None] = []
        added = []
        for slot, value, letter in ((words.radius, spelling.radius, "@"), (words.angle, spelling.angle, "^")):
            if value is None:
                executed.append(None)
                continue
            places = max(-value.as_tuple().exponent, 0)
            if slot is None:
                added.append((letter, format_like(float(value), "0", min_decimals=places)))
                executed.append(value)
                continue
            slot_edits, done = self._written(slot, value, places)
            edits += slot_edits
            executed.append(done)
        if added:
            edits.append(self._append_words(point.target, added))
        return (executed[0], executed[1]), edits

    def _quantised(self, point: Point, values: np.ndarray, previous: tuple[Decimal, ...]) -> tuple[Decimal, ...]:
        """A split point's commanded position, quantised like the statement's own numbers."""
        frame = self._frame(point)
        return tuple(
            self._on_grid(value, self._places(_template(point.given.get(i)), i, point.units), frame[i])
            for i, value in enumerate(values)
        )

    def _places(self, text: str, index: int, units: str | None) -> int:
        if self.binding.space is Space.COUNTS:
            return 0
        return max(style_of(text).decimals, decimals_for(self.binding, index, units))

    def _style(self, places: int) -> dict[str, object]:
        if self.binding.space is Space.COUNTS:
            return {"integer": True}
        # Undoing drops the decimals compensation added, as far as the value allows.
        return {"min_decimals": places, "pad_decimals": 0 if self.undo else None}

    def _check_range(self, target: Target, word: str, offset: int, written: Decimal) -> None:
        if self.program.dialect is not Dialect.GALIL:
            return
        segment = target.kind is MotionKind.SEGMENT
        low, high = (-GALIL_SEGMENT_MAX, GALIL_SEGMENT_MAX) if segment else (GALIL_MIN, GALIL_MAX)
        if not low <= written <= high:
            self.errors.append(CompensationError(
                self.source.location(offset),
                f"{target.command} {word}: the compensated value {written} is outside the controller's "
                f"range {low}..{high}",
                "the program's targets are too close to the range limit for this robot",
            ))

    # --- words and statements that are not there yet --------------------------

    def _insert_words(self, point: Point, missing: list[tuple[int, Decimal]]) -> list[Edit]:
        """G-code: add the words of robot coordinates that must move; Galil: refuse."""
        target = point.target
        if self.binding.space is Space.COUNTS:
            letters = ", ".join(self.binding.letters[i] or "?" for i, _ in missing)
            self.errors.append(CompensationError(
                self.source.location(target.span.start),
                f"{target.command} moves only some of the robot's axes, but on the identified robot "
                f"axes {letters} must move as well",
                "write the robot's axes together in one statement (PA a,b,c), started by one BG",
            ))
            return []
        others = [i for i, _ in missing if self.binding.letters[i] not in ("X", "Z")]
        if point.contour and others:
            letters = ", ".join(self.binding.letters[i] for i in others)
            self.errors.append(CompensationError(
                self.source.location(target.span.start),
                f"{target.command}: on the identified robot this line, part of {point.contour}, must move "
                f"{letters} as well, which a lathe cycle does not (it reads only X and Z)",
                "on a machine without that axis, give the signature no error that couples it with X and Z; "
                "or write the passes out as G0/G1/G2/G3 moves",
            ))
            return []
        return [self._append_words(target, [
            (self.binding.letters[index], format_like(float(value * self._word_scale(point, index)), "0",
                                                      min_decimals=decimals_for(self.binding, index, point.units)))
            for index, value in missing])]

    def _append_words(self, target: Target, words: list[tuple[str, str]]) -> Edit:
        return appended_words(self.source, target, words)

    def _insert_pieces(self, point: Point, pieces: list[tuple[Decimal, ...]]) -> Edit:
        """The statements that carry the pieces after the first, placed after the original."""
        texts = []
        for previous, piece in zip(pieces, pieces[1:]):
            origin = self._origin(point) if point.target.reference is Reference.SEQUENCE else previous
            relative = point.relative
            frame = self._frame(point)
            values = [piece[i] - origin[i] if relative else piece[i] - frame[i] for i in range(len(piece))]
            moved = [piece[i] != previous[i] for i in range(len(piece))]
            texts.append(self._statement(point, values, moved))
        return self._after(point, texts)

    def _circle(self, point: Point, ends: list[np.ndarray], start: tuple[Decimal, ...],
                interior: Interior | None) -> PlannedTarget:
        """A Galil ``CR`` kept as an arc gets new ``r,θ0,Δθ`` (rewriter.dialects.galil.arcs); otherwise it
        becomes ``VP`` segments on the intended arc, measured from the sequence start."""
        target = point.target
        if interior is not None and interior.keep_arc:
            return self._kept_circle(point, ends[-1], start, interior)
        origin = tuple(self.commanded[point.origin[i]][i] if point.origin[i] >= 0 else Decimal(0)
                       for i in range(len(start)))
        pieces, texts, previous = [], [], start
        for end in ends:
            piece = self._quantised(point, end, previous)
            moved = [piece[i] != previous[i] for i in range(len(piece))]
            texts.append(self._galil_statement(point, [piece[i] - origin[i] for i in range(len(piece))], moved, "VP"))
            pieces.append(piece)
            previous = piece
        span = target.span
        edits = [Edit(span, self.source.text[span.start : span.end], texts[0])]
        if len(texts) > 1:
            edits.append(self._after(point, texts[1:]))
        if not self.undo:  # a note before the line: which arc became these segments
            at = self.source.line_span(target.line).start
            note = galil_tag(len(texts), self.source.text[span.start : span.end].strip())
            edits.insert(0, Edit(Span(at, at), "", note + self.source.dominant_newline()))
        return PlannedTarget(point, tuple(pieces), tuple(edits), start, None, interior)

    def _kept_circle(self, point: Point, end: np.ndarray, start: tuple[Decimal, ...],
                     interior: Interior) -> PlannedTarget:
        from rewriter.dialects.galil.arcs import kept_circle

        plane = interior.arc.plane
        off_plane = [self.binding.letters[i] for i in range(len(start))
                     if i not in plane and quantize(end[i], 0) != start[i]]
        if off_plane:
            self.errors.append(CompensationError(
                self.source.location(point.target.span.start),
                f"this CR needs axes {', '.join(map(str, off_plane))} to move as well, which an arc in its plane "
                "cannot command", "use LM/LI with all of the robot's axes, or --arcs linearize"))
        edits, stops, centre = kept_circle(point.target, plane, start, interior.centre, end, interior.arc.sweep)
        return PlannedTarget(point, (stops,), tuple(edits), start, centre, interior)

    def _after(self, point: Point, texts: list[str]) -> Edit:
        """Added statements after the target: new lines, or ``;``-joined on a Galil line that goes on."""
        target = point.target
        if self.program.dialect is Dialect.GALIL and not statement_is_last_on_line(self.source, target):
            return Edit(Span(target.span.end, target.span.end), "", "".join(";" + t for t in texts))
        newline = self.source.dominant_newline()
        prefix = block_delete_prefix(self.source, target.line) if self.program.dialect is Dialect.GCODE else ""
        at = line_end(self.source, target.line)
        return Edit(Span(at, at), "", "".join(newline + prefix + t for t in texts))

    def _origin(self, point: Point) -> tuple[Decimal, ...]:
        return tuple(self._base(point, i) for i in range(len(point.nominal)))

    def _statement(self, point: Point, values: list[Decimal], moved: list[bool]) -> str:
        """One inserted statement: Galil ``LI``/``VP`` with its slots, or G-code axis words."""
        if self.program.dialect is Dialect.GALIL:
            return self._galil_statement(point, values, moved)
        words = []
        lower = any(s.word[:1].islower() for s in point.given.values())
        for index, value in enumerate(values):
            letter = self.binding.letters[index]
            if letter is None or not (index in point.given or moved[index]):
                continue
            slot = point.given.get(index)
            template = _template(slot)
            places = self._places(template, index, point.units)
            number = format_like(float(value * self._word_scale(point, index)), template, **self._style(places))
            words.append((letter.lower() if lower else letter) + number)
        return " ".join(words)

    def _galil_statement(self, point: Point, values: list[Decimal], moved: list[bool], command: str = "") -> str:
        target = point.target
        command = command or target.command
        if target.kind in (MotionKind.VECTOR, MotionKind.CIRCLE):
            order = list(target.modal.motion_axes[:2])
        else:
            order = list("ABCDEFGH")
        outside = [letter for letter, m in zip(self.binding.letters, moved) if m and letter not in order]
        if outside:
            self.errors.append(CompensationError(
                self.source.location(target.span.start),
                f"splitting this {target.command} needs axes {', '.join(outside)} to move as well, "
                f"which a {command} in this plane cannot command",
                "use LM/LI with all of the robot's axes, or --max-deviation none"))
        slots = [""] * (max(order.index(a) for a in self.binding.axes if a in order) + 1)
        for index, letter in enumerate(self.binding.letters):
            if letter in order:
                slots[order.index(letter)] = str(int(values[index]))
        return f"{command} " + ",".join(slots)

    # --- arcs ------------------------------------------------------------------

    def _arc_words(self, point: Point, start: tuple[Decimal, ...], end: tuple[Decimal, ...],
                   interior: Interior) -> tuple[tuple[Decimal, Decimal], list[Edit]]:
        """Centre words of a kept arc, written from the quantised start (G91.1) or absolute (G90.1), or its R;
        and the centre the controller makes of them."""
        words = point.arc
        edits: list[Edit] = []
        plane = words.plane
        places = [self._places("0", i, point.units) for i in plane]
        frame = self._frame(point)
        centre = tuple(self._on_grid(float(c), p, frame[i]) for c, p, i in zip(interior.centre, places, plane))
        edits += self._turns_word(point, interior.turns)
        if words.radius is not None:
            literal = words.radius.value
            ends = (np.array([[float(v[i]) for i in plane]]) for v in (start, end))
            radius, made = written_radii(*ends, np.array([[float(c) for c in centre]]),
                                         np.array([words.clockwise]), np.array([literal.value < 0]),
                                         np.array([10.0 ** -max(places)]),
                                         np.array([RADIUS_SHORTFALL.get(point.units, 0.0)]))
            signed = float(radius[0])
            centre = tuple(Decimal(repr(float(c))) for c in made[0])
            if isinstance(literal, Computed):
                edit, _ = corrected_expression(literal, quantize(signed, max(places)), max(places))
                edits += [edit] if edit is not None else []
                return centre, edits
            text = format_like(signed, literal.text, **self._style(max(places)))
            edits.append(Edit(literal.span, literal.text, text))
            return centre, edits
        missing = []
        for k in (0, 1):
            value = centre[k] - frame[plane[k]] if words.absolute_centre else centre[k] - start[plane[k]]
            slot = words.centre_slots.get(k)
            if slot is None:
                if value != 0:
                    missing.append((_CENTRE_WORD[words.letters[k]], value, places[k]))
                continue
            literal = slot.value
            if isinstance(literal, Computed):
                edit, _ = corrected_expression(literal, quantize(float(value), places[k]), places[k])
                edits += [edit] if edit is not None else []
                continue
            style = self._style(self._places(literal.text, plane[k], point.units))
            text = format_like(float(value), literal.text, **style)
            edits.append(Edit(literal.span, literal.text, text))
        if missing:
            edits.append(self._append_words(point.target, [
                (word, format_like(float(value), "0", min_decimals=p)) for word, value, p in missing]))
        return centre, edits

    def _spline_words(self, point: Point, interior: Interior) -> list[Edit]:
        """A kept G5/G5.1's control words, mapped (rewriter.pipeline.splines): each written as its literal
        was, a missing one added where it is not zero, and a G5's I J where it omitted them but the G5
        before it (whose P Q it would mirror) became chords."""
        words, plane = point.spline.slots, point.spline.plane
        edits: list[Edit] = []
        missing = []
        for letter, value in interior.offsets.items():
            index = plane[0] if letter in "IP" else plane[1]
            slot = words.get(letter)
            if slot is None:
                if point.spline.implicit and self.spline_kept:
                    continue  # the controller mirrors the P Q just written on the G5 before
                places = decimals_for(self.binding, index, point.units)
                number = quantize(value, places)
                if number != 0 or point.spline.implicit:
                    missing.append((letter, format_like(float(number), "0", min_decimals=places)))
                continue
            places = self._places(_template(slot), index, point.units)
            edits += self._written(slot, quantize(value, places), places)[0]
        if missing:
            edits.append(self._append_words(point.target, missing))
        return edits

    def _turns_word(self, point: Point, turns: int) -> list[Edit]:
        """Write the kept arc's P when its full turns changed (see interior.turns_for)."""
        if turns == point.arc.turns:
            return []
        slot = next((s for s in point.target.slots if s.role is Role.TURNS), None)
        if slot is not None:
            return [Edit(slot.value.span, slot.value.text, str(turns))]
        return [self._append_words(point.target, [("P", str(turns))])]

    def _motion_mode(self, point: Point, keep: bool) -> list[Edit]:
        """Keep the rewritten program's G-code motion mode right around linearized arcs.

        A linearized arc's line says G1 instead of G2/G3 and loses its centre
        words. From there until the next line that writes a motion code, the
        rewritten program is in G1 where the original was in an arc mode, so
        a modal line in between that stays what it was gets its code written.
        """
        target = point.target
        line = self.source.line_span(target.line)
        if self.override is not None and has_motion_code(self.source, self.override_end, line.start):
            self.override = None
        explicit = has_motion_code(self.source, line.start, line.end)
        edits: list[Edit] = []
        if (target.kind in ARC_KINDS or target.kind is MotionKind.SPLINE) and not keep:
            edits += self._linearized_words(point, explicit)
            self.override, self.override_end = "G1", line.end
        elif self.override is not None and not explicit:
            if target.command != self.override:
                at = self._offset(target)
                edits.append(Edit(Span(at, at), "", f"{target.command} "))
            self.override = None
        elif explicit:
            self.override = None
        return edits

    def _linearized_words(self, point: Point, explicit: bool) -> list[Edit]:
        """G2/G3 becomes G1 (written where the line had no code) and the centre words go."""
        target = point.target
        edits = []
        if explicit:
            change = motion_code_edit(self.source, target, "G1")
            if change is not None:
                edits.append(change)
        elif self.override is None:
            at = self._offset(target)
            edits.append(Edit(Span(at, at), "", "G1 "))
        words = point.arc
        if words is None:  # a spline: its control words go
            doomed = list(point.spline.slots.values())
        else:
            doomed = [*words.centre_slots.values(), *([words.radius] if words.radius else [])]
            doomed += [s for s in target.slots if s.role is Role.TURNS]
        edits += [delete_word(self.source, slot) for slot in doomed]
        return edits

    def _offset(self, target: Target) -> int:
        return self.source.line_span(target.line).start + target.column - 1


def corrected_expression(value: Computed, written: Decimal, places: int) -> tuple[Edit | None, Decimal]:
    """A computed G-code value that keeps its expression: ``X[2019*#3+#5]`` → ``X[2019*#3+#5+0.0012]``.

    The correction (``written`` minus the expression's value, to ``places``
    decimals) is added inside the closing bracket when the expression's top
    level binds as tightly as ``+`` or tighter, and otherwise the value is
    wrapped: ``Z#1004`` → ``Z[#1004-0.0021]``, ``X[#1 GT 2]`` → ``X[[#1 GT 2]+0.0012]``.
    The parameters themselves are never changed. Returns the edit (``None``
    when the correction rounds to zero) and the value the new text has.
    """
    current = Decimal(repr(float(value.value)))
    delta = quantize(float(written - current), places)
    if delta == 0:
        return None, current
    correction = f"{'+' if delta > 0 else '-'}{abs(delta):f}"
    undone = _without_correction(value, delta)
    if undone is not None:
        text = undone  # --undo: the correction this tool added comes off again
    elif value.appendable:
        text = f"{value.text[:-1]}{correction}]"
    else:
        text = f"[{value.text}{correction}]"
    return Edit(value.span, value.text, text), current + delta


# A correction this tool appended: `+0.0012]` after the end of an operand, at the top level of a sum.
_APPENDED = re.compile(r"(?<=[\d.\]>])[ \t]*([+-]\d+\.\d+)\]$")
# What corrected_expression wraps rather than appends to: a parameter, a negated one, a bracket, a function.
_WRAPPED = re.compile(r"-?#(?:\d+|<[^>]*>)|\[.*\]|-?[a-z]+\[.*\]", re.IGNORECASE)


def _without_correction(value: Computed, delta: Decimal) -> str | None:
    """The text without its trailing correction, when ``delta`` cancels it exactly; else ``None``."""
    match = _APPENDED.search(value.text) if value.appendable else None
    if match is None or Decimal(match.group(1)) != -delta:
        return None
    inner = value.text[1 : match.start()]
    return inner if _WRAPPED.fullmatch(inner) else f"[{inner}]"


def _written_value(slot: Slot) -> Decimal:
    """What a slot's number says as written: its text for a literal, its value for an expression."""
    if isinstance(slot.value, Computed):
        return Decimal(repr(float(slot.value.value)))
    return Decimal(slot.value.text.replace(" ", ""))


def _template(slot: Slot | None) -> str:
    """The literal whose style a new number of this slot's coordinate follows ("0": none, or an expression)."""
    if slot is None or not isinstance(slot.value, NumberLiteral):
        return "0"
    return slot.value.text


def _merge_insertions(edits: list[Edit]) -> list[Edit]:
    """Join insertions at the same offset into one, in the order they were planned.

    Added words and added lines can meet at a line's end; the emitter
    rightly refuses two edits at one place, so the planner says which comes first.
    """
    merged: dict[int, Edit] = {}
    out = []
    for edit in edits:
        if len(edit.span) == 0 and edit.span.start in merged:
            first = merged[edit.span.start]
            out[out.index(first)] = merged[edit.span.start] = Edit(first.span, "", first.new_text + edit.new_text)
        else:
            if len(edit.span) == 0:
                merged[edit.span.start] = edit
            out.append(edit)
    return out


def plan_edits(program: Program, binding: Binding, points: list[Point], corrected: np.ndarray,
               vias: dict[int, np.ndarray] | None = None, interiors: dict[int, Interior] | None = None,
               undo: bool = False, as_written: frozenset[int] = frozenset(), expressions: dict | None = None,
               ) -> tuple[list[PlannedTarget], list[LocatedError]]:
    """The planned targets (with their edits) and the errors of a program.

    ``as_written`` are the indices of target points whose statements keep their numbers; ``expressions``
    the lines (statement spans) written as one affine expression for every run.
    """
    planner = Planner(program, binding, points, corrected, vias or {}, interiors or {}, undo, as_written,
                      expressions)
    planned = planner.run()
    return planned, planner.errors
