"""G91 canned cycles: the steps of L holes written again, or the holes written out one block each.

In G91 a canned-cycle block's plane words step from the hole before, its R
from the level the tool has before the block, its Z (the depth word) from R;
LinuxCNC works R and the bottom out once and drills L holes, each a step on
from the last (LinuxCNC manual, canned cycles, "G91"). After compensation the
holes need corrections of their own. Where the quantised steps of all L holes
agree, the block keeps its L and gets the compensated steps; where they do
not, its L becomes 1 and the other holes follow as blocks of their own (the
cycle is modal: plane words, depth word and R), each stepping from the tool's
place after the one before, which the report counts as added lines.

The tracker gives each hole two points, the hole and its R level, both marked
with ``repeat = (k, L)`` (:meth:`rewriter.pipeline.track.Tracker._canned_steps`).
"""

from __future__ import annotations

import re
from decimal import Decimal
from typing import TYPE_CHECKING

from rewriter.errors import CompensationError
from rewriter.ir import Role
from rewriter.pipeline.polar import polar_end
from rewriter.pipeline.track import PLANE_AXES, Point
from rewriter.text.edits import Edit
from rewriter.text.numbers import format_like, quantize
from rewriter.text.source import Span

if TYPE_CHECKING:
    from rewriter.pipeline.plan import PlannedTarget, Planner

__all__ = ["plan_cycle"]

_L_WORD = re.compile(r"(?<![A-Za-z])[Ll]\s*([0-9]+(?:\.0*)?)")


def plan_cycle(planner: Planner, first: int) -> dict[int, PlannedTarget]:
    """The plans of all 2L points of the G91 cycle block whose first hole is point ``first``."""
    from rewriter.pipeline.plan import PlannedTarget

    points = planner.points
    hole = points[first]
    repeats = hole.repeat[1]
    depth = points[first + 1].retract
    plane = [planner.binding.index(a) for a in PLANE_AXES[hole.target.modal.plane]]
    plane = [i for i in plane if i is not None and i != depth]
    before = tuple(planner._base(hole, i) for i in range(len(hole.nominal)))
    places = {i: planner._places(_template(hole, i), i, hole.units) for i in [*plane, depth]}
    r_places = planner._places(_template(points[first + 1], depth), depth, hole.units)

    corrected = planner.corrected
    # What the block commands if it still repeats: R and the bottom once, the same plane step each time.
    r_word = _step(corrected[first + 1][depth], before[depth], r_places)
    clear = before[depth] + r_word
    z_word = _step(corrected[first][depth], clear, places[depth])
    polar_edits, spot0 = [], None
    if hole.polar is not None:
        polar_edits, holes, written_out = _polar_holes(planner, first, before, depth, z_word, r_word, clear)
        blocks = [({}, z_word, r_word)] * repeats
        spot0 = holes[0][0]
    else:
        steps = {i: _step(corrected[first][i], before[i], places[i]) for i in plane}
        holes = [(_advance(before, steps, k + 1, depth, clear + z_word), clear) for k in range(repeats)]
        blocks = [(steps, z_word, r_word)] * repeats
        written_out = not all(_repeats(planner, first + 2 * k, holes[k - 1][0] if k else before, before[depth],
                                       blocks[0], depth, places, r_places) for k in range(repeats))
    if written_out:
        holes, blocks = _written_out(planner, first, before, plane, depth, places, r_places, spot0)
        edits = _block_edits(planner, hole, *blocks[0], depth) + polar_edits + _l_edit(planner, hole)
        edits.append(planner._after(hole, [_block_text(planner, hole, *b, depth) for b in blocks[1:]]))
    else:
        edits = _block_edits(planner, hole, *blocks[0], depth) + polar_edits
    _check_other_axes(planner, first, before, plane, depth)
    planner.cycle_words = blocks[-1][1:]  # the Z and R the next block without them repeats
    plans = {}
    for k, (spot, level) in enumerate(holes):
        r_point = tuple(level if i == depth else v for i, v in enumerate(spot))
        plans[first + 2 * k] = PlannedTarget(points[first + 2 * k], (spot,), tuple(edits) if k == 0 else (),
                                             added=int(written_out and k > 0))
        plans[first + 2 * k + 1] = PlannedTarget(points[first + 2 * k + 1], (r_point,), ())
    return plans


