"""The splice emitter changes exactly the planned spans and nothing else."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rewriter.text.edits import Edit, apply_edits
from rewriter.errors import InternalError
from rewriter.text.source import Span


def test_edits_apply_back_to_front_and_keep_everything_else():
    text = "PA 1000,,-50\r\nBG A\r\n"
    edits = [Edit(Span(3, 7), "1000", "1002"), Edit(Span(9, 12), "-50", "-49")]
    assert apply_edits(text, edits) == "PA 1002,,-49\r\nBG A\r\n"


def test_overlapping_edits_are_a_bug_not_a_choice():
    with pytest.raises(InternalError, match="overlapping"):
        apply_edits("X10Y20", [Edit(Span(1, 3), "10", "11"), Edit(Span(2, 3), "0", "1")])


def test_an_edit_must_find_its_old_text_at_its_span():
    with pytest.raises(InternalError, match="expected"):
        apply_edits("X10Y20", [Edit(Span(1, 3), "11", "12")])


def test_a_noop_edit_is_dropped_even_when_it_would_not_match():
    # A no-op edit never reaches the text, so it cannot change a byte.
    assert apply_edits("X10", [Edit(Span(1, 3), "10", "10")]) == "X10"


def test_an_insertion_has_an_empty_span():
    assert apply_edits("G1 X1\n", [Edit(Span(0, 0), "", "(marker)\n")]) == "(marker)\nG1 X1\n"


@st.composite
def text_and_edits(draw):
    text = draw(st.text(alphabet="0123456789 XY-.\r\n;(", min_size=1, max_size=60))
    cuts = sorted(set(draw(st.lists(st.integers(0, len(text)), max_size=10))))
    edits = []
    for start, end in zip(cuts[::2], cuts[1::2]):
        edits.append(Edit(Span(start, end), text[start:end], draw(st.text("0123456789-.", max_size=5))))
    return text, edits


@given(text_and_edits())
def test_random_edits_change_exactly_their_spans(case):
    text, edits = case
    out = apply_edits(text, edits)
    # Rebuild the expected output independently, front to back.
    expected, position = [], 0
    for edit in sorted(edits, key=lambda e: e.span):
        expected.append(text[position : edit.span.start])
        expected.append(edit.new_text)
        position = edit.span.end
    expected.append(text[position:])
    assert out == "".join(expected)
