"""Parts of a program the lane hands to the whole-file pipeline: its head, and the lines it declines later.

Real programs rarely start where a reader knows the machine: a homing cycle, a first move that states only Z,
a preamble of G28 and G92 lines. The lane declines those lines (it only carries positions it knows), and one
declined line used to send the whole file to the whole-file pipeline, 40 to 60 times slower. The rules for a
program's start (free coordinates, homing, offsets, ``--start``, ``--unresolved``) are written once, in the
whole-file pipeline; so the head goes there, up to the first plain move after which every coordinate is
known, and the lane goes on from where the head leaves the machine (:class:`Part`): its modal state, its
position, the command it ends on and the corrected value its next segment starts from.

Later in a program the lane declines what only the whole-file pipeline does: a segment that must be split to
stay on its path, an arc it would linearize, a switch of units. There the lane hands the pipeline the lines
from the declined one to the next plain move, with where the lane stands (:class:`~rewriter.pipeline.track.Resume`),
and goes on after them (:func:`part_for`): a split costs the lines around it, not the file.

That is exact, not an approximation: a part without parameters, expressions or O-words
(:func:`~rewriter.dialects.gcode.read.runs_in_file_order`) is read and rewritten alone as it is within the
whole program (the tracker and the planner only look back), and the lane checks the rest as it checks the
chunks it reads itself. A later part is taken only when the pipeline says nothing about it (no warning,
no note): what it would say may depend on lines before it, which it has not read.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from decimal import Decimal
from pathlib import Path

from rewriter.dialects import parse_program
from rewriter.dialects.gcode.read import runs_in_file_order
from rewriter.errors import RewriterError
from rewriter.ir import Dialect, ModalState
from rewriter.pipeline.binding import binding_for
from rewriter.pipeline.columnar.lane import modal_after
from rewriter.pipeline.columnar.shapes import Declined
from rewriter.pipeline.columnar.spelling import scaled_integers
from rewriter.pipeline.options import RewriteOptions
from rewriter.pipeline.rewrite import plain_move, rewrite_text, track_options
from rewriter.pipeline.track import Continuation, Resume, track_program
from rewriter.robot.signature import Signature
from rewriter.text.source import SourceText

#: The lane hands a program's start to the whole-file pipeline when it declines within this many lines.
HEAD_LINES = 5000
#: Lines read past the declined one to find where the machine is known again.
LOOKAHEAD_LINES = 1000
#: A later part's lines read past the declined one (most end on it: a split move is a plain move).
PART_LOOKAHEAD = 50
#: A head is worth it only for a file this many times larger than the part read to find it.
WORTH = 4
#: Candidate ends of a part tried (each a plain move after the declined line).
CANDIDATES = 3


@dataclass(frozen=True)
class Part:
    """Lines of a program rewritten by the whole-file pipeline, and where they leave the machine."""

    text: str  # the rewritten lines, without the provenance marker (the lane adds it)
    changed: bool
    last_line: int  # the last input line it covers
    size: int  # how many bytes of the input it covers
    modal: ModalState  # in force after it
    end: Continuation
    warnings: tuple[str, ...]
    tool_length_noted: bool  # its warnings say what a tool length set after its first target implies
    commanded: tuple[tuple[Decimal, ...], ...]  # what each statement of ``text`` commands (split pieces each)


def head_for(path: Path, signature: Signature, options: RewriteOptions, declined: Declined) -> Part | None:
    """The head that lets the lane go on after ``declined``, or None (the whole file is the whole-file
    pipeline's: a later line, a head with flow, a file too small for it to matter, no known point)."""
    if not 0 < declined.line <= HEAD_LINES:
        return None
    prefix = read_lines(path, 0, declined.line + LOOKAHEAD_LINES)
    if prefix is None or WORTH * len(prefix) > path.stat().st_size:
        return None
    source = SourceText(prefix, str(path))
    if not runs_in_file_order(source):
        return None
    return _first_that_ends(source, _ends(source, declined.line, signature, options, None), signature, options, None)


def part_for(text: str, line: int, path: str, signature: Signature, options: RewriteOptions,
             resume: Resume) -> Part | None:
    """The lines of ``text`` (the program's from ``line`` on) up to a plain move, rewritten from where the lane
    stands (``resume``); None when the pipeline says anything of them, or they do not end where a reader knows
    the machine (then the lane reads them again, or the whole file is the whole-file pipeline's)."""
    if not text:
        return None
    source = SourceText(text, path, line)
    if not runs_in_file_order(source):
        return None
    # Most parts are the declined line alone (a split move): try it before reading ahead for an end.
    part = _part(source, line, signature, options, resume)
    if part is not None:
        return part
    ends = [end for end in _ends(source, line, signature, options, resume) if end != line]
    return _first_that_ends(source, ends, signature, options, resume)


def _ends(source: SourceText, line: int, signature: Signature, options: RewriteOptions,
          resume: Resume | None) -> list[int]:
    """Candidate last lines: the first plain moves from ``line`` on."""
    try:
        program = parse_program(source, Dialect.GCODE, None if resume is None else resume.modal)
        binding = binding_for(signature, Dialect.GCODE)
        tracking = replace(track_options(signature, binding, options), resume=resume)
        points = track_program(program, binding, tracking).points
    except RewriterError:
        return []  # the whole-file pipeline reports it, located
    return [p.target.line for p in points if plain_move(p) and p.target.line >= line][:CANDIDATES]


def _first_that_ends(source: SourceText, ends: list[int], signature: Signature, options: RewriteOptions,
                     resume: Resume | None) -> Part | None:
    for end in ends:
        part = _part(source, end, signature, options, resume)
        if part is not None:
            return part
    return None


def _part(source: SourceText, last: int, signature: Signature, options: RewriteOptions,
          resume: Resume | None) -> Part | None:
    """The source's lines up to ``last`` rewritten, if they end where a reader knows the machine."""
    text = source.text[:source.after_line(last)]
    try:
        result = rewrite_text(SourceText(text, source.path, source.first_line), Dialect.GCODE, signature,
                              replace(options, mark=False), resume)
    except RewriterError:
        return None
    if result.continuation is None or (resume is not None and result.warnings):
        return None
    if scaled_integers(result.continuation.commanded) is None:
        return None  # the lane could not go on from a command with more decimals than it spells
    try:
        modal = modal_after(signature, text, None if resume is None else resume.modal)
    except Declined:
        return None
    if modal != result.continuation.modal:
        return None  # the lane would read what follows in another state than the whole-file reader does
    return Part(result.text, result.changed, last, len(text.encode("latin-1")), modal, result.continuation,
                result.warnings, result.tool_length_gradient is not None, result.commanded)


def read_lines(path: Path, offset: int, count: int) -> str | None:
    """Up to ``count`` lines of the file from byte ``offset`` (None when it cannot be read: the whole-file path
    says why)."""
    lines = []
    try:
        with path.open("rb") as handle:
            handle.seek(offset)
            for _ in range(count):
                line = handle.readline()
                if not line:
                    break
                lines.append(line)
    except OSError:
        return None
    return b"".join(lines).decode("latin-1")
