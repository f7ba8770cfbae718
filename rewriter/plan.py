"""From corrected absolute values to text edits, quantised with carry.

Each target's corrected absolute position is quantised to what its literal
can hold (Galil: integer counts; G-code: the literal's decimals, at least
4 in mm, 5 in inch). A relative number becomes the difference of quantised
absolute positions, so rounding errors never add up along a program. A
robot coordinate the statement does not carry must stay where it was: in
G-code a word is added when it must move, in Galil that is an error (adding
an axis to ``PA`` would not make ``BG A`` start it).
"""

from __future__ import annotations

from dataclasses import dataclass
from decimal import Decimal

import numpy as np

from rewriter.binding import Binding, Space
from rewriter.emit import Edit
from rewriter.errors import CompensationError, LocatedError
from rewriter.ir import MotionKind, NumberLiteral, Program, Target
from rewriter.numbers import GALIL_MAX, GALIL_MIN, format_like, quantize, style_of
from rewriter.source import Span
from rewriter.track import Point

#: Galil LI segments are limited to this many counts per axis (DMC-4103 ref., LI).
GALIL_SEGMENT_MAX = 8_388_607


@dataclass(frozen=True)
class PlannedTarget:
    """One compensated target: where it is and what it now commands (absolute, program units)."""

    target: Target
    nominal: np.ndarray
    commanded: tuple[Decimal, ...]
    edits: tuple[Edit, ...]


def decimals_for(binding: Binding, index: int, units: str | None) -> int:
    """Decimal places a G-code value needs: 0.1 µm in mm, 0.25 µm in inch, 1e-4 degree."""
    if binding.space is Space.COUNTS:
        return 0
    if binding.revolute[index]:
        return 4 if binding.angle_scale != 1.0 else 6
    return 5 if units == "in" else 4


class Planner:
    """Quantises corrected values along a track and produces the edits."""

    def __init__(self, program: Program, binding: Binding, points: list[Point],
                 corrected: np.ndarray, undo: bool = False) -> None:
        self.program = program
        self.binding = binding
        self.points = points
        self.corrected = corrected  # (len(points), n): targets' corrected values, defined points' nominal
        self.undo = undo
        self.commanded: list[tuple[Decimal, ...]] = []
        self.errors: list[LocatedError] = []

    def run(self) -> list[PlannedTarget]:
        planned = []
        for index, point in enumerate(self.points):
            if point.target is None:
                self.commanded.append(self._defined(point))
                continue
            edits, commanded = self._target(point, self.corrected[index])
            self.commanded.append(commanded)
            planned.append(PlannedTarget(point.target, point.nominal, commanded, tuple(edits)))
        return planned

    def _base(self, point: Point, index: int) -> Decimal:
        return self.commanded[point.base[index]][index] if point.base[index] >= 0 else Decimal(0)

    def _defined(self, point: Point) -> tuple[Decimal, ...]:
        return tuple(
            Decimal(repr(float(point.nominal[i]))) if i in point.defines else self._base(point, i)
            for i in range(len(point.nominal))
        )

    def _target(self, point: Point, values: np.ndarray) -> tuple[list[Edit], tuple[Decimal, ...]]:
        edits: list[Edit] = []
        commanded = []
        missing: list[tuple[int, Decimal]] = []
        for index, value in enumerate(values):
            slot = point.given.get(index)
            base = self._base(point, index)
            if slot is None:
                quantised = quantize(value, decimals_for(self.binding, index, point.units))
                if quantised != base:
                    missing.append((index, quantised - base if point.relative else quantised))
                    commanded.append(quantised)
                else:
                    commanded.append(base)
                continue
            literal = slot.value
            assert isinstance(literal, NumberLiteral)
            places = self._places(literal, index, point.units)
            quantised = quantize(value, places)
            written = quantised - base if point.relative else quantised
            self._check_range(point.target, slot.word or slot.axis, literal, written)
            text = format_like(float(written), literal.text, **self._style(places))
            edits.append(Edit(literal.span, literal.text, text))
            # What the controller will really execute is what the text says.
            commanded.append((base if point.relative else 0) + Decimal(text.replace(" ", "")))
        if missing:
            edits.extend(self._insert(point, missing))
        return edits, tuple(commanded)

    def _places(self, literal: NumberLiteral, index: int, units: str | None) -> int:
        if self.binding.space is Space.COUNTS:
            return 0
        return max(style_of(literal.text).decimals, decimals_for(self.binding, index, units))

    def _style(self, places: int) -> dict[str, object]:
        if self.binding.space is Space.COUNTS:
            return {"integer": True}
        # Undoing drops the decimals compensation added, as far as the value allows.
        return {"min_decimals": places, "pad_decimals": 0 if self.undo else None}

    def _check_range(self, target: Target, word: str, literal: NumberLiteral, written: Decimal) -> None:
        if self.program.dialect.value != "galil":
            return
        limit = GALIL_SEGMENT_MAX if target.kind is MotionKind.SEGMENT else GALIL_MAX
        low = -limit if target.kind is MotionKind.SEGMENT else GALIL_MIN
        if not low <= written <= limit:
            self.errors.append(CompensationError(
                self.program.source.location(literal.span.start),
                f"{target.command} {word}: the compensated value {written} is outside the controller's "
                f"range {low}..{limit}",
                "the program's targets are too close to the range limit for this robot",
            ))

    def _insert(self, point: Point, missing: list[tuple[int, Decimal]]) -> list[Edit]:
        """G-code: add the words of robot coordinates that must move; Galil: refuse."""
        target = point.target
        letters = ", ".join(self.binding.letters[i] or "?" for i, _ in missing)
        if self.binding.space is Space.COUNTS:
            self.errors.append(CompensationError(
                self.program.source.location(target.span.start),
                f"{target.command} moves only some of the robot's axes, but on the identified robot "
                f"axes {letters} must move as well",
                "write the robot's axes together in one statement (PA a,b,c), started by one BG",
            ))
            return []
        last = max((s.value.span for s in point.given.values()), key=lambda span: span.end)
        text = self.program.source.text
        glued = last.start >= 1 and text[last.start - 1].isalpha() and (
            last.start < 2 or not text[last.start - 2].isspace())
        lower = text[last.start - 1].islower() if last.start >= 1 else False
        words = []
        for index, value in missing:
            letter = self.binding.letters[index]
            letter = letter.lower() if lower else letter
            number = format_like(float(value), "0", min_decimals=decimals_for(self.binding, index, point.units))
            words.append(("" if glued else " ") + letter + number)
        return [Edit(Span(last.end, last.end), "", "".join(words))]


def plan_edits(program: Program, binding: Binding, points: list[Point],
               corrected: np.ndarray, undo: bool = False) -> tuple[list[PlannedTarget], list[LocatedError]]:
    """The planned targets (with their edits) and the errors of a program."""
    planner = Planner(program, binding, points, corrected, undo)
    planned = planner.run()
    return planned, planner.errors
