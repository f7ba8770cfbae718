"""Measurement files: a CSV with a header, one row per measured pose, in the signature's units.

Columns (see the README): the model's joints as commanded, named as
``signature show`` names them (``rho1,rho2,rho3``; ``X,Y,theta``; ``x,y,z``),
and the measured pose as ``measured_`` + pose component (``measured_x``,
``measured_theta``). The prefix is on every measured column, so a pose
component that shares a joint's name (the gantry's ``x``, the stage's
``theta``) is never ambiguous. Lines starting with ``#`` and blank lines are
skipped. Every problem is a :class:`MeasurementError` at ``file:line:col``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rewriter.errors import InputError, LocatedError, Location

__all__ = ["MEASURED_PREFIX", "MeasurementError", "Table", "read_header", "read_table"]

MEASURED_PREFIX = "measured_"


class MeasurementError(LocatedError):
    """A measurement file that cannot be used, at the place where it goes wrong."""

    kind = "measurement error"


@dataclass(frozen=True)
class Table:
    """The numeric columns of a measurement file.

    Attributes
    ----------
    path : str
    columns : dict of str to array, shape (k,)
        Values as written (the signature's units), per column present.
    lines : array of int, shape (k,)
        The 1-based line of each row in the file, for messages and reports.
    header_line, header_text : int, str
        Where the header is, for errors about the columns as a whole.
    """

    path: str
    columns: dict[str, NDArray[np.float64]]
    lines: NDArray[np.int64]
    header_line: int = 1
    header_text: str = ""

    def __len__(self) -> int:
        return int(self.lines.size)

    def stack(self, names: Sequence[str]) -> NDArray[np.float64]:
        """The named columns side by side, shape (k, len(names))."""
        return np.stack([self.columns[n] for n in names], axis=-1) if names else np.zeros((len(self), 0))

    def header_error(self, message: str, hint: str) -> MeasurementError:
        """An error located at the header line."""
        return MeasurementError(Location(self.path, self.header_line, 1, self.header_text), message, hint)


def read_header(path: str | Path) -> list[str]:
    """The column names of a measurement file's header (empty when it cannot be read: read_table says why)."""
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError):
        return []
    for line in lines:
        if line.strip() and not line.lstrip().startswith("#"):
            return [cell.strip() for cell in line.split(",")]
    return []


def read_table(path: str | Path, required: Sequence[str], optional: Sequence[str] = ()) -> Table:
    """Read a measurement CSV; every required column must be there, no column may be unknown."""
    name = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise InputError(f"{name}: cannot read: {error.strerror or error}") from None
    except UnicodeDecodeError:
        raise InputError(f"{name}: not a text file (UTF-8 CSV expected)") from None
    rows = [(number, line) for number, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith("#")]
    if not rows:
        raise InputError(f"{name}: no header line: expected the columns {','.join(required)}")
    header_line, header_text = rows[0]
    header = [cell.strip() for cell in header_text.split(",")]
    _check_header(name, header_line, header_text, header, required, optional)
    values = np.empty((len(rows) - 1, len(header)))
    for i, (number, line) in enumerate(rows[1:]):
        values[i] = _row(name, number, line, header)
    return Table(name, {column: values[:, j] for j, column in enumerate(header)},
                 np.array([n for n, _ in rows[1:]], dtype=np.int64), header_line, header_text)


def _check_header(path: str, number: int, text: str, header: list[str], required: Sequence[str],
                  optional: Sequence[str]) -> None:
    expected = f"expected the columns {','.join(required)}" + (
        f" (optional: {','.join(optional)})" if optional else "")
    for j, column in enumerate(header):
        where = Location(path, number, _column_start(text, j), text)
        if column not in required and column not in optional:
            raise MeasurementError(where, f"unknown column {column!r}", expected)
        if column in header[:j]:
            raise MeasurementError(where, f"column {column!r} appears twice", expected)
    missing = [c for c in required if c not in header]
    if missing:
        raise MeasurementError(Location(path, number, 1, text), f"missing column(s) {', '.join(missing)}", expected)


def _row(path: str, number: int, text: str, header: list[str]) -> list[float]:
    cells = text.split(",")
    if len(cells) != len(header):
        raise MeasurementError(Location(path, number, 1, text),
                               f"has {len(cells)} fields, the header has {len(header)}",
                               "one number per column on every row")
    values = []
    for j, cell in enumerate(cells):
        where = Location(path, number, _column_start(text, j), text)
        try:
            value = float(cell)
        except ValueError:
            raise MeasurementError(where, f"column {header[j]}: {cell.strip()!r} is not a number",
                                   "write a plain decimal number") from None
        if not math.isfinite(value):
            raise MeasurementError(where, f"column {header[j]}: {cell.strip()} is not a finite number",
                                   "remove the row or measure the pose again")
        values.append(value)
    return values


def _column_start(text: str, index: int) -> int:
    """1-based character column where field ``index`` starts (after its leading blanks)."""
    start = sum(len(cell) + 1 for cell in text.split(",")[:index])
    cell = text.split(",")[index] if index < len(text.split(",")) else ""
    return start + (len(cell) - len(cell.lstrip())) + 1
