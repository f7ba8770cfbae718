"""Quantising and spelling many numbers at once, exactly as :func:`rewriter.text.numbers.format_like` does.

Values are quantised to scaled integers with numpy (half-even, as
``Decimal(repr(value)).quantize``; the few values within rounding noise of
a tie go through :func:`rewriter.text.numbers.quantize` itself) and spelled with
one ``%`` format per count of decimals. Literals with an unusual spelling
(``+5``, ``.5``, ``1.``) are spelled by ``format_like``
itself: they are rare, and that keeps a single definition of the style rules.
"""

from __future__ import annotations

from decimal import Decimal

import numpy as np

from rewriter.text.numbers import format_like, quantize

#: Commanded positions are compared as integers in units of 10^-SCALE_DECIMALS.
SCALE_DECIMALS = 9
_POW10 = 10.0 ** np.arange(SCALE_DECIMALS + 1)
_IPOW10 = 10 ** np.arange(SCALE_DECIMALS + 1, dtype=np.int64)


class NotSpellable(ValueError):
    """A value the lane does not spell (not finite, or more decimals than it compares)."""


def scaled_integers(values: tuple[Decimal, ...]) -> np.ndarray | None:
    """Exact decimals as the lane's scaled integers (units of 10**-SCALE_DECIMALS); None when one has more
    decimals than that (the lane cannot go on from it)."""
    scaled = [value.scaleb(SCALE_DECIMALS) for value in values]
    if any(value != value.to_integral_value() for value in scaled):
        return None
    return np.array([int(value) for value in scaled], dtype=np.int64)


def from_scaled(values: np.ndarray) -> tuple[Decimal, ...]:
    """The lane's scaled integers as exact decimals (the inverse of :func:`scaled_integers`)."""
    return tuple(Decimal(int(v)).scaleb(-SCALE_DECIMALS) for v in values)


def decimals_of(texts: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Digits after the point of each literal (``10`` -> 0, ``1.50`` -> 2, ``1.`` -> 0), and which
    literals have an unusual spelling (``+5``, ``.5``, ``-.5``, ``1.``).

    One pass over the joined bytes with numpy, not one Python call per literal.
    """
    if not texts:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
    joined = np.frombuffer(("\n".join(texts) + "\n").encode("latin-1"), dtype=np.uint8)
    ends = np.flatnonzero(joined == 10)  # one past each literal
    starts = np.concatenate([[0], ends[:-1] + 1])
    dots = np.flatnonzero(joined == 46)
    decimals = np.zeros(len(texts), dtype=np.int64)
    owner = np.searchsorted(ends, dots)  # the literal each point belongs to
    decimals[owner] = ends[owner] - dots - 1
    first, last = joined[starts], joined[ends - 1]
    second = joined[np.minimum(starts + 1, len(joined) - 1)]
    unusual = (first == 43) | (first == 46) | ((first == 45) & (second == 46)) | (last == 46)
    return decimals, unusual


def unspellable(values: np.ndarray, places: np.ndarray) -> np.ndarray:
    """Which values :func:`quantize_scaled` refuses at these places: not finite, too large, or more decimals
    than the lane compares exactly (a mask of the broadcast shape)."""
    return ~np.isfinite(values) | (np.abs(values) >= 1e8) | (places > SCALE_DECIMALS)


def quantize_scaled(values: np.ndarray, places: np.ndarray) -> np.ndarray:
    """``round(value * 10**places)`` half-even on the value's shortest decimal form, as int64."""
    if np.any(unspellable(values, places)):
        raise NotSpellable("a value that is not finite" if not np.all(np.isfinite(values)) else
                           "a value with more digits than the lane compares exactly")
    scaled = values * _POW10[places]
    rounded = np.rint(scaled)
    fraction = scaled - np.floor(scaled)
    near_tie = np.abs(fraction - 0.5) < np.maximum(1e-6, 8 * np.spacing(np.abs(scaled)))
    out = rounded.astype(np.int64)
    for i in np.flatnonzero(near_tie):
        out[i] = int(quantize(float(values[i]), int(places[i])).scaleb(int(places[i])))
    return out


def spell(values: np.ndarray, texts: list[str], min_decimals: np.ndarray,
          originals: np.ndarray | None = None) -> tuple[np.ndarray, list[str], np.ndarray]:
    """New literals for ``values`` in the style of ``texts``, and the values they spell.

    ``originals`` are the texts' values when the caller has read them already.

    Returns the indices of the literals whose value changes, their new texts
    (an unchanged value keeps its text, like ``format_like``), and every
    spelled value as an integer in units of ``10**-SCALE_DECIMALS``.
    """
    original_decimals, unusual = decimals_of(texts)
    places = np.maximum(original_decimals, min_decimals)
    q = quantize_scaled(values, places)
    if originals is None:
        originals = np.fromiter(map(float, texts), float, len(texts))
    original = np.rint(originals * _POW10[places]).astype(np.int64)
    changed = np.flatnonzero(q != original)
    spelled = _spell_changed(q[changed], places[changed], original_decimals[changed])
    for k in np.flatnonzero(unusual[changed]).tolist():
        i = int(changed[k])
        spelled[k] = format_like(float(values[i]), texts[i], min_decimals=int(places[i]))
    return changed, spelled, q * _IPOW10[SCALE_DECIMALS - places]


def _spell_changed(q: np.ndarray, places: np.ndarray, keep: np.ndarray) -> list[str]:
    """Spell changed values in the usual style; trailing zeros go down to the original's decimals (``keep``)."""
    shown = places.copy()
    for t in range(1, int((places - keep).max(initial=0)) + 1):
        strip = (places - keep >= t) & (q % _IPOW10[t] == 0) & (shown == places - t + 1)
        shown -= strip
    floats = q / _POW10[places]
    out = np.empty(len(q), dtype=object)
    for decimals in range(int(shown.min(initial=0)), int(shown.max(initial=-1)) + 1):
        group = np.flatnonzero(shown == decimals)
        if len(group):
            numbers = floats[group].tolist()  # one % over all of them: a third faster than one call each
            out[group] = (f"%.{decimals}f\n" * len(numbers) % tuple(numbers)).split("\n")[:-1]
    return out.tolist()


__all__ = ["SCALE_DECIMALS", "NotSpellable", "decimals_of", "quantize_scaled", "spell"]
