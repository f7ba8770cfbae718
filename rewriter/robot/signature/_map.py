"""Reading and checking a ``grid`` signature's ``[identified.map]`` (and ``[nominal.map]``).

The table holds the grid lines ``x``, ``y`` and optionally ``z`` (strictly
increasing, at least two each) and the error arrays ``ex``, ``ey``, ``ez``
(at least one), indexed ``[y][x]`` on an ``x y`` grid and ``[z][y][x]`` on an
``x y z`` grid, in the signature's length unit. A bed height map is ``ez``
alone. Every problem is a :class:`~rewriter.errors.SignatureError` naming the
key (``identified.map.ez[2]``), like the rest of the loader.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from rewriter.errors import SignatureError
from rewriter.robot.kinematics._grid import AXES, COMPONENTS, ErrorMap

__all__ = ["read_map"]

#: Bounds no real survey leaves (the loader's ``MAX_LENGTH`` and ``MAX_TABLE_ERROR``, README "Signature files").
MAX_EXTENT = 100.0  # m
MAX_ERROR = 0.01  # m
#: More nodes than this is not a survey but a mistake (a 1000 x 1000 probe grid takes days).
MAX_NODES = 1_000_000


class _Reader(Protocol):
    """What the signature loader's reader provides (rewriter.robot.signature._schema._Reader)."""

    length_scale: float

    def fail(self, key: str, message: str) -> SignatureError: ...

    def table(self, value: Any, key: str) -> dict[str, Any]: ...

    def known_keys(self, table: Any, allowed: Any, key: str) -> None: ...

    def required(self, table: Any, name: str, key: str) -> Any: ...

    def number(self, value: Any, key: str) -> float: ...

    def numbers(self, value: Any, key: str, size: int | None = None) -> list[float]: ...


def read_map(reader: _Reader, value: Any, key: str, axes: int) -> ErrorMap:
    """The map table at ``key`` for a machine of ``axes`` axes, converted to SI.

    Parameters
    ----------
    reader : the signature loader's reader (file, units, error helpers)
    value : the TOML value of the ``map`` key
    key : its dotted name, e.g. ``identified.map``
    axes : 2 or 3, the model's axis count (``ez`` and ``z`` need 3)

    Returns
    -------
    ErrorMap
    """
    table = reader.table(value, key)
    reader.known_keys(table, (*AXES, *COMPONENTS), key)
    lines = [_grid_line(reader, reader.required(table, name, key), f"{key}.{name}") for name in AXES[:2]]
    if "z" in table:
        if axes < 3:
            raise reader.fail(f"{key}.z", "a 2-axis machine has no z: give an x y map (or use 3 actuators)")
        lines.append(_grid_line(reader, table["z"], f"{key}.z"))
    present = tuple(name for name in COMPONENTS if name in table)
    if not present:
        raise reader.fail(key, "gives no error: give at least one of ex, ey, ez")
    if "ez" in present and axes < 3:
        raise reader.fail(f"{key}.ez", "a 2-axis machine has no z error: use 3 actuators (x y z) for ez")
    shape = tuple(line.size for line in lines)
    if int(np.prod(shape)) > MAX_NODES:
        raise reader.fail(key, f"has {int(np.prod(shape))} nodes; at most {MAX_NODES} are read")
    errors = np.zeros(shape + (axes,))
    for name in present:
        nested = _nested(reader, table[name], f"{key}.{name}", lines)
        # The file is [z][y][x]; the interpolator's axes are x, y(, z).
        errors[..., COMPONENTS.index(name)] = np.transpose(nested, tuple(reversed(range(len(lines)))))
    peak = float(np.max(np.abs(errors)))
    # A site's positioning (GNSS without RTK, UWB) errs by metres, as its origin may (the loader's slack).
    largest = MAX_ERROR if reader.max_travel <= MAX_EXTENT else max(MAX_ERROR, reader.length_slack)
    if not peak <= largest:
        worst = next(n for n in present if np.max(np.abs(errors[..., COMPONENTS.index(n)])) == peak)
        raise reader.fail(f"{key}.{worst}", f"an error of {peak / reader.length_scale:g} is not a survey result "
                                            f"(at most {largest / reader.length_scale:g} in the length unit)")
    error_map = ErrorMap(tuple(lines), errors, present)
    _monotone(reader, error_map, key)
    return error_map


def _grid_line(reader: _Reader, value: Any, key: str) -> np.ndarray:
    """A strictly increasing line of at least 2 positions within the bounds, SI."""
    values = reader.numbers(value, key)
    if len(values) < 2:
        raise reader.fail(key, f"needs at least 2 grid lines, has {len(values)}")
    for i in range(1, len(values)):
        if not values[i] > values[i - 1]:
            raise reader.fail(key, f"must be strictly increasing: entry {i} ({values[i]:g}) <= "
                                   f"entry {i - 1} ({values[i - 1]:g})")
    line = np.array(values) * reader.length_scale
    extent = max(MAX_EXTENT, reader.max_travel)  # a [site] map spans the area a vehicle may travel
    if not max(abs(line[0]), abs(line[-1])) <= extent:
        raise reader.fail(key, f"reaches beyond any machine (at most {extent / reader.length_scale:g} "
                               "in the length unit)")
    return line


def _nested(reader: _Reader, value: Any, key: str, lines: list[np.ndarray]) -> np.ndarray:
    """A nested array ``[z][y][x]`` (or ``[y][x]``) whose sizes match the lines, SI."""
    names = AXES[: len(lines)]
    sizes = [line.size for line in lines]

    def read(item: Any, where: str, level: int) -> Any:
        axis = len(lines) - 1 - level  # the outermost index is the last axis (y, or z)
        if not isinstance(item, list):
            raise reader.fail(where, f"must be an array of {sizes[axis]} entries (one per {names[axis]} line), "
                                     f"not {type(item).__name__}")
        if len(item) != sizes[axis]:
            raise reader.fail(where, f"has {len(item)} entries, but there are {sizes[axis]} {names[axis]} lines "
                                     f"(the arrays are indexed {''.join(f'[{n}]' for n in reversed(names))})")
        if axis == 0:
            return [reader.number(v, f"{where}[{i}]") for i, v in enumerate(item)]
        return [read(v, f"{where}[{i}]", level + 1) for i, v in enumerate(item)]

    return np.array(read(value, key, 0)) * reader.length_scale


def _monotone(reader: _Reader, error_map: ErrorMap, key: str) -> None:
    """Refuse a map that folds: there, two commanded points reach one and the inverse is not unique."""
    dets = error_map.jacobian_determinants()
    if not np.all(dets > 0.0):
        raise reader.fail(key, f"folds over: somewhere the error falls faster than the position rises "
                               f"(det(I + de/dq) = {float(np.min(dets)):.3g} <= 0 at a cell corner), so two "
                               "commanded points would reach one place; the map cannot be inverted")
