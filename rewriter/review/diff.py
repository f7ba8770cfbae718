"""The side-by-side diff of a program, built from the rewrite's edits rather than by comparing texts.

The rewrite already says which bytes changed (each :class:`~rewriter.text.edits.Edit`),
so the diff needs no line matching over the whole file: the lines an edit
touches form a *block*, and only the blocks the page shows are rebuilt. Each
edit's replaced and new characters become the *marks* of the two sides.

A CAM program changes nearly every line, so collapsing unchanged lines is not
enough to keep its page small: the view shows at most ``budget`` rows,
chosen first around the lines the reviewer should see (errors, warnings,
the largest corrections), then from the top of the file; every hidden run
becomes one gap row saying how many lines, and how many changed ones, it holds.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from rewriter.text.edits import Edit
from rewriter.text.source import LINE_BREAK, SourceText

#: Unchanged lines shown around a changed one.
CONTEXT = 2
#: Rows shown of one block (a line split into hundreds): its first and last rows around a gap row.
BLOCK_HEAD, BLOCK_TAIL = 40, 10


@dataclass(frozen=True)
class Marked:
    """Characters ``[start, end)`` of a rendered line that an edit replaced or wrote."""

    start: int
    end: int
    edit: int  # index of the edit in the view's edit list


@dataclass(frozen=True)
class Side:
    """One half of a row: a line number of its file, its text and its marks."""

    number: int
    text: str
    marks: tuple[Marked, ...] = ()


@dataclass(frozen=True)
class Row:
    """A row of the view: ``same``, ``changed``, ``added``, ``removed``, or ``gap`` (hidden lines)."""

    kind: str
    old: Side | None = None
    new: Side | None = None
    first: int = 0  # gap rows: the original lines first..last are hidden
    last: int = 0
    hidden_changed: int = 0  # gap rows: of those, lines the rewrite changed
    hidden_rows: int = 0  # gap rows inside a block: rewritten rows not shown

    @property
    def hidden(self) -> int:
        return self.last - self.first + 1 if self.kind == "gap" and not self.hidden_rows else 0


@dataclass(frozen=True)
class Block:
    """Original lines ``first..last`` that one or more edits touch, and those edits."""

    first: int
    last: int
    edits: tuple[int, ...]
    growth: int  # lines the rewritten block has beyond the original's


@dataclass
class DiffView:
    """The rows the page shows, and what it left out."""

    rows: list[Row]
    changed_lines: int
    hidden_changed: int  # changed lines in gaps because of the row budget
    hidden_unchanged: int
    budget: int
    edits: Sequence[Edit] = field(default_factory=tuple)


def build_view(source: SourceText, edits: Sequence[Edit], priority: Iterable[int] = (),
               budget: int = 2500) -> DiffView:
    """The side-by-side rows for ``source`` and its sorted, non-overlapping ``edits``.

    ``priority`` lists original line numbers to show first, most important first.
    """
    blocks = _blocks(source, edits)
    line_count = max(source.line_count, 1)
    changed = [0] * (line_count + 2)
    for block in blocks:
        for line in range(block.first, block.last + 1):
            changed[line] = 1
    intervals = _choose(blocks, list(priority), line_count, budget)
    rows = _rows(source, edits, blocks, intervals, changed, line_count)
    shown = {line for first, last in intervals for line in range(first, last + 1)}
    changed_total = sum(changed)
    hidden_changed = changed_total - sum(changed[line] for line in shown)
    return DiffView(rows, changed_total, hidden_changed, line_count - len(shown) - hidden_changed, budget, edits)


def _blocks(source: SourceText, edits: Sequence[Edit]) -> list[Block]:
    """Group edits by the original lines they touch; an edit across a line break joins its lines."""
    groups: list[list] = []  # [first, last, edit indices, growth]; lists: a CAM program has 10^5 of them
    for index, edit in enumerate(edits):
        first = source.line_col(edit.span.start)[0]
        last = first if len(edit.old_text) <= 1 or not _has_break(edit.old_text) else (
            source.line_col(edit.span.end - 1)[0])
        growth = _breaks(edit.new_text) - _breaks(edit.old_text)
        if groups and first <= groups[-1][1]:
            group = groups[-1]
            group[1] = max(group[1], last)
            group[2].append(index)
            group[3] += growth
        else:
            groups.append([first, last, [index], growth])
    return [Block(first, last, tuple(indices), growth) for first, last, indices, growth in groups]


def _has_break(text: str) -> bool:
    return "\n" in text or "\r" in text


def _breaks(text: str) -> int:
    return len(LINE_BREAK.findall(text)) if _has_break(text) else 0


def _choose(blocks: list[Block], priority: list[int], line_count: int, budget: int) -> list[tuple[int, int]]:
    """The original line intervals to show: priority lines first, then blocks in file order.

    The cost of an interval is the rows it adds to those already chosen, so
    neighbouring blocks that share their context are not counted twice.
    """
    firsts = [b.first for b in blocks]
    shown = bytearray(line_count + 2)
    chosen: list[tuple[int, int]] = []
    cost = 0

    def block_at(line: int) -> Block | None:
        i = bisect.bisect_right(firsts, line) - 1
        return blocks[i] if i >= 0 and blocks[i].first <= line <= blocks[i].last else None

    def take(first: int, last: int, extra_rows: int) -> bool:
        nonlocal cost
        low, high = max(1, first - CONTEXT), min(line_count, last + CONTEXT)
        rows = high - low + 1 - sum(shown[low:high + 1]) + (extra_rows if not shown[first] else 0)
        if cost + rows > budget and chosen:
            return False
        shown[low:high + 1] = b"\x01" * (high - low + 1)
        chosen.append((low, high))
        cost += rows
        return True

    for line in priority:
        block = block_at(line)
        if block is None:
            ok = take(line, line, 0)
        else:
            ok = take(block.first, block.last, _block_rows_cost(block) - (block.last - block.first + 1))
        if not ok:
            break
    for block in blocks:
        if not take(block.first, block.last, _block_rows_cost(block) - (block.last - block.first + 1)):
            break
    if not blocks and not chosen:
        chosen.append((1, min(line_count, budget)))  # nothing changed: the top of the file
    return _merge(chosen)


def _merge(intervals: list[tuple[int, int]]) -> list[tuple[int, int]]:
    merged: list[tuple[int, int]] = []
    for first, last in sorted(intervals):
        if merged and first <= merged[-1][1] + 1:
            merged[-1] = (merged[-1][0], max(merged[-1][1], last))
        else:
            merged.append((first, last))
    return merged


def _rows(source: SourceText, edits: Sequence[Edit], blocks: list[Block], intervals: list[tuple[int, int]],
          changed: list[int], line_count: int) -> list[Row]:
    firsts = [b.first for b in blocks]
    growth_before = [0]
    for block in blocks:
        growth_before.append(growth_before[-1] + block.growth)

    def new_number(line: int) -> int:
        """The rewritten line number of original line ``line`` (not inside a block that grows before it)."""
        return line + growth_before[bisect.bisect_left(firsts, line)]

    rows: list[Row] = []
    previous_end = 0
    for first, last in intervals:
        first = _block_start(blocks, firsts, first)
        if first <= previous_end:
            first = previous_end + 1
        if first > previous_end + 1:
            rows.append(_gap(changed, previous_end + 1, first - 1))
        line = first
        while line <= last:
            i = bisect.bisect_right(firsts, line) - 1
            if i >= 0 and blocks[i].first <= line <= blocks[i].last:
                block = blocks[i]
                rows += _capped(block_rows(source, edits, block, new_number(block.first)))
                line = block.last + 1
                last = max(last, block.last)
            else:
                text = source.line_text(line) if line <= source.line_count else ""
                rows.append(Row("same", Side(line, text), Side(new_number(line), text)))
                line += 1
        previous_end = max(previous_end, last)
    if previous_end < line_count:
        rows.append(_gap(changed, previous_end + 1, line_count))
    return rows


def _capped(rows: list[Row]) -> list[Row]:
    """A block's rows, with the middle of a very long one (a line split hundreds of times) elided."""
    if len(rows) <= BLOCK_HEAD + BLOCK_TAIL + 1:
        return rows
    hidden = rows[BLOCK_HEAD:-BLOCK_TAIL]
    return [*rows[:BLOCK_HEAD], Row("gap", hidden_rows=len(hidden)), *rows[-BLOCK_TAIL:]]


