"""One edit for a G-code line that runs with different values, where the correction is affine.

A subroutine called with other arguments, or a loop, runs one line with other
values each time; one literal edit cannot serve every run. When the
signature's correction is exactly affine in program values, ``v' = A v + d``
(:mod:`rewriter.pipeline.affine`: a Cartesian gantry), the correction is one
*expression* for every run, written around the line's own expressions::

    G1 X[#1 + #6] Y[#2 + #5]   →   G1 X[#1 + #6+0.00012*[#1 + #6]-0.00026*[#2 + #5]-0.04999] Y[…]

so the program stays parametric and the controller evaluates the correction
of each run. Each coordinate's word is its own expression plus a term per
other expression of the line whose value changes between runs, plus a
constant; what the line does not state must be the same on every run (it
goes into the constant), otherwise the line is refused with that reason.
An increment (G91) and an arc's centre offset follow the linear part ``A``
alone. The coefficients are written with enough decimals that their rounding
stays below a twentieth of the written resolution over the values the runs
take, and every run is checked: a kept arc must pass the controller's radius
check and stay on its intended path within ``--max-deviation``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rewriter.ir import Computed, MotionKind, NumberLiteral, Value
from rewriter.pipeline.affine import AffineCorrection, affine_correction
from rewriter.pipeline.binding import Binding
from rewriter.pipeline.interior import ARC_SAMPLES, RADIUS_AGREEMENT, PathMaps, arc_of, consistent_centres
from rewriter.pipeline.plan import decimals_for
from rewriter.pipeline.track import RADIUS_SHORTFALL, Point, written_arcs_refused
from rewriter.robot.path import arc_sweeps, bisector_centres, centres_from_radius, radius_mismatches, sample_arcs
from rewriter.robot.signature import Signature
from rewriter.text.edits import Edit
from rewriter.text.numbers import format_like
from rewriter.text.source import SourceText
from rewriter.text.words import appended_words

#: A line is identified by its statement's bytes: every run of it has the same span.
LineKey = tuple[int, int]
#: A term's source: ("position", model coordinate), ("centre", arc-plane coordinate 0 or 1), or ("carried",
#: model coordinate): a coordinate the line leaves out, as the expression of the word that last set it.
Source = tuple[str, int]
_CENTRE_WORD = {"X": "I", "Y": "J", "Z": "K"}
#: Of the written resolution: how far a run's written value may be from its correction (the constant's
#: spread between runs), and how much each coefficient's rounding may cost over the runs' values.
_SPREAD, _ROUNDING = 1 / 20, 1 / 200
#: An R word's spread may reach the rounding of its digits: what it costs the path is checked once planned.
_RADIUS_SPREAD = 1 / 2
#: A term whose effect over the runs is below this (of the resolution) is folded into the constant.
_NEGLIGIBLE = 1 / 1000


@dataclass(frozen=True)
class Word:
    """A coordinate's word as every run writes it: its own value (the slot's, or 0 for an added word),
    plus ``coefficient * value`` of each term's source, plus ``constant``."""

    own: Source | None
    terms: tuple[tuple[float, Source], ...]
    constant: float

    def value(self, point: Point) -> float:
        """What the controller computes for this word on the run ``point`` (left to right, as written)."""
        total = _source_value(point, self.own) if self.own is not None else 0.0
        for coefficient, source in self.terms:
            total = total + coefficient * _source_value(point, source)
        return total + self.constant


@dataclass(frozen=True)
class LineExpression:
    """The written words of a line that runs with different values, and their one set of edits."""

    positions: dict[int, Word]  # model coordinate -> its word (rewritten or added)
    centres: dict[int, Word]  # arc-plane coordinate -> its centre word (rewritten or added)
    radius: Word | None  # an R-form arc's R word
    edits: tuple[Edit, ...]


def _source_value(point: Point, source: Source) -> float:
    return float(_value(point, source).value)


def _value(point: Point, source: Source) -> Value | None:
    """The source's value as written on the run ``point`` (None if the line has no such word)."""
    kind, index = source
    if kind == "carried":
        return point.carried.get(index)
    if kind == "radius":
        return point.arc.radius.value
    slot = point.given.get(index) if kind == "position" else point.arc.centre_slots.get(index)
    return None if slot is None else slot.value


