"""Galil constant expressions: the controller's left-to-right rule and its fixed-point numbers."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st
from independent import galil_constant

from rewriter.dialects.galil.expr import NotConstant, corrected_text, evaluate, whole_counts


@pytest.mark.parametrize(("text", "value"), [
    ("1+2*3", 9),  # the DMC reference's own example: no precedence
    ("1000+2*3", 3006),
    ("-25*125", -3125),
    ("(100+2)*3", 306),
    ("2*(3+4)", 14),
    ("2*-3", -6),
    ("-(5+1)*2", -12),
    ("10/4*2", 5),
    (" 7 - 2 ", 5),
    (".5*4", 2),
])
def test_left_to_right_with_parentheses(text, value):
    assert evaluate(text) == value == galil_constant(text)


@pytest.mark.parametrize(("text", "why"), [
    ("1000/3", "16 fraction bits"),
    ("2147483647+1", "32-bit range"),
    ("5/0", "divides by zero"),
    ("x+1", "is not a number"),
    ("(1+2", "not closed"),
    ("1+", "ends too early"),
    ("1 2", "unexpected '2'"),
])
def test_what_the_rewriter_will_not_evaluate(text, why):
    with pytest.raises(NotConstant, match=why):
        evaluate(text)


def test_a_position_must_be_a_whole_count():
    assert whole_counts("3/2*4") == 6
    with pytest.raises(NotConstant, match="not a whole count"):
        whole_counts("3/2")


_operand = st.one_of(st.integers(-9999, 9999).map(str), st.integers(1, 99).map(lambda n: f"({n}+{n}*2)"))


@given(st.lists(st.tuples(st.sampled_from("+-*"), _operand), max_size=5), _operand,
       st.integers(-100000, 100000))
def test_appending_the_correction_adds_it_to_any_expression(rest, first, correction):
    text = first + "".join(op + operand for op, operand in rest)
    try:
        value = evaluate(text)
    except NotConstant:
        return  # out of range: not written
    if abs(value + correction) >= 2**31:
        return
    assert evaluate(corrected_text(text, correction)) == value + correction
    assert galil_constant(corrected_text(text, correction)) == value + correction
