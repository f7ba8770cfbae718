"""Documented limits on program text, checked before a program is parsed.

No controller takes lines anywhere near these limits (Galil: 80 characters
a line; LinuxCNC: 256), so a program that exceeds one is refused with a
located error instead of costing the parser time or stack it cannot spare:

- :data:`MAX_LINE_LENGTH` characters a line. The grammars' parsers take
  time that grows faster than linearly with the number of statements on one
  line; below this limit a line costs well under a second.
- :data:`MAX_NESTING` levels of brackets and parentheses. The parse trees
  are walked recursively (lark's tree helpers and the dialect readers), and
  a few hundred levels would exhaust Python's stack.

Both checks cost time linear in the text and nearly nothing for ordinary
programs: only lines that could exceed a limit are looked at closely.
"""

from __future__ import annotations

import re


from rewriter.errors import ProgramSyntaxError, ValueOutOfRange
from rewriter.ir import Dialect, NumberLiteral, Program
from rewriter.text.source import SourceText

#: Characters a line may hold (16 KiB; controllers take 80 to 256). A line of short Galil statements
#: this long costs the parser about half a second.
MAX_LINE_LENGTH = 1 << 14
#: The largest magnitude of a target's number, in program units (mm, inch, degrees, Galil counts).
#: float64 holds 15-16 significant digits: at 1e10 its grid is 2e-6 units, still finer than the
#: 4-5 decimals the planner writes and the read-back's 1e-9 relative tolerance, and it admits every
#: Galil count (at most 2**31). Beyond it the correction's arithmetic no longer resolves the last
#: written digit, and nothing a machine reaches is that far.
MAX_MAGNITUDE = 1e10
#: Levels of ``[ ]`` (G-code) or ``( )`` and ``[ ]`` (Galil) a line may nest.
MAX_NESTING = 64

_WINDOW = MAX_LINE_LENGTH // 2  # a longer line covers at least one whole aligned window of this size
_OPENERS = {Dialect.GCODE: "[", Dialect.GALIL: "(["}
_CLOSERS = {Dialect.GCODE: "]", Dialect.GALIL: ")]"}
#: What cannot nest: G-code comments; Galil strings and comments (a rough cut; the count is an upper bound).
#: A line holding more than MAX_NESTING openers (a regular expression scans each line once).
_CROWDED = {dialect: re.compile(rf"(?:^|(?<=[\r\n]))(?:[^{re.escape(chars)}\r\n]*[{re.escape(chars)}])"
                                rf"{{{MAX_NESTING + 1}}}")
            for dialect, chars in _OPENERS.items()}
_QUIET = {Dialect.GCODE: re.compile(r"\([^()\r\n]*\)|;.*"), Dialect.GALIL: re.compile(r"\"[^\"\r\n]*\"?|'.*|//.*")}


def check_limits(source: SourceText, dialect: Dialect) -> None:
    """Raise :class:`ProgramSyntaxError` at the first place a line exceeds a limit."""
    text = source.text
    long_at = first_long_line(text)
    if long_at is not None:
        start, length = long_at
        raise ProgramSyntaxError(
            source.location(start + MAX_LINE_LENGTH), f"the line is {length} characters long, over the "
            f"rewriter's limit of {MAX_LINE_LENGTH} (controllers take at most a few hundred)",
            "split the line into several")
    if dialect not in _OPENERS:
        return
    for start in _crowded_lines(text, dialect):
        span = source.line_span(source.line_col(start)[0])
        too_deep = _too_deep_at(text[span.start:span.end], dialect)
        if too_deep is not None:
            raise ProgramSyntaxError(
                source.location(span.start + too_deep),
                f"brackets nest more than {MAX_NESTING} levels deep here, beyond the rewriter's limit",
                "write the expression with fewer levels (or compute it in steps)")


def check_magnitudes(program: Program) -> None:
    """Raise :class:`ValueOutOfRange` at the first target number beyond :data:`MAX_MAGNITUDE` or not finite."""
    for target in program.targets:
        for slot in target.slots:
            value = slot.value
            if isinstance(value, NumberLiteral) and not abs(value.value) <= MAX_MAGNITUDE:
                word = slot.word if slot.word and slot.word != target.command else slot.axis
                raise ValueOutOfRange(
                    program.source.location(value.span.start),
                    f"{target.command} {word}: {_short(value.text)} is beyond +-{MAX_MAGNITUDE:g}, "
                    "more than the correction's precision supports (and than any machine reaches)",
                    "check the number; the program cannot be compensated with it")


def _short(text: str) -> str:
    return text if len(text) <= 24 else f"{text[:10]}...{text[-10:]} ({len(text)} characters)"


def first_long_line(text: str) -> tuple[int, int] | None:
    """(start, length) of the first line longer than :data:`MAX_LINE_LENGTH`, or None.

    Only windows of :data:`_WINDOW` characters without a line break can lie
    inside such a line; each window is searched for a break (C speed, and it
    stops at the first one, a few characters in for ordinary programs).
    """
    for window in range(0, len(text), _WINDOW):
        end = min(window + _WINDOW, len(text))
        if end - window < _WINDOW or text.find("\n", window, end) >= 0 or text.find("\r", window, end) >= 0:
            continue
        start = max(text.rfind("\n", 0, window), text.rfind("\r", 0, window)) + 1
        ends = [i for i in (text.find("\n", end), text.find("\r", end)) if i >= 0]
        stop = min(ends) if ends else len(text)
        if stop - start > MAX_LINE_LENGTH:
            return start, stop - start
    return None


def _crowded_lines(text: str, dialect: Dialect) -> list[int]:
    """Where the lines with more than :data:`MAX_NESTING` openers start (only they could nest that deep)."""
    return [m.start() for m in _CROWDED[dialect].finditer(text)]


def _too_deep_at(line: str, dialect: Dialect) -> int | None:
    """The column (0-based) of the first opener beyond :data:`MAX_NESTING` levels, outside comments and strings."""
    quiet = _QUIET[dialect]
    masked = quiet.sub(lambda m: " " * len(m.group()), line)
    depth = 0
    openers, closers = _OPENERS[dialect], _CLOSERS[dialect]
    for column, char in enumerate(masked):
        if char in openers:
            depth += 1
            if depth > MAX_NESTING:
                return column
        elif char in closers:
            depth = max(depth - 1, 0)
    return None


__all__ = ["MAX_LINE_LENGTH", "MAX_MAGNITUDE", "MAX_NESTING", "check_limits", "check_magnitudes", "first_long_line"]
