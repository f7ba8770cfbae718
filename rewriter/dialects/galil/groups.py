"""Galil motion as the controller runs it: ``PA``/``PR`` settings started by ``BG``.

On a Galil controller ``PA``, ``PR``, ``PAm=`` and ``PRm=`` only *set* the
next target of each axis; nothing moves until ``BG`` starts the axes of its
mask (reference section 4, DMC-4103 PA/PR/BG entries). So a move is the
*group* of the settings made since each started axis was last started,
across statements and lines, and a skipped list slot (``PA ,,500``) leaves
that axis's setting as it was. An axis that ``BG`` starts without a new
setting repeats what it was last told: it stays at its ``PA`` target, or
moves its ``PR`` distance again (``PA 700;BG`` in the PA entry).

This module follows that in axis letters, with no robot and no positions:
:class:`GroupState` takes the program's items in order and hands back a
:class:`Group` at each ``BG`` that starts a setting or a repeat. The tracker
(:mod:`rewriter.dialects.galil.track`) maps a group onto the robot; ``rewriter
parse`` lists the groups; :func:`assemble` gives the warnings a program's
text earns on its own (a setting no ``BG`` starts before ``EN``).

What this does not follow it says: a ``BG ~a`` whose axes are chosen at run
time, position tracking (``PT``: each ``PA`` moves at once), and anything
past a label, jump or branch (another path may have set the axis).
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field

from rewriter.ir import (
    Diagnostic,
    Event,
    EventKind,
    Item,
    MotionKind,
    NumberLiteral,
    Reference,
    Severity,
    Slot,
    Target,
    Unresolvable,
    UnresolvedValue,
)

#: The axes a bare ``BG`` starts: every independent axis (DMC-4103 BG: "no argument: all axes").
ALL_AXES = "ABCDEFGH"
_ALIASES = {"X": "A", "Y": "B", "Z": "C", "W": "D"}
_MASK_AXES = set(ALL_AXES) | set(_ALIASES) | {"M", "N"}
_COORDINATED = {"S", "T"}  # BGS/BGT start an LI/VP sequence, followed elsewhere
_SETTINGS = {"PA", "PR"}
_MNEMONIC = re.compile(r"^\s*[A-Z]{2}")
_BARRIERS = {EventKind.LABEL, EventKind.JUMP, EventKind.BRANCH, EventKind.RETURN, EventKind.UNPARSED}


@dataclass(frozen=True, slots=True)
class Setting:
    """One axis's target as one statement sets it: the slot, and the statement it is in."""

    axis: str  # canonical letter
    slot: Slot
    statement: Target

    @property
    def relative(self) -> bool:
        return self.statement.reference is Reference.RELATIVE

    @property
    def place(self) -> str:
        return f"{self.statement.command} at {self.statement.line}:{self.statement.column}"


@dataclass(frozen=True, slots=True)
class Hold:
    """A started axis without a new setting whose last target is where it is: it does not move."""


@dataclass(frozen=True, slots=True)
class Repeat:
    """A started axis without a new setting whose last setting was a ``PR``: it moves that far again."""

    setting: Setting


@dataclass(frozen=True, slots=True)
class Unknown:
    """A started axis without a new setting, whose last setting cannot be known here."""

    why: str


Carried = Hold | Repeat | Unknown

_NEVER_SET = Unknown("no PA/PR has set it since the program start")


@dataclass(frozen=True, slots=True)
class Group:
    """The settings one ``BG`` starts.

    ``settings`` are the last setting of each started axis since it was last
    started; ``carried`` says what every other started axis does;
    ``unknown_mask`` is why the mask itself is unknown (``BG ~a``), or ''.
    """

    bg: Event
    started: tuple[str, ...]
    settings: dict[str, Setting]
    carried: dict[str, Carried]
    unknown_mask: str = ""

    @property
    def place(self) -> str:
        return f"BG at {self.bg.line}:{self.bg.column}"


