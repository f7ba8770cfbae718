"""QGC WPL 110 plain-text missions (``.waypoints``, ``.mission``, ``.txt``), read losslessly.

The format (pymavlink ``mavwp``, Mission Planner, QGroundControl): a first
line ``QGC WPL 110``, then one row per item of 12 whitespace-separated
columns: seq, current, frame, command, param1-4, x (latitude), y
(longitude), z (altitude), autocontinue. pymavlink also reads blank lines
and lines starting with ``#`` in column 1 (comments). Every byte of a row is
kept: only the spans of the numbers that change are replaced, so tabs or
spaces, each field's decimals, CRLF, comments and the seq numbers as
written all stay.
"""

from __future__ import annotations

import re

from rewriter.dialects.mavlink._definitions import command_for, frame_kind
from rewriter.dialects.mavlink._items import MissionItem, literal, raise_all, syntax_error
from rewriter.errors import LocatedError
from rewriter.text.source import SourceText, Span

HEADER = "QGC WPL 110"
#: What ``str.split()`` splits on in pymavlink's reader, within a line.
_FIELD = re.compile(r"[^ \t\v\f]+")
_INTEGER = re.compile(r"[+-]?\d+")
COLUMNS = ("seq", "current", "frame", "command", "param1", "param2", "param3", "param4", "x", "y", "z",
           "autocontinue")
_INTEGER_COLUMNS = frozenset((0, 1, 2, 3, 11))


def looks_like_wpl(head: bytes) -> bool:
    """Whether a file's first bytes are a QGC WPL header (for ``.txt``, which is a mission only then)."""
    return head.lstrip(b"\xef\xbb\xbf").startswith(b"QGC WPL")


def read_wpl(source: SourceText) -> list[MissionItem]:
    """Every item row of a QGC WPL 110 mission; located errors for what pymavlink would not read."""
    _check_header(source)
    items: list[MissionItem] = []
    errors: list[LocatedError] = []
    for line in range(2, source.line_count + 1):
        span = source.line_span(line)
        text = source.text[span.start:span.end]
        if not text.strip() or text.startswith("#"):
            continue  # blank lines and comments pass through as they are
        try:
            items.append(_row(source, line, span, text, home=not items))
        except LocatedError as error:
            errors.append(error)
    raise_all(errors)
    return items


def _check_header(source: SourceText) -> None:
    first = source.line_text(1) if source.text else ""
    if first.rstrip(" \t") != HEADER:
        found = repr(first[:40]) if first else "an empty file"
        raise syntax_error(source, 0, f"not a QGC WPL 110 mission: the first line is {found}",
                           f"a mission file starts with the line {HEADER!r} (pymavlink, Mission Planner and "
                           "QGroundControl read no other header)")


def _row(source: SourceText, line: int, span: Span, text: str, home: bool) -> MissionItem:
    if text.lstrip().startswith("#"):
        column = text.index("#")
        raise syntax_error(source, span.start + column, "a comment must start in column 1",
                           "pymavlink reads an indented '#' line as a broken row: remove the indent")
    fields = [(m.group(), span.start + m.start()) for m in _FIELD.finditer(text)]
    if len(fields) != len(COLUMNS):
        offset = fields[len(COLUMNS)][1] if len(fields) > len(COLUMNS) else span.end
        raise syntax_error(source, offset, f"a mission row has {len(COLUMNS)} columns "
                                           f"({', '.join(COLUMNS)}); this one has {len(fields)}",
                           "separate the columns with tabs and give every one a number")
    for index, (field, start) in enumerate(fields):
        if index in _INTEGER_COLUMNS and not _INTEGER.fullmatch(field):
            raise syntax_error(source, start, f"{COLUMNS[index]} must be a whole number, not {field!r}",
                               "pymavlink reads seq, current, frame, command and autocontinue with int()")
        if index not in _INTEGER_COLUMNS:
            try:
                float(field)
            except ValueError:
                raise syntax_error(source, start, f"{COLUMNS[index]} must be a number, not {field!r}") from None
    frame, frame_at = int(fields[2][0]), fields[2][1]
    if frame_kind(frame) is None:
        raise syntax_error(source, frame_at, f"frame {frame} is not a MAV_FRAME that pymavlink knows",
                           "use a MAV_FRAME number (0 GLOBAL, 3 GLOBAL_RELATIVE_ALT, 1 LOCAL_NED, ...)")
    number, command_at = int(fields[3][0]), fields[3][1]
    command = command_for(number, home_row=home)
    if command is None:
        raise syntax_error(source, command_at, f"command {number} is not a MAV_CMD that pymavlink knows",
                           "use a MAV_CMD number of the MAVLink common or ardupilotmega definitions")
    params = tuple(literal(source, start, field) for field, start in fields[4:11])
    return MissionItem(line, fields[0][1] - span.start + 1, span, frame, command, params,
                       home=home and command.short_name == "NAV_WAYPOINT")
