"""A mission as the rewriter reads it: its items, each number with its exact span and text.

Both file formats (QGC WPL text and QGroundControl ``.plan`` JSON) are read
into :class:`MissionItem` rows; nothing is re-encoded. A parameter is a
:class:`~rewriter.ir.NumberLiteral` (its source text, span and value), or
None where the file has no number there (a JSON ``null``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from rewriter.dialects.mavlink._definitions import Command
from rewriter.errors import LocatedError, MultipleErrors, ProgramSyntaxError
from rewriter.ir import NumberLiteral
from rewriter.text.source import SourceText, Span

#: A number the rewriter can spell again in the same style: what ``rewriter.text.numbers`` reads.
PLAIN_DECIMAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)")


@dataclass(frozen=True)
class MissionItem:
    """One mission item (a WPL row, a ``.plan`` SimpleItem, or ``plannedHomePosition``).

    Attributes
    ----------
    line, column : int
        1-based, of the row's first field or the item's ``{``.
    span : Span
        The row or the JSON object.
    frame : int
        The MAV_FRAME number (``plannedHomePosition`` is MAV_FRAME_GLOBAL).
    command : Command
        The MAV_CMD as pymavlink defines it.
    params : tuple of NumberLiteral or None, length 7
        param1-4, then x (latitude), y (longitude), z (altitude).
    home : bool
        The home row (a mission's first row, or ``plannedHomePosition``).
    complex : str
        For a QGroundControl complex item (survey, corridor scan), its type; else ''.
    """

    line: int
    column: int
    span: Span
    frame: int
    command: Command | None
    params: tuple[NumberLiteral | None, ...]
    home: bool = False
    complex: str = ""

    @property
    def position(self) -> tuple[NumberLiteral | None, NumberLiteral | None, NumberLiteral | None]:
        """x, y, z (params 5-7)."""
        return self.params[4], self.params[5], self.params[6]


def literal(source: SourceText, start: int, text: str) -> NumberLiteral:
    """A NumberLiteral for ``text`` at ``start``; its value as float() reads it (as pymavlink and json do)."""
    return NumberLiteral(text, Span(start, start + len(text)), float(text))


def raise_all(errors: list[LocatedError]) -> None:
    """Raise the errors found, all at once, when there are any."""
    if errors:
        raise errors[0] if len(errors) == 1 else MultipleErrors(errors)


def syntax_error(source: SourceText, offset: int, message: str, hint: str = "") -> ProgramSyntaxError:
    return ProgramSyntaxError(source.location(offset), message, hint)
