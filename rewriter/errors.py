"""Every error the rewriter reports to a user, in one tree.

Errors about a place in a program carry the path, the 1-based line and
column and the text of that line, and render like a compiler's::

    prog.dmc:12:5: unresolved target: PA slot 2 is the expression x*2
        PA 1000,x*2
            ^

Bad input and our own bugs are told apart (isort's Existing vs Introduced):
``VerificationError`` and ``InternalError`` mean the rewriter is wrong,
never the user's program.
"""

from __future__ import annotations

from dataclasses import dataclass

# The exit codes (README, "Exit codes"), defined once: the command line, the errors and the
# batch summary (rewriter.pipeline.report.Summary) all take them from here.
EXIT_OK = 0
EXIT_CHECK_FINDINGS = 1
EXIT_USAGE = 2
EXIT_BAD_SIGNATURE = 3
EXIT_NOT_IDENTIFIABLE = 4  # rewriter identify: the measurements cannot determine what was asked
EXIT_FAILED = 123
EXIT_INTERNAL = 125


class RewriterError(Exception):
    """Base class of every error the command line reports without a traceback."""

    #: The exit code ``rewriter`` uses when this error fails a program.
    exit_code: int = EXIT_FAILED
    #: The warnings of the program it fails, printed before it (a flow not followed says why a parameter is unknown).
    warnings: tuple[str, ...] = ()


#: Characters of a line shown under an error; a longer line is shown around the column.
_CARET_WIDTH = 160


@dataclass(frozen=True)
class Location:
    """A place in a program file: 1-based line and column, and that line's text."""

    path: str
    line: int
    column: int
    line_text: str = ""

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.column}"

    def caret(self) -> str:
        """The line and a caret under the column, indented by four spaces."""
        if not self.line_text:
            return ""
        text = self.line_text.rstrip("\r\n")
        column = self.column
        if len(text) > _CARET_WIDTH:  # a long line: the part around the column, marked as cut
            first = max(0, min(column - 1 - _CARET_WIDTH // 2, len(text) - _CARET_WIDTH))
            text = ("..." if first else "") + text[first:first + _CARET_WIDTH] + (
                "..." if first + _CARET_WIDTH < len(text) else "")
            column = column - first + (3 if first else 0)
        # Tabs stay tabs so the caret lines up in a terminal.
        pad = "".join("\t" if ch == "\t" else " " for ch in text[: column - 1])
        return f"    {text}\n    {pad}^"


class LocatedError(RewriterError):
    """An error at a place in a program."""

    kind = "error"

    def __init__(self, location: Location, message: str, hint: str = "") -> None:
        self.location = location
        self.message = message
        self.hint = hint
        super().__init__(self.render())

    def render(self) -> str:
        """``path:line:col: kind: message``, the caret context and a hint."""
        parts = [f"{self.location}: {self.kind}: {self.message}"]
        caret = self.location.caret()
        if caret:
            parts.append(caret)
        if self.hint:
            parts.append(f"    hint: {self.hint}")
        return "\n".join(parts)


class ProgramSyntaxError(LocatedError):
    """The program text cannot be read as the dialect at all."""

    kind = "syntax error"


class UnsupportedConstruct(LocatedError):
    """A construct the rewriter understands but will not rewrite (arcs, for now)."""

    kind = "unsupported"


class UnresolvedTarget(LocatedError):
    """A motion target whose value or absolute position is not known statically."""

    kind = "unresolved target"


class CompensationError(LocatedError):
    """A compensated command the robot or controller cannot take.

    Outside an actuator's travel, outside the controller's number range, a
    line pushed past the controller's line length, or an inverse solve that
    did not converge.
    """

    kind = "compensation error"


class ValueOutOfRange(LocatedError):
    """A number in a program that no correction can be computed for (see :mod:`rewriter.text.limits`)."""

    kind = "value out of range"


class AlreadyCompensated(LocatedError):
    """The program carries a provenance marker: rewriting it again would compensate twice."""

    kind = "already compensated"


class MultipleErrors(RewriterError):
    """Several located errors in one program, reported together."""

    def __init__(self, errors: list[LocatedError]) -> None:
        self.errors = errors
        super().__init__("\n".join(e.render() for e in errors))


class SignatureError(RewriterError):
    """A signature file that cannot be used, naming the file and the key."""

    exit_code = EXIT_BAD_SIGNATURE

    def __init__(self, path: str, key: str, message: str) -> None:
        self.path = path
        self.key = key
        self.message = message
        where = f"{path}: {key}" if key else path
        super().__init__(f"{where}: {message}")


class InputError(RewriterError):
    """A file that cannot be read, an unknown dialect, a bad path."""

    exit_code = EXIT_FAILED


class OutputError(RewriterError):
    """An output that cannot be written (a folder that is a file, a full disk, no permission).

    The program failed, but nothing was lost: the input and any existing
    output are left as they were, so it is an ordinary failure (123).
    """

    exit_code = EXIT_FAILED


class UsageError(RewriterError):
    """Arguments that contradict each other or the files they name (exit code 2, as argparse's)."""

    exit_code = EXIT_USAGE


class VerificationError(RewriterError):
    """The output failed the rewriter's own check: a bug in the rewriter, not in the program."""

    exit_code = EXIT_INTERNAL  # a bug of the rewriter (README: internal error)

    def __init__(self, path: str, message: str) -> None:
        super().__init__(
            f"{path}: internal error: the rewritten program failed verification: {message}"
            " (please report this; no output was written)"
        )
        self.path, self.message = path, message

    def __reduce__(self) -> tuple[type, tuple[str, str]]:
        return type(self), (self.path, self.message)  # crosses process boundaries (the lane's worker)


class InternalError(RewriterError):
    """An invariant of the rewriter broke."""

    exit_code = EXIT_INTERNAL  # a bug of the rewriter (README: internal error)