def _block_rows_cost(block: Block) -> int:
    return min(block.last - block.first + 1 + max(0, block.growth), BLOCK_HEAD + BLOCK_TAIL + 1)


def _block_start(blocks: list[Block], firsts: list[int], line: int) -> int:
    """Start an interval at the start of the block it falls inside, so no block is shown in part."""
    i = bisect.bisect_right(firsts, line) - 1
    return blocks[i].first if i >= 0 and blocks[i].first <= line <= blocks[i].last else line


def _gap(changed: list[int], first: int, last: int) -> Row:
    return Row("gap", first=first, last=last, hidden_changed=sum(changed[first:last + 1]))


def block_rows(source: SourceText, edits: Sequence[Edit], block: Block, new_first: int) -> list[Row]:
    """The rows of one block: old and new lines paired where a new line keeps an old line's characters."""
    start = source.line_span(block.first).start
    end = source.line_span(block.last).end
    old_text = source.text[start:end]
    new_parts: list[str] = []
    old_marks: list[tuple[int, int, int]] = []
    new_marks: list[tuple[int, int, int]] = []
    kept: list[tuple[int, int, int]] = []  # (new start, new end, old start): original characters kept
    cursor, length = start, 0
    for index in block.edits:
        edit = edits[index]
        if edit.span.start > cursor:
            kept.append((length, length + edit.span.start - cursor, cursor - start))
            new_parts.append(source.text[cursor:edit.span.start])
            length += edit.span.start - cursor
        old_marks.append((edit.span.start - start, edit.span.end - start, index))
        new_marks.append((length, length + len(edit.new_text), index))
        new_parts.append(edit.new_text)
        length += len(edit.new_text)
        cursor = edit.span.end
    if end > cursor:
        kept.append((length, length + end - cursor, cursor - start))
        new_parts.append(source.text[cursor:end])
    new_text = "".join(new_parts)
    old_lines = _split(old_text)
    new_lines = _split(new_text)
    pairs = _pair(old_lines, new_lines, kept)
    rows: list[Row] = []
    for old_index, new_index in pairs:
        old = None if old_index is None else _side(old_text, old_lines[old_index], block.first + old_index, old_marks)
        new = None if new_index is None else _side(new_text, new_lines[new_index], new_first + new_index, new_marks)
        kind = ("added" if old is None else "removed" if new is None
                else "same" if old.text == new.text else "changed")
        rows.append(Row(kind, old, new))
    return rows


