"""Tables for a person at a terminal, plain text for everything else.

On a terminal (and without ``-q``) a table is drawn with rich, the way Python
tools' users expect; piped, redirected or quiet, the command prints the
plain fixed-width text it always has, which scripts and tests can rely on.
rich is imported only when a table is drawn on a terminal, and when it is
not installed the plain text is printed there too.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import TextIO


def wants_rich(stream: TextIO, quiet: bool = False) -> bool:
    """True when ``stream`` is a terminal, output is not quiet, and rich can be imported."""
    if quiet or not _is_terminal(stream):
        return False
    try:
        import rich  # noqa: F401
    except ImportError:
        return False
    return True


def _is_terminal(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # a closed or foreign stream
        return False


def print_table(title: str, header: Sequence[str], rows: Sequence[Sequence[str]], footer: Sequence[str] = (),
                right: Sequence[bool] | None = None, stream: TextIO | None = None) -> None:
    """Draw one table with rich: ``rows`` of already formatted cells, ``footer`` lines below it."""
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    # Text, not strings: "[mm]" in a header is a unit, not rich markup.
    console = Console(file=stream or sys.stdout, highlight=False)
    table = Table(title=Text(title), title_justify="left", header_style="bold")
    for index, name in enumerate(header):
        table.add_column(Text(name), justify="right" if right is None or right[index] else "left", no_wrap=True)
    for row in rows:
        table.add_row(*(Text(cell) for cell in row))
    console.print(table)
    for line in footer:
        console.print(line, markup=False)