@dataclass(frozen=True, slots=True)
class Immediate:
    """A ``PA`` on axes in position tracking mode: it moves at once, without ``BG``."""

    statement: Target
    axes: tuple[str, ...]
    mode: str  # where PT was switched on


@dataclass(frozen=True, slots=True)
class Stopped:
    """``ST``/``AB`` on axes that may still be moving: they stop wherever they are."""

    event: Event
    axes: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class Jogged:
    """A ``BG`` that starts jogging (``JG``) axes: where they end is not in the program."""

    event: Event
    axes: tuple[str, ...]


Step = Group | Immediate | Stopped | Jogged


@functools.lru_cache(maxsize=1024)  # a program has few distinct masks ("BG ABC"), met at every move
def mask_axes(text: str) -> tuple[tuple[str, ...], str]:
    """The independent axes a mask statement (``BG ABC``, ``BGX,Y``, bare ``BG``) names, in order.

    Returns the canonical letters and, when the mask cannot be read here
    (``BG ~a``, a variable), why. ``S``/``T`` (coordinated) are left out.
    """
    mask = _MNEMONIC.sub("", text).split("'")[0].strip()
    if not mask:
        return tuple(ALL_AXES), ""
    axes: list[str] = []
    for char in mask.replace(",", "").replace(" ", ""):
        if char in _COORDINATED:
            continue
        if char not in _MASK_AXES:
            return (), f"the axes of '{text.strip()}' are chosen at run time"
        letter = _ALIASES.get(char, char)
        if letter not in axes:
            axes.append(letter)
    return tuple(axes), ""


def _flags(event: Event) -> dict[str, Value]:
    """``PT 1,1,,0`` / ``PTA=1`` as axis -> value (``None`` when not a plain number)."""
    return dict(_flags_of(event.text))


@functools.lru_cache(maxsize=1024)
def _flags_of(text: str) -> tuple[tuple[str, Value], ...]:
    return tuple(_flag_dict(text).items())


def _flag_dict(text: str) -> dict[str, Value]:
    text = text.strip()
    head = re.match(r"[A-Z]{2}\s*([A-HXYZW])\s*=(.*)", text)
    if head:
        return {_ALIASES.get(head.group(1), head.group(1)): _number(head.group(2))}
    values = re.sub(r"^[A-Z]{2}", "", text).split(";")[0].split("'")[0].split(",")
    return {ALL_AXES[i]: _number(v) for i, v in enumerate(values[: len(ALL_AXES)]) if v.strip()}


Value = float | None


def _number(text: str) -> Value:
    try:
        return float(text.strip())
    except ValueError:
        return None


