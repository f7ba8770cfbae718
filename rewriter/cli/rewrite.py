"""``rewriter rewrite``: compensated, controller-ready programs."""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import sys
import tempfile
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from rewriter.cli._common import (
    add_unresolved_argument,
    add_dialect_argument,
    add_path_arguments,
    add_signature_arguments,
    dialect_of,
    internal_errors_name,
    load_signature_cached,
    max_deviation,
    signature_path,
)
from rewriter.errors import EXIT_FAILED, EXIT_INTERNAL, InputError, RewriterError, UsageError
from rewriter.dialects import names_a_program
from rewriter.text.files import default_output, discover, read_program, write_atomically
from rewriter.ir import Dialect
from rewriter.pipeline.report import (
    FileOutcome,
    Status,
    Summary,
    failed,
    reports_json,
    target_report,
    unified_diff,
)
from rewriter.pipeline.rewrite import GALIL_LINE_LENGTH, RewriteOptions, rewrite_text
from rewriter.robot.signature import Signature
from rewriter.text.source import SourceText

_PROGRESS_MIN = 5  # show a progress line on a terminal for batches at least this long


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "rewrite", help="compensate programs for a robot's signature",
        description="Rewrite programs so the identified robot lands on their intended targets.")
    parser.add_argument("programs", nargs="+", metavar="PROGRAM",
                        help="program files or folders (searched recursively by extension); - for stdin")
    add_signature_arguments(parser)
    parser.add_argument("-o", "--output", metavar="OUT",
                        help="output file (one program) or folder (mirrors the input tree)")
    parser.add_argument("--in-place", action="store_true", help="replace each input, atomically")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--check", action="store_true", help="write nothing; exit 1 if a program would change")
    mode.add_argument("--diff", action="store_true", help="print unified diffs; write nothing")
    parser.add_argument("--report", metavar="FILE.json", help="per-target landing errors as JSON")
    parser.add_argument("--undo", action="store_true", help="turn a compensated program back into its nominal form")
    parser.add_argument("--force", action="store_true", help="rewrite a program that is already compensated")
    add_unresolved_argument(parser)
    parser.add_argument("--line-length", type=int, default=GALIL_LINE_LENGTH, metavar="N",
                        help=f"Galil controller line length (default {GALIL_LINE_LENGTH})")
    add_path_arguments(parser)
    parser.add_argument("-j", "--jobs", type=int, default=1, metavar="N", help="programs processed in parallel")
    parser.add_argument("-q", "--quiet", action="store_true", help="only errors and the summary")
    add_dialect_argument(parser)
    parser.set_defaults(func=run)


@dataclass(frozen=True)
class Job:
    """One program to rewrite, and everything a worker process needs for it."""

    path: str
    output: str | None  # None: write nothing (--check, --diff, or standard output)
    signature: str
    dialect: str | None
    options: RewriteOptions
    diff: bool
    report: bool
    lane_worker: bool = False  # the streaming lane may use a second process (no other jobs run in parallel)


def run(args: argparse.Namespace) -> int:
    signature = signature_path(args)
    loaded = load_signature_cached(signature)  # a bad signature fails once, before any program
    options = RewriteOptions(unresolved=args.unresolved, force=args.force, undo=args.undo,
                             line_length=args.line_length, max_deviation=max_deviation(args, loaded),
                             arcs=args.arcs, report=bool(args.report), start=args.start)
    if args.programs == ["-"]:
        return _run_stdio(args, signature, options)
    jobs = _jobs(args, signature, options)
    summary = Summary(check=args.check, quiet=args.quiet)
    reports = []
    for done, outcome in enumerate(_execute(jobs, args.jobs), start=1):
        summary.add(outcome)
        _print_outcome(args, outcome, done, len(jobs))
        if outcome.report is not None:
            reports.append({"path": outcome.path, "status": outcome.status.value, **outcome.report.to_json()})
    code = summary.return_code
    if args.report:
        try:
            write_atomically(Path(args.report), reports_json(signature, reports).encode())
        except RewriterError as error:  # the programs' outputs are written: say so, then fail
            print(f"error: {error}", file=sys.stderr)
            code = max(code, EXIT_FAILED)
    print(summary.line(), file=sys.stderr)
    return code


def _jobs(args: argparse.Namespace, signature: str, options: RewriteOptions) -> list[Job]:
    found = list(discover([Path(p) for p in args.programs], names_a_program))
    if not found:
        raise InputError("no programs found in " + " ".join(args.programs))
    serial = load_signature_cached(signature).serial
    several = len(found) > 1 or any(Path(p).is_dir() for p in args.programs)
    if args.output and args.in_place:
        raise InputError("-o and --in-place exclude each other")
    jobs = []
    for path, root in found:
        if args.check or args.diff:
            output = None
        elif args.in_place:
            output = str(path)
        elif args.output and several:
            output = str(Path(args.output) / path.relative_to(root))
        elif args.output:
            output = str(Path(args.output) / path.name) if Path(args.output).is_dir() else args.output
        else:
            output = str(default_output(path, serial))
        jobs.append(Job(str(path), output, signature, args.dialect, options, args.diff, bool(args.report),
                        lane_worker=args.jobs <= 1 and (os.cpu_count() or 1) > 1))
    if args.output:
        _refuse_outputs_over_inputs(jobs)
    _refuse_shared_outputs(jobs)
    return jobs


