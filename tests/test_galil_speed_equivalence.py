"""The fast paths of a Galil rewrite agree with the plain ones they replace.

* Lines of one shape share a parse tree (``rewriter.dialects.galil.read``): that
  rests on the grammar treating all ten digits alike, checked here on the
  grammar's own terminal patterns, and is held to a full lark parse of every
  line on the corpus, on the corpus with its digits changed, and on fuzzed
  programs.
* A built parser is cached on disk (``rewriter.dialects.grammar``).
* Integer quantisation, plain-integer styles, the line-length count and the
  vectorised checks of ``rewriter.pipeline.rewrite`` against the general code.
"""

from __future__ import annotations

import math
import re
import re._constants as sre_c  # the parsed form of a pattern: what a regex can match, structurally
import re._parser as sre_parse
from decimal import ROUND_HALF_EVEN, Context, Decimal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rewriter.text.edits import Edit, apply_edits
from rewriter.text.numbers import _style_of, quantize, style_of
from rewriter.dialects import grammar as _grammar
from rewriter.dialects.galil import read as galil
from rewriter.dialects.galil.read import build_parser, parse_galil, shape_of
from rewriter.pipeline.rewrite import _line_lengths, rows_beyond_limits, _rows_close
from rewriter.text.source import SourceText, Span

CORPUS = Path(__file__).resolve().parents[1].parent / "shared" / "corpus" / "galil"
FILES = sorted(p for p in CORPUS.rglob("*") if p.is_file() and p.name != "SOURCES.md") if CORPUS.is_dir() else []
DIGITS = "0123456789"
# Every digit replaced by another one: same shape, other numbers, labels and comments.
OTHER_DIGITS = str.maketrans(DIGITS, "7308159246")


# ---- the grammar treats all digits alike ------------------------------------------


def _digits_matched(items: list[tuple[object, object]]) -> set[str]:
    """The digits a character class (the items of an ``IN`` node) matches."""
    negate = any(op is sre_c.NEGATE for op, _ in items)
    matched = set()
    for digit in DIGITS:
        hit = False
        for op, arg in items:
            if op is sre_c.LITERAL:
                hit |= arg == ord(digit)
            elif op is sre_c.RANGE:
                hit |= arg[0] <= ord(digit) <= arg[1]
            elif op is sre_c.CATEGORY:
                hit |= arg in (sre_c.CATEGORY_DIGIT, sre_c.CATEGORY_WORD, sre_c.CATEGORY_NOT_SPACE)
        if hit != negate:
            matched.add(digit)
    return matched


def _digit_biased_nodes(pattern: sre_parse.SubPattern) -> list[str]:
    """Nodes of a parsed regex that tell one digit from another (should be none)."""
    found = []
    for op, arg in pattern:
        if op in (sre_c.LITERAL, sre_c.NOT_LITERAL) and chr(arg) in DIGITS:
            found.append(f"{op} {chr(arg)!r}")
        elif op is sre_c.IN and _digits_matched(arg) not in (set(), set(DIGITS)):
            found.append(f"class matching only {''.join(sorted(_digits_matched(arg)))}")
        elif op is sre_c.BRANCH:
            for branch in arg[1]:
                found += _digit_biased_nodes(branch)
        elif op in (sre_c.MAX_REPEAT, sre_c.MIN_REPEAT, sre_c.POSSESSIVE_REPEAT):
            found += _digit_biased_nodes(arg[2])
        elif op is sre_c.SUBPATTERN:
            found += _digit_biased_nodes(arg[3])
        elif op in (sre_c.ASSERT, sre_c.ASSERT_NOT):
            found += _digit_biased_nodes(arg[1])
        elif op is sre_c.ATOMIC_GROUP:
            found += _digit_biased_nodes(arg)
        elif op in (sre_c.GROUPREF_EXISTS,):
            found += ["conditional group"]
    return found


def test_every_galil_terminal_treats_the_ten_digits_alike() -> None:
    """What lets lines of one shape share a tree: no terminal tells 3 from 7."""
    parser = build_parser()
    problems = {}
    for terminal in parser.terminals:
        biased = _digit_biased_nodes(sre_parse.parse(terminal.pattern.to_regexp()))
        if biased:
            problems[terminal.name] = biased
    assert problems == {}


def test_the_digit_check_would_see_a_biased_terminal() -> None:
    assert _digit_biased_nodes(sre_parse.parse(r"G[0-3]"))
    assert _digit_biased_nodes(sre_parse.parse(r"M30"))
    assert not _digit_biased_nodes(sre_parse.parse(r"\d+(?:\.\d*)?|[A-Za-z0-9_]+|[^\]\r\n]"))