@dataclass
class GroupState:
    """The settings and modes of every axis at one point of a program.

    ``pending``: the last setting of each axis since it was last started.
    ``carried``: what a ``BG`` that starts an axis without a new setting does.
    ``homing``/``jogging``: axes the next ``BG`` starts homing or jogging.
    ``tracking``: axes in ``PT`` mode (where it was switched on).
    ``moving``: axes a ``BG`` started that no ``AM``/``MC`` has waited for.
    """

    pending: dict[str, Setting] = field(default_factory=dict)
    carried: dict[str, Carried] = field(default_factory=dict)
    homing: set[str] = field(default_factory=set)
    jogging: dict[str, str] = field(default_factory=dict)
    tracking: dict[str, str] = field(default_factory=dict)
    moving: set[str] = field(default_factory=set)
    # Settings no BG has started, by axis: for the warning at EN and at the end.
    unstarted: dict[str, Setting] = field(default_factory=dict)

    def copy(self) -> GroupState:
        return GroupState(dict(self.pending), dict(self.carried), set(self.homing), dict(self.jogging),
                          dict(self.tracking), set(self.moving), dict(self.unstarted))

    def carried_of(self, axis: str) -> Carried:
        return self.carried.get(axis, _NEVER_SET)

    # --- items ---------------------------------------------------------------

    def on_item(self, item: Item) -> Step | None:
        """Follow one item; a ``BG`` that starts something gives its :class:`Group`."""
        if isinstance(item, Target):
            return self._on_target(item)
        command = item.command.upper()
        if item.kind in _BARRIERS:
            self.forget(f"{item.kind.value} {item.command} at {item.line}:{item.column}")
        elif item.kind is EventKind.HOME:
            axes, _ = mask_axes(item.text)
            self.homing.update(axes)
            for axis in axes:
                self._drop(axis)
        elif item.kind is EventKind.MODE:
            return self._on_mode(item, command)
        return None

    def _on_target(self, target: Target) -> Step | None:
        if target.command in _SETTINGS and target.kind is MotionKind.INDEPENDENT:
            return self._on_setting(target)
        if target.command not in ("DP", "IP"):
            return None  # LI, VP, CR...: segments of a sequence, which BGS starts (followed elsewhere)
        axes = [canonical(s.axis) for s in target.positions()]
        if target.kind is MotionKind.DEFINE and target.command == "DP":
            for axis in filter(None, axes):
                # DP sets the commanded position too: a BG without a new setting holds.
                self.carried[axis] = Hold()
        elif target.command == "IP":
            for axis in filter(None, axes):
                self.carried[axis] = Unknown(f"the IP at {target.line}:{target.column} changed its target")
        return None

    def _on_setting(self, target: Target) -> Step | None:
        settings = [(canonical(slot.axis), slot) for slot in target.positions() if not _is_query(slot)]
        tracked = tuple(axis for axis, _ in settings if axis in self.tracking) if self.tracking else ()
        if tracked:
            for axis in tracked:
                self.carried[axis] = Unknown(f"the {target.command} at {target.line}:{target.column} "
                                             "moved it in position tracking mode")
            return Immediate(target, tracked, self.tracking[tracked[0]])
        for axis, slot in settings:
            if axis is None:  # ~a, a template, '*': any axis may have been set
                self.forget(f"the {target.command} at {target.line}:{target.column}, whose axis is "
                            "chosen at run time")
                return None
            setting = Setting(axis, slot, target)
            self.pending[axis] = self.unstarted[axis] = setting
        return None

    def _on_mode(self, event: Event, command: str) -> Step | None:
        if command == "BG":
            return self.start(event)
        if command in ("AM", "MC"):
            axes, unknown = mask_axes(event.text)
            self.moving.difference_update(ALL_AXES if unknown else axes)
        elif command in ("ST", "AB"):
            return self._stop(event, command)
        elif command == "JG":
            for axis in _flags(event):
                self.jogging[axis] = f"JG at {event.line}:{event.column}"
                self._drop(axis)
        elif command == "PT":
            for axis, value in _flags(event).items():
                if value == 0:
                    self.tracking.pop(axis, None)
                else:
                    self.tracking[axis] = f"PT at {event.line}:{event.column}"
        return None

    def _stop(self, event: Event, command: str) -> Step | None:
        axes, unknown = mask_axes("" if command == "AB" else event.text)
        axes = tuple(ALL_AXES) if unknown else axes
        for axis in axes:
            self.tracking.pop(axis, None)
            self.jogging.pop(axis, None)
        stopped = tuple(a for a in axes if a in self.moving)
        self.moving.difference_update(axes)
        for axis in stopped:
            self.carried[axis] = Unknown(f"the {command} at {event.line}:{event.column} stopped it")
        return Stopped(event, stopped) if stopped else None

    def start(self, bg: Event) -> Step | None:
        """``BG``: the group of the axes it starts, or ``None`` when it starts nothing to follow."""
        axes, unknown = mask_axes(bg.text)
        if unknown:
            group = Group(bg, (), dict(self.pending), {}, unknown)
            self.forget(f"the BG at {bg.line}:{bg.column}, whose axes are chosen at run time")
            return group if group.settings else None
        self.moving.update(axes)
        jogged: tuple[str, ...] = ()
        started = axes
        if self.jogging or self.homing:  # rare: most BGs start axes that neither jog nor home
            jogged = tuple(a for a in axes if a in self.jogging)
            homed = {a for a in axes if a in self.homing}
            for axis in axes:
                self.homing.discard(axis)
                self.jogging.pop(axis, None)
            for axis in homed:
                self.carried[axis] = Hold()  # homing ends with the axis at its new zero (DMC-4103 HM, FI)
            started = tuple(a for a in axes if a not in jogged and a not in homed)
        pending, carried_now = self.pending, self.carried
        settings = {a: pending.pop(a) for a in started if a in pending}
        for axis in settings:
            self.unstarted.pop(axis, None)
        carried = {a: carried_now.get(a, _NEVER_SET) for a in started if a not in settings}
        for axis, setting in settings.items():
            carried_now[axis] = _after_start(setting)
        for axis in jogged:
            carried_now[axis] = Unknown(f"it jogged after the BG at {bg.line}:{bg.column}")
        if jogged:
            return Jogged(bg, jogged)
        if not settings and not any(isinstance(c, Repeat) for c in carried.values()):
            return None  # "A BG with no settings since the last one is no target"
        return Group(bg, started, settings, carried)

    def forget(self, why: str) -> None:
        """After a label, jump or branch: another path may have set any axis."""
        unknown = Unknown(f"it may have been set on another path to the {why}")
        for axis in set(self.pending) | set(self.carried) | set(ALL_AXES):
            self.carried[axis] = unknown
        self.pending.clear()
        self.unstarted.clear()
        self.homing.clear()
        self.jogging.clear()

    def _drop(self, axis: str) -> None:
        self.pending.pop(axis, None)
        self.unstarted.pop(axis, None)

    def never_started(self, where: str) -> list[Diagnostic]:
        """A warning per statement whose settings no ``BG`` started, at ``EN`` or the end of the program."""
        by_statement: dict[int, list[Setting]] = {}
        for setting in self.unstarted.values():
            by_statement.setdefault(setting.statement.span.start, []).append(setting)
        out = []
        for _, settings in sorted(by_statement.items()):
            statement = settings[0].statement
            axes = ", ".join(sorted(s.axis for s in settings))
            out.append(Diagnostic(
                statement.line, statement.column, Severity.WARNING, "never-started",
                f"{statement.command} sets axis {axes} but no BG starts it before {where}: the program "
                "sets a target it never moves to"))
        self.unstarted.clear()
        return out


