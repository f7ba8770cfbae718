"""One-dimensional error lookup tables, linearly interpolated, and their exact inverse.

Both the lead-screw error tables of the drive layer and the position- and
angle-dependent error tables of the XYΘ stage (micropositioning paper §IV.B:
"lookup tables", "linear interpolation") are tables of this kind.

Outside the table the end values hold (``numpy.interp``'s behaviour): an error
measured at the last point is the best guess just past it, and extrapolating a
slope from two noisy end points would be worse. This is the convention of
LinuxCNC's screw-error compensation files as well.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Table", "readonly"]


def readonly(values: ArrayLike) -> NDArray[np.float64]:
    """A float64 copy of ``values`` that cannot be written to."""
    array = np.array(values, dtype=np.float64)
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class Table:
    """An error as a function of a position, by linear interpolation.

    Parameters
    ----------
    at : array, shape (m,)
        Strictly increasing positions (SI: m or rad), ``m >= 2``.
    error : array, shape (m,)
        The error at each position (SI: m or rad).
    """

    at: NDArray[np.float64]
    error: NDArray[np.float64]

    def __post_init__(self) -> None:
        object.__setattr__(self, "at", readonly(self.at))
        object.__setattr__(self, "error", readonly(self.error))
        if self.at.ndim != 1 or self.at.shape != self.error.shape or self.at.size < 2:
            raise ValueError("a table needs two 1-D arrays of equal length >= 2")
        if not np.all(np.diff(self.at) > 0):
            raise ValueError("table positions must be strictly increasing")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Table):
            return NotImplemented
        return bool(np.array_equal(self.at, other.at) and np.array_equal(self.error, other.error))

    def __hash__(self) -> int:
        return hash((self.at.tobytes(), self.error.tobytes()))

    def __call__(self, x: ArrayLike) -> NDArray[np.float64]:
        """The interpolated error at ``x`` (any shape), end values held outside."""
        return np.interp(x, self.at, self.error)

    def slopes(self) -> NDArray[np.float64]:
        """The slope of each segment, shape (m - 1,)."""
        return np.diff(self.error) / np.diff(self.at)

    def is_invertible_with(self, gain: float, sign: float) -> bool:
        """Whether ``g(x) = gain * x + sign * table(x)`` is strictly increasing."""
        return bool(gain > 0 and np.all(gain + sign * self.slopes() > 0))

    def invert_with(self, y: ArrayLike, gain: float, sign: float) -> NDArray[np.float64]:
        """Solve ``gain * x + sign * table(x) = y`` for ``x``, exactly.

        ``g`` is piecewise linear with the table's knots, so its inverse is the
        piecewise linear interpolation through the points ``(g(at_i), at_i)``;
        outside the table ``g`` has slope ``gain`` and the end error holds.
        The result is exact up to floating-point rounding (no iteration). The
        caller guarantees that ``g`` is strictly increasing
        (:meth:`is_invertible_with`); the signature loader checks it.

        Parameters
        ----------
        y : array, shape (...)
            Values of ``g`` (SI).
        gain, sign : float
            ``gain > 0``; ``sign`` is +1 or -1.

        Returns
        -------
        x : array, shape (...)
        """
        y = np.asarray(y, dtype=np.float64)
        knots = gain * self.at + sign * self.error
        x = np.interp(y, knots, self.at)
        below = (y - sign * self.error[0]) / gain
        above = (y - sign * self.error[-1]) / gain
        return np.where(y < knots[0], below, np.where(y > knots[-1], above, x))
