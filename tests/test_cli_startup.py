"""Start-up: a run imports the one sub-command it names; help and mistakes still see every command.

Each check runs a fresh interpreter, since what matters is what a new process
has imported, not what this test session already holds.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

import pytest

from rewriter import cli

COMMANDS = ("parse", "rewrite", "simulate", "review", "signature", "identify", "accuracy", "sensitivity", "fit")


def imported_commands(argv: list[str]) -> list[str]:
    """The ``rewriter.cli.<command>`` modules a fresh process holds after building the parser for ``argv``."""
    code = ("import sys; from rewriter.cli import build_parser; build_parser(sys.argv[1:]); "
            f"print(sorted(n for n in {COMMANDS!r} if 'rewriter.cli.' + n in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, check=True)
    return eval(done.stdout)  # noqa: S307 - our own print of a list of names


def test_a_rewrite_imports_only_the_rewrite_command():
    assert imported_commands(["rewrite", "x.dmc", "-s", "sig.toml"]) == ["rewrite"]


def test_version_imports_no_command_at_all():
    assert imported_commands(["--version"]) == []


@pytest.mark.parametrize("argv", [["--help"], ["-h", "rewrite"], [], ["bogus"], ["--verbose", "rewrite"]],
                         ids=["help", "help-first", "none", "unknown", "unknown-flag-first"])
def test_help_and_mistakes_build_the_whole_parser(argv: list[str]):
    assert imported_commands(argv) == sorted(COMMANDS)


def subcommand_names(parser: argparse.ArgumentParser) -> list[str]:
    actions = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]  # noqa: SLF001 - argparse
    return list(actions[0].choices)


def test_without_argv_every_command_is_registered_in_order():
    assert subcommand_names(cli.build_parser()) == list(COMMANDS)


def test_top_level_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["--help"])
    assert exit_.value.code == 0
    listing = capsys.readouterr().out
    assert all(re.search(rf"^    {name}\b", listing, re.M) for name in COMMANDS)


def test_an_unknown_command_names_every_choice(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["rewrit"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'rewrit'" in err and all(repr(name) in err for name in COMMANDS)


def test_python_dash_m_rewriter_cli_runs_the_command_line():
    done = subprocess.run([sys.executable, "-m", "rewriter.cli", "--version"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip() == "rewriter 0.1.0"


PICK = Path(__file__).resolve().parents[1] / "examples" / "prexyt_pick.dmc"


def test_a_process_of_its_own_collects_less_often():
    code = ("import gc, sys; from rewriter.cli import main; sys.argv = ['rewriter', 'parse', sys.argv[1]]; "
            "code = main(); print(code, gc.get_threshold()[0], gc.get_freeze_count() > 0, file=sys.stderr)")
    done = subprocess.run([sys.executable, "-c", code, str(PICK)], capture_output=True, text=True, check=True)
    assert done.stderr.split() == ["0", "20000", "True"]


def test_a_caller_passing_argv_keeps_its_collector_settings(capsys):
    import gc

    before = gc.get_threshold()
    assert cli.main(["parse", str(PICK)]) == 0
    assert gc.get_threshold() == before