@given(st.text(alphabet=st.characters(codec="latin-1", exclude_characters="\r\n"), max_size=40))
def test_whole_line_comments_run_to_the_line_end_whatever_they_say(body: str) -> None:
    """``shape_of`` blanks these bodies: each terminal must swallow any of them."""
    patterns = {t.name: re.compile(t.pattern.to_regexp()) for t in build_parser().terminals}
    for name, head in (("COMMENT", "'"), ("COMMENT", "//"), ("NO_STMT", "NO"), ("REM_LINE", "REM ")):
        assert patterns[name].fullmatch(head + body), (name, head + body)


def test_shape_keeps_length_and_blanks_digits_and_whole_line_comments() -> None:
    assert shape_of("PA 136651,-392287;BG ABC") == "PA 000000,-000000;BG ABC"
    assert shape_of("  'move 33: pick") == "  '0000000000000"
    assert shape_of("REM next 5") == "REM 000000"
    assert shape_of("REMARK=5") == "REMARK=0"  # an assignment, not a REM line
    assert shape_of("NO anything;PA 1") == "NO00000000000000"


# ---- shared trees give the same program as parsing every line ------------------------


def _both_ways(text: str, path: str = "<fuzz>") -> tuple[object, object]:
    source = SourceText(text, path)
    return parse_galil(source), parse_galil(source, share_trees=False)


@pytest.mark.skipif(not FILES, reason=f"the shared Galil corpus is not at {CORPUS}")
@pytest.mark.parametrize("path", FILES, ids=[str(p.relative_to(CORPUS)) for p in FILES])
def test_corpus_file_parses_the_same_with_shared_trees(path: Path) -> None:
    text = SourceText.from_bytes(path.read_bytes(), str(path)).text
    shared, plain = _both_ways(text, str(path))
    assert shared == plain
    # The same program with other digits now reuses the trees the first one left behind.
    shared, plain = _both_ways(text.translate(OTHER_DIGITS), str(path))
    assert shared == plain


_NUMBERS = st.sampled_from(["0", "7", "-12", "+3", ".5", "5.", "-0.25", "00012", "2147483647", "1.2.3", "- 4"])
_FRAGMENTS = st.sampled_from([
    "PA ", "PR ", "IP ", "LI ", "VP ", "CR ", "CD ", "DP ", "DE ", "PV", "PAX=", "PR~a=", "PAA=", "VPA=",
    "LM AB", "VM AB", "CM ABC", "LM XYZ", "BG A", "BGS", "AM", "LE", "VE", "JP#L1", "JS#SUB2(1,&v3)", "EN",
    "#L1", "#ST23", "IF(x1>5)", "ELSE", "ENDIF", "T1=5", "x2=3", "DC=100", "PA1=4", "MG \"v 12;\"", "MG {F4.2}",
    "_TPA", "@ABS[x9]", "${X1}", "$1F", "^a", "~a", "?", "*", "<", ">", "=", ",", ", ", ";", " ", "  ", "+", "-",
    "(", ")", "[", "]", "'note 33", "'x;PA 5,6", "REM 7 s", "NO 8;PA 1", "//c 9", "\\", "`",
])


@st.composite
def _lines(draw: st.DrawFn) -> str:
    parts = draw(st.lists(st.one_of(_FRAGMENTS, _NUMBERS), min_size=1, max_size=12))
    return "".join(parts)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_lines(), min_size=1, max_size=8), st.sampled_from(["\n", "\r\n", "\r"]))
def test_fuzzed_programs_parse_the_same_with_shared_trees(lines: list[str], newline: str) -> None:
    text = newline.join(lines)
    for variant in (text, text.translate(OTHER_DIGITS)):
        shared, plain = _both_ways(variant)
        assert shared == plain


def test_lines_of_one_shape_keep_their_own_numbers_labels_and_comments() -> None:
    text = "#ST1\nPA 1,2,3;BG A 'a 1\n#ST2\nPA 4,5,6;BG A 'a 2\nREM x 5\nREM y 6\n"
    # The two PA lines (and the two labels) have one shape, so one tree between them.
    assert galil._shape_tree(shape_of("PA 1,2,3;BG A 'a 1")) is galil._shape_tree(shape_of("PA 4,5,6;BG A 'a 2"))
    program = parse_galil(SourceText(text))
    labels = [item.command for item in program.items if getattr(item, "kind", None) and item.kind.value == "label"]
    assert labels == ["#ST1", "#ST2"]
    values = [slot.value.value for target in program.targets for slot in target.slots]
    assert values == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    first, second = text.index("PA 1,2,3"), text.index("PA 4,5,6")
    assert [target.span for target in program.targets] == [Span(first, first + 8), Span(second, second + 8)]


