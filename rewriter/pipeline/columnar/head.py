"""The head of a program: its first lines through the whole-file pipeline, the rest through the lane.

Real programs rarely start where a reader knows the machine: a homing cycle, a first move that states only Z,
a preamble of G28 and G92 lines. The lane declines those lines (it only carries positions it knows), and one
declined line used to send the whole file to the whole-file pipeline, 40 to 60 times slower. The rules for a
program's start (free coordinates, homing, offsets, ``--start``, ``--unresolved``) are written once, in the
whole-file pipeline; so the head goes there, up to the first plain move after which every coordinate is
known, and the lane goes on from where the head leaves the machine (:class:`Head`): its modal state, its
position, the command it ends on and the corrected value its next segment starts from.

That is exact, not an approximation: a head without parameters, expressions or O-words
(:func:`~rewriter.dialects.gcode.read.runs_in_file_order`) is read and rewritten alone as it is within the
whole program (the tracker and the planner only look back), and the lane checks the rest as it checks the
chunks it reads itself.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from rewriter.dialects import parse_program
from rewriter.dialects.gcode.read import runs_in_file_order
from rewriter.errors import RewriterError
from rewriter.ir import Dialect, ModalState
from rewriter.pipeline.binding import binding_for
from rewriter.pipeline.columnar.lane import modal_after
from rewriter.pipeline.columnar.shapes import Declined
from rewriter.pipeline.options import RewriteOptions
from rewriter.pipeline.rewrite import Continuation, plain_move, rewrite_text, track_options
from rewriter.pipeline.track import track_program
from rewriter.robot.signature import Signature
from rewriter.text.source import SourceText

#: The lane hands a program's start to the whole-file pipeline when it declines within this many lines.
HEAD_LINES = 5000
#: Lines read past the declined one to find where the machine is known again.
LOOKAHEAD_LINES = 1000
#: A head is worth it only for a file this many times larger than the part read to find it.
WORTH = 4
#: Candidate ends of the head tried (each a plain move after the declined line).
CANDIDATES = 3


@dataclass(frozen=True)
class Head:
    """A program's first lines, rewritten by the whole-file pipeline, and where they leave the machine."""

    text: str  # the rewritten head, without the provenance marker (the lane adds it)
    changed: bool
    lines: int  # how many lines of the input it covers
    size: int  # how many bytes of the input it covers
    modal: ModalState  # in force after it
    end: Continuation
    warnings: tuple[str, ...]
    tool_length_noted: bool  # its warnings say what a tool length set after its first target implies


def head_for(path: Path, signature: Signature, options: RewriteOptions, declined: Declined) -> Head | None:
    """The head that lets the lane go on after ``declined``, or None (the whole file is the whole-file
    pipeline's: a later line, a head with flow, a file too small for it to matter, no known point)."""
    if not 0 < declined.line <= HEAD_LINES:
        return None
    prefix = _first_lines(path, declined.line + LOOKAHEAD_LINES)
    if prefix is None or WORTH * len(prefix) > path.stat().st_size:
        return None
    source = SourceText(prefix, str(path))
    if not runs_in_file_order(source):
        return None
    try:
        program = parse_program(source, Dialect.GCODE)
        binding = binding_for(signature, Dialect.GCODE)
        points = track_program(program, binding, track_options(signature, binding, options)).points
    except RewriterError:
        return None  # the whole-file pipeline reports it, located
    ends = [p.target.line for p in points if plain_move(p) and p.target.line >= declined.line][:CANDIDATES]
    for line in ends:
        head = _head(source, line, signature, options)
        if head is not None:
            return head
    return None


def _head(source: SourceText, line: int, signature: Signature, options: RewriteOptions) -> Head | None:
    """The program's lines 1..``line`` rewritten, if they end where a reader knows the machine."""
    end = source.after_line(line)
    text = source.text[:end]
    try:
        result = rewrite_text(SourceText(text, source.path), Dialect.GCODE, signature, replace(options, mark=False))
    except RewriterError:
        return None
    if result.continuation is None:
        return None
    try:
        modal = modal_after(signature, text)  # the lane's own reader: the state it goes on in
    except Declined:
        return None
    return Head(result.text, result.changed, line, len(text.encode("latin-1")), modal, result.continuation,
                result.warnings, result.tool_length_gradient is not None)


def _first_lines(path: Path, count: int) -> str | None:
    """The file's first ``count`` lines (None when it cannot be read: the whole-file path says why)."""
    lines = []
    try:
        with path.open("rb") as handle:
            for _ in range(count):
                line = handle.readline()
                if not line:
                    break
                lines.append(line)
    except OSError:
        return None
    return b"".join(lines).decode("latin-1")
