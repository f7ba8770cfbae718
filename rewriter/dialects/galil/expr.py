"""Galil constant expressions (``PRA=-25*125``, ``PA 1000+2*3``), evaluated as the controller does.

Galil evaluates strictly left to right with no operator precedence, and
parentheses group (DMC-4103 command reference, "(,)" and "*" entries;
reference section 1.5): ``1000+2*3`` is 3006. Numbers are fixed point, a
32-bit integer part and 16 fraction bits (reference 1.2), so the value is
computed exactly with fractions and refused where the controller would
have to round: a result or intermediate value that 1/65536 does not divide,
or one outside the 32-bit range. A position that is not a whole count is
refused too (how the controller rounds a target is not documented).

Because the last operation is applied last, appending ``+d`` or ``-d`` to
an expression adds ``d`` to its value whatever it contains; that is how a
compensated expression keeps the user's text (:func:`corrected_text`).
"""

from __future__ import annotations

import re
from decimal import Decimal, InvalidOperation
from fractions import Fraction

_TOKEN = re.compile(r"\s*(?:(\d+\.?\d*|\.\d+)|([-+*/()]))")
_FRACTION_BITS = 16
_LIMIT = 2**31
_OPERATIONS = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": lambda a, b: a * b,
    "/": lambda a, b: a / b,
}


class NotConstant(ValueError):
    """The text is not a constant expression the rewriter can evaluate exactly; the message says why."""


def evaluate(text: str) -> Fraction:
    """The value of a constant Galil expression, exactly; :class:`NotConstant` otherwise."""
    tokens = _tokens(text)
    value, at = _expression(tokens, 0)
    if at != len(tokens):
        raise NotConstant(f"unexpected {tokens[at]!r}")
    return value


def whole_counts(text: str) -> int:
    """The value of a constant expression that is a position in counts (a whole number)."""
    value = evaluate(text)
    if value.denominator != 1:
        raise NotConstant(f"its value {float(value):.6g} is not a whole count")
    return int(value)


def whole_count(text: str) -> bool:
    """Whether a literal is a whole number of counts, exactly (``1.00000000000000000001`` is not)."""
    if text.lstrip("+-").isdigit():  # the common case, decided without a Decimal: digits only are whole
        return True
    try:
        return Decimal(text.replace(" ", "")) % 1 == 0
    except InvalidOperation:
        return True  # not a plain decimal (hex, say): the parser judged it already


def corrected_text(text: str, correction: int) -> str:
    """``text`` with ``correction`` added by the controller's own last operation (``+d`` / ``-d``)."""
    if correction == 0:
        return text
    return f"{text}{'+' if correction > 0 else '-'}{abs(correction)}"


def _tokens(text: str) -> list[str]:
    tokens, at = [], 0
    text = text.rstrip()
    while at < len(text):
        match = _TOKEN.match(text, at)
        if match is None:
            raise NotConstant(f"{text[at:].strip()!r} is not a number or + - * / ( )")
        tokens.append(match.group(1) or match.group(2))
        at = match.end()
    return tokens


def _expression(tokens: list[str], at: int) -> tuple[Fraction, int]:
    """``operand (op operand)*``, applied left to right."""
    value, at = _operand(tokens, at)
    while at < len(tokens) and tokens[at] in _OPERATIONS:
        op = tokens[at]
        right, at = _operand(tokens, at + 1)
        if op == "/" and right == 0:
            raise NotConstant("it divides by zero")
        value = _fixed(_OPERATIONS[op](value, right))
    return value, at


def _operand(tokens: list[str], at: int) -> tuple[Fraction, int]:
    """``[sign] (number | '(' expression ')')``."""
    if at >= len(tokens):
        raise NotConstant("it ends too early")
    sign = 1
    if tokens[at] in "+-":
        sign = -1 if tokens[at] == "-" else 1
        at += 1
        if at >= len(tokens):
            raise NotConstant("it ends too early")
    if tokens[at] == "(":
        value, at = _expression(tokens, at + 1)
        if at >= len(tokens) or tokens[at] != ")":
            raise NotConstant("a parenthesis is not closed")
        return _fixed(sign * value), at + 1
    if tokens[at][0].isdigit() or tokens[at][0] == ".":
        return _fixed(sign * Fraction(tokens[at])), at + 1
    raise NotConstant(f"unexpected {tokens[at]!r}")


def _fixed(value: Fraction) -> Fraction:
    """``value`` if the controller's fixed-point numbers hold it exactly, else :class:`NotConstant`."""
    if (value * 2**_FRACTION_BITS).denominator != 1:
        raise NotConstant(f"{float(value):.10g} needs more than the controller's 16 fraction bits")
    if not -_LIMIT <= value < _LIMIT:
        raise NotConstant(f"{float(value):.10g} is outside the controller's 32-bit range")
    return value
