"""Finding and writing whole words and statements in program text.

The parsers give the spans of numbers; the few edits that touch more than a
number (turning a linearized arc's G2 into G1, dropping its centre words,
adding a word or a line) find their place here, in the original text, with
the file's own case, spacing and line break.
"""

from __future__ import annotations

import re

from rewriter.text.edits import Edit
from rewriter.ir import MotionKind, Slot, Target
from rewriter.text.source import SourceText, Span

# A G-code comment: ( ... ) or ; to the end of the line.
_COMMENT = re.compile(r"\([^)]*\)?|;.*")
_ARC_CODE = re.compile(r"(?i)(?<![A-Za-z0-9#<_.])g\s*(0*[235](?:\.\d*)?)(?![\d.])")
# Codes that set the modal motion mode (RS-274/NGC group 1).
_MOTION_CODE = re.compile(r"(?i)(?<![A-Za-z0-9#<_.])g\s*0*(?:[0-3]|33|38\.\d|5(?:\.\d)?|7[36]|8\d)(?![\d])")


def _without_comments(text: str) -> str:
    """The text with comments blanked out, so offsets stay the same."""
    return _COMMENT.sub(lambda m: " " * len(m.group()), text)


def arc_code_span(source: SourceText, target: Target, tenths: tuple[int, ...] = (20, 30)) -> Span | None:
    """The span of a G2/G3 word (``tenths``: G5/G5.1 are 50, 51) on the target's line, or None on a modal line.

    The whole number counts: LinuxCNC reads a code to one decimal, so ``G2.000001`` is G2 too.
    """
    line = source.line_span(target.line)
    for match in _ARC_CODE.finditer(_without_comments(source.text[line.start : line.end])):
        if round(float(match.group(1)) * 10) in tenths:
            return Span(line.start + match.start(), line.start + match.end())
    return None


def has_motion_code(source: SourceText, start: int, end: int) -> bool:
    """True when the text between two offsets writes a motion code (outside comments)."""
    return _MOTION_CODE.search(_without_comments(source.text[start:end])) is not None


def motion_code_edit(source: SourceText, target: Target, code: str) -> Edit | None:
    """Replace the line's G2/G3 (a spline's G5/G5.1) by ``code`` (case as written), or None if it has none."""
    span = arc_code_span(source, target, (50, 51) if target.kind is MotionKind.SPLINE else (20, 30))
    if span is None:
        return None
    old = source.text[span.start : span.end]
    return Edit(span, old, code.lower() if old[0].islower() else code)


def word_span(source: SourceText, slot: Slot) -> Span:
    """The span of a word (its letter, any blanks, and its number) plus one blank before it."""
    start = slot.value.span.start - 1
    text = source.text
    while start > 0 and text[start] in " \t":
        start -= 1
    if start > 0 and text[start - 1] in " \t":
        start -= 1
    return Span(start, slot.value.span.end)


def delete_word(source: SourceText, slot: Slot) -> Edit:
    """Remove a word from its block."""
    span = word_span(source, slot)
    return Edit(span, source.text[span.start : span.end], "")


def word_style(source: SourceText, slot: Slot) -> tuple[bool, bool]:
    """(glued, lower case) for words written after ``slot``: ``X1Y2`` style, ``x1 y2`` style."""
    text, start = source.text, slot.value.span.start
    letter = start - 1
    while letter > 0 and text[letter] in " \t":
        letter -= 1
    glued = letter >= 1 and not text[letter - 1].isspace()
    return glued, text[letter].islower()


def appended_words(source: SourceText, target: Target, words: list[tuple[str, str]]) -> Edit:
    """Words (letter, number) added after the block's last number, in the block's case and spacing.

    The last number of any kind: a full circle has only centre words.
    """
    last = max(target.slots, key=lambda s: s.value.span.end)
    glued, lower = word_style(source, last)
    text = "".join(("" if glued else " ") + (letter.lower() if lower else letter) + number
                   for letter, number in words)
    end = last.value.span.end
    return Edit(Span(end, end), "", text)


def line_end(source: SourceText, line: int) -> int:
    """The offset where a line's text ends (before its line break)."""
    return source.line_span(line).end


def statement_is_last_on_line(source: SourceText, target: Target) -> bool:
    """True when only blanks or a comment follow the statement on its line (Galil)."""
    rest = source.text[target.span.end : line_end(source, target.line)].strip()
    return rest == "" or rest.startswith("'") or rest.startswith(";'")


def block_delete_prefix(source: SourceText, line: int) -> str:
    """'/' when the G-code line is block-deleted, so inserted lines are skipped with it."""
    return "/" if source.line_text(line).lstrip().startswith("/") else ""
