"""Quantising and spelling many numbers at once, exactly as :func:`rewriter.numbers.format_like` does.

Values are quantised to scaled integers with numpy (half-even, as
``Decimal(repr(value)).quantize``; the few values within rounding noise of
a tie go through :func:`rewriter.numbers.quantize` itself) and spelled with
one ``%`` format per count of decimals. Literals with an unusual spelling
(``+5``, ``.5``, ``1.``) are spelled by ``format_like``
itself: they are rare, and that keeps a single definition of the style rules.
"""

from __future__ import annotations

from itertools import repeat

import numpy as np

from rewriter.numbers import format_like, quantize

#: Commanded positions are compared as integers in units of 10^-SCALE_DECIMALS.
SCALE_DECIMALS = 9
_POW10 = 10.0 ** np.arange(SCALE_DECIMALS + 1)
_IPOW10 = 10 ** np.arange(SCALE_DECIMALS + 1, dtype=np.int64)
_UNUSUAL_START = ("+", ".", "-.")  # spelled by format_like itself (tokens never hold blanks)


class NotSpellable(ValueError):
    """A value the lane does not spell (not finite, or more decimals than it compares)."""


def decimals_of(texts: list[str]) -> np.ndarray:
    """Digits after the point of each literal (``10`` -> 0, ``1.50`` -> 2, ``1.`` -> 0)."""
    lengths = np.fromiter(map(len, texts), np.int64, len(texts))
    dots = np.fromiter(map(str.find, texts, repeat(".")), np.int64, len(texts))
    return np.where(dots >= 0, lengths - dots - 1, 0)


def quantize_scaled(values: np.ndarray, places: np.ndarray) -> np.ndarray:
    """``round(value * 10**places)`` half-even on the value's shortest decimal form, as int64."""
    if not np.all(np.isfinite(values)):
        raise NotSpellable("a value that is not finite")
    if np.any(places > SCALE_DECIMALS) or np.any(np.abs(values) >= 1e8):
        raise NotSpellable("a value with more digits than the lane compares exactly")
    scaled = values * _POW10[places]
    rounded = np.rint(scaled)
    fraction = scaled - np.floor(scaled)
    near_tie = np.abs(fraction - 0.5) < np.maximum(1e-6, 8 * np.spacing(np.abs(scaled)))
    out = rounded.astype(np.int64)
    for i in np.flatnonzero(near_tie):
        out[i] = int(quantize(float(values[i]), int(places[i])).scaleb(int(places[i])))
    return out


def spell(values: np.ndarray, texts: list[str], min_decimals: np.ndarray) -> tuple[list[str], np.ndarray]:
    """New literals for ``values`` in the style of ``texts``, and the values they spell.

    Returns the texts (a text is the original when its value is unchanged,
    like ``format_like``) and the spelled values as integers in units of
    ``10**-SCALE_DECIMALS``.
    """
    original_decimals = decimals_of(texts)
    places = np.maximum(original_decimals, min_decimals)
    q = quantize_scaled(values, places)
    original = np.rint(np.fromiter(map(float, texts), float, len(texts)) * _POW10[places]).astype(np.int64)
    out = list(texts)
    changed = np.flatnonzero(q != original)
    if len(changed):
        _spell_changed(out, q[changed], places[changed], original_decimals[changed], changed, values, texts)
    return out, q * _IPOW10[SCALE_DECIMALS - places]


def _spell_changed(out: list[str], q: np.ndarray, places: np.ndarray, keep: np.ndarray, where: np.ndarray,
                   values: np.ndarray, texts: list[str]) -> None:
    """Spell the changed values; trailing zeros go down to the original's decimals (``keep``)."""
    shown = places.copy()
    for t in range(1, int((places - keep).max(initial=0)) + 1):
        strip = (places - keep >= t) & (q % _IPOW10[t] == 0) & (shown == places - t + 1)
        shown -= strip
    floats = q / _POW10[places]
    for decimals in np.unique(shown):
        group = np.flatnonzero(shown == decimals)
        spelled = map(f"%.{decimals}f".__mod__, floats[group].tolist())
        for i, text in zip(where[group].tolist(), spelled):
            out[i] = text
    unusual = np.fromiter(map(str.startswith, (texts[i] for i in where), repeat(_UNUSUAL_START)), bool, len(where))
    trailing_dot = np.fromiter(map(str.endswith, (texts[i] for i in where), repeat(".")), bool, len(where))
    for k in np.flatnonzero(unusual | trailing_dot):
        i = int(where[k])
        out[i] = format_like(float(values[i]), texts[i], min_decimals=int(places[k]))


__all__ = ["SCALE_DECIMALS", "NotSpellable", "decimals_of", "quantize_scaled", "spell"]
