"""Writing a new value in the style of the literal it replaces.

A corrected number should look like its neighbours in the diff: the same
sign style (``+5``), the same leading-zero habit (``.5`` or ``0.5``), a
trailing dot kept (``1.``), and no more decimal places than the value needs
beyond the original's (``10`` becomes ``10.012``, never ``10.0120000``).
Quantisation to what the dialect can hold happens here too: Galil positions
are integer counts in a 32-bit range.
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass
from decimal import MAX_EMAX, MIN_EMIN, ROUND_HALF_EVEN, Context, Decimal

#: Galil numbers are 32.16 fixed point; positions are integer counts in this range
#: (DMC-4103 command reference, "Operators" and PA).
GALIL_MAX = 2_147_483_647
GALIL_MIN = -2_147_483_648

_LITERAL = re.compile(r"^(?P<sign>[+-]?)(?P<int>\d*)(?P<dot>\.?)(?P<frac>\d*)$")


@dataclass(frozen=True)
class NumberStyle:
    """How a decimal literal is spelled."""

    plus_sign: bool  # "+5"
    leading_zero: bool  # "0.5" rather than ".5" (True when the literal shows no choice)
    decimals: int  # digits after the point
    trailing_dot: bool  # "1." with no digits after the point


#: The style of an unsigned or minus-signed integer such as ``7`` or ``-136651``.
_PLAIN_INTEGER = NumberStyle(plus_sign=False, leading_zero=True, decimals=0, trailing_dot=False)


def style_of(text: str) -> NumberStyle:
    """The spelling style of a literal such as ``-0.25``, ``+.5``, ``10.`` or ``7``.

    Spaces inside a G-code number (``1 0.5``) are ignored for the style.
    """
    # Galil counts are integers, nearly all different: answer those without the cache.
    digits = text[1:] if text[:1] == "-" else text
    if digits.isascii() and digits.isdigit():
        return _PLAIN_INTEGER
    return _style_of(text)


@functools.lru_cache(maxsize=4096)  # CAM files repeat a few spellings millions of times
def _style_of(text: str) -> NumberStyle:
    match = _LITERAL.match(text.replace(" ", "").replace("\t", ""))
    if match is None:
        raise ValueError(f"not a decimal literal: {text!r}")
    integer_part, fraction = match["int"], match["frac"]
    return NumberStyle(
        plus_sign=match["sign"] == "+",
        leading_zero=integer_part != "" or not match["dot"],
        decimals=len(fraction),
        trailing_dot=bool(match["dot"]) and not fraction,
    )


#: Below this magnitude a float's own half-even rounding to an integer equals that of its
#: ``repr``: every ``k + 0.5`` there is a float, so the shortest decimal that reads back
#: as the value can never lie across one. (From 2**52 on, ``repr(2.0**60)`` is not exact.)
_EXACT_ROUNDING = 2.0**52
_NEGATIVE_ZERO = Decimal("-0")


def quantize(value: float, decimals: int) -> Decimal:
    """``value`` rounded half-even to ``decimals`` places, as an exact Decimal.

    The value is rounded as its shortest decimal ``repr``, so ``2.675`` is
    ``2.68`` at two places, as written, though its binary value is a little
    below 2.675. Integer counts (``decimals == 0``) take
    an exact shortcut through Python's ``round`` that gives the same Decimal,
    minus sign of a zero included.
    """
    value = float(value)  # numpy scalars repr as "np.float64(...)"
    if not math.isfinite(value):
        raise ValueError(f"cannot write {value!r} as a program number")
    if decimals == 0 and abs(value) < _EXACT_ROUNDING:
        whole = round(value)
        return Decimal(whole) if whole or math.copysign(1.0, value) > 0 else _NEGATIVE_ZERO
    exact = Decimal(repr(value))
    # A local context as precise as the result needs: the default's 28 digits would trap
    # (InvalidOperation) on a literal with many decimals or a count beyond 10**28.
    digits = max(exact.adjusted(), 0) + decimals + 2
    return exact.quantize(_quantum(decimals), rounding=ROUND_HALF_EVEN, context=_context(max(digits, 28)))


@functools.lru_cache(maxsize=64)
def _context(precision: int) -> Context:
    """A decimal context of ``precision`` digits that rounds half-even and traps nothing it cannot hold."""
    return Context(prec=precision, rounding=ROUND_HALF_EVEN, Emax=MAX_EMAX, Emin=MIN_EMIN)


@functools.cache
def _quantum(decimals: int) -> Decimal:
    """``10 ** -decimals`` as a Decimal exponent for ``Decimal.quantize``."""
    return Decimal(1).scaleb(-decimals)


def format_like(
    value: float, original: str, *, min_decimals: int = 0, integer: bool = False, pad_decimals: int | None = None
) -> str:
    """Write ``value`` in the style of ``original``.

    Parameters
    ----------
    value : float
        The new value, in the program's units.
    original : str
        The literal it replaces, as written.
    min_decimals : int
        Resolution the value needs (for G-code: 4 in mm, 5 in inch); the
        output has at least the original's decimals and at most this many
        more significant ones, trailing zeros beyond the original's dropped.
    integer : bool
        Quantise to an integer (Galil counts) while keeping the original's
        decimal places, so ``2.0`` stays ``3.0`` and ``2`` stays ``3``.

    pad_decimals : int, optional
        Keep at least this many decimals when dropping trailing zeros
        (default: the original's). ``--undo`` passes 0, so a value that was
        ``10`` before compensation is ``10`` again after it.

    Returns the original text unchanged when the quantised value equals the
    original's value, so an unchanged number never produces a noise diff.
    """
    style = style_of(original)
    places = style.decimals if integer else max(style.decimals, min_decimals)
    number = quantize(round(float(value)) if integer else value, places)
    if number == Decimal(original.replace(" ", "").replace("\t", "")):
        return original
    return _spell(number, style, style.decimals if pad_decimals is None else pad_decimals)


def _spell(number: Decimal, style: NumberStyle, pad: int) -> str:
    """Spell a quantised Decimal with the style's sign, zero and dot habits."""
    if number.is_zero():
        number = abs(number)  # never write "-0" for a value that rounded to zero
    text = f"{abs(number):f}"
    if "." in text:
        whole, fraction = text.split(".")
        fraction = fraction.rstrip("0").ljust(pad, "0")
    else:
        whole, fraction = text, ""
    if not style.leading_zero and whole == "0" and fraction:
        whole = ""
    body = f"{whole}.{fraction}" if fraction else (f"{whole}." if style.trailing_dot else whole)
    if number < 0:
        return f"-{body}"
    return f"+{body}" if style.plus_sign else body


def value_of(text: str) -> float:
    """The value of a decimal literal as the controller reads it (spaces ignored)."""
    return float(text.replace(" ", "").replace("\t", ""))
