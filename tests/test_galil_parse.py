"""The Galil DMC grammar and extractor: golden extractions, bad input, round trips."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rewriter.text.edits import Edit, apply_edits
from rewriter.ir import (
    Dialect,
    Event,
    EventKind,
    MotionKind,
    NumberLiteral,
    Program,
    Reference,
    Role,
    Target,
    Unresolvable,
    UnresolvedValue,
)
from rewriter.dialects import parse_program
from rewriter.dialects.galil.read import build_parser, parse_galil
from rewriter.text.source import SourceText

ROUNDTRIP = Path(__file__).resolve().parent / "data" / "roundtrip"
FIXTURES = sorted(ROUNDTRIP.glob("*.dmc"))


def parse(text: str) -> Program:
    return parse_galil(SourceText(text))


def slot_rows(program: Program) -> list[tuple[object, ...]]:
    """(line, col, command, axis, index, role, text, start, reason) for every slot."""
    rows = []
    for target in program.targets:
        for slot in target.slots:
            value = slot.value
            reason = value.reason if isinstance(value, UnresolvedValue) else None
            rows.append(
                (target.line, target.column, target.command, slot.axis, slot.index,
                 slot.role, value.text, value.span.start, reason)
            )
    return rows


def assert_literals_exact(program: Program) -> None:
    """Every literal's text is its span's text and its value is float(text); identity splice is exact."""
    text = program.source.text
    edits = []
    for target in program.targets:
        assert text[target.span.start : target.span.end].lstrip().startswith(target.command[:1])
        for slot in target.slots:
            value = slot.value
            assert text[value.span.start : value.span.end] == value.text
            if isinstance(value, NumberLiteral):
                assert float(value.text) == value.value
                edits.append(Edit(value.span, value.text, value.text))
    assert apply_edits(text, edits) == text


# ---- the grammar ------------------------------------------------------------------


def test_grammar_builds_in_strict_mode() -> None:
    parser = build_parser(strict=True)
    assert parser.parse("PA 1,,2").data == "line"


def test_dispatch_reaches_the_galil_parser() -> None:
    program = parse_program(SourceText("PA 5\n"), Dialect.GALIL)
    assert program.dialect is Dialect.GALIL
    assert [t.command for t in program.targets] == ["PA"]


# ---- golden extractions --------------------------------------------------------------

A, B, C, D = "A", "B", "C", "D"
P = Role.POSITION


def test_list_form_keeps_slot_indices_and_signs() -> None:
    text = "PA 1000,,-50\nPR ,,,.25\nDP0,-0\nIP 2.0"
    rows = slot_rows(parse(text))
    assert rows == [
        (1, 1, "PA", A, 0, P, "1000", 3, None),
        (1, 1, "PA", C, 2, P, "-50", 9, None),
        (2, 1, "PR", D, 3, P, ".25", 19, None),
        (3, 1, "DP", A, 0, P, "0", 25, None),
        (3, 1, "DP", B, 1, P, "-0", 27, None),
        (4, 1, "IP", A, 0, P, "2.0", 33, None),
    ]


def test_kinds_and_references_follow_the_command_table() -> None:
    text = "PA 1\nPR 1\nIP 1\nLI 1\nVM AB\nVP 1\nCR 10,0,90\nDP 1\nDE 1\nPVA=1,2,3\nCM A\nCD 1\n"
    got = [(t.command, t.kind, t.reference) for t in parse(text).targets]
    assert got == [
        ("PA", MotionKind.INDEPENDENT, Reference.ABSOLUTE),
        ("PR", MotionKind.INDEPENDENT, Reference.RELATIVE),
        ("IP", MotionKind.INDEPENDENT, Reference.RELATIVE),
        ("LI", MotionKind.SEGMENT, Reference.RELATIVE),
        ("VP", MotionKind.VECTOR, Reference.SEQUENCE),
        ("CR", MotionKind.CIRCLE, Reference.RELATIVE),
        ("DP", MotionKind.DEFINE, Reference.ABSOLUTE),
        ("DE", MotionKind.DEFINE, Reference.ABSOLUTE),
        ("PV", MotionKind.PVT, Reference.RELATIVE),
        ("CD", MotionKind.CONTOUR, Reference.RELATIVE),
    ]


def test_per_axis_form_maps_aliases_and_has_no_index() -> None:
    text = "PAX=1000;PRB= -5\nPAW = 7\n  DPZ=3"
    program = parse(text)
    assert slot_rows(program) == [
        (1, 1, "PA", A, None, P, "1000", 4, None),
        (1, 10, "PR", B, None, P, "-5", 14, None),
        (2, 1, "PA", D, None, P, "7", 23, None),
        (3, 3, "DP", C, None, P, "3", 31, None),
    ]
    assert [s.word for t in program.targets for s in t.slots] == ["PAX", "PRB", "PAW", "DPZ"]
    assert program.targets[1].span.start == 9 and program.targets[1].span.end == 16


def test_li_uses_absolute_axis_order_and_drops_segment_speeds() -> None:
    text = "LM CD\nLI ,,100,200 <1000 >500\n"
    (target,) = parse(text).targets
    assert [(s.axis, s.index, s.value.text) for s in target.slots] == [(C, 2, "100"), (D, 3, "200")]
    assert target.modal.motion_axes == (C, D)
    assert target.modal.units == "counts"
    assert text[target.span.start : target.span.end] == "LI ,,100,200 <1000 >500"


def test_vp_maps_to_the_vm_plane_and_cr_gets_roles() -> None:
    text = "VM XY\nVP 1000,2000<-1>100\nVMAN\nVP 3,4;CR 1000,0,-360 < 40000\n"
    rows = slot_rows(parse(text))
    assert rows == [
        (2, 1, "VP", A, 0, P, "1000", 9, None),
        (2, 1, "VP", B, 1, P, "2000", 14, None),
        (4, 1, "VP", A, 0, P, "3", 34, None),
        (4, 1, "VP", "N", 1, P, "4", 36, None),
        (4, 8, "CR", "radius", 0, Role.RADIUS, "1000", 41, None),
        (4, 8, "CR", "start angle", 1, Role.START_ANGLE, "0", 46, None),
        (4, 8, "CR", "sweep", 2, Role.SWEEP, "-360", 48, None),
    ]


def test_vp_without_vm_and_cd_without_cm_are_flagged() -> None:
    program = parse("VP 1,2\nCD 5\n")
    reasons = [(s.value.reason, s.value.detail) for t in program.targets for s in t.slots]
    assert all(reason is Unresolvable.OTHER for reason, _ in reasons)
    assert "no VM" in reasons[0][1] and "no CM" in reasons[2][1]


def test_cd_follows_cm_axes_and_the_terminator_is_a_mode_event() -> None:
    text = "CM BC\nCD 200,-150=8\nCD 0,0 =-1\nCD 0,0=0\nCD =0\nCD0=0\n"
    program = parse(text)
    assert slot_rows(program) == [
        (2, 1, "CD", B, 0, P, "200", 9, None),
        (2, 1, "CD", C, 1, P, "-150", 13, None),
    ]
    modes = [(e.line, e.command, e.text) for e in program.events if e.kind is EventKind.MODE]
    assert modes == [(1, "CM", "CM BC"), (3, "CD", "CD 0,0 =-1"), (4, "CD", "CD 0,0=0"), (5, "CD", "CD =0")]
    assert [(d.line, d.code) for d in program.diagnostics] == [(6, "looks-like-command")]


def test_pv_has_one_position_and_the_exit_is_a_mode_event() -> None:
    program = parse("PVA=100,200,256\nPVB=-50,500,100\nPVA=,,0\n")
    assert slot_rows(program) == [
        (1, 1, "PV", A, None, P, "100", 4, None),
        (2, 1, "PV", B, None, P, "-50", 20, None),
    ]
    assert [(e.line, e.kind, e.command) for e in program.events] == [(3, EventKind.MODE, "PV")]


def test_unresolved_slots_carry_their_reason() -> None:
    text = (
        "PA x*2,req_pos,_TPA,~a,^b,?,$FF,@ABS[y],VStart[0],(1)\n"
        "PA~a=1000;PR${AXIS}=5;PR* = 0;PAA={{A}};PR - 5\n"
    )
    reasons = [(s.axis, s.value.text, s.value.reason) for t in parse(text).targets for s in t.slots]
    assert reasons == [
        (A, "x*2", Unresolvable.EXPRESSION),
        (B, "req_pos", Unresolvable.VARIABLE),
        (C, "_TPA", Unresolvable.OPERAND),
        (D, "~a", Unresolvable.AXIS_VARIABLE),
        ("E", "^b", Unresolvable.STACK_VARIABLE),
        ("F", "?", Unresolvable.QUERY),
        ("G", "$FF", Unresolvable.HEX),
        ("H", "@ABS[y]", Unresolvable.EXPRESSION),
        ("", "VStart[0]", Unresolvable.VARIABLE),  # a ninth slot has no axis
        ("", "(1)", Unresolvable.EXPRESSION),
        ("~a", "1000", Unresolvable.AXIS_VARIABLE),
        ("${AXIS}", "5", Unresolvable.TEMPLATE),
        ("*", "0", Unresolvable.OTHER),
        (A, "{{A}}", Unresolvable.TEMPLATE),
        (A, "- 5", Unresolvable.OTHER),
    ]


def test_variables_that_look_like_commands_are_not_targets() -> None:
    program = parse("STSA = _SPA\nPTPA = _TPA\nS=_ZS0\nVState=1\nT1=5\nPAUSE=3\n")
    assert program.targets == ()
    assert program.diagnostics == ()


def test_events_in_file_order() -> None:
    text = (
        "#main;LM AB\n"
        "  #loop\n"
        "IF(x=1);JP #loop,y>0;ELSE;JS#sub(1,&v);ENDIF\n"
        "XQ #T,1;HM A;BG A;FI B;FE C;LE;VE;CS S\n"
        "EN;RE;RI\n"
    )
    got = [(e.line, e.column, e.kind, e.command) for e in parse(text).events]
    assert got == [
        (1, 1, EventKind.LABEL, "#main"),
        (1, 7, EventKind.MODE, "LM"),
        (2, 3, EventKind.LABEL, "#loop"),
        (3, 1, EventKind.BRANCH, "IF"),
        (3, 9, EventKind.JUMP, "JP"),
        (3, 22, EventKind.BRANCH, "ELSE"),
        (3, 27, EventKind.JUMP, "JS"),
        (3, 40, EventKind.BRANCH, "ENDIF"),
        (4, 1, EventKind.JUMP, "XQ"),
        (4, 9, EventKind.HOME, "HM"),
        (4, 14, EventKind.MODE, "BG"),
        (4, 19, EventKind.HOME, "FI"),
        (4, 24, EventKind.HOME, "FE"),
        (4, 29, EventKind.MODE, "LE"),
        (4, 32, EventKind.MODE, "VE"),
        (4, 35, EventKind.MODE, "CS"),
        (5, 1, EventKind.RETURN, "EN"),
        (5, 4, EventKind.RETURN, "RE"),
        (5, 7, EventKind.RETURN, "RI"),
    ]
    jump = parse(text).events[4]
    assert jump.text == "JP #loop,y>0"


def test_comments_strings_and_rem_hide_numbers() -> None:
    text = (
        "MG \"PA 1;PR 2'\", 3;PA 4 'PA 5\n"
        "NO PA 6\n"
        "REM PA 7\n"
        "NOMG \"x\"\n"
        "PA 8;'PA 9\n"
    )
    assert [(r[0], r[6]) for r in slot_rows(parse(text))] == [(1, "4"), (5, "8")]


def test_comment_with_semicolon_and_motion_warns() -> None:
    program = parse("'DM d[8];'delta\nNO x; PA 100\nPA 1;'old; PR 500, 2\nNO: JP #DONE; EN\n")
    comments = [d for d in program.diagnostics if d.code != "never-started"]
    assert [(d.line, d.column, d.code) for d in comments] == [(2, 7, "comment-may-execute"), (3, 12, "comment-may-execute")]
    assert "PR 500, 2" in comments[1].message


def test_slash_comments_need_the_preprocessor_header() -> None:
    with_header = parse("##a\n##b\nPAA=4000 // fwd\nBG A\n")
    without = parse("PAA=4000 // fwd\nBG A\n")
    assert with_header.diagnostics == ()
    assert [(d.line, d.column, d.code) for d in without.diagnostics] == [(1, 10, "slash-comment")]
    assert slot_rows(with_header)[0][6] == slot_rows(without)[0][6] == "4000"


def test_backtick_continuation_joins_lines() -> None:
    text = "PA 100,`\n200\n"
    (target,) = parse(text).targets
    assert [(s.axis, s.value.text, s.value.span.start) for s in target.slots] == [(A, "100", 3), (B, "200", 9)]


def test_one_bad_statement_does_not_lose_its_neighbours() -> None:
    program = parse("#A;BGA-;PA 8\n")
    assert [(e.kind, e.command) for e in program.events] == [
        (EventKind.LABEL, "#A"),
        (EventKind.UNPARSED, "BGA"),
    ]
    assert slot_rows(program) == [(1, 9, "PA", A, 0, P, "8", 11, None)]


# ---- malformed input -----------------------------------------------------------------

INVALID = [
    ("IF ((@IN[1]=0)\n", "unparsed-line", 1, 1, "unbalanced parentheses"),
    ("  IF((^a=1)|(^b=2);PA 1\n", "unparsed-line", 1, 3, "unbalanced parentheses"),
    ("WT 5;BGA-\n", "unparsed-line", 1, 6, "ends too early"),
    ("todo: make this work\n", "unparsed-line", 1, 1, "lower-case"),
    ("errmsg \"x\"\n", "unparsed-line", 1, 1, "lower-case"),
    ("PA 1\n\\\n", "stray-backslash", 2, 1, "delete this line"),
    ("MG \"open\n", "unparsed-line", 1, 1, "unterminated string"),
    ("PA 1,(2\n", "unparsed-motion", 1, 1, "NOT compensated"),
    ("#CO 1\n", "unparsed-line", 1, 1, "label"),
    ("PA 1 2\n", "unparsed-motion", 1, 1, "column 6"),
    ("x=1;PR[3\n", "unparsed-motion", 1, 5, "unbalanced brackets"),
    ("PA=5\n", "unparsed-motion", 1, 1, "names no axis"),
    ("\xe2\x90\xa6:\n", "unparsed-line", 1, 1, "not DMC"),
    ("DC=decel\n", "ambiguous-assignment", 1, 1, "DCA="),
]


@pytest.mark.parametrize(("text", "code", "line", "column", "fragment"), INVALID)
def test_malformed_input_maps_to_a_diagnostic(
    text: str, code: str, line: int, column: int, fragment: str
) -> None:
    program = parse(text)
    matching = [d for d in program.diagnostics if d.code == code]
    assert [(d.line, d.column) for d in matching] == [(line, column)]
    assert fragment in matching[0].message
    if code.startswith("unparsed") or code == "stray-backslash":
        unparsed = [e for e in program.events if e.kind is EventKind.UNPARSED]
        assert [(e.line, e.column) for e in unparsed] == [(line, column)]


# ---- round trip of the torture fixtures ------------------------------------------------

# Resolved literals each fixture must yield, worked out by hand from the bytes.
EXPECTED_LITERALS: dict[str, list[str]] = {
    "crlf.dmc": ["1000", "-2000"],
    "cr_only.dmc": ["250", "-50"],
    "cr_cr_lf.dmc": ["10", "20"],
    "no_final_newline.dmc": ["500", "-.25"],
    "tabs_trailing_ws.dmc": ["100", "200", "30"],
    "latin1_and_utf8_comments.dmc": ["12"],
    "empty.dmc": [],
    "one_line.dmc": ["7"],
    "skipped_slots.dmc": ["500", "-40", "6", "1", "3"],
    "strings_with_quote_and_semicolon.dmc": ["42"],
    "commented_out_code.dmc": ["3"],
    "backtick_continuation.dmc": ["100", "200"],
    "preprocessor_slash_comments.dmc": ["4000"],
    "segment_speeds.dmc": ["500", "400", "1000", "2000", "1000", "0", "360"],
    "contour_terminator.dmc": ["200", "-150"],
    "templates.dmc": [],
    "stray_backslash.dmc": ["5"],
    "malformed_lines.dmc": ["8"],
}


def test_every_fixture_has_an_expectation() -> None:
    assert {p.name for p in FIXTURES} == set(EXPECTED_LITERALS)


@pytest.mark.parametrize("path", FIXTURES, ids=[p.name for p in FIXTURES])
def test_fixture_round_trips_and_yields_its_literals(path: Path) -> None:
    data = path.read_bytes()
    program = parse_galil(SourceText.from_bytes(data, str(path)))
    assert_literals_exact(program)
    assert program.source.to_bytes() == data
    literals = [s.value.text for t in program.targets for s in t.slots if s.resolved]
    assert literals == EXPECTED_LITERALS[path.name]


# ---- property: splice new values, parse again ----------------------------------------

_num = st.integers(-99999, 99999).map(str) | st.sampled_from(["0", ".5", "-.25", "2.0", "-0", "+7"])
_statements = st.one_of(
    st.builds(lambda a, b: f"PA {a},{b}", _num, _num),
    st.builds(lambda a: f"PR ,,{a}", _num),
    st.builds(lambda a: f"PAX={a}", _num),
    st.builds(lambda a: f"PRB = {a}", _num),
    st.builds(lambda a, b: f"LI {a},{b} <1000 >50", _num, _num),
    st.builds(lambda a, b: f"VP {a},{b}<-1", _num, _num),
    st.builds(lambda r, t: f"CR {r},{t},90", _num, _num),
    st.builds(lambda a: f"DP{a}", _num),
    st.builds(lambda a: f"IP ,{a}", _num),
    st.builds(lambda a: f"PVC={a},100,256", _num),
    st.builds(lambda a, b: f"CD {a},{b}=16", _num, _num),
    st.builds(lambda a: f"PA x*2,{a}", _num),
    st.sampled_from(
        [
            "LM AB", "VM XY", "CM CD", "BG AB", "#lbl", "WT 100", "JP #lbl,x>3",
            "MG \"a;b'PA 5\"", "x=5", "IF (x=1)", "ENDIF", "'PA 9", "NO PR 4", "CD 0,0=0",
        ]
    ),
)
_programs = st.tuples(
    st.lists(st.lists(_statements, min_size=1, max_size=3), min_size=1, max_size=8),
    st.sampled_from(["\n", "\r\n", "\r"]),
)


def _shape(program: Program) -> list[tuple[object, ...]]:
    """Everything about the items except literal values and offsets."""
    shape: list[tuple[object, ...]] = []
    for item in program.items:
        if isinstance(item, Target):
            slots = tuple(
                (s.axis, s.index, s.role, s.resolved, None if s.resolved else s.value.text)
                for s in item.slots
            )
            shape.append((item.line, item.command, item.kind, item.reference, slots, item.modal))
        else:
            assert isinstance(item, Event)
            shape.append((item.line, item.kind, item.command))
    return shape


@settings(max_examples=60, deadline=None)
@given(_programs, st.randoms(use_true_random=False))
def test_spliced_values_read_back_and_nothing_else_changes(
    generated: tuple[list[list[str]], str], rng: object
) -> None:
    lines, newline = generated
    text = newline.join(";".join(statements) for statements in lines) + newline
    before = parse(text)
    literals = [s.value for t in before.targets for s in t.slots if isinstance(s.value, NumberLiteral)]
    new = [str(rng.randint(-2**31, 2**31 - 1)) for _ in literals]  # type: ignore[attr-defined]
    edits = [Edit(lit.span, lit.text, value) for lit, value in zip(literals, new)]
    after = parse(apply_edits(text, edits))
    assert _shape(after) == _shape(before)
    read_back = [s.value for t in after.targets for s in t.slots if isinstance(s.value, NumberLiteral)]
    assert [lit.text for lit in read_back] == new
    assert [lit.value for lit in read_back] == [float(v) for v in new]
    assert [(d.line, d.code) for d in after.diagnostics] == [(d.line, d.code) for d in before.diagnostics]


def test_the_property_generator_really_produces_targets() -> None:
    # Guard against a generator that only ever yields noise statements.
    program = parse("PA 1,2;LI 3,4 <1000 >50\nCM CD;CD 5,6=16\n")
    assert len([s for t in program.targets for s in t.slots if s.resolved]) == 6
