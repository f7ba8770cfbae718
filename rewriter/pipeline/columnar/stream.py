"""Streaming a G-code file through the columnar lane, with an atomic output.

The file is read in line-aligned chunks of about :data:`CHUNK_BYTES` and
each rewritten chunk is written to a temporary file beside the output, which
is renamed over the output only when the whole program has been rewritten
and verified: an error on the last line still leaves no output file
(:mod:`rewriter.text.files`). Memory holds a few chunks, not the file.

What the marker needs from the whole file (its line break, its comment
habit) comes from a first, cheap pass over the bytes.
"""

from __future__ import annotations

import itertools
import multiprocessing
import os
import shutil
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from rewriter.pipeline.columnar.head import Head, head_for
from rewriter.pipeline.options import ArcMode, RewriteOptions
from rewriter.pipeline.binding import binding_for
from rewriter.pipeline.columnar.lane import (
    Checker,
    Corrected,
    Kinematics,
    Lane,
    Pending,
    Plan,
    ReadState,
    Rows,
    chained,
)
from rewriter.pipeline.columnar.shapes import Declined
from rewriter.errors import InputError, VerificationError
from rewriter.text.files import AtomicFile
from rewriter.ir import Dialect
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


@dataclass(frozen=True)
class Scan:
    """What the marker needs to know about the whole file."""

    newline: str
    uses_parens: bool


def chunks(path: Path, size: int = CHUNK_BYTES, start: int = 0) -> Iterator[str]:
    """The file's text from byte ``start`` in pieces that end at a line break (the last piece may not)."""
    try:
        with path.open("rb") as handle:
            handle.seek(start)
            rest = b""
            while block := handle.read(size):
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
    ``head_options``, a program the lane declines near its start goes on
    through the lane after its head is rewritten by the whole-file pipeline
    with those options (:mod:`rewriter.pipeline.columnar.head`). ``parallel``
    runs the kinematics and the read-back checks of a program of several
    chunks in a worker process, beside the reading and spelling here: the
    same work, on two cores.
    """
    head = None
    for attempt in range(HEAD_ATTEMPTS + 1):
        try:
            return _rewrite_file(path, output, signature, tolerance, chunk_bytes, parallel, arcs, head)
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
                  chunk_bytes: int, parallel: bool, arcs: ArcMode, head: Head | None) -> Streamed:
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
        texts = chunks(path, chunk_bytes, start=0 if head is None else head.size)
        pieces = _rewritten(lane, stages, texts)
        first = True
        for text in pieces if head is None else itertools.chain([head.text], pieces):
            out.write((_with_marker(text, marker) if first else text).encode("latin-1"))
            first = False
        if not lane.changed and output is not None and output.resolve() == path.resolve():
            out.discard()  # in place and unchanged: leave the file alone
        elif not lane.changed:
            out.restart()  # an unchanged program carries no marker: the output is the input
            with path.open("rb") as original:
                shutil.copyfileobj(original, out)
    return Streamed(lane.changed, (() if head is None else head.warnings) + lane.tool.note(str(path), binding,
                                                                                        signature))


def _rewritten(lane: Lane, stages: Stages, texts: Iterator[str]) -> Iterator[str]:
    """Rewritten chunks in order, one chunk ahead: chunk i+1 is read while chunk i's kinematics run."""
    waiting: tuple[Pending, Future | None] | None = None
    checks: list[tuple[ReadState, Future]] = []
    for text in texts:
        pending = lane.read(text)
        ahead = (pending, None if pending.rows is None else stages.kinematics(pending.rows))
        if waiting is not None:
            yield _finish(lane, stages, *waiting, checks)
        waiting = ahead
    if waiting is not None:
        yield _finish(lane, stages, *waiting, checks)
    _settle(checks, 0, stages.checker.path)


def _finish(lane: Lane, stages: Stages, pending: Pending, corrected: Future | None,
            checks: list[tuple[ReadState, Future]]) -> str:
    start = None if lane.parse_only else lane.check_start(pending)
    text, plan = lane.spell(pending, None if corrected is None else corrected.result())
    if start is not None:
        checks.append((start, stages.check(text, plan, start)))
        _settle(checks, 3, stages.checker.path)
    return text


def _settle(checks: list[tuple[ReadState, Future]], keep: int, path: str) -> None:
    """Wait for the oldest checks (all but ``keep``); each must end where the next one began."""
    while len(checks) > max(keep, 1):
        (_, first), (start, _) = checks[0], checks[1]
        if not chained(first.result(), start):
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
