"""Cutting Galil program text into the pieces the grammar reads.

The grammar reads one logical line at a time. Three things happen here, all
without moving a byte offset: a backtick line continuation is masked to
spaces so the two physical lines read as one; the text is cut at CR, LF and
CRLF; and, for a line the grammar rejects, the line is cut at its top-level
``;`` so that one bad statement does not take its neighbours down with it.
"""

from __future__ import annotations

import re
from collections.abc import Iterator

from rewriter.text.source import LINE_BREAK, Span, line_spans

# A backtick right before a line break joins the next line to this one
# (DMC-40x0 command reference, "` Line Continuation Character"; gclib level 4).
_CONTINUATION = re.compile(r"`(?:\r\n|\r|\n)")


def mask_continuations(text: str) -> str:
    """``text`` with each backtick continuation replaced by spaces of equal length."""
    return _CONTINUATION.sub(lambda m: " " * len(m.group()), text)


def logical_lines(masked: str) -> Iterator[Span]:
    """Spans of the lines of ``masked`` (continuations already masked), without breaks."""
    return line_spans(masked)


def has_preprocessor_header(text: str) -> bool:
    """True when the first two lines start with ``##`` (gclib "quad hash", enabling ``//``)."""
    lines = LINE_BREAK.split(text, maxsplit=2)
    return len(lines) >= 2 and lines[0].startswith("##") and lines[1].startswith("##")


def split_statements(line: str) -> list[Span]:
    """Spans (relative to ``line``) of the ``;``-separated pieces of one line.

    Strings are skipped (a ``;`` in ``"..."`` is text), and a ``'`` or ``//``
    comment, a ``NO`` statement or a ``REM`` line runs to the end of the line,
    as the grammar reads them. Blank pieces are dropped.
    """
    pieces: list[Span] = []
    start = 0
    index = 0
    in_string = False
    blank = True  # the piece so far is blank: kept as we go, so a long line costs linear time
    while index < len(line):
        char = line[index]
        if in_string:
            in_string = char != '"'
        elif char == '"':
            in_string = True
        elif char == "'" or line.startswith("//", index) or (blank and _starts_rest_of_line(line, start, index)):
            index = len(line)
            break
        elif char == ";":
            pieces.append(Span(start, index))
            start = index + 1
            blank = True
            index += 1
            continue
        blank = blank and char.isspace()
        index += 1
    pieces.append(Span(start, len(line)))
    return [span for span in pieces if line[span.start : span.end].strip()]


def _starts_rest_of_line(line: str, piece_start: int, index: int) -> bool:
    """True when a ``NO`` (or a line-initial ``REM``) statement begins at ``index`` of a blank-so-far piece."""
    if line.startswith("NO", index):
        return True
    return piece_start == 0 and line.startswith("REM", index)
