"""Streaming a G-code file through the columnar lane, with an atomic output.

The file is read in line-aligned chunks of about :data:`CHUNK_BYTES` and
each rewritten chunk is written to a temporary file beside the output, which
is renamed over the output only when the whole program has been rewritten
and verified: an error on the last line still leaves no output file
(:mod:`rewriter.text.files`). Memory holds a few chunks, not the file.

What the marker needs from the whole file (its line break, its comment
habit) comes from a first, cheap pass over the bytes.

A line the lane declines goes to the whole-file pipeline with the lines up to
the next plain move, from where the lane stands, and the lane goes on after
them (:mod:`rewriter.pipeline.columnar.parts`): a move to split is spliced
into its chunk's output; anything else is written after the lane reads the
lines before it again.
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, replace
from decimal import Decimal
from pathlib import Path

import numpy as np

from rewriter.pipeline.columnar.parts import PART_LOOKAHEAD, Part, head_for, part_for, read_lines
from rewriter.pipeline.columnar.spelling import scaled_integers
from rewriter.pipeline.options import ArcMode, RewriteOptions
from rewriter.pipeline.binding import binding_for
from rewriter.pipeline.columnar.lane import (
    Checker,
    Corrected,
    Kinematics,
    Lane,
    LaneState,
    Pending,
    Plan,
    ReadState,
    Rows,
    chained,
)
from rewriter.pipeline.columnar.shapes import Declined
from rewriter.errors import InputError, VerificationError
from rewriter.text.files import AtomicFile
from rewriter.ir import Dialect, ModalState
from rewriter.text.limits import first_long_line
from rewriter.pipeline.marker import (
    MARKER_PHRASE,
    PRINTER_CODE,
    comment_in_parens,
    has_paren_comment,
    insertion_point,
    marker_text,
)
from rewriter.robot.signature import Signature
from rewriter.text.source import SourceText

#: How many times the head may grow past a line the lane declines (each costs a lane start).
HEAD_ATTEMPTS = 3
#: Bytes read per chunk: large enough for numpy to pay off, small enough to keep memory flat.
CHUNK_BYTES = 1 << 19
#: Chunk size after a part: the lane reads on in chunks of AFTER_PART_BYTES, growing to 1/CLEAN_SHARE of
#: what it has read since (up to CHUNK_BYTES), so a line declined soon after costs a small chunk read again
#: (and the one read ahead of it), not a large one.
AFTER_PART_BYTES = 1 << 15
CLEAN_SHARE = 16
#: Later parts handed to the whole-file pipeline: this many, and then one per this many bytes of the file read
#: so far (a part costs a few milliseconds, the whole-file pipeline about 0.2 ms a line): where they come
#: denser (every arc under --arcs linearize), the whole file is soon the whole-file pipeline's.
PARTS_MIN = 64
PART_BYTES = 4096


@dataclass(frozen=True)
class Scan:
    """What the marker needs to know about the whole file."""

    newline: str
    uses_parens: bool


def chunks(path: Path, size: int | Callable[[], int] = CHUNK_BYTES, start: int = 0) -> Iterator[str]:
    """The file's text from byte ``start`` in pieces that end at a line break (the last piece may not);
    ``size`` may be a function, asked before each read."""
    next_size = size if callable(size) else (lambda: size)
    try:
        with path.open("rb") as handle:
            handle.seek(start)
            rest = b""
            while block := handle.read(next_size()):
                block = rest + block
                cut = block.rfind(b"\n") + 1
                if cut == 0:
                    rest = block
                    continue
                rest = block[cut:]
                yield block[:cut].decode("latin-1")
            if rest:
                yield rest.decode("latin-1")
    except OSError as error:
        raise InputError(f"{path}: cannot read: {error.strerror or error}") from None


def scan(path: Path) -> Scan:
    """Line breaks and comment habit of the whole file (as ``dominant_newline`` and the marker read them)."""
    crlf = lf = cr = 0
    parens = semicolons = printer = False
    for text in chunks(path):
        if first_long_line(text) is not None:  # chunks hold whole lines
            raise Declined("a line longer than the rewriter's limit")
        pairs = text.count("\r\n")
        crlf, lf, cr = crlf + pairs, lf + text.count("\n") - pairs, cr + text.count("\r") - pairs
        parens = parens or has_paren_comment(text)
        semicolons = semicolons or ";" in text
        printer = printer or (not parens and not semicolons and PRINTER_CODE.search(text) is not None)
    if cr:
        raise Declined("carriage returns that are not followed by a line feed")
    counts = {"\r\n": crlf, "\r": cr, "\n": lf}
    best = max(counts, key=counts.__getitem__)
    return Scan(best if counts[best] else "\n", comment_in_parens(parens, semicolons, printer))


def rewrite_file(path: Path, output: Path | None, signature: Signature, tolerance: float | None,
                 chunk_bytes: int = CHUNK_BYTES, parallel: bool = False, arcs: ArcMode = ArcMode.KEEP,
                 head_options: RewriteOptions | None = None) -> Streamed:
    """Rewrite a G-code program file through the lane; ``output=None`` writes nothing.

    Raises :class:`Declined` (before anything is written, or with the
    temporary output removed) when the whole-file pipeline must do it. With
    ``head_options``, the lines the lane declines go to the whole-file
    pipeline with those options, and the lane goes on after them
    (:mod:`rewriter.pipeline.columnar.parts`): a program's head, up to where
    the machine is known, and later the lines from a declined one to the next
    plain move. ``parallel`` runs the kinematics and the read-back checks of a
    program of several chunks in a worker process, beside the reading and
    spelling here: the same work, on two cores.
    """
    head = None
    for attempt in range(HEAD_ATTEMPTS + 1):
        try:
            return _rewrite_file(path, output, signature, tolerance, chunk_bytes, parallel, arcs, head, head_options)
        except Declined as declined:
            # A longer head each time: the lane declines a line the last head did not reach.
            if head_options is None or signature.is_identity or attempt == HEAD_ATTEMPTS:
                raise
            head = head_for(path, signature, head_options, declined)
            if head is None:
                raise
    raise AssertionError("unreachable")  # the loop returns or raises


@dataclass(frozen=True)
class Streamed:
    """What the lane did with a program: whether it changed, and the warnings of its head."""

    changed: bool
    warnings: tuple[str, ...] = ()


def _rewrite_file(path: Path, output: Path | None, signature: Signature, tolerance: float | None,
                  chunk_bytes: int, parallel: bool, arcs: ArcMode, head: Part | None,
                  options: RewriteOptions | None) -> Streamed:
    marker = _marker_line(signature, scan(path))
    binding = binding_for(signature, Dialect.GCODE)
    lane = Lane(signature, binding, str(path), signature.is_identity)
    kinematics = Kinematics(signature, binding, tolerance, arcs)
    if head is not None:
        lane.go_on_from(head)
        kinematics.go_on_from(head)
    stages = Stages(kinematics, Checker(binding, str(path)),
                    parallel and not lane.parse_only and path.stat().st_size > 2 * chunk_bytes)
    with _output(output) as out, stages:
        stream = _Stream(path, lane, stages, out, marker, chunk_bytes)
        if head is not None:
            stream.write(head.text)
        stream.run(_Standing(0 if head is None else head.size, lane.standing(), kinematics.last_corrected,
                             kinematics.last_units), None if signature.is_identity else options, signature)
        if not lane.changed and output is not None and output.resolve() == path.resolve():
            out.discard()  # in place and unchanged: leave the file alone
        elif not lane.changed:
            out.restart()  # an unchanged program carries no marker: the output is the input
            with path.open("rb") as original:
                shutil.copyfileobj(original, out)
    return Streamed(lane.changed, (() if head is None else head.warnings) + lane.tool.note(str(path), binding,
                                                                                        signature))


@dataclass(frozen=True)
class _Standing:
    """Where the stream stands after what it has written: the input bytes it covers, and the lane's state and
    the kinematics' last target there (to go on from again when a later line is handed over)."""

    offset: int
    lane: LaneState
    corrected: np.ndarray
    units: str | None


