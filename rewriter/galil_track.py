"""Following a Galil program where its moves happen: at ``BG``.

:class:`GalilTracker` is the :class:`~rewriter.track.Tracker` for Galil. It
keeps every rule of the base tracker for the statements that move by
themselves (``IP``, the buffered ``LI``/``VP``/``CR`` segments of ``LM``/``VM``
sequences, ``DP``, homing) and replaces the per-statement view of ``PA``/
``PR`` by the groups of :mod:`rewriter.galil_groups`: each ``BG`` that starts
robot settings becomes one target, whose slots are the literals in the
statements where the program wrote each axis's value (each keeps its own
span), so correction and planning see one pose per move. The target itself
is located at the ``BG``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rewriter.galil_expr import NotConstant, whole_counts
from rewriter.galil_groups import Group, GroupState, Immediate, Jogged, Repeat, Setting, Stopped, Unknown
from rewriter.ir import (
    EventKind,
    Item,
    ModalState,
    MotionKind,
    NumberLiteral,
    Reference,
    Target,
    Unresolvable,
)
from rewriter.track import IssueKind, Point, Track, Tracker


@dataclass(frozen=True)
class GroupPlan:
    """What the planner needs to know about a group beyond its slots (model coordinate indices).

    ``relative``: coordinates set by ``PR``; ``started``: coordinates ``BG``
    starts (only those may get an added setting); ``repeats``: coordinates that
    repeat an earlier ``PR`` and so must get an explicit setting;
    ``insert_at``: the offset after the group's last setting, where added
    ``PAm=`` statements go; ``expressions``: the value of each slot that is a
    constant expression rather than a literal.
    """

    bg_line: int
    bg_column: int
    relative: frozenset[int]
    started: frozenset[int]
    repeats: frozenset[int]
    insert_at: int
    expressions: dict[int, int]


def setting_value(setting: Setting) -> float | str:
    """The value of a setting: its literal, or its constant expression evaluated (else why not)."""
    value = setting.slot.value
    if isinstance(value, NumberLiteral):
        return value.value
    if value.reason is not Unresolvable.EXPRESSION:
        return f"{value.reason.value} {value.text!r}" + (f" ({value.detail})" if value.detail else "")
    try:
        return float(whole_counts(value.text))
    except NotConstant as why:
        return f"expression {value.text!r}, which the rewriter cannot evaluate: {why}"


def _word(setting: Setting) -> str:
    """``PAB`` as written, or ``PA B`` for a list slot."""
    word = setting.slot.word
    return word if word and word != setting.statement.command else f"{setting.statement.command} {setting.axis}"


class GalilTracker(Tracker):
    """The tracker of a Galil program: PA/PR settings move at the BG that starts them."""

    def run(self) -> Track:
        self.groups = GroupState()
        unparsed_motion = {d.line for d in self.program.diagnostics if d.code == "unparsed-motion"}
        for item in self.program.items:
            self._item(item, unparsed_motion)
        return Track(self.points, self.issues)

    def _item(self, item: Item, unparsed_motion: set[int]) -> None:
        step = self.groups.on_item(item)
        if isinstance(item, Target):
            if not (item.command in ("PA", "PR") and item.kind is MotionKind.INDEPENDENT):
                self.on_target(item)  # settings wait for their BG
        elif item.kind is EventKind.UNPARSED and item.line in unparsed_motion:
            self._issue(IssueKind.UNRESOLVED, item.line, item.column, item.command,
                        "a motion line the parser could not read; fix the line so it can be checked")
            self._forget(f"the unparsed motion line {item.line}:{item.column}")
        else:
            self.on_event(item)
        if step is not None:
            self._step(step)

    def _step(self, step: object) -> None:
        if isinstance(step, Group):
            self._on_group(step)
        elif isinstance(step, Immediate):
            target = step.statement
            if self._robot_indices(step.axes):
                self._issue(IssueKind.UNSUPPORTED, target.line, target.column, target.command,
                            f"axis {step.axes[0]} is in position tracking mode ({step.mode}): this PA moves "
                            "at once, without BG, and the rewriter compensates only moves that BG starts")
                self._forget(f"the {target.command} at {target.line}:{target.column} in PT mode",
                             self._robot_indices(step.axes))
        elif isinstance(step, (Stopped, Jogged)):
            verb = "stopped by" if isinstance(step, Stopped) else "jogging after"
            self._forget(f"it was {verb} the {step.event.command} at {step.event.line}:{step.event.column}",
                         self._robot_indices(step.axes))

    def _robot_indices(self, axes: tuple[str, ...]) -> dict[int, None]:
        return {i: None for i in (self.binding.index(a) for a in axes) if i is not None}

    # --- one group -------------------------------------------------------------

    def _on_group(self, group: Group) -> None:
        settings = {i: s for a, s in group.settings.items() if (i := self.binding.index(a)) is not None}
        carried = {i: c for a, c in group.carried.items() if (i := self.binding.index(a)) is not None}
        repeats = {i: c.setting for i, c in carried.items() if isinstance(c, Repeat)}
        bg = group.bg
        if group.unknown_mask:
            if settings:
                self._issue(IssueKind.UNRESOLVED, bg.line, bg.column, "BG", group.unknown_mask)
                self._forget(group.place)
            return
        if not settings:
            if repeats:
                self._refuse_repeat(group, repeats)
            return
        target = self._group_target(group, settings)
        why = self._why_group_unresolved(group, settings, carried)
        if why:
            line, column, command, message = why
            self._issue(IssueKind.UNRESOLVED, line, column, command, message)
            self._group_as_written(group, settings, carried)
            return
        self._add_group(group, target, settings, repeats)

    def _refuse_repeat(self, group: Group, repeats: dict[int, Setting]) -> None:
        """A ``BG`` with no new setting that moves a robot axis its ``PR`` distance again."""
        index, setting = next(iter(repeats.items()))
        letter = self.binding.letters[index]
        self._issue(IssueKind.UNRESOLVED, group.bg.line, group.bg.column, "BG",
                    f"{group.place} starts axis {letter} without a new setting, so it repeats the "
                    f"{setting.place}; write the target again before this BG so it can be compensated")
        self._forget(f"the repeated move of the {group.place}", repeats)

    def _group_target(self, group: Group, settings: dict[int, Setting]) -> Target:
        """The group as one target at its ``BG``; the slots stay in the statements that wrote them."""
        slots = tuple(settings[i].slot for i in sorted(settings))
        absolute = any(not s.relative for s in settings.values())
        reference = Reference.ABSOLUTE if absolute else Reference.RELATIVE
        bg = group.bg
        return Target(bg.line, bg.column, bg.span, "BG", MotionKind.INDEPENDENT, reference, slots,
                      ModalState(units="counts"))

    def _why_group_unresolved(self, group: Group, settings: dict[int, Setting],
                              carried: dict[int, object]) -> tuple[int, int, str, str] | None:
        """Where and why the group's absolute end point is unknown, or ``None``."""
        for index, setting in sorted(settings.items()):
            value = setting_value(setting)
            if isinstance(value, str):
                return (setting.statement.line, setting.statement.column, setting.statement.command,
                        f"{_word(setting)} is {value}, started by the {group.place}")
        for index, state in sorted(carried.items()):
            letter = self.binding.letters[index]
            if isinstance(state, Unknown):
                return (group.bg.line, group.bg.column, "BG",
                        f"{group.place} starts axis {letter} without a new setting, and its last target is "
                        f"unknown: {state.why}")
            if isinstance(state, Repeat) and isinstance(setting_value(state.setting), str):
                return (group.bg.line, group.bg.column, "BG",
                        f"{group.place} starts axis {letter} without a new setting, so it repeats the "
                        f"{state.setting.place}, whose distance is {setting_value(state.setting)}")
        for index, letter in enumerate(self.binding.letters):
            setting = settings.get(index)
            needed = setting is None or setting.relative
            if letter is not None and needed and self.nominal[index] is None:
                return (group.bg.line, group.bg.column, "BG",
                        f"the position of axis {letter} is unknown ({self.unknown_why[index]})")
        return None

    def _group_as_written(self, group: Group, settings: dict[int, Setting], carried: dict[int, object]) -> None:
        """An unresolved group runs as written: its absolute literals still define their axes."""
        values = {i: setting_value(s) for i, s in settings.items()}
        defined = {i: values[i] for i, s in settings.items() if not s.relative and not isinstance(values[i], str)}
        unknown = {i: None for i in [*settings, *carried] if i not in defined
                   and not (i in carried and not isinstance(carried[i], (Repeat, Unknown)))}
        if unknown:
            self._forget(f"the unresolved move of the {group.place}", unknown)
        if defined:
            self._add_defined(set(defined), defined)

    def _add_group(self, group: Group, target: Target, settings: dict[int, Setting],
                   repeats: dict[int, Setting]) -> None:
        nominal = list(self.nominal)
        for index, setting in settings.items():
            value = setting_value(setting)  # a number: checked by _why_group_unresolved
            nominal[index] = self.nominal[index] + value if setting.relative else value
        for index, setting in repeats.items():
            nominal[index] = self.nominal[index] + setting_value(setting)
        expressions = {i: int(setting_value(s)) for i, s in settings.items()
                       if not isinstance(s.slot.value, NumberLiteral)}
        started = frozenset(i for a in group.started if (i := self.binding.index(a)) is not None)
        plan = GroupPlan(group.bg.line, group.bg.column,
                         frozenset(i for i, s in settings.items() if s.relative), started,
                         frozenset(repeats), max(s.statement.span.end for s in group.settings.values()),
                         expressions)
        start = None if any(v is None for v in self.nominal) else np.array(self.nominal, dtype=float)
        relative = all(s.relative for s in settings.values())
        self.points.append(Point(np.array(nominal, dtype=float), tuple(self.source), target,
                                 {i: s.slot for i, s in settings.items()}, relative=relative, units="counts",
                                 start=start, before=tuple(self.source), group=plan))
        self._set(range(len(nominal)), nominal, len(self.points) - 1)
