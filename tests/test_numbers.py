"""New values are written in the style of the literal they replace."""

import numpy as np
import pytest

from rewriter.text.numbers import format_like, style_of, value_of


@pytest.mark.parametrize(
    "value, original, kwargs, expected",
    [
        # Galil counts: integers, original decimals kept, sign style kept.
        (1002.4, "1000", {"integer": True}, "1002"),
        (-49.6, "-50", {"integer": True}, "-50"),
        (-48.6, "-50", {"integer": True}, "-49"),
        (3.2, "2.0", {"integer": True}, "3.0"),
        (7.0, "+5", {"integer": True}, "+7"),
        (-0.4, "3", {"integer": True}, "0"),
        # G-code: at least min_decimals of resolution, trailing zeros beyond the original's dropped.
        (10.05, "10", {"min_decimals": 4}, "10.05"),
        (10.050049, "10", {"min_decimals": 4}, "10.05"),
        (10.0501, "10.000", {"min_decimals": 4}, "10.0501"),
        (10.05, "10.000", {"min_decimals": 4}, "10.050"),
        (0.5012, ".5", {"min_decimals": 4}, ".5012"),
        (-0.25, "-.5", {"min_decimals": 4}, "-.25"),
        (0.25, "0.5", {"min_decimals": 4}, "0.25"),
        (2.0, "1.", {"min_decimals": 4}, "2."),
        (2.125, "1.", {"min_decimals": 4}, "2.125"),
        (-0.00001, "0", {"min_decimals": 4}, "0"),
        (np.float64(1.5), "1", {"min_decimals": 4}, "1.5"),
    ],
)
def test_values_are_written_like_the_original(value, original, kwargs, expected):
    assert format_like(value, original, **kwargs) == expected


@pytest.mark.parametrize(
    "value, original, kwargs",
    [
        (10.00004, "10", {"min_decimals": 4}),  # no "10" -> "10.0000" noise
        (1000.3, "1000", {"integer": True}),
        (0.5, ".5", {"min_decimals": 4}),
        (-0.0, "-0", {"min_decimals": 4}),
        (12.5, "1 2.5", {"min_decimals": 4}),  # LinuxCNC reads spaces inside numbers
    ],
)
def test_unchanged_values_keep_the_original_bytes(value, original, kwargs):
    assert format_like(value, original, **kwargs) == original


def test_style_is_read_from_the_spelling():
    style = style_of("+.250")
    assert (style.plus_sign, style.leading_zero, style.decimals, style.trailing_dot) == (True, False, 3, False)
    assert style_of("7.").trailing_dot


def test_a_non_literal_is_refused():
    with pytest.raises(ValueError):
        style_of("#1")
    with pytest.raises(ValueError):
        format_like(float("nan"), "1")


def test_value_of_ignores_spaces_inside_numbers():
    assert value_of("1 0.5") == 10.5
    assert value_of("-\t.5") == -0.5