def _refuse_shared_outputs(jobs: list[Job]) -> None:
    """Two programs that would write one output (``a/p.ngc b/p.ngc -o dir``): the second would replace the first."""
    seen: dict[str, str] = {}
    for job in jobs:
        if job.output is None:
            continue
        key = os.path.normcase(os.path.realpath(job.output))
        if key in seen:
            raise UsageError(f"{seen[key]} and {job.path} would both be written to {job.output}; "
                             "rewrite them separately, or give -o a folder for a tree they share")
        seen[key] = job.path


def _refuse_outputs_over_inputs(jobs: list[Job]) -> None:
    """Only ``--in-place`` replaces an input: an ``-o`` that names one (``-o dir`` beside it) is refused.

    Inputs are compared as files (symbolic and hard links included), so no
    spelling of a path gets around it.
    """
    inputs = {}
    for job in jobs:
        identity = _file_identity(job.path)
        if identity is not None:
            inputs[identity] = job.path
    for job in jobs:
        if job.output is None:
            continue
        named = inputs.get(_file_identity(job.output))
        if named is not None:
            raise UsageError(f"the output {job.output} is the input {named}: rewriting into it would replace "
                             "the program; use --in-place to do that, or give -o another file or folder")


def _file_identity(path: str) -> tuple[int, int] | None:
    """(device, inode) of an existing file, following links; None when there is none."""
    try:
        status = os.stat(path)
    except OSError:
        return None
    return status.st_dev, status.st_ino


def _execute(jobs: list[Job], workers: int) -> Iterator[FileOutcome]:
    """Every job's outcome, in the jobs' order; never raises for a program (LibCST's runner)."""
    if workers <= 1 or len(jobs) <= 1:
        yield from map(process, jobs)
        return
    yield from _in_parallel(jobs, workers)


def _in_parallel(jobs: list[Job], workers: int) -> Iterator[FileOutcome]:
    """The jobs in a pool of processes; a worker that dies fails its own program and no other.

    When a worker dies (a signal, the out-of-memory killer), the pool fails
    every job it had not finished, without saying whose worker died. Those
    jobs are then run one at a time in a pool of one worker, where a death
    can only be the running job's: it is reported for that program, and the
    rest goes back to a full pool.
    """
    from concurrent.futures import ProcessPoolExecutor  # imported here: only batches pay for it
    from concurrent.futures.process import BrokenProcessPool

    outcomes: dict[int, FileOutcome] = {}
    pending = list(range(len(jobs)))
    emitted = 0
    while pending:
        broken: list[int] = []
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = [(i, pool.submit(process, jobs[i])) for i in pending]
            for i, future in futures:
                try:
                    outcomes[i] = future.result()
                except BrokenProcessPool:
                    broken.append(i)
                except Exception as error:  # noqa: BLE001 - e.g. an outcome that cannot be sent back
                    outcomes[i] = failed(jobs[i].path, error)
                while emitted in outcomes:
                    yield outcomes.pop(emitted)
                    emitted += 1
        pending = _isolate(jobs, broken, outcomes, BrokenProcessPool)
        while emitted in outcomes:
            yield outcomes.pop(emitted)
            emitted += 1


def _isolate(jobs: list[Job], broken: list[int], outcomes: dict[int, FileOutcome],
             broken_pool: type[Exception]) -> list[int]:
    """Run the jobs a broken pool left, one at a time, until one kills its worker.

    Returns the jobs after that one (for a full pool again), or [] when all ran.
    """
    from concurrent.futures import ProcessPoolExecutor

    for position, i in enumerate(broken):
        with ProcessPoolExecutor(max_workers=1) as single:
            try:
                outcomes[i] = single.submit(process, jobs[i]).result()
                continue
            except broken_pool:
                outcomes[i] = FileOutcome(jobs[i].path, Status.FAILED, exit_code=EXIT_INTERNAL, message=(
                    f"{jobs[i].path}: internal error: the worker process rewriting it died "
                    "(killed, or out of memory); nothing was written for this program"))
            except Exception as error:  # noqa: BLE001
                outcomes[i] = failed(jobs[i].path, error)
                continue
        return broken[position + 1:]
    return []


def process(job: Job) -> FileOutcome:
    """Rewrite one program and write its output; every failure becomes a value.

    A G-code program goes through the streaming columnar lane when it can
    (same output, memory independent of its length); the lane declines
    anything it does not reproduce, and the whole-file pipeline takes it.
    Any other exception is a bug of the rewriter: an internal error of this
    program (exit code 125), which never stops the batch.
    """
    try:
        return _process(job)
    except Exception as error:  # noqa: BLE001 - the batch goes on; the outcome names the file
        return failed(job.path, error)


