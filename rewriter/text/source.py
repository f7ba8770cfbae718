"""Program text as bytes, with offsets that are byte offsets.

A program is read as bytes and decoded as latin-1, which maps every byte to
exactly one character: lark's ``start_pos``/``end_pos`` are then byte
offsets, and CR, LF, CRLF and stray UTF-8 in comments all survive the trip
back through ``encode("latin-1")``. Nothing here opens a file in text mode.
"""

from __future__ import annotations

import bisect
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cached_property

from rewriter.errors import Location

ENCODING = "latin-1"

# A line ends at CRLF, a lone CR or a lone LF (Galil controllers use CR).
LINE_BREAK = re.compile(r"\r\n|\r|\n")


def line_spans(text: str) -> Iterator[Span]:
    """The span of every line of ``text`` without its break; CRLF, lone CR and LF all end a line.

    A final line break does not start another line; a last line without one is still a line.
    """
    start = 0
    for match in LINE_BREAK.finditer(text):
        yield Span(start, match.start())
        start = match.end()
    if start < len(text):
        yield Span(start, len(text))


@dataclass(frozen=True, order=True, slots=True)
class Span:
    """Half-open byte range ``[start, end)`` of the program text."""

    start: int
    end: int

    def __post_init__(self) -> None:
        if not 0 <= self.start <= self.end:
            raise ValueError(f"bad span {self.start}..{self.end}")

    def __len__(self) -> int:
        return self.end - self.start

    def overlaps(self, other: Span) -> bool:
        """True when the two spans share at least one byte."""
        return self.start < other.end and other.start < self.end


@dataclass(frozen=True)
class SourceText:
    """A program's text (latin-1 decoded) and its path for messages.

    ``first_line`` numbers the text's first line: a part of a file (the lines the
    streaming lane hands to the whole-file pipeline) keeps the file's line numbers,
    so what is said about it names the file's lines. ``line_count`` stays a count.
    """

    text: str
    path: str = "<string>"
    first_line: int = 1
    _line_starts: tuple[int, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        starts = [0] + [m.end() for m in LINE_BREAK.finditer(self.text)]
        object.__setattr__(self, "_line_starts", tuple(starts))

    @classmethod
    def from_bytes(cls, data: bytes, path: str = "<string>") -> SourceText:
        """Decode program bytes one byte to one character."""
        return cls(data.decode(ENCODING), path)

    def to_bytes(self) -> bytes:
        """The exact bytes this text was decoded from."""
        return self.text.encode(ENCODING)

    def line_col(self, offset: int) -> tuple[int, int]:
        """1-based line and column of a byte offset."""
        index = bisect.bisect_right(self._line_starts, offset) - 1
        return index + self.first_line, offset - self._line_starts[index] + 1

    def line_span(self, line: int) -> Span:
        """Span of a 1-based line, without its line break."""
        index = line - self.first_line
        start = self._line_starts[index]
        end = self._line_starts[index + 1] if index + 1 < len(self._line_starts) else len(self.text)
        match = LINE_BREAK.search(self.text, start, end)
        return Span(start, match.start() if match else end)

    def after_line(self, line: int) -> int:
        """The offset just past a 1-based line and its line break (where the next line starts)."""
        index = line - self.first_line + 1
        return self._line_starts[index] if index < len(self._line_starts) else len(self.text)

    def line_text(self, line: int) -> str:
        """The text of a 1-based line, without its line break."""
        span = self.line_span(line)
        return self.text[span.start : span.end]

    @cached_property
    def line_count(self) -> int:
        """Number of lines; a final line break does not start a new line."""
        starts = self._line_starts
        return len(starts) - (1 if len(starts) > 1 and starts[-1] == len(self.text) else 0)

    def location(self, offset: int) -> Location:
        """The :class:`Location` of a byte offset, with its line for a caret."""
        line, column = self.line_col(offset)
        return Location(self.path, line, column, self.line_text(line))

    def dominant_newline(self) -> str:
        """The line break the file uses most (``\\n`` for a file with none)."""
        return self._dominant_newline

    @cached_property
    def _dominant_newline(self) -> str:
        counts = {"\r\n": self.text.count("\r\n")}
        counts["\r"] = self.text.count("\r") - counts["\r\n"]
        counts["\n"] = self.text.count("\n") - counts["\r\n"]
        best = max(counts, key=counts.__getitem__)
        return best if counts[best] else "\n"