def _after_start(setting: Setting) -> Carried:
    """What a later ``BG`` that starts the axis again without a new setting does."""
    if not setting.relative:
        return Hold()
    value = setting.slot.value
    if isinstance(value, NumberLiteral) and value.value == 0:
        return Hold()
    return Repeat(setting)


def _is_query(slot: Slot) -> bool:
    return isinstance(slot.value, UnresolvedValue) and slot.value.reason is Unresolvable.QUERY


def canonical(axis: str) -> str | None:
    """``A``..``H``, ``M``, ``N`` for an axis letter (``X`` is ``A``), else ``None``."""
    letter = _ALIASES.get(axis, axis)
    return letter if len(letter) == 1 and letter in ALL_AXES + "MN" else None


@dataclass(frozen=True)
class Assembly:
    """A program's steps (groups, immediate moves, stops) and the warnings its settings earn."""

    steps: tuple[Step, ...]
    diagnostics: tuple[Diagnostic, ...]

    @property
    def groups(self) -> tuple[Group, ...]:
        return tuple(s for s in self.steps if isinstance(s, Group))


def assemble(items: tuple[Item, ...]) -> Assembly:
    """Follow a Galil program's items in file order (no robot, no positions)."""
    state = GroupState()
    steps: list[Step] = []
    diagnostics: list[Diagnostic] = []
    for item in items:
        if isinstance(item, Event) and item.kind is EventKind.RETURN and item.command.upper() == "EN":
            diagnostics += state.never_started(f"the EN at {item.line}:{item.column}")
        step = state.on_item(item)
        if step is not None:
            steps.append(step)
    diagnostics += state.never_started("the end of the program")
    return Assembly(tuple(steps), tuple(diagnostics))