def _split(text: str) -> list[tuple[int, int]]:
    """(start, end) of each line of ``text`` without its break; an empty text is one empty line."""
    spans, start = [], 0
    for match in LINE_BREAK.finditer(text):
        spans.append((start, match.start()))
        start = match.end()
    spans.append((start, len(text)))
    return spans


def _pair(old_lines: list[tuple[int, int]], new_lines: list[tuple[int, int]],
          kept: list[tuple[int, int, int]]) -> list[tuple[int | None, int | None]]:
    """Rows as (old line, new line) indices, in order.

    A new line holding kept characters of an old line is that line's
    partner (a marker or split lines added around it hold none). An old line
    with no partner, all of its characters replaced, takes the first new
    line without kept characters before the next partner, or stands alone.
    """
    partner: dict[int, int] = {}
    owner: list[int | None] = []
    for j, line in enumerate(new_lines):
        i = _old_line_of(line, old_lines, kept)
        if i is not None and i not in partner:
            partner[i] = j
            owner.append(i)
        else:
            owner.append(None)
    pending = [i for i in range(len(old_lines)) if i not in partner]
    rows: list[tuple[int | None, int | None]] = []
    for j, i in enumerate(owner):
        if i is not None:
            while pending and pending[0] < i:
                rows.append((pending.pop(0), None))
            rows.append((i, j))
            continue
        next_partnered = min((p for p, q in partner.items() if q > j), default=len(old_lines))
        rows.append((pending.pop(0), j) if pending and pending[0] < next_partnered else (None, j))
    rows += [(k, None) for k in pending]
    return rows


def _old_line_of(new_line: tuple[int, int], old_lines: list[tuple[int, int]],
                 kept: list[tuple[int, int, int]]) -> int | None:
    """The old line whose kept characters new line ``new_line`` holds, if any."""
    a, b = new_line
    for new_start, new_end, old_start in kept:
        lo, hi = max(new_start, a), min(new_end, b)
        empty_kept = a == b and (new_start < a < new_end or a == new_start == 0 < new_end)
        if lo < hi or empty_kept:
            offset = old_start + lo - new_start
            return next((i for i, (_, end) in enumerate(old_lines) if offset <= end), len(old_lines) - 1)
    return None


def _side(text: str, line: tuple[int, int], number: int, marks: list[tuple[int, int, int]]) -> Side:
    start, end = line
    inside = tuple(Marked(max(a, start) - start, min(b, end) - start, index)
                   for a, b, index in marks if max(a, start) < min(b, end))
    return Side(number, text[start:end], inside)


__all__ = ["Block", "DiffView", "Marked", "Row", "Side", "block_rows", "build_view"]