def expression_lines(runs_of: dict[LineKey, list[Point]], starts_of: dict[LineKey, list[tuple]],
                     indices: dict[int, int], corrected: np.ndarray, binding: Binding, signature: Signature,
                     source: SourceText) -> tuple[dict[LineKey, LineExpression], dict[LineKey, str]]:
    """The lines whose runs one affine expression serves, and for the others why not.

    ``runs_of`` gives each line's runs (track points, in order) and
    ``starts_of`` where the rewritten program has the machine before each
    (commanded, every coordinate); ``indices`` maps ``id(point)`` to its row
    of ``corrected`` (the track's corrected values).
    """
    done: dict[LineKey, LineExpression] = {}
    why: dict[LineKey, str] = {}
    affine_of: dict[str | None, AffineCorrection | None] = {}
    for key, runs in runs_of.items():
        units = runs[0].units
        if units not in affine_of:
            affine_of[units] = affine_correction(binding, signature, units)
        affine = affine_of[units]
        if affine is None:
            why[key] = "one edit can serve them only where the correction is affine (a Cartesian gantry)"
            continue
        reason = _unsupported(runs)
        if reason is None:
            starts = [np.array([np.nan if v is None else float(v) for v in s] if s is not None else
                               np.full(len(binding.letters), np.nan)) for s in starts_of[key]]
            rows = [indices[id(p)] for p in runs]
            line, reason = _Builder(runs, starts, rows, corrected, affine, binding, source).build()
            if reason is None:
                done[key] = line
                continue
        why[key] = reason
    return done, why


def _unsupported(runs: list[Point]) -> str | None:
    first = runs[0]
    if any(p.rebase or p.retract is not None or p.repeat is not None or p.group is not None for p in runs):
        return "a G92, G10 or canned cycle is corrected for each run by its own numbers"
    if first.polar is not None:
        return "X and Y are no affine function of its polar words @ ^, so no one expression serves its runs"
    if any(p.target.modal.diameter for p in runs):  # its X words are diameters, its values radii
        return "in lathe diameter mode (G7) a line run with different values is not corrected by an expression yet"
    if first.target.kind not in (MotionKind.RAPID, MotionKind.LINEAR, MotionKind.ARC_CW, MotionKind.ARC_CCW):
        return f"a {first.target.command} is not corrected by an expression"
    if any(p.relative != first.relative or p.units != first.units for p in runs):
        return "its runs are in different distance modes or units"
    if first.arc is not None:
        if any(p.arc is None or p.start is None for p in runs):
            return "an arc whose start is unknown on a run"
        if first.arc.absolute_centre:
            return "a G90.1 centre is not corrected by an expression"
        if any(p.arc.turns != first.arc.turns or p.arc.plane != first.arc.plane for p in runs):
            return "its runs turn differently"
    return None


