"""LinuxCNC polar coordinates: ``@`` distance and ``^`` angle (degrees) in the XY plane of the current system.

The rules are LinuxCNC's ``Interp::find_ends`` (interp_find.cc) and, for canned cycles, ``convert_cycle_xy``
(interp_cycles.cc); the manual states them in g-code.adoc "Polar Coordinates":

- G90: the end point is ``@ cos ^``, ``@ sin ^`` from the XY origin of the current coordinate system; a missing
  ``@`` takes the current point's distance from the origin, a missing ``^`` its angle (an ``@`` alone at the
  origin is refused: "Must specify angle in polar coordinate if at the origin").
- G91: ``@`` is added to the current point's distance keeping its angle, then ``^`` to its angle keeping the
  (new) distance; at the origin both are refused ("... indeterminate when at the origin").
- X or Y on the same line are refused ("Cannot specify X or Y words with polar coordinate"), so are polar words
  with G53.
- A G91 canned cycle adds its ``@`` and ``^`` again at every one of its L holes (the manual's bolt-circle
  example ``G91 G81 ^[360/17] R.1 Z-0.5 L17``); in G90 it takes them as above. Only the G17 cycles read
  polar words.

This module is the geometry and the spelling; the tracker (:mod:`rewriter.pipeline.track`) follows the
program with it and the planner (:mod:`rewriter.pipeline.plan`, :mod:`rewriter.pipeline.cycles`) writes the
corrected points back as polar words. Positions here are program-frame XY, in program units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from decimal import Decimal

from rewriter.ir import Slot, Target
from rewriter.text.numbers import quantize

RADIUS, ANGLE = "@", "^"
AT_ORIGIN_G90 = "LinuxCNC refuses an @ without ^ at the origin (\"Must specify angle in polar coordinate if at " \
                "the origin\")"
AT_ORIGIN_G91 = "LinuxCNC refuses G91 polar words at the origin (\"Incremental motion with polar coordinates is " \
                "indeterminate when at the origin\")"


@dataclass(frozen=True, slots=True)
class PolarWords:
    """A target's polar words: the ``@`` and ``^`` slots (either may be absent) and whether they are steps."""

    radius: Slot | None
    angle: Slot | None
    relative: bool


def polar_words(target: Target, relative: bool) -> PolarWords | None:
    """The target's ``@``/``^`` slots, or None when it has none."""
    radius = next((s for s in target.positions() if s.axis == RADIUS), None)
    angle = next((s for s in target.positions() if s.axis == ANGLE), None)
    if radius is None and angle is None:
        return None
    return PolarWords(radius, angle, relative)


def polar_end(x: float, y: float, radius: float | None, angle: float | None, relative: bool) -> tuple[float, float]:
    """Where the words take the tool from program point (x, y), as find_ends computes it (degrees for ``angle``).

    Raises ValueError where LinuxCNC refuses the words at the origin.
    """
    if relative:
        if x == 0 and y == 0:
            raise ValueError(AT_ORIGIN_G91)
        if radius is not None:  # the distance grows along the current angle
            theta, r = math.atan2(y, x), math.hypot(y, x) + radius
            x, y = r * math.cos(theta), r * math.sin(theta)
        if angle is not None:  # then the angle turns at the current distance
            theta, r = math.atan2(y, x) + math.radians(angle), math.hypot(y, x)
            x, y = r * math.cos(theta), r * math.sin(theta)
        return x, y
    if radius is None and angle is None:
        return x, y
    if angle is None and x == 0 and y == 0:
        raise ValueError(AT_ORIGIN_G90)
    r = radius if radius is not None else math.hypot(y, x)
    theta = math.radians(angle) if angle is not None else math.atan2(y, x)
    return r * math.cos(theta), r * math.sin(theta)


def angle_places(length_places: int, radius: float) -> int:
    """Decimals of a ``^`` word whose rounding moves the point at ``radius`` less than a length quantum does.

    Half a unit of the angle's last decimal, 0.5e-k degrees, moves the point by ``radius * pi/180 * 0.5e-k``;
    that stays within the length words' 0.5e-L when ``k >= L + log10(radius * pi / 180)``. At least 4.
    """
    arc = abs(radius) * math.pi / 180.0
    needed = length_places + math.log10(arc) if arc > 0 else 0.0
    return max(4, math.ceil(needed - 1e-9))


def near_turn(value: float, like: float) -> float:
    """``value`` (degrees) moved by whole turns to lie within half a turn of ``like``: the angle as written."""
    return value + 360.0 * round((like - value) / 360.0)


@dataclass(frozen=True, slots=True)
class PolarSpelling:
    """The polar numbers a line writes (None: the word stays absent)."""

    radius: Decimal | None
    angle: Decimal | None


def spell(start: tuple[float, float], target: tuple[float, float], words: PolarWords, length_places: int,
          radius_places: int, angle_places_min: int, written_angle: float | None) -> PolarSpelling:
    """The ``@``/``^`` numbers that take the tool from ``start`` to ``target`` (program XY), quantised.

    G90: the distance and angle of the target; G91: their increments over the start's. A word the line lacks is
    added only when the value it would take from the current point (G90) or zero (G91) is not the quantised
    one. ``written_angle`` is the line's own ``^`` value, so that the angle keeps its turn (350 stays 350,
    not -10). What the line then executes is :func:`polar_end` of the numbers as finally written.
    """
    r_target, a_target = math.hypot(*target), math.degrees(math.atan2(target[1], target[0]))
    k = max(angle_places_min, angle_places(length_places, r_target))
    if words.relative:
        r_start, a_start = math.hypot(*start), math.degrees(math.atan2(start[1], start[0]))
        dr = quantize(r_target - r_start, radius_places)
        da = quantize(near_turn(a_target - a_start, written_angle if written_angle is not None else 0.0), k)
        radius = dr if (words.radius is not None or dr != 0) else None
        angle = da if (words.angle is not None or da != 0) else None
    else:
        r_here, a_here = math.hypot(*start), math.degrees(math.atan2(start[1], start[0]))
        radius = quantize(r_target, radius_places)
        angle = quantize(near_turn(a_target, written_angle if written_angle is not None else a_here), k)
        if words.radius is None and radius == quantize(r_here, radius_places):
            radius = None
        if words.angle is None and angle == quantize(near_turn(a_here, float(angle)), k):
            angle = None
    return PolarSpelling(radius, angle)
