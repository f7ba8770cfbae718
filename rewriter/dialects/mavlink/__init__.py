"""MAVLink missions: QGC WPL 110 text files and QGroundControl ``.plan`` JSON, read and rewritten losslessly.

:func:`parse` gives the mission as a :class:`~rewriter.ir.Program` (one target per item with a position);
:func:`rewrite_mission` compensates it for a signature with ``[mavlink]`` (and ``[site]`` for global frames)
tables. Which items are positions comes from pymavlink's MAVLink definitions (:mod:`._definitions`); global
frames are compensated in the site's ENU plane (:mod:`._geodesy`). pymavlink and pymap3d load only when a
mission is read.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rewriter.ir import Program
    from rewriter.text.source import SourceText

EXTENSIONS = (".waypoints", ".mission", ".plan")
#: A ``.txt`` is a mission when it starts with the QGC WPL header.
SNIFFED_EXTENSIONS = (".txt",)

__all__ = ["EXTENSIONS", "SNIFFED_EXTENSIONS", "parse", "parse_mission", "rewrite_mission", "sniff"]


def sniff(head: bytes) -> bool:
    """Whether a file's first bytes are a QGC WPL header."""
    from rewriter.dialects.mavlink._wpl import looks_like_wpl

    return looks_like_wpl(head)


def parse(source: SourceText) -> Program:
    """The mission's items as the :mod:`rewriter.ir` model."""
    from rewriter.dialects.mavlink._program import parse_mission

    return parse_mission(source)


parse_mission = parse


def rewrite_mission(*args: Any, **kwargs: Any) -> Any:
    """:func:`rewriter.dialects.mavlink._rewrite.rewrite_mission` (the mission pipeline), loaded on first use."""
    from rewriter.dialects.mavlink._rewrite import rewrite_mission as rewrite

    return rewrite(*args, **kwargs)
