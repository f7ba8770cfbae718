"""Following a Galil program where its moves happen: at ``BG``.

:class:`GalilTracker` is the :class:`~rewriter.pipeline.track.Tracker` for Galil. It
keeps every rule of the base tracker for the statements that move by
themselves (``IP``, the buffered ``LI``/``VP``/``CR`` segments of ``LM``/``VM``
sequences, ``DP``, homing) and replaces the per-statement view of ``PA``/
``PR`` by the groups of :mod:`rewriter.dialects.galil.groups`: each ``BG`` that starts
robot settings becomes one target, whose slots are the literals in the
statements where the program wrote each axis's value (each keeps its own
span), so correction and planning see one pose per move. The target itself
is located at the ``BG``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rewriter.dialects.galil.expr import NotConstant, whole_count, whole_counts
from rewriter.dialects.galil.flow import FlowInfo, Snapshot, flow_info, jump_of, merge, same_groups
from rewriter.dialects.galil.groups import Group, GroupState, Immediate, Jogged, Repeat, Setting, Stopped, Unknown
from rewriter.dialects.galil.runtime import RUNTIME_REASONS, RuntimeGroup, runtime_reason
from rewriter.ir import (
    Diagnostic,
    Event,
    EventKind,
    Item,
    ModalState,
    MotionKind,
    NumberLiteral,
    Reference,
    Role,
    Slot,
    Target,
    Unresolvable,
    UnresolvedValue,
)
from rewriter.pipeline.track import IssueKind, Point, Track, Tracker, unparsed_motions

_FLOW = {EventKind.LABEL, EventKind.JUMP, EventKind.BRANCH, EventKind.RETURN}
#: Passes over the program before a fixpoint of label entries and subroutine exits is given up.
_MAX_PASSES = 8
#: Point indices from here up name a point a later item of the pass makes (see GalilTracker._settle).
_FORWARD = 1 << 40
#: The modal state of every BG group's target (frozen, so one serves them all).
_COUNTS = ModalState(units="counts")


@dataclass
class _Edges:
    """What one pass found arriving at each label (jumps, calls) and leaving each subroutine (EN)."""

    entries: dict[str, Snapshot] = field(default_factory=dict)
    exits: dict[str, Snapshot] = field(default_factory=dict)
    # The state a subroutine's body starts from, to tell what it leaves untouched (see _returned).
    starts: dict[str, Snapshot] = field(default_factory=dict)

    def same(self, other: _Edges) -> bool:
        return (self.entries.keys() == other.entries.keys() and self.exits.keys() == other.exits.keys()
                and all(v.same(other.entries[k]) for k, v in self.entries.items())
                and all(v.same(other.exits[k]) for k, v in self.exits.items()))


def _subroutine_start(entry: Snapshot, name: str) -> Snapshot:
    """The state a subroutine starts from: a coordinate its callers disagree on is unknown *because of
    where it is called from*, a reason that stays as it is while the body leaves the coordinate alone."""
    why = tuple(w if v is not None else f"it depends on where {name} is called from ({w})"
                for v, w in zip(entry.nominal, entry.unknown_why))
    return Snapshot(entry.nominal, entry.keys, why, entry.origin, entry.groups)


def _returned(caller: Snapshot | None, start: Snapshot | None, exit_state: Snapshot) -> Snapshot:
    """The state after a ``JS`` returns: the caller's own for what the subroutine leaves untouched.

    A coordinate is untouched when the subroutine ends with it as it started
    (the same value set by the same statement, or unknown for the same
    reason); a subroutine that only waits or switches outputs then keeps
    each caller's position, wherever it is called from.
    """
    if caller is None or start is None:
        return exit_state
    nominal, keys, why = list(exit_state.nominal), list(exit_state.keys), list(exit_state.unknown_why)
    for i in range(len(nominal)):
        same = (start.nominal[i] == exit_state.nominal[i] and start.keys[i] == exit_state.keys[i]
                and (start.nominal[i] is not None or start.unknown_why[i] == exit_state.unknown_why[i]))
        if same:
            nominal[i], keys[i], why[i] = caller.nominal[i], caller.keys[i], caller.unknown_why[i]
    groups = caller.groups if same_groups(start.groups, exit_state.groups) else exit_state.groups
    origin = caller.origin if start.origin == exit_state.origin else exit_state.origin
    return Snapshot(tuple(nominal), tuple(keys), tuple(why), origin, groups)


def _in_file_order(points: list[Point]) -> bool:
    """Whether every point refers only to points before it (or to none), as a program without jumps back does."""
    for i, point in enumerate(points):
        for refs in (point.base, point.before, point.origin):
            if refs and max(refs) >= i:
                return False
    return True


def _dependency_order(points: list[Point]) -> list[int] | None:
    """Point indices so that each comes after the points it refers to (file order where free)."""
    import heapq

    deps = [{r for name in ("base", "before", "origin") for r in (getattr(p, name) or ()) if 0 <= r != i}
            for i, p in enumerate(points)]
    users: dict[int, list[int]] = {}
    for i, refs in enumerate(deps):
        for r in refs:
            users.setdefault(r, []).append(i)
    waiting = [len(refs) for refs in deps]
    ready = [i for i, n in enumerate(waiting) if n == 0]
    heapq.heapify(ready)
    order = []
    while ready:
        i = heapq.heappop(ready)
        order.append(i)
        for user in users.get(i, ()):
            waiting[user] -= 1
            if waiting[user] == 0:
                heapq.heappush(ready, user)
    return order if len(order) == len(points) else None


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
        if not whole_count(value.text):  # as a constant expression's: how the axis rounds is the controller's
            return f"the position {value.text!r}, which is not a whole count"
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

    def _why_unresolved(self, target: Target, slots: dict[int, Slot], assume: frozenset[int] = frozenset()) -> str:
        """As for any dialect, and a literal that is not a whole count: the axis moves by whole counts, and
        how the controller rounds this one is not known offline (a constant expression's, likewise)."""
        why = super()._why_unresolved(target, slots, assume)
        if why:
            return why
        geometry = [t for t in target.slots if t.role in (Role.CENTRE, Role.RADIUS, Role.TURNS)]
        fraction = next((s for s in [*slots.values(), *geometry] if not whole_count(s.value.text)), None)
        if fraction is None:
            return ""
        return f"{fraction.word or fraction.axis} is the position {fraction.value.text!r}, which is not a whole count"

    def run(self) -> Track:
        info = flow_info(self.program.items)
        unparsed_motion = unparsed_motions(self.program)
        previous = _Edges()
        for _ in range(_MAX_PASSES):
            edges = self._pass(info, previous, unparsed_motion)
            if edges.same(previous):
                break
            previous = edges
        else:
            edges = None
        if edges is None or not self._settle():
            # No fixpoint, or a point that depends on a later one in a cycle: every label, jump and
            # branch forgets the position, as the conservative rule says.
            self._pass(info, _Edges(), unparsed_motion, conservative=True)
            self._settle()
        return Track(self.points, self.issues, runtime=list(self.runtime))

    # --- one pass over the program ----------------------------------------------

    def _pass(self, info: FlowInfo, previous: _Edges, unparsed_motion: dict[int, Diagnostic],
              conservative: bool = False) -> _Edges:
        """Follow the program once; label entries and subroutine exits come from ``previous`` and this pass."""
        # Each pass starts afresh (and with default options); the signature's affinity is the caller's.
        runtime_affine = getattr(self, "runtime_affine", self.options.runtime_affine)
        Tracker.__init__(self, self.program, self.binding)
        self.runtime_affine = runtime_affine
        self.runtime: list[RuntimeGroup] = []
        self.groups = GroupState()
        self.keys: list[object] = [(-1, 0)]  # per point: (item index, n-th point of the item)
        self.key_index: dict[object, int] = {(-1, 0): 0}
        self.forward: list[object] = []  # keys of points a later item makes (a subroutine's last move)
        self.reachable = True
        self.if_stack: list[list[object]] = []
        self.routine: str | None = None
        self.conservative = conservative
        edges = _Edges()
        points, keys, key_index = self.points, self.keys, self.key_index
        for index, item in enumerate(self.program.items):
            if isinstance(item, Event) and item.kind in _FLOW:
                self._flow(item, info, previous, edges)
            else:
                self._item(item, unparsed_motion)
            for n in range(len(points) - len(keys)):  # the points this item made
                key_index[(index, n)] = len(keys)
                keys.append((index, n))
        return edges

    def _settle(self) -> bool:
        """Resolve references to points made later in the pass and order the points so that
        every point comes after the ones its numbers are measured from. False on a cycle."""
        def index_of(value: int) -> int | None:
            if value < _FORWARD:
                return value
            return self.key_index.get(self.forward[value - _FORWARD])

        points = self.points
        if not self.forward and _in_file_order(points):
            return True  # nothing refers ahead: file order is the dependency order _dependency_order would give
        for point in points:
            for name in ("base", "before", "origin"):
                refs = getattr(point, name)
                if refs is not None:
                    resolved = tuple(index_of(r) for r in refs)
                    if any(r is None for r in resolved):
                        return False
                    setattr(point, name, resolved)
        order = _dependency_order(points)
        if order is None:
            return False
        if order != list(range(len(points))):
            new_index = {old: new for new, old in enumerate(order)}
            for point in points:
                for name in ("base", "before", "origin"):
                    refs = getattr(point, name)
                    if refs is not None:
                        setattr(point, name, tuple(new_index.get(r, r) if r >= 0 else r for r in refs))
            self.points[:] = [points[i] for i in order]
        return True

    # --- labels, jumps, subroutines and IF blocks ----------------------------------

    def _flow(self, event: Event, info: FlowInfo, previous: _Edges, edges: _Edges) -> None:
        where = f"{event.kind.value} {event.command} at {event.line}:{event.column}"
        if self.conservative:
            self._forget_all(where)
            return
        if event.kind is EventKind.LABEL:
            self._label(event, info, previous, edges, where)
        elif event.kind is EventKind.JUMP:
            self._jump(event, info, previous, edges, where)
        elif event.kind is EventKind.RETURN:
            if self.reachable and self.routine is not None and event.command.upper() == "EN":
                edges.exits[self.routine] = merge(edges.exits.get(self.routine), self._snapshot(), where)
            self._dead(where)
        else:
            self._branch(event, where)

    def _label(self, event: Event, info: FlowInfo, previous: _Edges, edges: _Edges, where: str) -> None:
        name = event.text.strip()
        if name in info.called:
            self.routine = name
        outside = info.entered_from_outside.get(name)
        if outside or info.computed is not None:
            why = outside or f"the JP at {info.computed.line}:{info.computed.column} may jump to any label"
            self._forget_all(f"label {name} at {event.line}:{event.column}, which {why}")
            return
        entry = self._snapshot() if self.reachable else None
        for incoming in (previous.entries.get(name), edges.entries.get(name)):
            entry = merge(entry, incoming, f"label {name} at {event.line}:{event.column}")
        if entry is None:
            return  # reached by nothing the program says: stays as unknown as the dead code before it
        if name in info.called:
            entry = _subroutine_start(entry, name)
            edges.starts[name] = entry
        self._restore(entry)

    def _jump(self, event: Event, info: FlowInfo, previous: _Edges, edges: _Edges, where: str) -> None:
        jump = jump_of(event)
        if jump.command == "XQ" or jump.label is None or jump.label not in info.labels:
            # A thread may move the robot at any time; a computed or missing target goes who knows where.
            self._forget_all(where)
            if jump.command != "XQ" and not jump.conditional:
                self.reachable = False
            return
        here = self._snapshot() if self.reachable else None
        if here is not None:
            label = info.labels[jump.label]
            edges.entries[jump.label] = merge(edges.entries.get(jump.label), here,
                                              f"label {jump.label} at {label.line}:{label.column}")
        if jump.command == "JP":
            if not jump.conditional:
                self._dead(where)
            return
        exit_state = merge(previous.exits.get(jump.label), edges.exits.get(jump.label), where)
        tangled = info.tangled.get(jump.label)
        if tangled:
            self._forget_all(f"{where}: which EN returns from subroutine {jump.label} is unclear ({tangled})")
            return
        if exit_state is None:
            self._forget_all(f"{where}: subroutine {jump.label} is not seen to return")
            return
        start = edges.starts.get(jump.label) or previous.starts.get(jump.label)
        returned = _returned(here, start, exit_state)
        after = merge(here, returned, where) if jump.conditional else returned
        self._restore(after)

    def _branch(self, event: Event, where: str) -> None:
        command = event.command.upper()
        here = self._snapshot() if self.reachable else None
        if command == "IF":
            self.if_stack.append([here, None, False])
            return
        if not self.if_stack:
            self._forget_all(f"{where}, which has no IF")
            return
        frame = self.if_stack[-1]
        if command == "ELSE":
            frame[1], frame[2] = here, True
            self._restore_or_dead(frame[0], where)
            return
        self.if_stack.pop()
        other = frame[1] if frame[2] else frame[0]
        self._restore_or_dead(merge(here, other, where), where)

    # --- states ---------------------------------------------------------------

    def _snapshot(self) -> Snapshot:
        origin = None
        if self.origin is not None:
            origin = (tuple(self.origin[0]), tuple(self._key_of(i) for i in self.origin[1]))
        keys = tuple(self._key_of(i) if v is not None else None for i, v in zip(self.source, self.nominal))
        return Snapshot(tuple(self.nominal), keys, tuple(self.unknown_why), origin, self.groups.copy())

    def _key_of(self, index: int) -> object:
        if index >= _FORWARD:
            return self.forward[index - _FORWARD]
        return self.keys[index] if 0 <= index < len(self.keys) else ("none", index)

    def _index_of(self, key: object) -> int:
        if isinstance(key, tuple) and key and key[0] == "none":
            return key[1]
        if key in self.key_index:
            return self.key_index[key]
        self.forward.append(key)
        return _FORWARD + len(self.forward) - 1

    def _restore(self, state: Snapshot) -> None:
        self.nominal = list(state.nominal)
        self.source = [self._index_of(k) if k is not None else -1 for k in state.keys]
        self.unknown_why = list(state.unknown_why)
        self.origin = None if state.origin is None else (
            list(state.origin[0]), [self._index_of(k) for k in state.origin[1]])
        self.groups = state.groups.copy()
        self.reachable = True

    def _restore_or_dead(self, state: Snapshot | None, where: str) -> None:
        if state is None:
            self._dead(where)
        else:
            self._restore(state)

    def _dead(self, where: str) -> None:
        """What follows is reached only by a jump (or not at all): it starts from nothing known."""
        self._forget_all(where)
        self.reachable = False

    def _forget_all(self, where: str) -> None:
        self._forget(where)
        self.groups.forget(where)
        self.origin = None

    def _item(self, item: Item, unparsed_motion: dict[int, Diagnostic]) -> None:
        step = self.groups.on_item(item)
        if isinstance(item, Target):
            if not (item.command in ("PA", "PR") and item.kind is MotionKind.INDEPENDENT):
                self.on_target(item)  # settings wait for their BG
        elif item.kind is EventKind.UNPARSED and item.line in unparsed_motion:
            self.on_unparsed_motion(item, unparsed_motion[item.line])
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
        index_of = self.binding.index
        settings = {i: s for a, s in group.settings.items() if (i := index_of(a)) is not None}
        carried = {i: c for a, c in group.carried.items() if (i := index_of(a)) is not None}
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
        values = {i: setting_value(s) for i, s in settings.items()}  # each worked out once, used thrice
        why = self._why_group_unresolved(group, settings, carried, values)
        if why and self.runtime_affine:
            at_run_time = self._at_run_time(group, settings, carried)
            if at_run_time is True:
                return
            if at_run_time:
                why = (group.bg.line, group.bg.column, "BG", at_run_time)
        if why:
            line, column, command, message = why
            self._issue(IssueKind.UNRESOLVED, line, column, command, message)
            self._group_as_written(group, settings, carried, values)
            return
        self._add_group(group, target, settings, repeats, values)

    def _at_run_time(self, group: Group, settings: dict[int, Setting], carried: dict[int, object]) -> bool | str:
        """Record a group the controller can correct at run time (an affine signature); False if it is not one.

        It is one when every robot setting is a number or an expression of the
        program's own variables (at least one of them, or a ``PR`` from an
        unknown position: its distance needs only the linear part), all are ``PA`` or all
        ``PR``, no started axis repeats or has an unknown setting, and for
        ``PA`` every robot axis it does not set is at a known position. After
        it every robot axis is unknown offline: what it commands is computed
        by the controller. A group that is one but for an axis's unknown
        position gives the reason instead.
        """
        numbers: dict[int, float] = {}
        for index, setting in settings.items():
            value = setting_value(setting)
            if not isinstance(value, str):
                numbers[index] = value
            elif not isinstance(setting.slot.value, UnresolvedValue) or runtime_reason(setting.slot.value):
                return False
        relative = {s.relative for s in settings.values()}
        if len(relative) != 1:
            return False
        if len(numbers) == len(settings):
            # Numbers only: then it is a PR from where the robot is not known; only the linear part of the
            # correction applies to a distance, so the controller's position need not be known.
            unknown = any(v is None for v, letter in zip(self.nominal, self.binding.letters) if letter)
            if not (relative == {True} and unknown):
                return False
        if any(isinstance(c, (Repeat, Unknown)) for c in carried.values()):
            return False
        absolute = not relative.pop()
        for index, letter in enumerate(self.binding.letters):
            if letter is None or index in settings or not absolute:
                continue
            if self.nominal[index] is None:
                word = _word(next(s for s in settings.values() if s.slot.value.span.start not in
                                  {settings[i].slot.value.span.start for i in numbers}))
                return (f"{word} is set at run time, and the correction of a PA also depends on axis {letter}, "
                        f"which the {group.place} does not set and whose position is unknown "
                        f"({self.unknown_why[index]}); set it in this move too")
            numbers[index] = self.nominal[index]
        started = frozenset(i for a in group.started if (i := self.binding.index(a)) is not None)
        insert_at = max(s.statement.span.end for s in group.settings.values())
        self.runtime.append(RuntimeGroup(group.bg, settings, numbers, not absolute, started, insert_at))
        self._forget(f"the {group.place} moves to a target set at run time")
        return True

    def _runtime_why(self, setting: Setting) -> str:
        """Why a value known only at run time is not corrected in the controller ('' for other values)."""
        value = setting.slot.value
        if not isinstance(value, UnresolvedValue) or value.reason not in RUNTIME_REASONS:
            return ""
        if not self.runtime_affine:
            return ("; it is known only at run time, and the rewriter writes a correction into the program's "
                    "arithmetic only where the signature's correction is affine (a Cartesian gantry without "
                    "lookup tables), which this one's is not")
        why = runtime_reason(value)
        return f"; it is known only at run time, and {why}" if why else ""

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
                      _COUNTS)

    def _why_group_unresolved(self, group: Group, settings: dict[int, Setting], carried: dict[int, object],
                              values: dict[int, float | str]) -> tuple[int, int, str, str] | None:
        """Where and why the group's absolute end point is unknown, or ``None``; ``values`` are the settings'."""
        for index, setting in sorted(settings.items()):
            value = values[index]
            if isinstance(value, str):
                return (setting.statement.line, setting.statement.column, setting.statement.command,
                        f"{_word(setting)} is {value}, started by the {group.place}{self._runtime_why(setting)}")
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

    def _group_as_written(self, group: Group, settings: dict[int, Setting], carried: dict[int, object],
                          values: dict[int, float | str]) -> None:
        """An unresolved group runs as written: its absolute literals still define their axes."""
        defined = {i: values[i] for i, s in settings.items() if not s.relative and not isinstance(values[i], str)}
        unknown = {i: None for i in [*settings, *carried] if i not in defined
                   and not (i in carried and not isinstance(carried[i], (Repeat, Unknown)))}
        if unknown:
            self._forget(f"the unresolved move of the {group.place}", unknown)
        if defined:
            self._add_defined(set(defined), defined)

    def _add_group(self, group: Group, target: Target, settings: dict[int, Setting],
                   repeats: dict[int, Setting], values: dict[int, float | str]) -> None:
        here = self.nominal
        nominal = list(here)
        relative = [i for i, s in settings.items() if s.relative]
        for index in settings:
            value = values[index]  # a number: checked by _why_group_unresolved
            nominal[index] = value
        for index in relative:
            nominal[index] += here[index]
        for index, setting in repeats.items():
            nominal[index] = here[index] + setting_value(setting)
        expressions = {i: int(values[i]) for i, s in settings.items() if not isinstance(s.slot.value, NumberLiteral)}
        index_of = self.binding.index
        started = frozenset(i for a in group.started if (i := index_of(a)) is not None)
        plan = GroupPlan(group.bg.line, group.bg.column, frozenset(relative), started, frozenset(repeats),
                         max(s.statement.span.end for s in group.settings.values()), expressions)
        start = None if None in here else np.array(here, dtype=float)
        source = tuple(self.source)  # the move's base and the position before it: the same points
        self.points.append(Point(np.array(nominal, dtype=float), source, target,
                                 {i: s.slot for i, s in settings.items()}, relative=len(relative) == len(settings),
                                 units="counts", start=start, before=source, group=plan))
        self._set(range(len(nominal)), nominal, len(self.points) - 1)