def _step(value: float, base: Decimal, digits: int) -> Decimal:
    """The word that takes the tool from ``base`` to ``value``, at the block's resolution."""
    return quantize(float(Decimal(repr(float(value))) - base), digits)


def _template(point: Point, index: int) -> str:
    """How the block writes coordinate ``index``'s number (a written-out block spells it alike)."""
    slot = point.given.get(index)
    # A polar block's X Y are no words of its own: the holes written out in X Y take the default style.
    return slot.value.text if slot is not None and point.polar is None else "0"


def _advance(before: tuple[Decimal, ...], steps: dict[int, Decimal], count: int, depth: int,
             bottom: Decimal) -> tuple[Decimal, ...]:
    return tuple(bottom if i == depth else v + steps.get(i, Decimal(0)) * count for i, v in enumerate(before))


def _repeats(planner: Planner, index: int, previous: tuple[Decimal, ...], level: Decimal,
             block: tuple[dict[int, Decimal], Decimal, Decimal], depth: int, places: dict[int, int],
             r_places: int) -> bool:
    """Whether repeating the block's words puts hole ``index`` where its own correction does.

    A repeat steps from the hole before (``previous``), and comes down to the R
    level and the bottom worked out once, from the block's first ``level``.
    """
    steps, z_word, r_word = block
    corrected = planner.corrected
    return (all(_step(corrected[index][i], previous[i], places[i]) == s for i, s in steps.items())
            and _step(corrected[index + 1][depth], level, r_places) == r_word
            and _step(corrected[index][depth], level + r_word, places[depth]) == z_word)


def _written_out(planner: Planner, first: int, before: tuple[Decimal, ...], plane: list[int], depth: int,
                 places: dict[int, int], r_places: int, spot0: tuple[Decimal, ...] | None = None):
    """One block per hole: each steps from where the block before leaves the tool (G98 / G99).

    ``spot0``: where the first block's own polar words put its hole; the blocks after it step in X and Y
    (which LinuxCNC takes in G91 after polar moves): their corrections differ anyway, and X Y steps are
    what the other written-out cycles write.
    """
    corrected = planner.corrected
    hole = planner.points[first]
    retract = hole.target.modal.retract
    position, level = list(before), before[depth]
    holes, blocks = [], []
    for k in range(hole.repeat[1]):
        index = first + 2 * k
        steps = {i: _step(corrected[index][i], position[i], places[i]) for i in plane}
        if k == 0 and spot0 is not None:
            steps = {}
            for i in plane:
                position[i] = spot0[i]
        r_word = _step(corrected[index + 1][depth], level, r_places)
        clear = level + r_word
        z_word = _step(corrected[index][depth], clear, places[depth])
        for i, s in steps.items():
            position[i] += s
        spot = tuple(clear + z_word if i == depth else v for i, v in enumerate(position))
        holes.append((spot, clear))
        blocks.append((steps, z_word, r_word))
        # Where the next block starts along the depth axis: R (G99), or back up where this one began (G98).
        level = level if retract == "G98" and level > clear else clear
    return holes, blocks


def _polar_holes(planner: Planner, first: int, before: tuple[Decimal, ...], depth: int, z_word: Decimal,
                 r_word: Decimal, clear: Decimal) -> tuple[list[Edit], list[tuple[tuple[Decimal, ...], Decimal]], bool]:
    """A G91 polar cycle: the block's ``@`` ``^`` steps for its first hole, where the L holes they repeat land
    (LinuxCNC adds them again at each hole, from the hole before: rewriter.pipeline.polar), and whether any
    hole needs other steps (or other R and Z steps) than the first, so that the holes must be written out."""
    hole = planner.points[first]
    corrected = planner.corrected
    ix, iy = planner.binding.index("X"), planner.binding.index("Y")
    frame = planner._frame(hole)
    start, target = planner.polar_frame_points(hole, before, corrected[first])
    step, edits = planner.polar_spelling(hole, start, target)
    numbers = [None if v is None else float(v) for v in step]
    holes, repeats, position, level = [], True, start, before[depth]
    r_places = planner._places(_template(planner.points[first + 1], depth), depth, hole.units)
    z_places = planner._places(_template(hole, depth), depth, hole.units)
    for k in range(hole.repeat[1]):
        index = first + 2 * k
        if k:
            _, target = planner.polar_frame_points(hole, before, corrected[index])
            again, _ = planner.polar_spelling(hole, position, target)
            repeats = repeats and again == step and \
                _step(corrected[index + 1][depth], level, r_places) == r_word and \
                _step(corrected[index][depth], level + r_word, z_places) == z_word
        position = polar_end(position[0], position[1], *numbers, True)
        xy = {ix: frame[ix] + Decimal(repr(position[0])), iy: frame[iy] + Decimal(repr(position[1]))}
        spot = tuple(clear + z_word if i == depth else xy.get(i, v) for i, v in enumerate(before))
        holes.append((spot, clear))
    return edits, holes, not repeats


