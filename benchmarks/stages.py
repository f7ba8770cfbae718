"""``rewriter`` command line with a timer on every stage, for the share of time per stage.

It wraps (never edits) the functions that the two rewriting paths chain, by name, in
the modules or classes that call them, then runs ``rewriter.cli.main`` with the given
arguments:

- the whole-file pipeline (``rewriter.pipeline.rewrite.rewrite_text``): module-level functions,
  looked up at call time in ``rewriter.pipeline.rewrite`` and ``rewriter.cli.rewrite``;
- the streaming columnar lane (``rewriter.pipeline.columnar``): ``scan`` in its stream module,
  the methods of ``Reader``, ``Tracker``, ``Lane``, ``Kinematics`` and ``Checker``
  (the wrapper is set on the class), and ``correct`` as ``rewriter.pipeline.columnar.lane``
  imported it (booked as ``lane.correct``). Both shapes of the lane are listed: one
  ``Lane.rewrite`` per chunk (``_compensate``, ``_verify``), and the pipelined one
  (``Lane.read``, ``Kinematics.run``, ``Lane.spell``, ``Checker.check``).

A wrapper costs two ``perf_counter`` calls per stage call, nothing per line; the lane
calls its stages once per ~1 MB chunk, so a few hundred times for a 35 MB file.

A stage that is called inside another one (the re-parse inside ``_verify``, the
re-read inside ``Lane._verify`` or ``Checker.check``, ``lane.correct`` inside
``Lane._compensate``) is booked to the outer stage too, and separately as
``<outer>/<name>``, so the top-level shares add up without double counting. Calls that
enclose several stages (``rewrite_file``, ``Lane.rewrite``, ``Lane.read``,
``Kinematics.run``, ``Lane.spell``) are *spans*, not stages: timed and counted apart
(``spans`` in the JSON), never on the nesting stack. ``rewrite_file`` also records
whether it returned or raised (``Declined``: the whole-file pipeline then ran).

When the lane runs its kinematics and read-back check in a forked worker process
(``rewriter.pipeline.columnar.stream.Stages``), the worker inherits the wrappers; its
initializer is wrapped too, so the worker starts from empty totals and writes them
when it exits, and they appear under ``worker`` in the JSON (time that overlaps the
main process's).

Names that do not exist are skipped, so the profile follows the pipelines as others
extend them. Usage (jobs 1 only: worker processes would not report back)::

    REWRITER_BENCH_STAGES=out.json .venv/bin/python benchmarks/stages.py rewrite FILE -s SIG -o OUT
"""

from __future__ import annotations

import functools
import importlib
import json
import os
import sys
import time
from collections.abc import Callable
from typing import Any

_T0 = time.perf_counter()

#: (module, function names) to time; the order is the pipeline's.
STAGES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("rewriter.cli.rewrite", ("load_signature_cached", "read_program", "write_atomically")),
    ("rewriter.pipeline.rewrite", ("parse_program", "_marker_edits", "binding_for", "track_program", "_issue_errors",
                          "plan_interiors", "_correct_all", "correct", "_limit_errors", "plan_edits",
                          "_line_length_errors", "apply_edits", "_verify", "_reports")),
)

#: The columnar lane's stages: (module, attribute path, booked name). An attribute path
#: ``Class.method`` is wrapped on the class; a bare name in the module's namespace.
LANE_STAGES: tuple[tuple[str, str, str], ...] = (
    ("rewriter.pipeline.columnar.stream", "scan", "scan"),
    ("rewriter.pipeline.columnar.lane", "Reader.read", "Reader.read"),
    ("rewriter.pipeline.columnar.lane", "Tracker.positions", "Tracker.positions"),
    ("rewriter.pipeline.columnar.lane", "Lane._compensate", "Lane._compensate"),
    ("rewriter.pipeline.columnar.lane", "Kinematics._correct", "Kinematics._correct"),
    ("rewriter.pipeline.columnar.lane", "correct", "lane.correct"),
    ("rewriter.pipeline.columnar.lane", "Lane._check_limits", "Lane._check_limits"),
    ("rewriter.pipeline.columnar.lane", "Kinematics._check_limits", "Kinematics._check_limits"),
    ("rewriter.pipeline.columnar.lane", "Lane._check_interiors", "Lane._check_interiors"),
    ("rewriter.pipeline.columnar.lane", "Kinematics._check_interiors", "Kinematics._check_interiors"),
    ("rewriter.pipeline.columnar.lane", "Lane._spell", "Lane._spell"),
    ("rewriter.pipeline.columnar.lane", "Lane._verify", "Lane._verify"),
    ("rewriter.pipeline.columnar.lane", "Checker.check", "Checker.check"),
)

