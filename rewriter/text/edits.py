"""Splicing new number text into the original program text.

The output is never regenerated from a tree: it is the original text with
some spans replaced, applied from the end backwards so earlier offsets stay
valid (pyupgrade's ``reversed_enumerate``). Every byte outside an edit's span
is therefore unchanged by construction, whatever the grammar captured.
"""

from __future__ import annotations

import bisect
import itertools
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from rewriter.errors import InternalError
from rewriter.text.source import Span


@dataclass(frozen=True)
class Edit:
    """Replace ``old_text``, which stands at ``span``, with ``new_text``."""

    span: Span
    old_text: str
    new_text: str

    def __post_init__(self) -> None:
        if len(self.old_text) != len(self.span):
            raise InternalError(
                f"edit at {self.span.start}: old text {self.old_text!r} "
                f"does not fit its span of {len(self.span)} characters"
            )

    @property
    def is_noop(self) -> bool:
        """True when the edit would not change a byte."""
        return self.old_text == self.new_text


def merged_insertions(edits: Iterable[Edit]) -> list[Edit]:
    """``edits`` with the insertions at one offset made one, their texts in order (words appended to a
    line by two planners: an expression's added words and a P word)."""
    merged: list[Edit] = []
    at: dict[int, int] = {}  # offset -> index in merged of the insertion there
    for edit in edits:
        if edit.span.start != edit.span.end or edit.old_text:
            merged.append(edit)
        elif edit.span.start in at:
            first = merged[at[edit.span.start]]
            merged[at[edit.span.start]] = Edit(first.span, "", first.new_text + edit.new_text)
        else:
            at[edit.span.start] = len(merged)
            merged.append(edit)
    return merged


def effective_edits(edits: Iterable[Edit]) -> list[Edit]:
    """The edits that change something, sorted by position, checked for overlap.

    Raises :class:`InternalError` when two edits overlap: that is a planning
    bug, never something to resolve by picking one.
    """
    # Keyed by (start, end), Span's own order, as plain tuples: faster to compare than the dataclass.
    ordered = sorted((e for e in edits if e.old_text != e.new_text), key=lambda e: (e.span.start, e.span.end))
    for before, after in zip(ordered, ordered[1:]):
        if before.span.overlaps(after.span) or before.span == after.span:
            raise InternalError(f"overlapping edits at {before.span} and {after.span}")
    return ordered


def apply_edits(text: str, edits: Iterable[Edit]) -> str:
    """Return ``text`` with every edit applied.

    Each edit's ``old_text`` must be what stands at its span; an edit whose
    new text equals the old is dropped. Inserting (an empty span) is allowed,
    which is how a provenance marker line is added.
    """
    pieces: list[str] = []
    end = len(text)
    for edit in reversed(effective_edits(edits)):
        start, stop = edit.span.start, edit.span.end
        if stop > len(text) or text[start:stop] != edit.old_text:
            raise InternalError(
                f"edit at {start}: expected {edit.old_text!r}, found {text[start:stop]!r}"
            )
        pieces.append(text[stop:end])
        pieces.append(edit.new_text)
        end = start
    pieces.append(text[:end])
    return "".join(reversed(pieces))


def offset_after(edits: list[Edit]) -> Callable[[int], int]:
    """Where an offset of the source (outside every edit) is in the text ``edits`` make of it: shifted by
    what the edits that end before it add. ``edits`` sorted and not overlapping (:func:`effective_edits`),
    so their ends are sorted too."""
    ends = [e.span.end for e in edits]
    shifts = list(itertools.accumulate((len(e.new_text) - len(e.old_text) for e in edits), initial=0))
    return lambda offset: offset + shifts[bisect.bisect_right(ends, offset)]