def _check_other_axes(planner: Planner, first: int, before: tuple[Decimal, ...], plane: list[int],
                      depth: int) -> None:
    """A cycle moves its plane and its depth axis only: another robot axis the correction needs is an error."""
    hole = planner.points[first]
    for i, letter in enumerate(planner.binding.letters):
        if letter is None or i in plane or i == depth:
            continue
        digits = planner._places("0", i, hole.units)
        rows = planner.corrected[first:first + 2 * hole.repeat[1]:2, i]
        if any(_step(value, before[i], digits) != 0 for value in rows):
            planner.errors.append(CompensationError(
                planner.source.location(hole.target.span.start),
                f"{hole.target.command}: on the identified robot this hole needs axis {letter} to move as well, "
                "which a canned cycle cannot command", "write the hole as G0/G1 moves"))
            return


def _block_edits(planner: Planner, hole: Point, steps: dict[int, Decimal], z_word: Decimal, r_word: Decimal,
                 depth: int) -> list[Edit]:
    """The block's own numbers: its plane steps, its depth step from R and its R step; absent words added."""
    edits, added = [], []
    sticky_z, sticky_r = planner.cycle_words or (None, None)  # what the output's block before wrote
    for index, value in {**steps, depth: z_word}.items():
        slot = hole.given.get(index)
        if slot is None:
            if value != (sticky_z if index == depth else 0):
                added.append((planner.binding.letters[index], _number(planner, value, "0", index, hole.units)))
            continue
        edits += planner._written(slot, value, planner._places(slot.value.text, index, hole.units))[0]
    retract = next((s for s in hole.target.slots if s.role is Role.RETRACT), None)
    if retract is None:
        if r_word != sticky_r:
            added.append(("R", _number(planner, r_word, "0", depth, hole.units)))
    else:
        edits += planner._written(retract, r_word, planner._places(retract.value.text, depth, hole.units))[0]
    if added:
        edits.append(planner._append_words(hole.target, added))
    return edits


def _l_edit(planner: Planner, hole: Point) -> list[Edit]:
    """``L`` becomes 1: the holes after the first follow as blocks of their own."""
    span = hole.target.span
    text = planner.source.text[span.start:span.end]
    match = _L_WORD.search(re.sub(r"\([^)]*\)|;.*", lambda m: " " * len(m.group()), text))
    start, end = span.start + match.start(1), span.start + match.end(1)
    return [Edit(Span(start, end), planner.source.text[start:end], "1")]


def _block_text(planner: Planner, hole: Point, steps: dict[int, Decimal], z_word: Decimal, r_word: Decimal,
                depth: int) -> str:
    """A written-out hole: its plane steps, depth step and R step, in the order the block writes them."""
    lower = any(s.word[:1].islower() for s in hole.given.values())
    where = {i: slot.value.span.start for i, slot in hole.given.items()}
    order = sorted([*steps, depth], key=lambda i: where.get(i, 1 << 62))
    values = {**steps, depth: z_word}
    words = [(planner.binding.letters[i], _number(planner, values[i], _template(hole, i), i, hole.units))
             for i in order]
    words.append(("R", _number(planner, r_word, "0", depth, hole.units)))
    return " ".join((letter.lower() if lower else letter) + number for letter, number in words)


def _number(planner: Planner, value: Decimal, template: str, index: int, units: str | None) -> str:
    return format_like(float(value), template, **planner._style(planner._places(template, index, units)))