class _Builder:
    """The words of one line, fitted to every run's correction."""

    def __init__(self, runs: list[Point], starts: list[np.ndarray], rows: list[int], corrected: np.ndarray,
                 affine: AffineCorrection, binding: Binding, source: SourceText) -> None:
        self.runs, self.starts, self.rows, self.corrected, self.affine = runs, starts, rows, corrected, affine
        self.binding, self.source = binding, source
        self.first = runs[0]
        self.carried = self._carried()

    def build(self) -> tuple[LineExpression | None, str | None]:
        positions: dict[int, Word] = {}
        edits: list[Edit] = []
        added: list[tuple[str, str]] = []
        free = frozenset().union(*(p.free for p in self.runs))
        for index, letter in enumerate(self.binding.letters):
            if letter is None:
                continue
            own = ("position", index)
            if index in free and index not in self.first.given:
                if any(index not in p.free for p in self.runs) and self._unstated_moves(index) > \
                        self._resolution(index) / 2:
                    return None, (f"the line does not state {letter}, which the program has not stated yet on "
                                  "one run, and the correction moves it on another (give it with --start)")
                continue
            if any(abs(self.affine.gain[index, j]) > 0 for j in free):
                return None, (f"the {letter} correction depends on an axis the program has not stated yet on "
                              "one run (give it with --start)")
            if index not in self.first.given and not self.first.relative:
                moved = self._unstated_moves(index)
                if moved <= self._resolution(index) / 2:
                    continue  # the machine stays where it is on every run, as the line says
                if index in self.carried:
                    own = ("carried", index)  # written again, as the word that set it, with its correction
                elif np.ptp([p.nominal[index] for p in self.runs]) != 0:
                    return None, (f"the line does not state {letter}, which is not the same on every run, and "
                                  f"the correction moves it by up to {moved:.3g} (an absolute word would need "
                                  f"{letter}'s own value)")
            word, text, reason = self._word(own, self._position_wanted(index), self._sources("position"), index)
            if reason is not None:
                return None, f"the {letter} correction {reason}"
            if index in self.first.given or self._moves(index, word):
                positions[index] = word
                self._edit(own, text, letter, edits, added)
        centres: dict[int, Word] = {}
        radius = None
        if self.first.arc is not None and self.first.arc.radius is not None:
            own = ("radius", 0)
            # The spread may reach the resolution's rounding: what R costs the path is checked once planned
            # (arc_problems), since the centre an R gives moves much more than R does near a half circle. A
            # half circle's R is written short of its corrected half chord, which the controller takes as the
            # half circle on that chord (track.RADIUS_SHORTFALL; half of it, for the margin).
            index = self.first.arc.plane[0]
            if self._half_circles():
                radius, text, reason = self._word(own, self._half_chords(), [own], index, _fitted_slope,
                                                  shortfall=RADIUS_SHORTFALL.get(self.first.units, 0.0) / 2)
            else:
                radius, text, reason = self._word(own, self._radius_wanted(), [own], index, _fitted_slope,
                                                  _RADIUS_SPREAD)
            if reason is not None:
                return None, f"the radius's correction {reason}"
            self._edit(own, text, "R", edits, added)
        elif self.first.arc is not None:
            plane = self.first.arc.plane
            for k in (0, 1):
                own = ("centre", k)
                word, text, reason = self._word(own, self._centre_wanted(k), self._sources("centre"), plane[k])
                if reason is not None:
                    return None, f"the centre's correction {reason}"
                centres[k] = word
                self._edit(own, text, _CENTRE_WORD.get(str(self.first.arc.letters[k]).upper(), "I"), edits, added)
        if added:
            edits.append(self._append(added))
        return LineExpression(positions, centres, radius, tuple(edits)), None

    # --- what each run needs --------------------------------------------------------

    def _position_wanted(self, index: int) -> np.ndarray:
        """Per run, the value the word must give: the corrected position (in its frame) or increment."""
        values = []
        for point, row in zip(self.runs, self.rows):
            if point.relative:
                base = point.base[index]
                values.append(self.corrected[row, index] - (self.corrected[base, index] if base >= 0 else 0.0))
            else:
                values.append(self.corrected[row, index] - _frame(point, index))
        return np.array(values)

    def _centre_wanted(self, k: int) -> np.ndarray:
        """Per run, the centre offset (G91.1, from the commanded start) that keeps the corrected arc round.

        The linear part maps the intended offset; where a correction that is
        no similarity (axes out of square) leaves the radii unequal, the centre
        moves onto the corrected chord's bisector, as for an arc that runs once
        (:func:`rewriter.pipeline.interior.consistent_centres`); an intended
        spiral keeps its mapped centre.
        """
        starts, ends, offsets = self._corrected_arcs()
        plane = list(self.first.arc.plane)
        spirals = radius_mismatches(np.array([p.start[plane] for p in self.runs]),
                                    np.array([p.nominal[plane] for p in self.runs]),
                                    np.array([p.arc.centre for p in self.runs])) > RADIUS_AGREEMENT[self.first.units]
        known = ~np.isnan(starts).any(axis=1)
        centres, _ = consistent_centres(starts[known], ends[known], starts[known] + offsets[known],
                                        RADIUS_AGREEMENT[self.first.units], math.inf, spirals[known])
        offsets[known] = centres - starts[known]
        return offsets[:, k]

    def _radius_wanted(self) -> np.ndarray:
        """Per run, the R that joins the commanded start to the corrected end around the corrected centre.

        The controller puts an R-form arc's centre on the chord's bisector,
        so the corrected centre (the linear part's map of the intended one)
        is moved there, as for an arc that runs once; R keeps its sign (a
        negative R asks for the arc over 180°).
        """
        starts, ends, offsets = self._corrected_arcs()
        radii = np.hypot(*(bisector_centres(starts, ends, starts + offsets) - starts).T)
        return np.where([p.arc.radius.value.value < 0 for p in self.runs], -radii, radii)

    def _half_circles(self) -> bool:
        """Whether every run's intended arc is a half circle: its centre within the resolution of its chord's
        middle (where R cannot place the centre better)."""
        plane = list(self.first.arc.plane)
        middles = np.array([(p.start[plane] + p.nominal[plane]) / 2 for p in self.runs])
        centres = np.array([p.arc.centre for p in self.runs])
        return bool(np.all(np.hypot(*(centres - middles).T) <= self._resolution(plane[0])))

    def _half_chords(self) -> np.ndarray:
        """Per run, half the chord from the commanded start to the corrected end, with R's sign."""
        starts, ends, _ = self._corrected_arcs()
        halves = np.hypot(*(ends - starts).T) / 2
        return np.where([p.arc.radius.value.value < 0 for p in self.runs], -halves, halves)

    def _corrected_arcs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per run, in the arc's plane: the commanded start (NaN where not known), the corrected end, and the
        centre offset the correction's linear part makes of the intended one."""
        plane = list(self.first.arc.plane)
        starts, ends, offsets = [], [], []
        for point, start, row in zip(self.runs, self.starts, self.rows):
            offset = np.zeros(len(point.nominal))
            offset[plane] = point.arc.centre - point.start[plane]
            starts.append(start[plane])
            ends.append(self.corrected[row, plane])
            offsets.append((self.affine.matrix @ offset)[plane])
        return np.array(starts), np.array(ends), np.array(offsets)

    def _moves(self, index: int, word: Word) -> bool:
        """Whether an increment the line does not state needs a word on some run."""
        q = self._resolution(index)
        return any(abs(word.value(point)) > q / 2 for point in self.runs)

    def _unstated_moves(self, index: int) -> float:
        """How far, at most, an absolute line's correction moves a coordinate it does not state."""
        wanted = self._position_wanted(index)
        # Where the machine is before each run, corrected (not as the first plan spelled it: the line that
        # put it there may itself become an exact expression).
        stays = np.array([(self.corrected[point.before[index], index] if point.before[index] >= 0 else float(start[index]))
                          - _frame(point, index) for point, start in zip(self.runs, self.starts)])
        known = np.array([index not in point.free for point in self.runs])
        moved = np.abs(wanted - stays)[known]
        return math.inf if np.isnan(moved).any() else float(np.max(moved, initial=0.0))  # unknown: it may move

    # --- fitting ----------------------------------------------------------------------

    def _sources(self, kind: str) -> list[Source]:
        if kind == "centre":
            return [(kind, i) for i in sorted(self.first.arc.centre_slots)]
        return [(kind, i) for i in sorted(self.first.given)] + [("carried", i) for i in self.carried]

    def _carried(self) -> list[int]:
        """The coordinates the line leaves out whose earlier expression still gives, on every run, where the
        machine is (the same word, its parameters unchanged since): a term, or the word to add."""
        indices = []
        for index, value in self.first.carried.items():
            if index in self.first.given or self.first.relative:
                continue
            if all(index in p.carried and p.carried[index].span == value.span and index not in p.free and
                   math.isclose(p.carried[index].value, p.nominal[index] - _frame(p, index), rel_tol=1e-12,
                                abs_tol=1e-9) for p in self.runs):
                indices.append(index)
        return indices

    def _word(self, own: Source, wanted: np.ndarray, sources: list[Source], index: int,
              gain: Callable[[Source, np.ndarray, np.ndarray], float] | None = None, spread: float = _SPREAD,
              shortfall: float | None = None) -> tuple[Word, str | None, str | None]:
        """The word for ``own`` (a slot, or a word to add) that gives ``wanted`` on every run, and its text.

        Each source's coefficient is the correction's gain from it (``gain(source, values, residual)`` where
        the correction is no linear map of the words, as an R word's). With ``shortfall`` the word may fall
        short of ``wanted`` in magnitude by up to that much on every run, and never exceed it."""
        q = self._resolution(index)
        if not np.isfinite(wanted).all():
            return Word(None, (), 0.0), None, "needs where the machine is before a run, which is not known"
        own_value = _value(self.first, own)
        residual = wanted - (self._values(own) if own_value is not None else 0.0)
        plane = self.first.arc.plane if own[0] == "centre" else None
        terms: list[tuple[float, Source, int]] = []
        for source in sources:
            values = self._values(source)
            if not isinstance(_value(self.first, source), Computed) or np.ptp(values) == 0:
                continue  # the same on every run: part of the constant
            slope = (gain(source, values, residual) if gain is not None else
                     float(self.affine.gain[index, source[1] if plane is None else plane[source[1]]]))
            largest = float(np.max(np.abs(values)))
            if abs(slope) * largest < _NEGLIGIBLE * q:
                continue
            decimals = min(15, max(1, math.ceil(math.log10(largest / (_ROUNDING * q)))))
            coefficient = round(slope, decimals)
            terms.append((coefficient, source, decimals))
            residual = residual - coefficient * values
        low, high = float(np.min(residual)), float(np.max(residual))
        decimals = self._places(index) + 2
        if shortfall is not None:
            return self._short_word(own, own_value, terms, wanted, low, high, decimals, shortfall)
        if high - low > 2 * spread * q:
            return Word(None, (), 0.0), None, _differs(high - low)
        constant = round((low + high) / 2, decimals)
        if isinstance(own_value, NumberLiteral) and not terms:
            # A literal whose correction is the same on every run stays a literal, respelled in its style.
            text = format_like(float(own_value.value) + constant, own_value.text, min_decimals=self._places(index))
            constant = float(text) - float(own_value.value)
            return Word(own, (), constant), text, None
        word = Word(own if own_value is not None else None, tuple((c, s) for c, s, _ in terms), constant)
        text = _text(own_value, [(c, d, _operand(_value(self.first, s).text)) for c, s, d in terms], constant,
                     decimals)
        return word, text, None

    def _short_word(self, own: Source, own_value, terms: list, wanted: np.ndarray, low: float, high: float,
                    decimals: int, shortfall: float) -> tuple[Word, str | None, str | None]:
        """:meth:`_word` for a word that may fall short of ``wanted`` (residuals ``low`` to ``high`` after
        its terms) by up to ``shortfall`` in magnitude: the constant is on the short side of every run."""
        step = 10.0 ** -decimals
        positive = bool(np.all(wanted > 0))
        constant = math.floor(low / step) * step if positive else math.ceil(high / step) * step
        if (high - constant if positive else constant - low) > shortfall or not (positive or np.all(wanted < 0)):
            return Word(None, (), 0.0), None, _differs(high - low)
        constant = round(constant, decimals)
        word = Word(own, tuple((c, s) for c, s, _ in terms), constant)
        text = _text(own_value, [(c, d, _operand(_value(self.first, s).text)) for c, s, d in terms], constant,
                     decimals)
        return word, text, None

    def _values(self, source: Source) -> np.ndarray:
        return np.array([_source_value(p, source) for p in self.runs])

    def _resolution(self, index: int) -> float:
        return 10.0 ** -self._places(index)

    def _places(self, index: int) -> int:
        return decimals_for(self.binding, index, self.first.units)

    # --- spelling ---------------------------------------------------------------------

    def _edit(self, own: Source, text: str | None, letter: str, edits: list[Edit],
              added: list[tuple[str, str]]) -> None:
        value = _value(self.first, own) if own[0] != "carried" else None  # a carried word is another line's
        if value is not None:
            if text is not None and text != value.text:
                edits.append(Edit(value.span, value.text, text))
        elif text is not None:
            added.append((letter, text))

    def _append(self, words: list[tuple[str, str]]) -> Edit:
        return appended_words(self.source, self.first.target, words)


