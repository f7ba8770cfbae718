"""The ``rewriter`` command line: argument parsing, exit codes, nothing else.

Each sub-command lives in ``rewriter.cli.<name>`` and exposes
``register(subparsers)``, which adds its parser and sets ``func`` to a
function ``(args) -> int``. Only this module turns a :class:`RewriterError`
into a message on standard error; no traceback ever reaches the user.

Exit codes (documented in the README):

==== =====================================================================
0    success, or nothing to do
1    ``--check`` found programs that would change
2    usage error (bad arguments)
3    the signature file is invalid
4    ``identify``: the measurements cannot determine the parameters, or the fit failed
123  one or more programs failed (syntax, unresolved target, limits, I/O)
125  internal error in the rewriter (a bug: please report it)
==== =====================================================================
"""

from __future__ import annotations

import argparse
import gc
import importlib
import sys
from collections.abc import Sequence

from rewriter import __version__
from rewriter.errors import (  # noqa: F401 - re-exported: tests and callers take them from here
    EXIT_BAD_SIGNATURE,
    EXIT_CHECK_FINDINGS,
    EXIT_FAILED,
    EXIT_INTERNAL,
    EXIT_NOT_IDENTIFIABLE,
    EXIT_OK,
    EXIT_USAGE,
    RewriterError,
)

_COMMANDS = ("parse", "rewrite", "simulate", "review", "signature", "identify", "accuracy", "sensitivity", "fit")


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The top-level parser, with the sub-commands ``argv`` needs registered (all of them without ``argv``).

    Registering a sub-command imports its module and, with it, what the command
    runs on (numpy, the pipeline, the identification code): about a third of a
    second for all nine. A run names one command, so only that one is imported;
    ``--help``, a missing or unknown command get every command, so the listing and
    argparse's own messages are the same as with the full parser.
    """
    parser = argparse.ArgumentParser(
        prog="rewriter",
        description="Compensate robot and CNC programs for a calibrated robot's signature.",
    )
    parser.add_argument("--version", action="version", version=f"rewriter {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in _commands_for(argv):
        importlib.import_module(f"rewriter.cli.{name}").register(subparsers)
    return parser


def _commands_for(argv: Sequence[str] | None) -> tuple[str, ...]:
    """The sub-commands that parsing ``argv`` can reach, read the way argparse reads the top level.

    The top level takes only flags without values (``-h``, ``--version``), so
    the first word that is not a flag is the command; argparse acts on the flags
    before it in order, so ``--version`` first needs no command at all. Any other
    flag first (``-h``, an abbreviation, a mistake) gets every command: rare, and
    argparse then answers exactly as it always did.
    """
    if argv is None:
        return _COMMANDS
    for word in argv:
        if word == "--version":
            return ()
        if word.startswith("-"):
            return _COMMANDS
        return (word,) if word in _COMMANDS else _COMMANDS
    return _COMMANDS


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    words = sys.argv[1:] if argv is None else list(argv)
    args = build_parser(words).parse_args(words)
    if argv is None:  # a process of its own (the console script, python -m), not a caller's
        _collect_less()
    try:
        return int(args.func(args))
    except RewriterError as error:
        print(f"error: {error}", file=sys.stderr)
        return error.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except Exception as error:  # noqa: BLE001 - the last line of defence
        print(
            f"internal error: {type(error).__name__}: {error} (please report this)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


def _collect_less() -> None:
    """Tune the cyclic garbage collector for one short run of a command.

    A rewrite builds many small objects (parse trees, items, points) that
    reference counting frees; the collector's default young-generation pass,
    every 700 allocations, rescans them and, before ``freeze``, every module
    the imports made, for about a fifth of a 4,000-line Galil rewrite's time
    (measured whole-process, paired). The imports' objects live as long as the
    process, so they are frozen out of every scan, and the young generation is
    collected every 20,000 allocations; peak memory stays where it was.
    """
    gc.freeze()
    gc.set_threshold(20_000, 10, 10)
