"""A Galil ``CR r,θ0,Δθ`` kept as an arc: its three numbers rewritten for the compensated arc.

Where the correction along an arc is a similarity within the tolerance
(:func:`rewriter.pipeline.interior.keep_arcs`, as for G-code arcs), the arc
the controller must run is another circle: the compensated centre, through
the compensated start. ``CR`` states no centre and no end point (DMC-4103
CR: radius in counts, θ0 the start's angle seen from the centre and Δθ the
sweep, degrees, counterclockwise positive), so all three are recomputed
from where the previous statement leaves the robot:

* ``r`` is the whole count nearest the distance from the start to the centre;
* ``θ0`` the start's angle from the centre;
* ``Δθ`` the sweep from θ0 to the compensated end around the centre that
  ``r`` and θ0 imply, nearest the intended sweep (so no turn is gained or lost).

The angles get the fewest decimals (at most 5, the order of the controller's
1/65536 of a degree) that move the arc's ends by at most 0.05 counts. The end
is then where the written numbers put it, computed the way the tracker reads a
``CR``, so the read-back check compares like with like.
"""

from __future__ import annotations

import math
from decimal import Decimal

import numpy as np

from rewriter.ir import Role, Target
from rewriter.text.edits import Edit
from rewriter.text.numbers import format_like

#: How far (counts) an angle's written decimals may move the arc's ends.
_ANGLE_ERROR = 0.05
_MAX_DECIMALS = 5


def kept_circle(target: Target, plane: tuple[int, int], start: tuple[Decimal, ...], centre: np.ndarray,
                end: np.ndarray, sweep: float) -> tuple[list[Edit], tuple[Decimal, ...], tuple[Decimal, Decimal]]:
    """The edits of a kept ``CR``, where it leaves the robot, and the centre it turns about.

    ``start`` is the commanded position before the arc, ``centre`` the
    compensated centre in the plane (counts), ``end`` the compensated end
    point (all coordinates, counts) and ``sweep`` the intended sweep (rad).
    """
    s = np.array([float(start[i]) for i in plane])
    radius = float(round(math.hypot(*(s - centre))))
    places = _angle_decimals(radius)
    theta0 = round(math.degrees(math.atan2(*(s - centre)[::-1])), places)
    # The centre the controller derives from the written r and θ0 (tracker._circle does the same).
    t0 = np.radians(theta0)
    implied = s - radius * np.array([np.cos(t0), np.sin(t0)])
    reach = np.array([end[i] for i in plane]) - implied
    turned = math.atan2(reach[1], reach[0]) - t0
    delta = sweep + (turned - sweep + math.pi) % (2 * math.pi) - math.pi
    written = round(math.degrees(delta), places)
    slots = {slot.role: slot.value for slot in target.slots}
    texts = {Role.RADIUS: format_like(radius, slots[Role.RADIUS].text, integer=True),
             Role.START_ANGLE: format_like(theta0, slots[Role.START_ANGLE].text, min_decimals=places),
             Role.SWEEP: format_like(written, slots[Role.SWEEP].text, min_decimals=places)}
    edits = [Edit(slots[role].span, slots[role].text, text) for role, text in texts.items()]
    # What the text says, read as the tracker reads it (rewriter.pipeline.track.Tracker._circle).
    r, a0, da = (float(texts[role]) for role in (Role.RADIUS, Role.START_ANGLE, Role.SWEEP))
    a0, da = np.radians(a0), np.radians(da)
    derived = s - r * np.array([np.cos(a0), np.sin(a0)])
    stops = list(start)
    for k, index in enumerate(plane):
        stops[index] = Decimal(repr(float(derived[k] + r * (np.cos, np.sin)[k](a0 + da))))
    return edits, tuple(stops), (Decimal(repr(float(derived[0]))), Decimal(repr(float(derived[1]))))


def _angle_decimals(radius: float) -> int:
    """The fewest decimals of a degree that move a point at ``radius`` counts by at most 0.05 counts."""
    for places in range(_MAX_DECIMALS + 1):
        if radius * math.radians(0.5 * 10.0**-places) <= _ANGLE_ERROR:
            return places
    return _MAX_DECIMALS