# ---- the on-disk parser cache -------------------------------------------------------


@pytest.fixture
def cache_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setenv(_grammar.CACHE_ENV, str(tmp_path))
    _grammar.lark_parser.cache_clear()
    yield tmp_path
    _grammar.lark_parser.cache_clear()


def test_a_built_parser_is_saved_and_loaded_back(cache_folder: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    line = "PA 136651,-392287,358664;BG ABC 'done"
    built = _grammar.lark_parser("galil.lark", start="line", lexer="contextual", propagate_positions=True,
                                 maybe_placeholders=True)
    files = list(cache_folder.iterdir())
    assert [f.suffix for f in files] == [".lark-cache"]
    _grammar.lark_parser.cache_clear()

    def no_build(*args: object) -> None:
        raise AssertionError("the parser should have come from the cache")

    monkeypatch.setattr(_grammar, "_build", no_build)
    loaded = _grammar.lark_parser("galil.lark", maybe_placeholders=True, propagate_positions=True,
                                  lexer="contextual", start="line")
    assert loaded is not built
    assert _positions(loaded.parse(line)) == _positions(built.parse(line))


def _positions(tree: object) -> list[tuple[str, int, int]]:
    """Every node's name and span: equal trees with equal positions give equal lists."""
    from lark import Token, Tree

    if isinstance(tree, Token):
        return [(tree.type, tree.start_pos, tree.end_pos)]
    if isinstance(tree, Tree):
        meta = tree.meta
        spans = [(str(tree.data), getattr(meta, "start_pos", -1), getattr(meta, "end_pos", -1))]
        return spans + [span for child in tree.children for span in _positions(child)]
    return [("None", -1, -1)]


def test_other_options_or_a_broken_cache_file_build_afresh(cache_folder: Path) -> None:
    first = _grammar.cache_path("galil.lark", {"start": "line"})
    assert first != _grammar.cache_path("galil.lark", {"start": "line", "propagate_positions": True})
    first.parent.mkdir(parents=True, exist_ok=True)
    first.write_bytes(b"not a pickle")
    parser = _grammar.lark_parser("galil.lark", start="line")
    assert parser.parse("PA 1,2") is not None
    assert _grammar._load(first) is not None  # rewritten with a good parser


def test_an_unwritable_cache_folder_only_costs_time(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("a file where the folder should be")
    monkeypatch.setenv(_grammar.CACHE_ENV, str(blocker / "sub"))
    _grammar.lark_parser.cache_clear()
    try:
        assert _grammar.lark_parser("galil.lark", start="line").parse("PA 1") is not None
    finally:
        _grammar.lark_parser.cache_clear()


# ---- numbers ------------------------------------------------------------------------


def _reference_quantize(value: float, decimals: int) -> Decimal:
    # As precise as any float needs (issue 14: no InvalidOperation beyond the default 28 digits).
    return Decimal(repr(float(value))).quantize(Decimal(1).scaleb(-decimals), rounding=ROUND_HALF_EVEN,
                                                context=Context(prec=400))


_HALVES = st.integers(-(2**53), 2**53).flatmap(
    lambda k: st.sampled_from([k + 0.5, math.nextafter(k + 0.5, math.inf), math.nextafter(k + 0.5, -math.inf)]))


@settings(max_examples=2000)
@given(st.one_of(st.floats(allow_nan=False, allow_infinity=False), _HALVES,
                 st.sampled_from([0.0, -0.0, -0.5, 0.5, -0.4, 2.0**52 - 0.5, 2.0**52, 2.0**60, -1e-300])))
def test_integer_quantize_is_the_decimal_rounding_of_the_repr(value: float) -> None:
    # str() shows the exponent and the sign of zero as well as the value.
    assert _outcome(quantize, value, 0) == _outcome(_reference_quantize, value, 0)


def _outcome(function: object, value: float, decimals: int) -> str:
    """``str`` of the result, or the exception's type."""
    try:
        return str(function(value, decimals))  # type: ignore[operator]
    except ArithmeticError as error:
        return type(error).__name__


@given(st.floats(-1e9, 1e9), st.integers(1, 8))
def test_quantize_with_decimals_is_unchanged(value: float, decimals: int) -> None:
    assert _outcome(quantize, value, decimals) == _outcome(_reference_quantize, value, decimals)


@given(st.from_regex(r"[+-]?\d{0,8}\.?\d{0,4}", fullmatch=True) | st.text(max_size=6))
def test_style_of_plain_integers_is_the_style_the_pattern_gives(text: str) -> None:
    try:
        expected = _style_of(text)
    except ValueError:
        with pytest.raises(ValueError):
            style_of(text)
        return
    assert style_of(text) == expected


# ---- rewrite checks: vectorised and counted against the general code -------------------


_ROWS = st.integers(1, 4).flatmap(lambda n: st.lists(
    st.tuples(st.lists(st.floats(-1e7, 1e7) | st.sampled_from([math.inf, -math.inf, math.nan]), min_size=n,
                       max_size=n),
              st.lists(st.floats(-1e7, 1e7) | st.sampled_from([math.inf, -math.inf]), min_size=n, max_size=n),
              st.lists(st.sampled_from([0.0, 1e-12, 5e-10, 1e-9, 2e-9, 1e-3]), min_size=n, max_size=n)),
    max_size=6))


@pytest.mark.filterwarnings("ignore:One of rtol or atol is not valid")  # np.allclose on an infinite row
@given(_ROWS)
def test_rows_close_is_allclose_row_by_row(rows: list[tuple[list[float], list[float], list[float]]]) -> None:
    read = [np.array(planned) + np.array(noise) * np.where(np.isfinite(planned), 1, 0) for _, planned, noise in rows]
    read = [np.where(np.isnan(np.array(r)), r, x) for (r, _, _), x in zip(rows, read)]  # keep NaNs that were drawn
    planned = [np.array(p) for _, p, _ in rows]
    expected = [bool(np.allclose(a, b, rtol=0, atol=1e-9 * max(1.0, np.abs(b).max()))) for a, b in zip(read, planned)]
    assert _rows_close(read, planned) == expected


class _Actuator:
    def __init__(self, travel: tuple[float, float]) -> None:
        self.travel = travel


class _Signature:
    def __init__(self, travels: list[tuple[float, float]]) -> None:
        self.actuators = [_Actuator(t) for t in travels]


@given(st.lists(st.tuples(st.booleans(), st.lists(st.sampled_from([-1.0, -1.0 - 1e-12, -1.0 - 1e-11, 0.0, 2.0,
                                                                   2.0 + 1e-11, math.nan, 3.0]),
                                                  min_size=2, max_size=2)), max_size=8))
def test_rows_beyond_limits_are_those_the_scalar_check_rejects(rows: list[tuple[bool, list[float]]]) -> None:
    signature = _Signature([(-1.0, 2.0), (0.0, 3.0)])
    converged = np.array([ok for ok, _ in rows], dtype=bool)
    joints = np.array([j for _, j in rows], dtype=float).reshape(len(rows), 2)
    expected = [i for i, (ok, js) in enumerate(rows)
                if not ok or any(not a.travel[0] - 1e-12 <= j <= a.travel[1] + 1e-12
                                 for a, j in zip(signature.actuators, js))]
    assert rows_beyond_limits(signature, converged, joints) == expected


@given(st.text(alphabet="PA 0123456789,;", max_size=30), st.data())
def test_counted_line_length_is_the_spliced_one(line: str, data: st.DataObject) -> None:
    text = f"#A\n{line}\nEN\n"
    source = SourceText(text)
    span = source.line_span(2)
    cuts = sorted(data.draw(st.lists(st.integers(span.start, span.end), max_size=6)))
    edits = []
    for start, end in zip(cuts[::2], cuts[1::2]):
        new = data.draw(st.sampled_from(["", "1", "-123456", ";LI 5,6", "\nPA 1", "\r\nX"]))
        edits.append(Edit(Span(start, end), text[start:end], new))
    edits = [e for e in edits if e.old_text != e.new_text]
    if any(a.span.end > b.span.start or a.span == b.span for a, b in zip(edits, edits[1:])):
        return  # overlapping: never planned
    shifted = [Edit(Span(e.span.start - span.start, e.span.end - span.start), e.old_text, e.new_text) for e in edits]
    spliced = apply_edits(text[span.start:span.end], shifted)
    assert _line_lengths(source, span, edits) == [len(p) for p in re.split(r"\r\n|\r|\n", spliced)]
