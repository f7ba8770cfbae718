"""G-code arcs the rewrite turned into chords, and how ``--undo`` gives them back as they were written.

A linearized arc's first chord line keeps the arc's line (its feed, its
comment) and ends with a comment that holds the line as the program wrote
it and how many lines its chords now take::

    G1 X300.9094 Y60.0481 F1200 ; rewriter linearized 13 lines: G3 X340.000 Y100.000 I0.000 J40.000

A ``;`` comment runs to the end of the line (LinuxCNC, Marlin and Grbl read
it), so the original line, parentheses and all, needs no escaping. A reviewer
sees in the diff which arc became which chords; ``--undo`` puts the original
line back in place of its chords, byte for byte, instead of chords on the
nominal arc (issue 14: undo restores the program's meaning exactly).
"""

from __future__ import annotations

import re
from rewriter.errors import LocatedError
from rewriter.text.edits import Edit
from rewriter.text.source import SourceText, Span

__all__ = ["UndoError", "galil_tag", "galil_tags", "restorations", "tag"]

_PREFIX = " ; rewriter linearized "
_TAG = re.compile(r" ; rewriter linearized (\d+) lines?: (.*)$")
_GALIL_TAG = re.compile(r"^REM rewriter linearized (.*) into (\d+) VP segments?$")


class UndoError(LocatedError):
    """A compensated program ``--undo`` cannot turn back exactly."""

    kind = "undo error"


def tag(lines: int, original: str) -> str:
    """The comment a linearized arc's first chord line ends with."""
    return f"{_PREFIX}{lines} {'line' if lines == 1 else 'lines'}: {original}"


def restorations(source: SourceText) -> tuple[Edit, ...]:
    """Per linearized arc of a compensated program, the edit that puts its original line back in place
    of its chord lines (none when the program has no such arc)."""
    if _PREFIX not in source.text:
        return ()
    edits = []
    count = source.line_count
    number = 1
    while number <= count:
        span = source.line_span(number)
        match = _TAG.search(source.text[span.start:span.end])
        if match is None:
            number += 1
            continue
        last = number + int(match.group(1)) - 1
        if last > count:
            raise UndoError(source.location(span.start + match.start() + 1),
                            f"the arc's tag says its chords take {match.group(1)} lines, but the program ends before",
                            "undo the program as the rewriter wrote it")
        end = source.line_span(last).end
        edits.append(Edit(Span(span.start, end), source.text[span.start:end], match.group(2)))
        number = last + 1
    return tuple(edits)


def galil_tag(segments: int, statement: str) -> str:
    """The ``REM`` line before a Galil line whose ``CR`` became ``VP`` segments.

    gclib strips ``REM`` lines before a download (like the marker), so the
    note costs no controller memory; it names the arc for a reviewer and lets
    ``--undo`` refuse what it cannot give back: which ``VP`` statements were
    the arc is not in the program (they may share a line with others).
    """
    return f"REM rewriter linearized {statement} into {segments} VP {'segment' if segments == 1 else 'segments'}"


def galil_tags(source: SourceText) -> list[tuple[int, re.Match[str]]]:
    """The lines of a compensated Galil program that are :func:`galil_tag` notes, with what they say."""
    if "REM rewriter linearized" not in source.text:
        return []
    found = ((n, _GALIL_TAG.match(source.line_text(n).strip())) for n in range(1, source.line_count + 1))
    return [(n, match) for n, match in found if match]