#: Enclosing calls timed apart from the stages. ``rewrite_file`` is wrapped where the CLI
#: imports it from (``rewriter.pipeline.columnar``, at call time) and in its own module.
LANE_SPANS: tuple[tuple[str, str, str], ...] = (
    ("rewriter.pipeline.columnar", "rewrite_file", "rewrite_file"),
    ("rewriter.pipeline.columnar.stream", "rewrite_file", "rewrite_file"),
    ("rewriter.pipeline.columnar.lane", "Lane.rewrite", "Lane.rewrite"),
    ("rewriter.pipeline.columnar.lane", "Lane.read", "Lane.read"),
    ("rewriter.pipeline.columnar.lane", "Kinematics.run", "Kinematics.run"),
    ("rewriter.pipeline.columnar.lane", "Lane.spell", "Lane.spell"),
)

#: The lane's worker initializer (module, name): wrapped so that a forked worker reports its own totals.
WORKER_START = ("rewriter.pipeline.columnar.stream", "_start_worker")

_totals: dict[str, float] = {}
_calls: dict[str, int] = {}
_stack: list[str] = []
_spans: dict[str, float] = {}
_span_calls: dict[str, int] = {}
_outcomes: list[str] = []  # per rewrite_file call: "returned" or "raised <Type>: <message>"


def _timed(name: str, func: Callable[..., Any]) -> Callable[..., Any]:
    """``func`` with its inclusive wall time added to ``_totals[name]`` (or ``outer/name`` when nested)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        key = f"{_stack[0]}/{name}" if _stack else name
        _stack.append(name)
        start = time.perf_counter()
        try:
            return func(*args, **kwargs)
        finally:
            _totals[key] = _totals.get(key, 0.0) + time.perf_counter() - start
            _calls[key] = _calls.get(key, 0) + 1
            _stack.pop()

    return wrapper


def _span(name: str, func: Callable[..., Any]) -> Callable[..., Any]:
    """``func`` timed into ``_spans[name]``, off the nesting stack (the stages inside stay top level)."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        outcome = "returned"
        try:
            return func(*args, **kwargs)
        except BaseException as error:
            outcome = f"raised {type(error).__name__}: {error}"
            raise
        finally:
            _spans[name] = _spans.get(name, 0.0) + time.perf_counter() - start
            _span_calls[name] = _span_calls.get(name, 0) + 1
            if name == "rewrite_file":
                _outcomes.append(outcome[:300])

    return wrapper


def _owner(module: Any, path: str) -> tuple[Any, str] | None:
    """The object that holds the last name of ``path`` (module or class), and that name."""
    *outer, name = path.split(".")
    holder = module
    for part in outer:
        holder = getattr(holder, part, None)
        if holder is None:
            return None
    return holder, name


def _wrap_lane(table: tuple[tuple[str, str, str], ...], how: Callable[[str, Callable[..., Any]], Callable[..., Any]],
               wrapped: list[str]) -> None:
    for module_name, path, booked in table:
        try:
            module = importlib.import_module(module_name)
        except ImportError:  # the lane is absent from this checkout
            continue
        owner = _owner(module, path)
        func = getattr(owner[0], owner[1], None) if owner else None
        if owner and callable(func):
            # Set on the class for a method: every instance looks it up there at call time.
            setattr(owner[0], owner[1], how(booked, func))
            if booked not in wrapped:
                wrapped.append(booked)