def _process(job: Job) -> FileOutcome:
    try:
        signature = load_signature_cached(job.signature)
        streamed = _streamed(job, signature)
        if streamed is not None:
            return streamed
        source = SourceText.from_bytes(read_program(Path(job.path)), job.path)
        result = rewrite_text(source, dialect_of(job.path, job.dialect), signature, job.options)
        if job.output is not None and (result.changed or job.output != job.path):
            write_atomically(Path(job.output), result.text.encode("latin-1"))
    except RewriterError as error:
        return failed(job.path, error)
    report = None
    if job.report and result.binding is not None:
        report = target_report(signature, tuple(signature.kinematics.pose_names), result.targets,
                               (result.runtime_targets, result.runtime_rounding), result.cutter_gradient,
                               result.tool_length_gradient)
    return FileOutcome(
        job.path, Status.CHANGED if result.changed else Status.UNCHANGED, output=job.output or "",
        diff=unified_diff(job.path, source.text, result.text) if job.diff else "",
        warnings=result.warnings, report=report)


def _streamed(job: Job, signature: Signature) -> FileOutcome | None:
    """The outcome of rewriting through the columnar lane, or None when it declined.

    ``--diff`` streams into a temporary file and compares the two texts as the
    whole-file path does (the lane's output is that path's, byte for byte).
    """
    options = job.options
    if job.report or options.undo or dialect_of(job.path, job.dialect) is not Dialect.GCODE:
        return None
    if not Path(job.path).is_file() or (signature.is_identity and not options.identity_shortcut):
        return None  # the whole-file path reports unreadable inputs
    from rewriter.pipeline.columnar import (  # G-code only: Galil runs start faster without it
        Declined,
        rewrite_file,
    )
    with tempfile.TemporaryDirectory(prefix="rewriter-diff-") if job.diff else contextlib.nullcontext() as folder:
        output = Path(folder) / Path(job.path).name if job.diff else None if job.output is None else Path(job.output)
        try:
            streamed = rewrite_file(Path(job.path), output, signature, options.max_deviation,
                                    parallel=job.lane_worker, arcs=options.arcs, head_options=options)
        except Declined:
            return None
        diff = ""
        if job.diff and streamed.changed:
            before = SourceText.from_bytes(read_program(Path(job.path)), job.path).text
            diff = unified_diff(job.path, before, SourceText.from_bytes(output.read_bytes(), job.path).text)
    return FileOutcome(job.path, Status.CHANGED if streamed.changed else Status.UNCHANGED, output=job.output or "",
                       diff=diff, warnings=streamed.warnings)


def _print_warnings(args: argparse.Namespace, warnings: tuple[str, ...]) -> None:
    """A program's warnings (unless -q), in file order; a line in a loop says the same on every run: once, with
    how many."""
    if args.quiet:
        return
    for warning, times in sorted(Counter(warnings).items(), key=lambda item: _place(item[0])):
        print(warning if times == 1 else f"{warning} (on {times} runs of the line)", file=sys.stderr)


_PLACE = re.compile(r":(\d+):(\d+): ")


def _place(message: str) -> tuple[int, int]:
    """The line and column a ``path:line:col: ...`` message names (0, 0 for one that names none)."""
    found = _PLACE.search(message)
    return (int(found[1]), int(found[2])) if found else (0, 0)


def _print_outcome(args: argparse.Namespace, outcome: FileOutcome, done: int, total: int) -> None:
    if sys.stderr.isatty() and total >= _PROGRESS_MIN:
        print(f"\r\033[K[{done}/{total}] {outcome.path}", end="", file=sys.stderr, flush=True)
        if done == total:
            print(file=sys.stderr)
    _print_warnings(args, outcome.warnings)
    if outcome.status is Status.FAILED:
        print(f"error: {outcome.message}", file=sys.stderr)
    elif outcome.diff:
        sys.stdout.flush()
        sys.stdout.buffer.write(outcome.diff.encode("latin-1"))  # the file's own bytes
        sys.stdout.buffer.flush()
    elif not args.quiet and not args.check and outcome.output:
        print(f"{outcome.path} -> {outcome.output} ({outcome.status.value})", file=sys.stderr)
    elif args.check and outcome.status is Status.CHANGED and not args.quiet:
        print(f"would rewrite {outcome.path}", file=sys.stderr)


def _run_stdio(args: argparse.Namespace, signature: str, options: RewriteOptions) -> int:
    """Standard input to standard output: the rewriter as a LinuxCNC [FILTER] program."""
    data = sys.stdin.buffer.read()
    source = SourceText.from_bytes(data, "<stdin>")
    with internal_errors_name("<stdin>"):
        try:
            result = rewrite_text(source, dialect_of("-", args.dialect), load_signature_cached(signature), options)
        except RewriterError as error:
            _print_warnings(args, error.warnings)  # before the error, which the command line prints
            raise
    _print_warnings(args, result.warnings)
    if args.check:
        return 1 if result.changed else 0
    if args.diff:
        sys.stdout.buffer.write(unified_diff("<stdin>", source.text, result.text).encode("latin-1"))
        return 0
    sys.stdout.buffer.write(result.text.encode("latin-1"))
    sys.stdout.buffer.flush()
    return 0
