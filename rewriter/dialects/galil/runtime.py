"""Run-time Galil targets (``PRA=hoff[0]``, ``PA x,y``) corrected in the controller's own arithmetic.

When the signature's correction is exactly affine in counts, ``c' = M c + b``
(:func:`rewriter.robot.compensate.affine_counts`: a Cartesian gantry's lead
errors and squareness), a target whose value is known only when the program
runs can still be compensated: the rewriter writes ``M c + b`` into the
statement, around the user's own expression, for the controller to evaluate.

How it is spelled, and why (reference sections 1.2 and 1.5, DMC-4103 "(,)"):

* Galil evaluates strictly left to right, so every term after the first is
  parenthesised: ``x-(x/8334.3)+(y/3820.2)-20.0``.
* Numbers are 32-bit fixed point with 16 fraction bits: a multiplier such as
  1.00012 is held only to 1/65536, which at 10^6 counts is 15 counts. A term
  is therefore written as a *division* by ``1/k``: ``x/8333.3+x`` is
  ``x * 1.00012`` (``x-(x/8333.3)`` is ``x * 0.99988``) with the coefficient's own rounding far below a count,
  because a divisor near 8333 is held to 2^-16 of a unit, a relative 10^-9.
* The result is wrapped in ``@RND[...]`` (a documented function) so the axis
  gets a whole count by the documented rule, not by an undocumented
  truncation of a fractional target.

Cross-coupling: a squareness makes one axis's corrected value depend on
another's. That term is written with the other axis's expression, which is
then evaluated twice; it is written only where it gives the same value
(nothing but other ``PA``/``PR`` settings between the two places, and an
expression that reads no controller state), otherwise the target is refused
with that reason. The worst rounding over the actuators' travel is computed
for every written value and reported, in counts.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from rewriter.dialects.galil.expr import corrected_text, whole_counts
from rewriter.dialects.galil.groups import Setting
from rewriter.ir import Event, Program, Target, Unresolvable, UnresolvedValue
from rewriter.pipeline.track import Issue, IssueKind
from rewriter.robot.compensate import AffineCounts
from rewriter.text.edits import Edit
from rewriter.text.numbers import format_like
from rewriter.text.source import Span

#: 16 fraction bits (reference 1.2): a stored literal or an operation's result is off by at most this.
QUANTUM = 2.0**-16
#: "Division precision is 1/65,000" (DMC-1700 manual, ch. 5): a little coarser than 2^-16.
DIVISION_ERROR = 1.0 / 65000
_LIMIT = 2.0**31
#: A term whose whole effect over the axis's travel is below this many counts is left out (and bounded).
_NEGLIGIBLE = 1e-3
#: Decimals of a written constant: 0.005 counts, beside the half count of @RND (and shorter lines).
_CONSTANT_DECIMALS = 2
#: Values the rewriter may correct at run time: what reads only the program's own variables.
RUNTIME_REASONS = {Unresolvable.VARIABLE, Unresolvable.EXPRESSION, Unresolvable.STACK_VARIABLE}
# What reads the controller's state (operands, TIME, inputs) or is not arithmetic at all.
_STATEFUL = re.compile(r"(?<![A-Za-z0-9_])_[A-Za-z]|\bTIME\b|@(?:IN|AN|OUT|AO)\[|[?\"#~&$`]")
_SIMPLE = re.compile(r"\^?[A-Za-z][A-Za-z0-9_]*(?:\[[A-Za-z0-9_^]*\])?|\d+(?:\.\d*)?")


@dataclass(frozen=True)
class RuntimeGroup:
    """A ``BG`` group with at least one robot axis set at run time (the tracker's record of it).

    ``values`` gives every robot coordinate (model index) as the group sets
    it: a number (a literal or constant expression, or for an absolute group
    an axis it does not set, at its known position) or the :class:`Setting`
    whose expression the controller evaluates. ``relative``: every setting is
    a ``PR`` (then an axis the group does not set moves by 0).
    """

    bg: Event
    settings: dict[int, Setting]
    numbers: dict[int, float]
    relative: bool
    started: frozenset[int]
    insert_at: int

    @property
    def place(self) -> str:
        return f"BG at {self.bg.line}:{self.bg.column}"


def runtime_reason(value: UnresolvedValue) -> str:
    """Why a value known only at run time cannot be corrected in the controller, or '' when it can."""
    if value.reason not in RUNTIME_REASONS:
        return f"{value.reason.value} {value.text!r}"
    if _STATEFUL.search(value.text):
        return (f"{value.text!r} reads the controller's state or is not plain arithmetic, and the correction "
                "would evaluate it again")
    return ""


@dataclass(frozen=True)
class Written:
    """One corrected value as text ('' when it stays as written), and the worst difference (counts) of what
    it gives from ``M c + b``."""

    text: str
    rounding: float


@dataclass
class RuntimePlan:
    """The edits for a program's run-time targets, the issues of the refused ones, and the worst rounding."""

    edits: list[Edit]
    issues: list[Issue]
    rounding: float = 0.0  # counts, over every written value
    targets: int = 0


def plan_runtime(program: Program, affine: AffineCounts, letters: tuple[str | None, ...],
                 groups: list[RuntimeGroup]) -> RuntimePlan:
    """Plan every run-time group; a group that cannot be written becomes an unresolved issue."""
    plan = RuntimePlan([], [])
    by_span: dict[tuple[int, int], str] = {}
    for group in groups:
        try:
            edits, rounding = _plan_group(program, affine, letters, group)
        except _Refused as why:
            plan.issues.append(Issue(IssueKind.UNRESOLVED, group.bg.line, group.bg.column, "BG", str(why)))
            continue
        if any(by_span.get((e.span.start, e.span.end), e.new_text) != e.new_text for e in edits):
            plan.issues.append(Issue(IssueKind.UNRESOLVED, group.bg.line, group.bg.column, "BG",
                                     f"a setting of the {group.place} is also started by another BG that needs "
                                     "another correction of it"))
            continue
        fresh = [e for e in edits if (e.span.start, e.span.end) not in by_span]
        by_span.update({(e.span.start, e.span.end): e.new_text for e in edits})
        plan.edits += fresh
        plan.rounding = max(plan.rounding, rounding)
        plan.targets += 1
        at_run_time = any(j not in group.numbers for j in group.settings)
        what = ("a run-time target, corrected in the controller's arithmetic" if at_run_time else
                "a PR from a position not known offline: its distances get the linear part of the correction")
        plan.issues.append(Issue(IssueKind.NOTE, group.bg.line, group.bg.column, "BG",
                                 f"{what} (worst rounding {rounding:.3f} counts over the actuators' travel)"))
    return plan


class _Refused(Exception):
    """A run-time group that cannot be written; the message says why."""


def _plan_group(program: Program, affine: AffineCounts, letters: tuple[str | None, ...],
                group: RuntimeGroup) -> tuple[list[Edit], float]:
    """The edits of one group (settings rewritten, settings added after its last one) and its worst rounding."""
    edits: list[Edit] = []
    added: list[str] = []
    worst = 0.0
    for i, letter in enumerate(letters):
        if letter is None:
            continue
        edit, setting_text, rounding = _axis(program, affine, letter, i, group)
        worst = max(worst, rounding)
        if edit is not None:
            edits.append(edit)
        if setting_text is not None:
            if i not in group.started:
                raise _Refused(f"the {group.place} does not start axis {letter}, whose corrected target depends "
                               "on this move's settings (squareness); start it with this BG")
            added.append(f"{'PR' if group.relative else 'PA'}{letter}={setting_text}")
    if added:
        edits.append(Edit(Span(group.insert_at, group.insert_at), "", "".join(";" + a for a in added)))
    return edits, worst


def _axis(program: Program, affine: AffineCounts, letter: str, i: int,
          group: RuntimeGroup) -> tuple[Edit | None, str | None, float]:
    """Axis ``i`` of a group: the edit of its setting, or the value of a setting to add; and its rounding."""
    matrix = affine.matrix
    runtime = [j for j in group.settings if j not in group.numbers and matrix[i, j] != 0.0]
    setting = group.settings.get(i)
    constant = sum(matrix[i, j] * v for j, v in group.numbers.items())
    if not group.relative:
        constant += affine.offset[i]
    if not runtime:
        if setting is not None:  # a number of this group: its corrected value is a number
            return _literal_edit(setting, constant), None, 0.5 if group.relative else 0.0
        if not any(matrix[i, j] != 0.0 for j in group.settings):
            return None, None, 0.0  # it does not depend on this move: it stays where it is
        # Not set, but coupled to a setting of this move (squareness): it must move too.
        count = int(round(constant))
        return None, (None if group.relative and count == 0 else str(count)), 0.0
    place = setting.slot.value.span.start if setting is not None else group.insert_at
    for j in runtime:
        if j != i:
            _check_copy(program, group.settings[j], place, letter, group)
    written = spell([(float(matrix[i, j]), group.settings[j].slot.value.text, float(affine.travel[j]))
                     for j in runtime], float(constant))
    if not written.text:
        return None, None, written.rounding
    if setting is None:
        return None, written.text, written.rounding
    value = setting.slot.value
    return Edit(value.span, value.text, written.text), None, written.rounding


def _literal_edit(setting: Setting, value: float) -> Edit:
    """A literal's corrected whole count; a constant expression gets the difference appended."""
    slot = setting.slot.value
    count = int(round(value))
    if isinstance(slot, UnresolvedValue):  # a constant expression in a run-time group
        return Edit(slot.span, slot.text, corrected_text(slot.text, count - whole_counts(slot.text)))
    return Edit(slot.span, slot.text, format_like(float(count), slot.text, integer=True))


def _check_copy(program: Program, source: Setting, place: int, letter: str | None, group: RuntimeGroup) -> None:
    """Refuse unless ``source``'s expression has the same value at ``place`` as in its own statement."""
    span = source.statement.span
    low, high = (span.end, place) if place >= span.end else (place, span.start)
    text = program.source.text
    between = []
    at = low
    for item in program.items:
        if item.span.end <= low or item.span.start >= high or item is source.statement:
            continue
        if not (isinstance(item, Target) and item.command in ("PA", "PR")):
            break
        between.append(text[at:max(at, item.span.start)])
        at = max(at, item.span.end)
    else:
        between.append(text[at:high])
        if all(re.fullmatch(r"[ \t\r\n;]*", piece) for piece in between):
            return
    raise _Refused(
        f"on this robot the corrected target of axis {letter} depends on {source.slot.value.text!r} "
        f"(squareness), and between the {source.place} and where axis {letter}'s value is written the "
        f"program does more than set targets; set them in one statement (PA a,b,c) before the {group.place}")


def spell(terms: list[tuple[float, str, float]], constant: float) -> Written:
    """``@RND[...]`` of ``sum(m * (e)) + constant`` in Galil arithmetic, and its worst rounding.

    ``terms`` are (coefficient, expression text, largest |value| in counts).
    A coefficient near 1 is written ``e/D+e`` or ``e-(e/D)`` (``D = 1/|m-1|``),
    any other ``e/D`` or ``-e/D`` (``D = 1/|m|``), so no divisor is negative;
    each gets the fewest decimals that keep its own error below a thousandth
    of a count over the travel.
    """
    terms = sorted(terms, key=lambda t: -abs(t[0]))  # the diagonal (near 1) first: it needs no parentheses
    parts: list[tuple[bool, str]] = []  # (subtracted, text) of each term that is written
    bound = 0.5  # @RND: the nearest whole count
    for coefficient, expression, travel in terms:
        if 2.0 * travel >= _LIMIT:
            raise _Refused(f"{expression!r} may reach {travel:.0f} counts, and twice that is beyond the "
                           "controller's 32-bit numbers")
        operand = expression.strip() if _SIMPLE.fullmatch(expression.strip()) else f"({expression.strip()})"
        term, error = _term(coefficient, operand, travel)
        bound += error
        if term is not None:
            parts.append(term)
    if not parts:
        raise _Refused("internal: no term")  # callers pass at least one non-zero coefficient
    (negative, first), rest = parts[0], parts[1:]
    body = ("-" if negative else "") + first + "".join(f"{'-' if n else '+'}({t})" for n, t in rest)
    rounded = round(constant, _CONSTANT_DECIMALS)
    if len(terms) == 1 and body == operand and rounded == 0.0:
        return Written("", bound - 0.5)  # the correction is nothing: the value stays as the user wrote it
    if rounded != 0.0:
        body += f"{'+' if rounded > 0 else '-'}{_decimal(abs(rounded), _CONSTANT_DECIMALS)}"
        bound += abs(rounded - constant) + QUANTUM
    if abs(constant) + sum(abs(m) * t for m, _, t in terms) >= _LIMIT:
        raise _Refused("the corrected value may leave the controller's 32-bit numbers")
    return Written(f"@RND[{body}]", bound)


def _term(coefficient: float, operand: str, travel: float) -> tuple[tuple[bool, str] | None, float]:
    """One term's text (whether it is subtracted, and what), or ``None`` when it is left out; its worst error."""
    whole = abs(coefficient - 1.0) < 0.5
    rest = coefficient - 1.0 if whole else coefficient
    if abs(rest) * travel <= _NEGLIGIBLE:
        return ((False, operand) if whole else None), abs(rest) * travel
    divisor, error = _divisor(abs(rest), travel)
    quotient = f"{operand}/{divisor}"
    if whole:
        return (False, f"{quotient}+{operand}" if rest > 0 else f"{operand}-({quotient})"), error
    return (rest < 0, quotient), error


def _divisor(coefficient: float, travel: float) -> tuple[str, float]:
    """``1/coefficient`` (positive) with the fewest decimals (up to 4) that keep ``x/D`` within 1e-3 counts of
    ``x*coefficient`` for ``|x| <= travel``, held to 2^-16 by the controller; and the worst error."""
    exact = 1.0 / coefficient
    for decimals in range(5):
        text = _decimal(exact, decimals)
        value = float(text)
        # The stored divisor is within a quantum of the written one; the quotient is rounded once more.
        error = travel * max(abs(1.0 / (value + s * QUANTUM) - coefficient) for s in (-1, 1)) + DIVISION_ERROR
        if error <= _NEGLIGIBLE + DIVISION_ERROR or decimals == 4:
            return text, error + QUANTUM  # and the addition's result, held to 16 bits
    raise AssertionError("unreachable")


def _decimal(value: float, decimals: int) -> str:
    """``value`` with ``decimals`` places and no needless trailing zeros (``8333.3``, ``-3820``)."""
    text = f"{value:.{decimals}f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return text if text not in ("-0", "") else "0"