def _differs(spread: float) -> str:
    return (f"differs between runs by {spread:.3g} beyond what the line's own expressions carry (something the "
            "line does not state changes)")


def _fitted_slope(source: Source, values: np.ndarray, residual: np.ndarray) -> float:
    """The least-squares slope of ``residual`` on ``values``: an R word's correction grows with the radius
    by the correction's scale in the arc's direction, which no single gain gives."""
    centred = values - values.mean()
    return float(centred @ (residual - residual.mean()) / (centred @ centred))


def _frame(point: Point, index: int) -> float:
    return 0.0 if point.frame is None else float(point.frame[index])


def commanded_centre(point: Point, line: LineExpression, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """A run's arc centre (plane), commanded from ``start`` to ``end`` (every coordinate): start plus its
    centre words, or where the controller puts an R-form arc's centre (NaN if its R cannot join them)."""
    plane = list(point.arc.plane)
    if line.radius is None:
        return start[plane] + np.array([line.centres[k].value(point) for k in (0, 1)])
    centre, ok = centres_from_radius(start[plane][None], end[plane][None], np.array([line.radius.value(point)]),
                                     np.array([point.arc.clockwise]), RADIUS_SHORTFALL.get(point.units, 0.0))
    return centre[0] if ok[0] else np.full(2, np.nan)


def arc_problems(runs_of: dict[LineKey, list], binding: Binding, signature: Signature,
                 tolerance: float | None) -> dict[LineKey, str]:
    """Why the planned runs (``PlannedTarget``) of expression arc lines would not do, per line: the
    controller's and the read-back's radius checks, the sweep, and the real path against ``tolerance``."""
    maps = PathMaps(binding, signature)
    problems = {}
    for key, plans in runs_of.items():
        runs = [plan.point for plan in plans]
        if runs[0].arc is None:
            continue
        plane = list(runs[0].arc.plane)
        units = runs[0].units
        start = np.array([[float(v) for v in plan.start] for plan in plans])
        end = np.array([[float(v) for v in plan.commanded] for plan in plans])
        centre = np.array([[float(v) for v in plan.centre] for plan in plans])
        if np.isnan(centre).any():
            problems[key] = ("its R, corrected by one expression, would not join its corrected ends on some runs (near "
                             "a half circle R leaves no room: write the arc with I J K)")
            continue
        own = radius_mismatches(np.array([p.start[plane] for p in runs]), np.array([p.nominal[plane] for p in runs]),
                                np.array([p.arc.centre for p in runs]))
        if written_arcs_refused(start[:, plane], end[:, plane], centre, [units] * len(runs), own).any():
            problems[key] = "its arcs, corrected by one expression, would not stay round to the written digits"
            continue
        turns = np.array([plan.interior.turns for plan in plans])
        if np.ptp(turns) != 0:
            problems[key] = ("its corrected end meets a full circle's start on some runs and not on others, so "
                             "their P words differ")
            continue
        intended = np.array([arc_of(p).sweep for p in runs])
        clockwise = np.array([p.arc.clockwise for p in runs])
        sweeps = arc_sweeps(start[:, plane], end[:, plane], centre, clockwise, turns)
        if np.any(np.abs(sweeps - intended) > np.pi / 2):
            problems[key] = "its arcs, corrected by one expression, would turn otherwise"
            continue
        if tolerance is None:
            continue
        k, n = len(runs), start.shape[1]
        s = np.broadcast_to(np.linspace(0.0, 1.0, ARC_SAMPLES), (k, ARC_SAMPLES))
        planes = np.tile(np.array(plane), (k, 1))
        wanted = sample_arcs(np.array([p.start for p in runs]), np.array([p.nominal for p in runs]), planes,
                             np.array([p.arc.centre for p in runs]), intended, s)
        path = sample_arcs(start, end, planes, centre, sweeps, s)
        worst = float(maps.deviation(path.reshape(-1, n), wanted.reshape(-1, n), units).max())
        if worst > tolerance:
            problems[key] = (f"its arcs, corrected by one expression, would leave their path by "
                             f"{worst * 1e6:.3g} µm, beyond --max-deviation {tolerance * 1e6:.3g} µm")
    return problems


def _text(own, terms: list[tuple[float, int, str]], constant: float, decimals: int) -> str | None:
    """``[own+c1*t1-c2*t2+constant]``: the line's own value first, then the correction."""
    correction = "".join(f"{'-' if c < 0 else '+'}{abs(c):.{d}f}*{t}" for c, d, t in terms)
    if constant != 0:
        correction += f"{'-' if constant < 0 else '+'}{abs(constant):.{decimals}f}"
    if not correction:
        return None if own is None else own.text
    if own is None:
        return f"[{correction.lstrip('+')}]"
    if isinstance(own, Computed) and own.appendable:
        return f"{own.text[:-1]}{correction}]"
    return f"[{own.text}{correction}]"


def _operand(text: str) -> str:
    """A value's text as a factor: a parameter or one bracketed expression as it is, anything else bracketed."""
    if text.startswith("#") and (text[1:].isdigit() or (text[1] == "<" and text.endswith(">"))):
        return text
    if text.startswith("[") and _closes_at_end(text):
        return text
    return f"[{text}]"


def _closes_at_end(text: str) -> bool:
    depth = 0
    for i, char in enumerate(text):
        depth += char == "["
        depth -= char == "]"
        if depth == 0:
            return i == len(text) - 1
    return False