def _worker_start(func: Callable[..., Any]) -> Callable[..., Any]:
    """The worker's initializer, which also resets the totals the fork copied and dumps its own at exit."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from multiprocessing import util

        for table in (_totals, _calls, _spans, _span_calls):
            table.clear()
        _stack.clear()
        _outcomes.clear()
        out = os.environ.get("REWRITER_BENCH_STAGES")
        if out:
            # multiprocessing runs finalizers with an exit priority when a worker process ends normally
            util.Finalize(None, _dump_worker, args=(f"{out}.worker-{os.getpid()}",), exitpriority=10)
        return func(*args, **kwargs)

    return wrapper


def _dump_worker(path: str) -> None:
    with open(path, "w", encoding="utf-8") as handle:
        json.dump({"stages": _totals, "calls": _calls, "spans": _spans, "span_calls": _span_calls}, handle)


def _worker_totals(out: str) -> dict[str, Any] | None:
    """The totals the lane's worker processes wrote (merged, files removed), or None when none ran."""
    import glob

    merged: dict[str, Any] = {"stages": {}, "calls": {}, "spans": {}, "span_calls": {}, "processes": 0}
    for name in glob.glob(glob.escape(out) + ".worker-*"):
        with open(name, encoding="utf-8") as handle:
            data = json.load(handle)
        os.unlink(name)
        merged["processes"] += 1
        for table in ("stages", "calls", "spans", "span_calls"):
            for key, value in data[table].items():
                merged[table][key] = merged[table].get(key, 0) + value
    return merged if merged["processes"] else None


def install() -> list[str]:
    """Wrap every stage and span that exists; return the names wrapped."""
    wrapped = []
    for module_name, names in STAGES:
        module = importlib.import_module(module_name)
        for name in names:
            func = getattr(module, name, None)
            if callable(func):
                setattr(module, name, _timed(name, func))
                wrapped.append(name)
    _wrap_lane(LANE_STAGES, _timed, wrapped)
    _wrap_lane(LANE_SPANS, _span, wrapped)
    try:
        stream = importlib.import_module(WORKER_START[0])
    except ImportError:
        return wrapped
    start = getattr(stream, WORKER_START[1], None)
    if callable(start):
        setattr(stream, WORKER_START[1], _worker_start(start))
    return wrapped


def path_taken() -> str:
    """``lane`` when the columnar lane did the program's work, else ``whole-file``.

    The lane worked when it compensated or read a chunk outside its own verification
    (``Lane._compensate`` or ``Reader.read`` booked at top level) and ``rewrite_file``
    (when it was timed) did not decline: a ``Declined`` after some chunks means the
    whole-file pipeline redid the program. Any other exception out of
    ``rewrite_file`` ended the run inside the lane: ``lane (failed)``.
    """
    if any(o.startswith("raised Declined") for o in _outcomes):
        return "whole-file"
    if any(o.startswith("raised") for o in _outcomes):
        return "lane (failed)"
    worked = _calls.get("Lane._compensate", 0) > 0 or _calls.get("Reader.read", 0) > 0
    return "lane" if worked else "whole-file"


def main(argv: list[str]) -> int:
    """Run the CLI with timers; write the JSON profile to ``$REWRITER_BENCH_STAGES``."""
    wrapped = install()
    imported = time.perf_counter() - _T0
    from rewriter.cli import main as cli_main

    start = time.perf_counter()
    code = cli_main(argv)
    run = time.perf_counter() - start
    out = os.environ.get("REWRITER_BENCH_STAGES")
    if out:
        worker = _worker_totals(out)  # the lane shuts its worker down before rewrite_file returns
        with open(out, "w", encoding="utf-8") as handle:
            json.dump({"exit_code": code, "import_seconds": imported, "run_seconds": run, "path": path_taken(),
                       "stages": _totals, "calls": _calls, "spans": _spans, "span_calls": _span_calls,
                       "lane_outcomes": _outcomes, "wrapped": wrapped, "worker": worker}, handle, indent=1)
    return code


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
