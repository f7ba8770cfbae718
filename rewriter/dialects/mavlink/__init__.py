"""MAVLink missions: QGC WPL 110 text files and QGroundControl ``.plan`` JSON, read and rewritten losslessly.

:func:`parse_mission` gives the mission as a :class:`~rewriter.ir.Program`
(one target per item with a position); :func:`rewrite_mission` compensates it
for a signature with ``[mavlink]`` (and ``[site]`` for global frames) tables.
Which items are positions comes from pymavlink's MAVLink definitions
(:mod:`._definitions`); global frames are compensated in the site's ENU plane
(:mod:`._geodesy`).
"""

from rewriter.dialects.mavlink._program import parse_mission
from rewriter.dialects.mavlink._rewrite import rewrite_mission
from rewriter.dialects.mavlink._wpl import looks_like_wpl

MISSION_EXTENSIONS = (".waypoints", ".mission", ".plan")

__all__ = ["MISSION_EXTENSIONS", "looks_like_wpl", "parse_mission", "rewrite_mission"]
