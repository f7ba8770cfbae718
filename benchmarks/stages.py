"""``rewriter`` command line with a timer on every stage, for the share of time per stage.

It wraps (never edits) the module-level functions that ``rewriter.rewrite.rewrite_text``
chains, by name, in the modules that call them, then runs ``rewriter.cli.main`` with the
given arguments. Because ``rewrite_text`` and ``_verify`` look those names up at call
time, every call goes through a wrapper; a wrapper costs two ``perf_counter`` calls per
stage per program, nothing per line. A stage that is called inside another one
(the re-parse inside ``_verify``) is booked to the outer stage too, and separately
as ``verify/<name>``, so the top-level shares add up without double counting.

Names that no longer exist are skipped, so the profile follows the pipeline as others
extend it. Usage (jobs 1 only: worker processes would not report back)::

    REWRITER_BENCH_STAGES=out.json .venv/bin/python benchmarks/stages.py rewrite FILE -s SIG -o OUT
"""

from __future__ import annotations

import functools
import json
import os
import sys
import time
from collections.abc import Callable
from typing import Any

_T0 = time.perf_counter()

#: (module, function names) to time; the order is the pipeline's.
STAGES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("rewriter.commands.rewrite", ("load_signature_cached", "read_program", "write_atomically")),
    ("rewriter.rewrite", ("parse_program", "_marker_edits", "binding_for", "track_program", "_issue_errors",
                          "plan_interiors", "_correct_all", "correct", "_limit_errors", "plan_edits",
                          "_line_length_errors", "apply_edits", "_verify", "_reports")),
)

_totals: dict[str, float] = {}
_calls: dict[str, int] = {}
_stack: list[str] = []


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


def install() -> list[str]:
    """Wrap every stage that exists; return the names wrapped."""
    import importlib

    wrapped = []
    for module_name, names in STAGES:
        module = importlib.import_module(module_name)
        for name in names:
            func = getattr(module, name, None)
            if callable(func):
                setattr(module, name, _timed(name, func))
                wrapped.append(name)
    return wrapped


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
        with open(out, "w", encoding="utf-8") as handle:
            json.dump({"exit_code": code, "import_seconds": imported, "run_seconds": run,
                       "stages": _totals, "calls": _calls, "wrapped": wrapped}, handle, indent=1)
    return code


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
