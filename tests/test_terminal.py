"""``simulate`` draws a rich table on a terminal and prints its plain, stable text otherwise."""

from __future__ import annotations

import io
import re

import pytest
from review_pages import EXAMPLES, PREXYT

from rewriter.cli import main

pytest.importorskip("rich", reason="rich is not installed: pip install -e '.[review]'")

PROGRAM = str(EXAMPLES / "prexyt_pick.ngc")


class Terminal(io.StringIO):
    """Standard output as a terminal would be."""

    def isatty(self) -> bool:
        return True


def simulate_on(monkeypatch, stream: io.StringIO, *extra: str) -> str:
    monkeypatch.setattr("sys.stdout", stream)
    monkeypatch.setenv("COLUMNS", "240")
    assert main(["simulate", PROGRAM, "-s", PREXYT, *extra]) == 0
    return stream.getvalue()


def plain_rows(text: str) -> list[list[str]]:
    return [line.split() for line in text.splitlines() if re.match(r"\s*\d+:\d+ ", line)]


def test_piped_output_is_the_plain_table(monkeypatch):
    text = simulate_on(monkeypatch, io.StringIO())
    assert "┃" not in text and "\x1b[" not in text
    assert re.search(r"^target  command  x \[mm\]", text, re.M)
    assert len(plain_rows(text)) == 6


def test_a_terminal_gets_a_rich_table_with_the_same_cells(monkeypatch):
    plain = simulate_on(monkeypatch, io.StringIO())
    drawn = re.sub(r"\x1b\[[0-9;]*m", "", simulate_on(monkeypatch, Terminal()))
    assert "┃" in drawn and "x [mm]" in drawn and "theta [deg]" in drawn
    drawn_rows = [[c.strip() for c in line.strip("│ ").split("│")] for line in drawn.splitlines()
                  if re.match(r"│\s*\d+:\d+ ", line)]
    assert drawn_rows == plain_rows(plain)
    for line in plain.splitlines()[-4:]:  # the summary lines are the same text
        assert line in drawn


def test_quiet_on_a_terminal_is_plain(monkeypatch):
    plain = simulate_on(monkeypatch, io.StringIO())
    assert simulate_on(monkeypatch, Terminal(), "-q") == plain
