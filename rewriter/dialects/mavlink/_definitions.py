"""Which mission rows carry positions, from pymavlink's MAVLink definitions (not a table of our own).

pymavlink generates, from the MAVLink XML, one ``EnumEntry`` per ``MAV_CMD``
with its parameter descriptions and the XML's ``hasLocation`` flag, and one
per ``MAV_FRAME``. The ``ardupilotmega`` dialect is used because it includes
``common`` and adds the ArduPilot commands real missions hold
(``MAV_CMD_DO_AUX_FUNCTION``, 218). A command is a position when it has a
location; of its parameters 5-7 (x/latitude, y/longitude, z/altitude) those
whose description is ``Empty`` or ``Reserved`` are not positions (a fence
vertex's param7).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from enum import Enum

from pymavlink.dialects.v20 import ardupilotmega as _mavlink

__all__ = ["Command", "FrameKind", "command_for", "frame_kind", "frame_name"]

#: Mission Planner writes 0 as the home row's command; pymavlink reads it as MAV_CMD_NAV_WAYPOINT.
HOME_COMMAND_ZERO = 0
NAV_WAYPOINT = 16


class FrameKind(str, Enum):
    """What the x, y, z of a frame are."""

    GLOBAL = "global"  # latitude, longitude (degrees), altitude (m) above mean sea level
    GLOBAL_RELATIVE = "global relative"  # the altitude is above home or the terrain, not the sea
    LOCAL_NED = "local NED"  # metres north, east, down of the local origin
    LOCAL_ENU = "local ENU"  # metres east, north, up
    NONE = "no position"  # MAV_FRAME_MISSION: the columns hold other data
    VEHICLE = "relative to the vehicle"  # body and offset frames: where depends on where the vehicle is


@dataclass(frozen=True)
class Command:
    """A MAV_CMD as pymavlink defines it: its number, name, and which of x, y, z are positions."""

    number: int
    name: str
    has_location: bool
    positions: tuple[bool, bool, bool]  # params 5, 6, 7

    @property
    def short_name(self) -> str:
        """``NAV_WAYPOINT`` for ``MAV_CMD_NAV_WAYPOINT``: what a table or a message shows."""
        return self.name.removeprefix("MAV_CMD_")


@functools.cache
def command_for(number: int, home_row: bool = False) -> Command | None:
    """The command ``number`` names, or None when pymavlink does not know it.

    ``home_row``: Mission Planner's home row may say 0, which is read as a waypoint (as pymavlink does).
    """
    if home_row and number == HOME_COMMAND_ZERO:
        number = NAV_WAYPOINT
    entry = _mavlink.enums["MAV_CMD"].get(number)
    if entry is None or entry.name.endswith("_ENUM_END"):
        return None
    described = [str(entry.param.get(index, "")).strip().lower() for index in (5, 6, 7)]
    positions = tuple(bool(entry.has_location) and not text.startswith(("empty", "reserved")) and text != ""
                      for text in described)
    return Command(number, entry.name, bool(entry.has_location), positions)  # type: ignore[arg-type]


def frame_name(number: int) -> str | None:
    """``MAV_FRAME_GLOBAL_RELATIVE_ALT`` for 3, or None when pymavlink does not know the number."""
    entry = _mavlink.enums["MAV_FRAME"].get(number)
    if entry is None or entry.name.endswith("_ENUM_END") or "RESERVED" in entry.name:
        return None
    return entry.name


@functools.cache
def frame_kind(number: int) -> FrameKind | None:
    """What the frame's x, y, z mean, or None for a number pymavlink does not know.

    Read from the frame's name: every ``MAV_FRAME_GLOBAL*`` is latitude,
    longitude and an altitude, above the sea unless its name says relative
    (``_RELATIVE_ALT``) or terrain (``_TERRAIN_ALT``); the ``_INT`` variants
    differ only in how the message packs the numbers.
    """
    name = frame_name(number)
    if name is None:
        return None
    if name.startswith("MAV_FRAME_GLOBAL"):
        relative = "RELATIVE_ALT" in name or "TERRAIN_ALT" in name
        return FrameKind.GLOBAL_RELATIVE if relative else FrameKind.GLOBAL
    if name == "MAV_FRAME_LOCAL_NED":
        return FrameKind.LOCAL_NED
    if name == "MAV_FRAME_LOCAL_ENU":
        return FrameKind.LOCAL_ENU
    if name == "MAV_FRAME_MISSION":
        return FrameKind.NONE
    return FrameKind.VEHICLE


def is_int_frame(number: int) -> bool:
    """Whether the frame is sent as MISSION_ITEM_INT (latitude and longitude as int32 of 1e-7 degrees)."""
    name = frame_name(number) or ""
    return name.endswith("_INT")
