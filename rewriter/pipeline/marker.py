"""The provenance marker: one comment line saying a program was compensated.

Compensating is not idempotent (a second pass would compensate twice), so
every output carries, as its first line, a comment in the dialect's own
syntax naming the robot's serial, the signature's hash and the tool's
version. It travels with the program when it is copied or uploaded; a
marked program is refused unless ``--force``, and ``--undo`` removes it.

Placement: after a G-code file's leading ``%`` line, and never in front of
a Galil ``##`` preprocessor header (gclib only enables the preprocessor when
the first two lines start with ``##``). Galil gets ``REM``, which the PC
tools strip before download, so it costs no controller memory or line limit.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from rewriter import __version__
from rewriter.text.edits import Edit
from rewriter.ir import Dialect
from rewriter.text.source import SourceText, Span

MARKER_PHRASE = "compensated by rewriter"
_MARKER = re.compile(
    r"compensated by rewriter (?P<version>\S+) for (?P<serial>.+?): signature (?P<hash>[0-9a-f]+)"
)
_SCAN_LINES = 8  # the marker is always among the first lines


@dataclass(frozen=True)
class Marker:
    """A marker found in a program."""

    line: int
    column: int
    span: Span  # the whole line with its line break
    version: str
    serial: str
    hash: str


def find_marker(source: SourceText) -> Marker | None:
    """The provenance marker among the first lines of a program, if any."""
    for line in range(1, min(source.line_count, _SCAN_LINES) + 1):
        match = _MARKER.search(source.line_text(line))
        if match:
            span = source.line_span(line)
            end = source.line_span(line + 1).start if line < source.line_count else span.end
            return Marker(line, match.start() + 1, Span(span.start, end),
                          match["version"], match["serial"], match["hash"])
    return None


def marker_text(dialect: Dialect, serial: str, signature_hash: str, model: str, uses_parens: bool) -> str:
    """The marker comment, without a line break; G-code in ( ) unless the file only uses ``;``."""
    serial = safe_comment_text(serial)
    body = f"{MARKER_PHRASE} {__version__} for {serial}: signature {signature_hash[:16]}, model {model}"
    if dialect is Dialect.GALIL:
        return f"REM {body}"
    return f"({body})" if uses_parens else f"; {body}"


def safe_comment_text(text: str) -> str:
    """``text`` as one line that every dialect's comment holds.

    ``signature check`` refuses serials that need this; it is the marker's own
    guard all the same: a line break (CR included, which ends a Galil line)
    would make the rest of the text a command of the program, ``;`` separates
    Galil statements, a backtick continues a Galil line, ``( )`` would end a
    G-code comment, and a program is latin-1 bytes.
    """
    text = text.replace("(", "[").replace(")", "]")
    return "".join("_" if ord(ch) < 0x20 or 0x7F <= ord(ch) <= 0x9F or ord(ch) > 0xFF or ch in ";`" else ch
                   for ch in text)


def uses_parens(text: str) -> bool:
    """A G-code file's comment habit: ``( )`` where it has a ( ) comment, or neither comment and no sign of a
    printer; else ``;``."""
    return comment_in_parens(has_paren_comment(text), ";" in text, PRINTER_CODE.search(text) is not None)


def comment_in_parens(paren_comment: bool, semicolon: bool, printer: bool) -> bool:
    """The marker's syntax from what the whole file has: a ( ) comment; a ``;``; a printer's codes.

    Fanuc and Haas read no ``;`` comment (``;`` ends a block there), and Marlin, Prusa's and Klipper's
    firmware read no ( ) comment, so a file that shows neither habit gets ( ) unless it is a printer's.
    """
    return paren_comment or not (semicolon or printer)


def has_paren_comment(text: str) -> bool:
    """A ( ) comment in ``text`` (whole lines): a ``(`` outside ``;`` comments, quoted text, Marlin's M117/M118
    message and Klipper's command arguments (``; sets acceleration (P, T)``, ``M117 Layer (1/2)``).

    Each ``(`` is looked at once (a CAM file's first is a comment; a slicer's few are in text of those kinds).
    """
    at = text.find("(")
    while at >= 0:
        line_start = max(text.rfind("\n", 0, at), text.rfind("\r", 0, at)) + 1
        before = text[line_start:at]
        if ";" not in before and before.count('"') % 2 == 0 and not _TEXT_LINE.match(before):
            return True
        at = text.find("(", at + 1)
    return False


#: A line whose rest is text, not words: Marlin's M117/M118, a Klipper command (rewriter.dialects.gcode's grammar).
_TEXT_LINE = re.compile(r"[ \t]*(?:n[ \t]*\d+[ \t]*)?(?:m[ \t]*11[78]|[a-z][a-z0-9]*_|[a-z]{2})", re.IGNORECASE)
#: A 3D printer's codes: temperatures (M104, M109, M140, M190), extrusion modes (M82, M83), a Klipper command.
PRINTER_CODE = re.compile(r"(?<![\w.])M(?:10[49]|140|190|8[23])(?![\d.])|^[ \t]*[a-z][a-z0-9]*_[a-z0-9_]*(?![^ \t\r\n;])",
                          re.IGNORECASE | re.MULTILINE)


def insertion_point(source: SourceText, dialect: Dialect) -> int:
    """Where the marker line goes: line 1, or after a `%` line or a `##` header."""
    skip = 0
    if dialect is Dialect.GCODE and source.line_count >= 1 and source.line_text(1).strip() == "%":
        skip = 1
    if dialect is Dialect.GALIL and source.line_count >= 2 and all(
        source.line_text(n).lstrip().startswith("##") for n in (1, 2)
    ):
        skip = 2
    if skip == 0:
        return 0
    return source.line_span(skip + 1).start if skip < source.line_count else len(source.text)


def add_marker(source: SourceText, dialect: Dialect, serial: str, signature_hash: str, model: str) -> Edit:
    """The insertion that puts the marker line in place, in the file's own line break."""
    newline = source.dominant_newline()
    line = marker_text(dialect, serial, signature_hash, model, uses_parens(source.text))
    at = insertion_point(source, dialect)
    if at == len(source.text) and source.text and not source.text.endswith(("\n", "\r")):
        return Edit(Span(at, at), "", newline + line)  # after a last line that has no line break
    return Edit(Span(at, at), "", line + newline)


def remove_marker(source: SourceText, marker: Marker) -> Edit:
    """The deletion of a marker line and its line break."""
    start, end = marker.span.start, marker.span.end
    if end == len(source.text) and start > 0 and marker.line > 1:
        # The marker was appended after a last line without a break: take the break before it.
        start = source.line_span(marker.line - 1).end
    return Edit(Span(start, end), source.text[start:end], "")
