"""An independent judge for the ``grid`` model: the map interpolated from its definition.

Nothing here uses ``rewriter.robot.kinematics``: the multilinear interpolation is
written out again (cell search, weights), and signatures are written as TOML
text from plain arrays, so a test can hide a map that only it knows.
"""

from __future__ import annotations

import numpy as np


def _cell(lines: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cell index of each value (edge cells hold the ends) and the fraction across it."""
    index = np.clip(np.searchsorted(lines, values, side="right") - 1, 0, len(lines) - 2)
    return index, (values - lines[index]) / (lines[index + 1] - lines[index])


def bilinear(xs: np.ndarray, ys: np.ndarray, grid_yx: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The bilinear interpolation of ``grid_yx`` (indexed [y][x]) at points (x, y)."""
    g = np.asarray(grid_yx, dtype=float)
    i, tx = _cell(np.asarray(xs, float), np.asarray(x, float))
    j, ty = _cell(np.asarray(ys, float), np.asarray(y, float))
    return ((1 - tx) * (1 - ty) * g[j, i] + tx * (1 - ty) * g[j, i + 1]
            + (1 - tx) * ty * g[j + 1, i] + tx * ty * g[j + 1, i + 1])


def trilinear(xs, ys, zs, grid_zyx, x, y, z) -> np.ndarray:
    """Two bilinear interpolations ([y][x] slices at the z cell's ends), blended along z."""
    g = np.asarray(grid_zyx, dtype=float)
    k, tz = _cell(np.asarray(zs, float), np.asarray(z, float))
    below = np.array([bilinear(xs, ys, g[kk], xx, yy) for kk, xx, yy in zip(np.atleast_1d(k), np.atleast_1d(x),
                                                                           np.atleast_1d(y))])
    above = np.array([bilinear(xs, ys, g[kk + 1], xx, yy) for kk, xx, yy in zip(np.atleast_1d(k), np.atleast_1d(x),
                                                                               np.atleast_1d(y))])
    return (1 - tz) * below + tz * above


def toml_array(values) -> str:
    """A nested list of numbers as TOML."""
    if not isinstance(values, list | tuple | np.ndarray):
        return repr(float(values))
    return "[" + ", ".join(toml_array(v) for v in values) + "]"


def grid_signature(axes: int, map_lines: dict[str, object], travel: list[tuple[float, float]],
                   identified: str = "", serial: str = "TEST-GRID") -> str:
    """A ``grid`` signature in mm with the given ``[identified.map]`` entries and axis travels."""
    names = "xyz"[:axes]
    map_text = "\n".join(f"{key} = {toml_array(value)}" for key, value in map_lines.items())
    actuators = "".join(f'\n[[actuator]]\njoint = "{n}"\naxis = "{n.upper()}"\nlead = 5.0\ncounts_per_rev = 2000\n'
                        f"travel = [{lo!r}, {hi!r}]\n" for n, (lo, hi) in zip(names, travel))
    words = "".join(f'{n} = "{n.upper()}"\n' for n in names)
    return (f'schema = "rewriter-signature/1"\n[robot]\nserial = "{serial}"\nmodel = "grid"\nlength_unit = "mm"\n'
            f'angle_unit = "deg"\n[nominal]\n[identified]\n{identified}\n[identified.map]\n{map_text}\n{actuators}\n'
            f'[gcode]\n{words}space = "cartesian"\n')
