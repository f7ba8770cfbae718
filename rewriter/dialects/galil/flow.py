"""The control flow of a Galil program: labels, jumps, subroutines and IF blocks.

The tracker follows a program in file order; at a label, after a jump,
a subroutine call or an ``ENDIF`` the position is only known when every
path that reaches the point leaves the robot at the same known position
(the same value, set by the same statement). This module reads what the
program text says about its paths, independently of any robot:

* which labels exist, which ``JP``/``JS``/``XQ`` name which label and
  whether the jump is conditional (``JP #L,x>0``) or computed
  (``JP #error_h + ecode``: any label may be its target);
* the labels entered from outside the program's flow: automatic
  subroutines (``#AUTO``, ``#POSERR``...) and thread starts (``XQ #T``);
* which ``IF``/``ELSE``/``ENDIF`` do not match, and jumps to missing labels,
  as located diagnostics (the controller would stop with error 63, or at
  the jump).

:class:`Snapshot` and :func:`merge` are the meeting of two paths.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from rewriter.dialects.galil.groups import GroupState, Hold, Repeat, Unknown
from rewriter.ir import Diagnostic, Event, EventKind, Item, Severity

#: Labels the controller enters by itself (DMC-4103 "#" entry: automatic subroutines).
AUTOMATIC_LABELS = frozenset(
    "#AUTO #AUTOERR #AMPERR #CMDERR #COMINT #FWERR #ININT #LIMSWI #MCTIME #POSERR #SERERR #TCPERR".split())
_JUMP = re.compile(r"\s*(JP|JS|XQ)\s*(#[A-Za-z_][A-Za-z0-9_]*)\s*(\([^)]*\))?\s*(?:,(.*))?$")


@dataclass(frozen=True)
class Jump:
    """One ``JP``/``JS``/``XQ``: its label (``None`` when computed) and whether it may not be taken."""

    command: str
    label: str | None
    conditional: bool


def jump_of(event: Event) -> Jump:
    """What a jump event names (``JP #L``, ``JS#SUB(1,&v),x>0``, ``XQ #T,1``)."""
    command = event.command.upper()
    match = _JUMP.match(event.text)
    if match is None:
        return Jump(command, None, True)
    condition = (match.group(4) or "").strip()
    # XQ's second number is a thread, not a condition.
    return Jump(command, match.group(2), bool(condition) and command != "XQ")


@dataclass
class FlowInfo:
    """The labels and jumps of a program, read from its text once."""

    labels: dict[str, Event] = field(default_factory=dict)
    called: set[str] = field(default_factory=set)  # JS targets: subroutines
    entered_from_outside: dict[str, str] = field(default_factory=dict)  # label -> why
    computed: Event | None = None  # a jump whose target is computed: any label may be reached
    # Subroutines a JP enters or leaves: which JS an EN there returns from is not in the text.
    tangled: dict[str, str] = field(default_factory=dict)
    diagnostics: list[Diagnostic] = field(default_factory=list)


def flow_info(items: tuple[Item, ...]) -> FlowInfo:
    """Labels, calls and the located problems of a program's flow."""
    info = FlowInfo()
    events = [i for i in items if isinstance(i, Event)]
    for event in events:
        if event.kind is EventKind.LABEL:
            name = event.text.strip()
            info.labels.setdefault(name, event)
            if name in AUTOMATIC_LABELS:
                info.entered_from_outside[name] = "the controller enters by itself"
    for event in events:
        if event.kind is not EventKind.JUMP:
            continue
        jump = jump_of(event)
        if jump.label is None:
            info.computed = info.computed or event
        elif jump.label not in info.labels:
            info.diagnostics.append(Diagnostic(
                event.line, event.column, Severity.WARNING, "missing-label",
                f"{jump.command} to {jump.label}, but the program has no label {jump.label}; "
                "positions after it are unknown"))
        elif jump.command == "JS":
            info.called.add(jump.label)
        elif jump.command == "XQ":
            info.entered_from_outside[jump.label] = f"the XQ at {event.line}:{event.column} starts as a thread"
    info.diagnostics += _unbalanced_ifs(events)
    _find_tangled(info, events)
    return info


def _find_tangled(info: FlowInfo, events: list[Event]) -> None:
    """Subroutines a ``JP`` crosses into or out of.

    The tracker takes an ``EN`` as the return of the subroutine whose label
    is the last called one before it in the file. A ``JP`` from one such
    region to another breaks that reading, so both subroutines' returns are
    left unknown.
    """
    routine_of_label: dict[str, str | None] = {}
    jumps: list[tuple[Event, str | None]] = []
    routine: str | None = None
    for event in events:
        if event.kind is EventKind.LABEL:
            name = event.text.strip()
            routine = name if name in info.called else routine
            routine_of_label.setdefault(name, routine)
        elif event.kind is EventKind.JUMP and event.command.upper() == "JP":
            jumps.append((event, routine))
    for event, routine in jumps:
        label = jump_of(event).label
        if label is None or label not in routine_of_label or routine_of_label[label] == routine:
            continue
        for crossed in (routine, routine_of_label[label]):
            if crossed is not None:
                info.tangled.setdefault(crossed, f"the JP at {event.line}:{event.column} crosses into or out of it")


def _unbalanced_ifs(events: list[Event]) -> list[Diagnostic]:
    """ELSE or ENDIF without an IF, a second ELSE, and IFs no ENDIF closes (in file order)."""
    out: list[Diagnostic] = []
    open_ifs: list[tuple[Event, bool]] = []
    for event in events:
        if event.kind is not EventKind.BRANCH:
            continue
        if event.command == "IF":
            open_ifs.append((event, False))
        elif not open_ifs:
            out.append(_unbalanced(event, f"{event.command} without an IF before it"))
        elif event.command == "ELSE":
            if open_ifs[-1][1]:
                out.append(_unbalanced(event, "a second ELSE for one IF"))
            open_ifs[-1] = (open_ifs[-1][0], True)
        else:
            open_ifs.pop()
    out += [_unbalanced(event, "IF without an ENDIF after it") for event, _ in open_ifs]
    return out


def _unbalanced(event: Event, what: str) -> Diagnostic:
    return Diagnostic(event.line, event.column, Severity.WARNING, "unbalanced-if",
                      f"{what}: the controller stops with error 63 or runs the wrong block; "
                      "positions after it are unknown")


# --- the state where paths meet ------------------------------------------------------------


@dataclass(frozen=True)
class Snapshot:
    """The tracker's state at one point of a path, with points named by stable keys.

    ``keys[i]`` names the statement that set coordinate ``i`` (``None`` when
    unknown); keys outlive a pass over the program, point indices do not.
    """

    nominal: tuple[float | None, ...]
    keys: tuple[object, ...]
    unknown_why: tuple[str, ...]
    origin: tuple[tuple[float | None, ...], tuple[object, ...]] | None
    groups: GroupState

    def same(self, other: Snapshot | None) -> bool:
        """Equal as far as what follows can tell (the reasons of unknowns aside)."""
        if other is None:
            return False
        known = [(v, k) if v is not None else None for v, k in zip(self.nominal, self.keys)]
        theirs = [(v, k) if v is not None else None for v, k in zip(other.nominal, other.keys)]
        return known == theirs and self.origin == other.origin and same_groups(self.groups, other.groups)


def merge(a: Snapshot | None, b: Snapshot | None, where: str) -> Snapshot | None:
    """Two paths meeting at ``where``: what both agree on stays known, the rest is unknown."""
    if a is None or b is None:
        return a or b
    nominal, keys, why = list(a.nominal), list(a.keys), list(a.unknown_why)
    for i, (va, vb) in enumerate(zip(a.nominal, b.nominal)):
        if va is None or vb is None or va != vb or a.keys[i] != b.keys[i]:
            nominal[i], keys[i] = None, None
            if va is None and vb is None:
                why[i] = a.unknown_why[i]
            elif va is None or vb is None:
                unknown = a.unknown_why[i] if va is None else b.unknown_why[i]
                # Several paths meeting at one place are merged two at a time: say it once.
                meet = f"after {where}, "
                why[i] = unknown if unknown.startswith(meet) else f"{meet}where a path arrives on which it is unknown ({unknown})"
            else:
                why[i] = f"after {where}, where paths that leave it at different positions meet"
    origin = a.origin if a.origin == b.origin else None
    return Snapshot(tuple(nominal), tuple(keys), tuple(why), origin, merge_groups(a.groups, b.groups, where))


def merge_groups(a: GroupState, b: GroupState, where: str) -> GroupState:
    """Settings both paths agree on stay pending; a setting or repeat they differ on is unknown."""
    out = a.copy()
    unknown = Unknown(f"it is set differently on the paths that meet at {where}")
    for axis in set(a.pending) | set(b.pending):
        if a.pending.get(axis) != b.pending.get(axis):
            out.pending.pop(axis, None)
            out.unstarted.pop(axis, None)
            out.carried[axis] = unknown
    for axis in set(a.carried) | set(b.carried):
        if axis not in out.pending and not _same_carried(a.carried_of(axis), b.carried_of(axis)):
            out.carried[axis] = unknown
    out.homing |= b.homing
    out.jogging = {**b.jogging, **a.jogging}
    out.tracking = {**b.tracking, **a.tracking}
    out.moving |= b.moving
    return out


def _same_carried(a: object, b: object) -> bool:
    if isinstance(a, Hold) and isinstance(b, Hold):
        return True
    if isinstance(a, Repeat) and isinstance(b, Repeat):
        return a.setting == b.setting
    return False


def same_groups(a: GroupState, b: GroupState) -> bool:
    axes = set(a.carried) | set(b.carried)
    return (a.pending == b.pending and all(_same_kind(a.carried_of(x), b.carried_of(x)) for x in axes)
            and a.homing == b.homing and a.jogging.keys() == b.jogging.keys()
            and a.tracking.keys() == b.tracking.keys() and a.moving == b.moving)


def _same_kind(a: object, b: object) -> bool:
    return _same_carried(a, b) or (isinstance(a, Unknown) and isinstance(b, Unknown))
