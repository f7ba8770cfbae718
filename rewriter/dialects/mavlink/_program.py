"""Which mission items are targets, and the mission as the pipeline's :class:`~rewriter.ir.Program`.

An item is a target when pymavlink says its command has a location, its
frame has a position (global or local), and its x, y are not the ``0, 0``
placeholder of a global frame ("here": a takeoff or loiter at the current
point). Items in ``MAV_FRAME_MISSION``, commands whose parameters are not
positions (``DO_JUMP``, ``DO_CHANGE_SPEED``...) and, unless the signature asks
(``[mavlink] compensate_home = true``), the home row pass through as written.
In a local frame ``0, 0`` is the origin, a position like any other.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import PurePath

from rewriter.dialects.mavlink._definitions import FrameKind, frame_kind, frame_name
from rewriter.dialects.mavlink._items import PLAIN_DECIMAL, MissionItem
from rewriter.dialects.mavlink._plan import read_plan
from rewriter.dialects.mavlink._wpl import read_wpl
from rewriter.ir import Dialect, MotionKind, ModalState, NumberLiteral, Program, Reference, Role, Slot, Target
from rewriter.text.source import SourceText

_GLOBAL_AXES = ("lat", "lon", "alt")
_LOCAL_AXES = ("x", "y", "z")


@dataclass(frozen=True)
class MissionTarget:
    """A target item: its frame, which of x, y, z the rewrite may change, and its IR target."""

    item: MissionItem
    kind: FrameKind
    edited: tuple[bool, bool, bool]
    target: Target


@dataclass(frozen=True)
class Issue:
    """An item with a position the rewriter cannot compensate (it stays as written under --unresolved warn)."""

    item: MissionItem
    offset: int
    command: str
    message: str


def read_items(source: SourceText) -> list[MissionItem]:
    """A mission's items, from a ``.plan`` file's JSON or a QGC WPL text."""
    if PurePath(source.path).suffix.lower() == ".plan" or source.text.lstrip()[:1] == "{":
        return read_plan(source)
    return read_wpl(source)


def classify(items: list[MissionItem], compensate_home: bool = True) -> tuple[list[MissionTarget], list[Issue]]:
    """The target items and the items with a position that cannot be compensated."""
    targets: list[MissionTarget] = []
    issues: list[Issue] = []
    for item in items:
        if item.complex:
            issues.append(Issue(item, item.span.start, item.complex,
                                f"a QGroundControl {item.complex} is regenerated from its polygon and settings, "
                                "so its waypoints cannot be compensated here; convert it to waypoints first"))
            continue
        command, kind = item.command, frame_kind(item.frame)
        x, y, _ = item.position
        if command is None or not command.has_location or kind is FrameKind.NONE or x is None or y is None:
            continue
        if item.home and not compensate_home:
            continue
        if kind in (FrameKind.GLOBAL, FrameKind.GLOBAL_RELATIVE) and x.value == 0 and y.value == 0:
            continue  # 0, 0: "at the current position", not a place
        if kind is FrameKind.VEHICLE:
            issues.append(Issue(item, x.span.start, command.short_name,
                                f"{frame_name(item.frame)} is relative to the vehicle, so where this item is "
                                "depends on where the vehicle is when it runs"))
            continue
        edited = tuple(flag and literal is not None for flag, literal in zip(command.positions, item.position))
        odd = next((p for p, e in zip(item.position, edited) if e and not PLAIN_DECIMAL.fullmatch(p.text)), None)
        if odd is not None:
            issues.append(Issue(item, odd.span.start, command.short_name,
                                f"{odd.text!r} is not a plain decimal number, so it cannot be written back in "
                                "its own style"))
            continue
        targets.append(MissionTarget(item, kind, edited, _target(item, kind, edited)))  # type: ignore[arg-type]
    return targets, issues


def _target(item: MissionItem, kind: FrameKind, edited: tuple[bool, ...]) -> Target:
    axes = _GLOBAL_AXES if kind in (FrameKind.GLOBAL, FrameKind.GLOBAL_RELATIVE) else _LOCAL_AXES
    slots = tuple(Slot(axis, Role.POSITION, literal, index=4 + i, word=f"param{5 + i}")
                  for i, (axis, literal, used) in enumerate(zip(axes, item.position, edited))
                  if used and isinstance(literal, NumberLiteral))
    return Target(item.line, item.column, item.span, item.command.short_name, MotionKind.WAYPOINT,
                  Reference.ABSOLUTE, slots, ModalState(frame=str(item.frame)))


def parse_mission(source: SourceText) -> Program:
    """The mission as a Program: one target per item with a position (the home row included)."""
    targets, _ = classify(read_items(source))
    return Program(source, Dialect.MAVLINK, tuple(t.target for t in targets))
