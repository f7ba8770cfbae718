"""Every real G-code program and every torture fixture parses and round-trips.

The corpus lives outside the repository (``../shared/corpus/gcode``); those
tests skip with a reason when it is absent. The fixtures in
``tests/data/roundtrip`` are ours and always run.
"""

from __future__ import annotations

import re
import time
from itertools import pairwise
from pathlib import Path

import pytest

from rewriter.text.edits import Edit, apply_edits
from rewriter.ir import Computed, EventKind, NumberLiteral, Program, Unresolvable
from rewriter.dialects.gcode.block import fast_block, lark_block
from rewriter.dialects.gcode.read import line_spans, parse_gcode
from rewriter.text.source import SourceText

GCODE_SUFFIXES = {".nc", ".ngc", ".gcode"}
CORPUS = Path(__file__).resolve().parents[1].parent / "shared" / "corpus" / "gcode"
FIXTURES = Path(__file__).resolve().parent / "data" / "roundtrip"
NO_CORPUS = f"the shared G-code corpus is not at {CORPUS}"
# A literal as LinuxCNC spells a number: sign, digits, one point, blanks inside.
LITERAL = re.compile(r"[+-]?[ \t]*(?:\d[\d \t]*(?:\.[\d \t]*)?|\.[\d \t]*\d)")


def _programs(folder: Path) -> list[Path]:
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.suffix.lower() in GCODE_SUFFIXES)


CORPUS_FILES = _programs(CORPUS)
FIXTURE_FILES = _programs(FIXTURES)
corpus_params = pytest.mark.parametrize(
    "path",
    CORPUS_FILES or [pytest.param(None, marks=pytest.mark.skip(reason=NO_CORPUS))],
    ids=lambda p: p.name if p else "no-corpus",
)

_PARSED: dict[Path, tuple[Program, float]] = {}


def parsed(path: Path) -> Program:
    """Parse once per test session; the corpus is 10 MB."""
    if path not in _PARSED:
        source = SourceText.from_bytes(path.read_bytes(), str(path))
        start = time.perf_counter()
        program = parse_gcode(source)
        _PARSED[path] = (program, time.perf_counter() - start)
    return _PARSED[path][0]


def literals(program: Program) -> list[NumberLiteral]:
    """Each literal once: a line that runs several times with the same values is a target per run."""
    found = {
        s.value.span: s.value
        for t in program.targets
        for s in t.slots
        if isinstance(s.value, NumberLiteral)
    }
    return list(found.values())


def assert_round_trip(program: Program) -> None:
    text = program.source.text
    found = literals(program)
    for literal in found:
        assert text[literal.span.start : literal.span.end] == literal.text
        assert LITERAL.fullmatch(literal.text), literal
        assert literal.value == float(literal.text.replace(" ", "").replace("\t", ""))
    spans = sorted(lit.span for lit in found)
    assert all(a.end <= b.start for a, b in pairwise(spans)), "literal spans overlap"
    # Identity edits change nothing; marking every literal and unmarking it
    # gives the bytes back, which shows each span is exactly its literal.
    assert (
        apply_edits(text, [Edit(lit.span, lit.text, lit.text) for lit in found]) == text
    )
    marked = apply_edits(
        text, [Edit(lit.span, lit.text, f"\x02{lit.text}\x03") for lit in found]
    )
    assert marked.count("\x02") == len(found)
    assert (
        marked.replace("\x02", "").replace("\x03", "").encode("latin-1")
        == program.source.to_bytes()
    )


def assert_lines_kept(program: Program) -> None:
    """Items sit on the line they say, and unparsed lines keep their whole text."""
    source = program.source
    for item in program.items:
        assert source.line_col(item.span.start)[0] == item.line
        assert item.span == source.line_span(item.line)
        if getattr(item, "kind", None) is EventKind.UNPARSED:
            assert item.text == source.line_text(item.line)
    unparsed = {e.line for e in program.events if e.kind is EventKind.UNPARSED}
    warned = {d.line for d in program.diagnostics if d.code.startswith("unparsed")}
    assert unparsed == warned


@corpus_params
def test_corpus_program_parses_and_round_trips(path: Path):
    program = parsed(path)
    assert_round_trip(program)
    assert_lines_kept(program)


@pytest.mark.parametrize("path", FIXTURE_FILES, ids=lambda p: p.name)
def test_fixture_parses_and_round_trips(path: Path):
    program = parse_gcode(SourceText.from_bytes(path.read_bytes(), str(path)))
    assert_round_trip(program)
    assert_lines_kept(program)


def test_fixtures_cover_the_line_break_cases():
    names = {p.name for p in FIXTURE_FILES}
    assert {
        "crlf.nc",
        "cr_only.nc",
        "cr_cr_lf.nc",
        "no_final_newline.nc",
        "empty.nc",
    } <= names
    crlf = parse_gcode(SourceText.from_bytes((FIXTURES / "cr_cr_lf.nc").read_bytes()))
    # \r\r\n is a CR line end and then a CRLF one: the G1 is on line 3.
    assert [t.line for t in crlf.targets] == [3]


def _sample(path: Path, text: str) -> list:
    spans = list(line_spans(text))
    if len(spans) <= 20_000:
        return spans
    # Big CAM files repeat a few shapes: the head, and every 11th line after it.
    return spans[:3_000] + spans[3_000::11]


@corpus_params
def test_fast_reader_agrees_with_lark_on_corpus_lines(path: Path):
    text = parsed(path).source.text
    checked = 0
    for span in _sample(path, text):
        fast = fast_block(text, span)
        if fast is not None:
            assert lark_block(text, span) == fast, text[span.start : span.end]
            checked += 1
    if path.stat().st_size <= 100_000:
        # Whole-program check: the fast path changes nothing in the result.
        lark_only = parse_gcode(parsed(path).source, fast_path=False)
        assert lark_only == parsed(path)


@pytest.mark.skipif(not CORPUS_FILES, reason=NO_CORPUS)
def test_resolved_and_unresolved_slot_counts_per_corpus_file(capsys):
    rows = []
    for path in CORPUS_FILES:
        program = parsed(path)
        slots = [s for t in program.targets for s in t.slots]
        resolved = sum(s.resolved for s in slots)
        for slot in slots:
            # A literal reads as a number; a computed or unresolved value does not,
            # except a polar word, which is a number that cannot be moved as such.
            if isinstance(slot.value, Computed) or (
                slot.value.reason is not Unresolvable.POLAR
                if not slot.resolved
                else False
            ):
                assert LITERAL.fullmatch(slot.value.text) is None, slot
            elif slot.resolved:
                assert LITERAL.fullmatch(slot.value.text) is not None, slot
        lines = program.source.line_count
        seconds = _PARSED[path][1]
        rows.append(
            (
                path.name,
                lines,
                len(program.targets),
                resolved,
                len(slots) - resolved,
                seconds,
            )
        )
    total_lines = sum(r[1] for r in rows)
    total_seconds = sum(r[5] for r in rows)
    with capsys.disabled():
        print(
            f"\n{'file':42s} {'lines':>7s} {'targets':>7s} {'resolved':>8s} {'unresolved':>10s}"
        )
        for name, lines, targets, resolved, unresolved, _ in rows:
            print(f"{name:42s} {lines:7d} {targets:7d} {resolved:8d} {unresolved:10d}")
        print(
            f"{total_lines} lines parsed in {total_seconds:.1f} s: {total_lines / total_seconds:,.0f} lines/s"
        )
    assert sum(r[4] for r in rows) > 0  # the corpus has expressions and parameters
