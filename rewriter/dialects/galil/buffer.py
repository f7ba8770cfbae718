"""The controller's segment buffer: a coordinated sequence holds at most 511 ``LI``/``VP``/``CR`` segments.

An ``LM`` or ``VM`` sequence is buffered in the controller before (and
while) ``BGS`` runs it: the DMC-4103 LI entry gives "511 segments" as the
buffer's size (reference section 4, LI row; ``_LMS`` reads the free space).
A rewrite that splits moves into more segments than a sequence held before
can overflow it, which the controller reports only when the program runs.

A program may stream instead: it reads ``_LMS``/``_LMT`` (or ``_CS``, the
segment being run) and waits until there is room before it adds more
(DMC-4103 LM example: ``#LOOP;JP #LOOP,_LM<1``). The rewriter recognises
that by such an operand anywhere in the program outside comments, and then
does not count: the buffer holds what the program lets it hold.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from rewriter.errors import CompensationError, LocatedError
from rewriter.ir import Event, MotionKind, Program, Target

#: Segments an LM/VM sequence buffers (DMC-4103 command reference, LI and VP entries).
SEGMENT_BUFFER = 511
_SEGMENTS = {MotionKind.SEGMENT, MotionKind.VECTOR, MotionKind.CIRCLE}
_STARTS = {"LM", "VM"}
_ENDS = {"LE", "VE"}
# _LMS, _LMT, _LM (with or without a plane), _CSS, _CST: reading the buffer's state or the running segment.
_POLLING = re.compile(r"(?<![A-Za-z0-9_])_(?:LM|CS)[ST]?(?![A-Za-z0-9_])")


def streams(program: Program) -> bool:
    """Whether the program reads the buffer's state (``_LM``/``_CS``) outside comments to refill it."""
    for line in re.split(r"\r\n|\r|\n", program.source.text):
        code = line.lstrip()
        if code.startswith(("REM", "NO", "'")):
            continue
        if _POLLING.search(_without_comment(code)):
            return True
    return False


def _without_comment(line: str) -> str:
    """A line up to its ``'`` comment (a ``'`` inside a string is text, reference section 7 item 1)."""
    quoted = False
    for at, char in enumerate(line):
        if char == '"':
            quoted = not quoted
        elif char == "'" and not quoted:
            return line[:at]
    return line


def overflow_errors(program: Program, pieces: dict[int, int]) -> list[LocatedError]:
    """Sequences the rewrite makes hold more than :data:`SEGMENT_BUFFER` segments.

    ``pieces`` maps a segment statement (its span start) to the statements it
    becomes. A sequence is counted from its ``LM``/``VM`` to its ``LE``/``VE``
    (or the next ``LM``/``VM``); one that already held more as written is the
    program's own, and left to it.
    """
    if streams(program):
        return []
    errors: list[LocatedError] = []
    for start, segments in _sequences(program.items):
        before = len(segments)
        after = sum(pieces.get(t.span.start, 1) for t in segments)
        if after > SEGMENT_BUFFER and after > before:
            errors.append(CompensationError(
                program.source.location(start.span.start),
                f"the {start.command} sequence at {start.line}:{start.column} would hold {after} segments "
                f"after the rewrite ({before} as written), over the controller's buffer of {SEGMENT_BUFFER}",
                "use a larger --max-deviation, end the sequence (LE/VE) and start another, or refill the "
                "buffer as it runs (wait on _LMS before adding segments)"))
    return errors


def _sequences(items: Sequence[object]) -> list[tuple[Event, list[Target]]]:
    """Each LM/VM event with the segment statements of its sequence, in file order."""
    sequences: list[tuple[Event, list[Target]]] = []
    for item in items:
        if isinstance(item, Event) and item.command.upper() in _STARTS:
            sequences.append((item, []))
        elif isinstance(item, Event) and item.command.upper() in _ENDS:
            if sequences:
                sequences.append((sequences[-1][0], None))  # closed: later segments belong to no sequence
        elif isinstance(item, Target) and item.kind in _SEGMENTS and sequences and sequences[-1][1] is not None:
            sequences[-1][1].append(item)
    return [(start, segments) for start, segments in sequences if segments is not None]