class _Unhanded(Declined):
    """A declined line the whole-file pipeline cannot take alone: the whole file is its."""


class _Stream:
    """Chunks through the lane, one ahead (chunk i+1 is read while chunk i's kinematics run), written in order;
    a line the lane declines is handed to the whole-file pipeline with the lines up to the next plain move."""

    def __init__(self, path: Path, lane: Lane, stages: Stages, out: AtomicFile | _Nowhere, marker: str,
                 chunk_bytes: int) -> None:
        self.path, self.lane, self.stages, self.out, self.marker = path, lane, stages, out, marker
        self.chunk_bytes = self.size = chunk_bytes  # the largest chunk, and the next one's size
        self.clean = CLEAN_SHARE * chunk_bytes  # bytes the lane has read since the last part (none yet: all)
        self.marked = False
        # Each chunk's read-back: where it starts, its future end, whether it follows the one before (not a part).
        self.checks: list[tuple[ReadState, Future, bool]] = []
        self.follows = True
        self.standing: _Standing | None = None
        self.options: RewriteOptions | None = None  # what parts are rewritten with; None: nothing is handed over
        self.signature: Signature | None = None
        self.parts = 0  # parts taken so far

    def write(self, text: str) -> None:
        if text and not self.marked:
            text, self.marked = _with_marker(text, self.marker), True
        self.out.write(text.encode("latin-1"))

    def run(self, standing: _Standing, options: RewriteOptions | None, signature: Signature) -> None:
        """The program from ``standing`` on; with ``options``, declined lines are handed over (while parts
        are worth it: :meth:`_another_part`)."""
        self.standing, self.options, self.signature = standing, options, signature
        line = None  # a declined line to hand over
        while True:
            try:
                if line is not None:
                    self._hand_over(line)
                    line = None
                self._stream(chunks(self.path, lambda: self.size, start=self.standing.offset))
                break
            except _Unhanded as unhanded:
                raise Declined(unhanded.reason, unhanded.line) from None
            except Declined as declined:
                if options is None or declined.line < self.standing.lane.line:
                    raise
                if not self._another_part(self.standing.offset):  # no line: no head would help either
                    raise Declined(f"parts come denser than one per {PART_BYTES} bytes") from None
                line = declined.line
                # The traceback holds the chunks' frames, and a future holds the exception: a cycle the
                # command line's rare collections would keep (hundreds of MiB on a file with many parts).
                traceback.clear_frames(declined.__traceback__)
                declined.__traceback__ = None
        _settle(self.checks, 0, str(self.path))

    def _stream(self, texts: Iterator[str]) -> None:
        lane, stages = self.lane, self.stages
        waiting: tuple[Pending, LaneState, Future | None] | None = None
        for text in texts:
            pending = lane.read(text)
            ahead = (pending, lane.standing(), None if pending.rows is None else stages.kinematics(pending.rows))
            if waiting is not None:
                self._finish(*waiting)
            waiting = ahead
        if waiting is not None:
            self._finish(*waiting)

    def _finish(self, pending: Pending, read: LaneState, corrected: Future | None) -> None:
        lane, standing = self.lane, self.standing
        start = None if lane.parse_only else lane.check_start(pending)
        values = None if corrected is None else corrected.result()
        text, plan = lane.spell(pending, values)
        if values is not None and len(values.split):
            text, plan = self._split_parts(pending, values, text, plan)
        if start is not None:
            self.checks.append((start, self.stages.check(text, plan, start), self.follows))
            self.follows = True
            _settle(self.checks, 3, str(self.path))
        self.write(text)
        self.clean += len(pending.text)
        self.size = min(max(self.clean // CLEAN_SHARE, AFTER_PART_BYTES), self.chunk_bytes)
        # Where the stream stands: the lane as it read this chunk, commanding what it spelled.
        after = replace(read, last_commanded=lane.last_commanded.copy(), changed=lane.changed)
        if values is None or not len(values.values):
            self.standing = replace(standing, offset=standing.offset + len(pending.text), lane=after)
        else:
            self.standing = _Standing(standing.offset + len(pending.text), after, values.values[-1],
                                      pending.rows.units[-1])

    def _hand_over(self, line: int) -> None:
        """The lines from ``line`` to a plain move through the whole-file pipeline, from where the lane stood
        after the last piece written (the lane reads the lines before ``line`` again, up to it)."""
        lane, standing = self.lane, self.standing
        lane.stand_at(standing.lane)
        self.stages.stand_at(standing.corrected, standing.units)
        before = read_lines(self.path, standing.offset, line - standing.lane.line)
        if before:
            self._stream(iter([before]))  # a line declined before ``line`` comes out here, to be handed over first
        standing = self.standing
        resume = lane.resume(standing.corrected, standing.units)
        text = read_lines(self.path, standing.offset, PART_LOOKAHEAD + 1)
        part = None if resume is None else part_for(text, line, str(self.path), self.signature, self.options,
                                                    resume)
        if part is None:
            raise _Unhanded("the lines from here are the whole-file pipeline's", line)
        try:
            lane.go_on_from(part)  # first: nothing of the part is written when the lane cannot go on after it
        except Declined as declined:
            raise _Unhanded(declined.reason, declined.line) from None
        self.stages.go_on_from(part)
        self.write(part.text)
        self.follows = False  # the pipeline checked the part: the next chunk's read-back starts after it
        self.clean, self.size = 0, min(AFTER_PART_BYTES, self.chunk_bytes)
        self.standing = _Standing(standing.offset + part.size, lane.standing(), np.array(part.end.corrected),
                                  part.modal.units)

    def _split_parts(self, pending: Pending, corrected: Corrected, text: str, plan: Plan) -> tuple[str, Plan]:
        """The chunk's output with each move that must be split rewritten by the whole-file pipeline, spliced in
        where the lane wrote it, and the plan with the pieces the part commands. The lane's numbers around a
        part stay as they are, so a part must end on the command the lane wrote there; where one does not (or
        cannot be had from the chunk's lines), :class:`Declined` at its move: the lane reads the chunk again up
        to it and hands it over (:meth:`_hand_over`)."""
        rows, lane = pending.rows, self.lane
        reason = "a segment that must be split to stay on its path"
        if self.options is None:
            raise Declined(reason, int(rows.lines[corrected.split[0]]))
        first_line = int(rows.lines[0] - pending.at.lines[0])
        starts_in, starts_out = _line_starts(pending.text), _line_starts(text)
        out, blocks, arcs, shift = [], [], plan.arc_rows, np.zeros_like(plan.arc_rows)
        row = cut = added = 0  # the next row of the lane's plan and byte of its output to keep
        for j in corrected.split.tolist():
            if j < row:
                continue  # the last part took it
            line = int(rows.lines[j])
            i = line - first_line
            part = self._split_part(pending, corrected, plan, j, starts_in) \
                if self._another_part(self.standing.offset + int(starts_in[i])) else None
            m = -1 if part is None else int(np.searchsorted(rows.lines, part.last_line))
            pieces = None if part is None or rows.lines[min(m, len(rows.lines) - 1)] != part.last_line \
                else _scaled(part.commanded)
            if pieces is None or not np.array_equal(pieces[-1], plan.commanded[m]) \
                    or np.any((arcs >= j) & (arcs <= m)) or not self._reads(part.text, lane.modal_before(pending, i)):
                raise Declined(reason, line)
            last = part.last_line - first_line
            blocks += [plan.commanded[row:j], pieces]
            out += [text[cut:starts_out[i]], part.text]
            added += part.text.count("\n") - pending.text.count("\n", starts_in[i], starts_in[last + 1])
            shift[arcs > m] += len(pieces) - (m - j + 1)  # the arcs after the part move down by its pieces
            row, cut = m + 1, starts_out[last + 1]
            lane.changed = lane.changed or part.changed
        blocks.append(plan.commanded[row:])
        out.append(text[cut:])
        return "".join(out), Plan(np.vstack(blocks), arcs + shift, plan.sweeps, plan.added + added)

    def _another_part(self, offset: int) -> bool:
        """Whether one more part is worth it, ``offset`` bytes into the file: :data:`PARTS_MIN`, and then one
        per :data:`PART_BYTES` read."""
        self.parts += 1
        return self.parts <= PARTS_MIN or self.parts * PART_BYTES <= offset

    def _split_part(self, pending: Pending, corrected: Corrected, plan: Plan, j: int,
                    starts: np.ndarray) -> Part | None:
        """The part from row ``j``'s line, read from where the lane stands before it (None: see part_for)."""
        rows, lane = pending.rows, self.lane
        i = int(pending.at.lines[j])
        if j > 0:
            commanded, values, units = plan.commanded[j - 1], corrected.values[j - 1], rows.units[j - 1]
        else:
            standing = self.standing
            commanded, values, units = standing.lane.last_commanded, standing.corrected, standing.units
        resume = lane.resume_at(lane.modal_before(pending, i), rows.starts[j], commanded, values, units)
        if resume is None:
            return None
        end = starts[min(i + PART_LOOKAHEAD + 1, len(starts) - 1)]
        return part_for(pending.text[starts[i]:end], int(rows.lines[j]), str(self.path), self.signature,
                        self.options, resume)

    def _reads(self, text: str, modal: ModalState) -> bool:
        """Whether the lane's reader takes a part's lines (the chunk's read-back reads them)."""
        try:
            self.lane.reader.read(text, self.lane.book.modal_id(modal), 1)
        except Declined:
            return False
        return True


def _line_starts(text: str) -> np.ndarray:
    """Where each line of ``text`` starts, and its end."""
    breaks = np.flatnonzero(np.frombuffer(text.encode("latin-1"), dtype=np.uint8) == 10) + 1
    return np.concatenate([[0], breaks, [] if text.endswith("\n") or not text else [len(text)]]).astype(np.int64)


def _scaled(commanded: tuple[tuple[Decimal, ...], ...]) -> np.ndarray | None:
    """Each statement's command in the lane's scaled integers, a row each (None: one it cannot spell)."""
    rows = [scaled_integers(piece) for piece in commanded]
    return None if not rows or any(r is None for r in rows) else np.vstack(rows)


def _settle(checks: list[tuple[ReadState, Future, bool]], keep: int, path: str) -> None:
    """Wait for the oldest checks (all but ``keep``); each must end where the next one began, unless a part
    the whole-file pipeline checked lies between them."""
    while len(checks) > max(keep, 1):
        (_, first, _), (start, _, follows) = checks[0], checks[1]
        if not chained(first.result(), start) and follows:
            raise VerificationError(path, f"the read-back of the chunk ending at line {start.line - 1} "
                                          "does not end where the next chunk's begins")
        checks.pop(0)
    if keep == 0 and checks:
        checks.pop(0)[1].result()


class Stages:
    """The kinematics and the check, run here or in one worker process (in order, either way)."""

    def __init__(self, kinematics: Kinematics, checker: Checker, parallel: bool) -> None:
        self.kinematics_stage, self.checker = kinematics, checker
        self.pool: ProcessPoolExecutor | None = None
        if parallel and "fork" in multiprocessing.get_all_start_methods():
            # fork: the worker inherits the signature (not picklable) and runs every task in order.
            # Where there is no fork (Windows), everything runs in this process.
            context = multiprocessing.get_context("fork")
            self.pool = ProcessPoolExecutor(1, mp_context=context, initializer=_start_worker,
                                            initargs=(kinematics, checker, os.getpid()))

    def kinematics(self, rows: Rows) -> Future:
        if self.pool is not None:
            return self.pool.submit(_worker_kinematics, rows)
        return _done(self.kinematics_stage.run, rows)

    def stand_at(self, corrected: np.ndarray, units: str | None) -> None:
        """The kinematics go on from this last target (after the tasks already given, in the worker)."""
        self.kinematics_stage.stand_at(corrected, units)
        if self.pool is not None:
            self.pool.submit(_worker_stand_at, corrected, units)

    def go_on_from(self, part: Part) -> None:
        self.stand_at(np.array(part.end.corrected), part.modal.units)

    def check(self, text: str, plan: Plan, start: ReadState) -> Future:
        """A chunk's read-back, in the worker when there is one: there it overlaps the reading and
        spelling of the next chunks here. (Keeping a check here whenever the worker fell behind was
        slower in 13 of 15 paired runs on the 1M-line files: the hand-over itself looks like a wait.)"""
        if self.pool is not None:
            return self.pool.submit(_worker_check, text, plan, start)
        return _done(self.checker.check, text, plan, start)

    def __enter__(self) -> Stages:  # noqa: PYI034 - a private class, never subclassed
        return self

    def __exit__(self, *exc: object) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)


def _done(function: Callable[..., object], *args: object) -> Future:
    """A completed future of ``function(*args)``: the in-process stages."""
    future: Future = Future()
    try:
        future.set_result(function(*args))
    except Exception as error:  # noqa: BLE001 - re-raised by result(), where the worker's would be
        future.set_exception(error)
    return future


_WORKER: dict[str, object] = {}


#: How often the worker checks that the process that started it is still there (seconds).
PARENT_POLL = 0.2


def _start_worker(kinematics: Kinematics, checker: Checker, parent: int) -> None:
    _WORKER["kinematics"], _WORKER["checker"] = kinematics, checker
    threading.Thread(target=_watch_parent, args=(parent,), name="watch-parent", daemon=True).start()


def _watch_parent(parent: int) -> None:
    """End this worker when the rewriter that started it is gone (killed, say).

    A forked worker holds both ends of its task pipe, so it would never see
    the pipe close and would wait for tasks forever. When the parent dies the
    worker is re-parented, and its parent id changes: that is the signal.
    """
    while os.getppid() == parent:
        time.sleep(PARENT_POLL)
    os._exit(1)


def _worker_kinematics(rows: Rows) -> Corrected:
    return _WORKER["kinematics"].run(rows)  # type: ignore[attr-defined]


def _worker_stand_at(corrected: np.ndarray, units: str | None) -> None:
    _WORKER["kinematics"].stand_at(corrected, units)  # type: ignore[attr-defined]


def _worker_check(text: str, plan: Plan, start: ReadState) -> ReadState:
    return _WORKER["checker"].check(text, plan, start)  # type: ignore[attr-defined]


def _output(path: Path | None) -> AtomicFile | _Nowhere:
    """Where the rewritten chunks go: an atomic file, or nowhere (``--check``)."""
    return _Nowhere() if path is None else AtomicFile(path)


class _Nowhere:
    """An output that keeps nothing."""

    def write(self, data: bytes) -> None:
        pass

    def restart(self) -> None:
        pass

    def discard(self) -> None:
        pass

    def __enter__(self) -> _Nowhere:  # noqa: PYI034
        return self

    def __exit__(self, *exc: object) -> None:
        pass


def _marker_line(signature: Signature, scan: Scan) -> str:
    text = marker_text(Dialect.GCODE, signature.serial, signature.hash, signature.model, scan.uses_parens)
    return text + scan.newline


def _with_marker(first: str, marker: str) -> str:
    """The first chunk with the marker line in place (after a leading ``%`` line)."""
    source = SourceText(first, "")
    if MARKER_PHRASE in "".join(source.line_text(n) for n in range(1, min(source.line_count, 8) + 1)):
        raise Declined("the program may already carry a marker")
    at = insertion_point(source, Dialect.GCODE)
    if at == len(first):
        raise Declined("a program with no line after its % line")
    return first[:at] + marker + first[at:]
