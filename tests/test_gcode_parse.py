"""The G-code grammar and extractor: golden programs, malformed lines, properties.

Expected spans are found with ``str.find`` on the program text, never taken
from the parser; expected modal states follow LinuxCNC's rules as the
G-code reference states them.
"""

from __future__ import annotations

import math
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rewriter.text.edits import Edit, apply_edits
from rewriter.ir import (
    Computed,
    Dialect,
    EventKind,
    ModalState,
    MotionKind,
    NumberLiteral,
    Reference,
    Role,
    Severity,
    Target,
    Unresolvable,
    UnresolvedValue,
)
from rewriter.dialects import parse_program
from rewriter.dialects.gcode.block import fast_block, lark_block
from rewriter.dialects.gcode.read import build_parser, line_spans, parse_gcode
from rewriter.text.source import SourceText, Span

ABS, REL, MACHINE = Reference.ABSOLUTE, Reference.RELATIVE, Reference.MACHINE


def parse(text: str):
    return parse_gcode(SourceText(text))


def at(text: str, needle: str, nth: int = 0) -> Span:
    """The span of the nth occurrence of ``needle``: an independent oracle for spans."""
    start = -1
    for _ in range(nth + 1):
        start = text.index(needle, start + 1)
    return Span(start, start + len(needle))


def slots(target: Target) -> list[tuple[str, Role, str, float | str]]:
    """(axis, role, text, value-or-reason) per slot."""
    out = []
    for slot in target.slots:
        value = slot.value
        detail = value.value if isinstance(value, NumberLiteral) else value.reason.value
        out.append((slot.axis, slot.role, value.text, detail))
    return out


# --- a part of a program -----------------------------------------------------------


def test_a_part_of_a_program_keeps_the_files_line_numbers_and_starts_in_the_given_modal_state():
    """What the streaming lane hands over: lines 41-43 of a file, read after a G91 G20 G2 the lines before set."""
    text = "X1 Y1 I1 J0\nG1 X2\n(done)\n"
    before = ModalState(units="in", distance=REL, motion_mode="G2")
    part = SourceText(text, "p.ngc", first_line=41)
    program = parse_gcode(part, modal=before)
    arc, line = program.targets
    assert (arc.line, arc.kind, arc.reference, arc.modal.units) == (41, MotionKind.ARC_CW, REL, "in")
    assert (line.line, line.kind, line.reference) == (42, MotionKind.LINEAR, REL)
    assert part.line_col(text.index("G1")) == (42, 1) and part.line_text(43) == "(done)"
    assert part.after_line(42) == text.index("(done)") and part.location(text.index("X2")).line == 42
    with pytest.raises(ValueError, match="file order"):  # a part never carries the flow of its program
        parse_gcode(SourceText("#1 = 2\nG1 X#1\n", "p.ngc", 41), modal=before)


# --- golden programs --------------------------------------------------------------


def test_g91_makes_targets_relative_until_g90():
    text = "G90 G0 X1\nG91 G1 X2 F100\nY3\nG90 X4\n"
    targets = parse(text).targets
    assert [(t.command, t.reference) for t in targets] == [
        ("G0", ABS),
        ("G1", REL),
        ("G1", REL),
        ("G1", ABS),
    ]
    assert targets[1].modal.distance is REL and targets[3].modal.distance is ABS


def test_units_switch_mid_file_and_each_switch_is_a_frame_event():
    text = "G0 X1\nG20\nG0 X1\nG21 G0 X25.4\n"
    program = parse(text)
    assert [t.modal.units for t in program.targets] == [None, "in", "mm"]
    frames = [
        (e.line, e.column, e.command)
        for e in program.events
        if e.kind is EventKind.FRAME
    ]
    assert frames == [(2, 1, "G20"), (4, 1, "G21")]
    # The unit change comes before the same line's motion in item order.
    kinds = [type(i).__name__ for i in program.items]
    assert kinds == ["Target", "Event", "Target", "Event", "Target"]


def test_arc_centre_words_and_radius_in_each_plane():
    text = (
        "G17 G2 X1 Y1 I.5 J0\nG18 G3 X1 Z1 I0 K.5\nG19 G2 Y1 Z1 R1\nG3 Y0 Z0 R-1 P2\n"
    )
    targets = parse(text).targets
    assert [(t.command, t.kind, t.modal.plane) for t in targets] == [
        ("G2", MotionKind.ARC_CW, "XY"),
        ("G3", MotionKind.ARC_CCW, "ZX"),
        ("G2", MotionKind.ARC_CW, "YZ"),
        ("G3", MotionKind.ARC_CCW, "YZ"),
    ]
    assert slots(targets[0]) == [
        ("X", Role.POSITION, "1", 1.0),
        ("Y", Role.POSITION, "1", 1.0),
        ("I", Role.CENTRE, ".5", 0.5),
        ("J", Role.CENTRE, "0", 0.0),
    ]
    assert slots(targets[1])[2:] == [
        ("I", Role.CENTRE, "0", 0.0),
        ("K", Role.CENTRE, ".5", 0.5),
    ]
    assert slots(targets[2])[2:] == [("R", Role.RADIUS, "1", 1.0)]
    assert slots(targets[3])[2:] == [
        ("R", Role.RADIUS, "-1", -1.0),
        ("P", Role.TURNS, "2", 2.0),
    ]
    assert targets[3].slots[2].value.span == at(text, "-1")


def test_arc_distance_defaults_to_g91_1_and_g90_1_makes_ijk_absolute():
    text = "G2 X1 Y0 I.5 J0\nG90.1\nG2 X2 Y0 I1.5 J0\nG91.1 G2 X3 Y0 I.5 J0\n"
    targets = parse(text).targets
    assert [t.modal.arc_distance for t in targets] == [REL, ABS, REL]


def test_g53_makes_one_block_machine_referenced():
    text = "G0 X1\nG53 G0 Z0\nZ1\n"
    targets = parse(text).targets
    assert [(t.command, t.reference, t.column) for t in targets] == [
        ("G0", ABS, 1),
        ("G0", MACHINE, 5),
        ("G0", ABS, 1),
    ]


def test_g92_is_a_define_and_g92_1_a_frame_event():
    text = "G92 X0 Y0 E0\nG92.1\n"
    program = parse(text)
    (target,) = program.targets
    assert (target.command, target.kind, target.reference) == (
        "G92",
        MotionKind.DEFINE,
        ABS,
    )
    assert slots(target) == [
        ("X", Role.POSITION, "0", 0.0),
        ("Y", Role.POSITION, "0", 0.0),
        ("E", Role.POSITION, "0", 0.0),
    ]
    assert [(e.kind, e.command, e.line) for e in program.events] == [
        (EventKind.FRAME, "G92.1", 2)
    ]


def test_g10_l2_is_an_offset_in_machine_coordinates_without_its_p_and_r_words():
    text = "G10 L2 P1 X1.5 Y-2 R45\nG10 L20 P2 Z0\nG10 L1 P1 Z2.5 R0.1\n"
    program = parse(text)
    offset, offset_here = program.targets
    assert (offset.command, offset.kind, offset.reference) == (
        "G10 L2",
        MotionKind.OFFSET,
        MACHINE,
    )
    assert slots(offset) == [
        ("X", Role.POSITION, "1.5", 1.5),
        ("Y", Role.POSITION, "-2", -2.0),
    ]
    assert (offset_here.command, offset_here.reference) == ("G10 L20", ABS)
    # G10 L1 writes the tool table: a frame change, no target.
    assert [(e.kind, e.command) for e in program.events] == [
        (EventKind.FRAME, "G10 L1")
    ]


def test_g52_is_an_offset():
    (target,) = parse("G52 X10 Y5\n").targets
    assert (target.kind, target.reference) == (MotionKind.OFFSET, ABS)


def test_canned_cycle_r_is_a_retract_slot_and_the_cycle_is_modal():
    text = "G17 G90 G98 G81 X1 Y1 Z-0.5 R0.1 F10\nX2\nG80\n"
    program = parse(text)
    first, second = program.targets
    assert (first.command, first.kind, first.column) == ("G81", MotionKind.CANNED, 13)
    assert slots(first) == [
        ("X", Role.POSITION, "1", 1.0),
        ("Y", Role.POSITION, "1", 1.0),
        ("Z", Role.POSITION, "-0.5", -0.5),
        ("R", Role.RETRACT, "0.1", 0.1),
    ]
    assert (second.command, slots(second)) == ("G81", [("X", Role.POSITION, "2", 2.0)])


def test_axis_only_lines_continue_the_modal_motion():
    text = "G1 X0 Z0 F100\n X1.25 Z-.5\nG3 X1 Z1 R1\nX0 Z0 R1\n"
    targets = parse(text).targets
    assert [(t.command, t.line, t.column) for t in targets] == [
        ("G1", 1, 1),
        ("G1", 2, 2),
        ("G3", 3, 1),
        ("G3", 4, 1),
    ]
    assert targets[1].slots[1].value == NumberLiteral("-.5", at(text, "-.5"), -0.5)
    assert targets[3].slots[2].role is Role.RADIUS


def test_glued_lowercase_words_keep_their_letters_as_written():
    text = "g0x0y-1.5z.25\n"
    (target,) = parse(text).targets
    assert target.command == "G0"
    assert [(s.axis, s.word) for s in target.slots] == [
        ("X", "x"),
        ("Y", "y"),
        ("Z", "z"),
    ]
    assert [s.value.span for s in target.slots] == [
        at(text, "0", 1),
        at(text, "-1.5"),
        at(text, ".25"),
    ]


def test_leading_zero_codes_are_normalised():
    (target,) = parse("G01 X1\n").targets
    assert target.command == "G1" and target.modal.motion_mode == "G1"


def test_expressions_and_parameters_are_computed_with_their_spans():
    # The offline evaluator (rewriter.dialects.gcode.evaluate) knows what the program set.
    text = "#1=2 #<x>=3\n#<_depth>=1.5\nG0 X[#1+2] Y#<x> Z-#<_depth> A COS[30] B#5061\n"
    (target,) = parse(text).targets

    def at(text: str, word: str) -> Span:
        start = text.index(word, text.index("G0"))
        return Span(start, start + len(word))

    assert [(s.axis, s.value) for s in target.slots] == [
        ("X", Computed("[#1+2]", at(text, "[#1+2]"), 4.0, True)),
        ("Y", Computed("#<x>", at(text, "#<x>"), 3.0)),
        ("Z", Computed("-#<_depth>", at(text, "-#<_depth>"), -1.5)),
        ("A", Computed("COS[30]", at(text, "COS[30]"), math.cos(math.radians(30)))),
        (
            "B",
            UnresolvedValue(
                "#5061",
                at(text, "#5061"),
                Unresolvable.PARAMETER,
                "#5061 is a probe result (G38), known only on the machine",
            ),
        ),
    ]
    assert target.unresolved() == target.slots[-1:]


def test_polar_words_are_positions_with_their_values():
    # The tracker turns them into X and Y (rewriter.pipeline.polar); the reader keeps the numbers.
    text = "G0 X0 Y0\nG81 R.1 Z-.5\n^120\nG91 G81 ^[360/17] R.1\n"
    targets = parse(text).targets
    assert slots(targets[2]) == [("^", Role.POSITION, "120", 120.0)]
    assert targets[3].slots[0].value.text == "[360/17]"
    assert targets[3].slots[0].value.value == pytest.approx(360 / 17)
    assert targets[3].reference is REL


def test_block_delete_is_extracted_with_a_note():
    text = "/G0 X1\n / G1 Y2\n"
    program = parse(text)
    assert [t.command for t in program.targets] == ["G0", "G1"]
    notes = [(d.line, d.column, d.code, d.severity) for d in program.diagnostics]
    assert notes == [
        (1, 1, "block-delete", Severity.NOTE),
        (2, 2, "block-delete", Severity.NOTE),
    ]


def test_line_numbers_are_not_slots_and_the_column_is_the_motion_word():
    text = "N10 G0 X1\nN4567.789 G1 Y2\nn 20 x3\n"
    targets = parse(text).targets
    assert [(t.command, t.column, [s.axis for s in t.slots]) for t in targets] == [
        ("G0", 5, ["X"]),
        ("G1", 11, ["Y"]),
        ("G1", 6, ["X"]),
    ]


def test_comments_never_give_words():
    text = "(X10 Y20) G0 X1 (Z5) ; Y7\n(G1 X99)\n; G0 X3\n"
    program = parse(text)
    (target,) = program.targets
    assert slots(target) == [("X", Role.POSITION, "1", 1.0)]
    assert program.diagnostics == ()


def test_spaces_inside_numbers_keep_the_text_and_read_the_value_like_linuxcnc():
    text = "G0X +0. 12 34Y 7\n"
    (target,) = parse(text).targets
    assert [(s.value.text, s.value.value, s.value.span) for s in target.slots] == [
        ("+0. 12 34", 0.1234, at(text, "+0. 12 34")),
        ("7", 7.0, at(text, "7")),
    ]


def test_o_words_are_jumps_branches_and_returns_when_the_flow_cannot_be_followed():
    # The if depends on a probe result: the program is read in file order, O-words as barriers.
    text = ("o100 sub\no101 if [#5061 GT 2]\no101 else\no101 endif\no100 endsub\no100 call [1] [2]\n"
            "o<x> while [1]\no<x> endwhile\nM30\n")
    program = parse(text)
    assert [(e.kind, e.command) for e in program.events] == [
        (EventKind.JUMP, "O100 sub"),
        (EventKind.BRANCH, "O101 if"),
        (EventKind.BRANCH, "O101 else"),
        (EventKind.BRANCH, "O101 endif"),
        (EventKind.RETURN, "O100 endsub"),
        (EventKind.JUMP, "O100 call"),
        (EventKind.JUMP, "O<x> while"),
        (EventKind.JUMP, "O<x> endwhile"),
        (EventKind.RETURN, "M30"),
    ]
    (warning,) = [d for d in program.diagnostics if d.code == "flow-not-followed"]
    assert (warning.line, "#5061" in warning.message) == (2, True)


def test_home_via_point_and_plain_home():
    text = "G91 G28 Z0\nG90 G28\n"
    program = parse(text)
    (target,) = program.targets
    assert (target.command, target.kind, target.reference) == (
        "G28",
        MotionKind.HOME_VIA,
        REL,
    )
    assert [(e.kind, e.command) for e in program.events] == [(EventKind.HOME, "G28")]


def test_spline_blocks_carry_their_control_words_as_slots():
    """G5.2 continuation lines are targets of their own (each is a control point); G5's I J P Q and G5.2's
    P are slots with their roles (LinuxCNC interp_convert.cc convert_spline / convert_nurbs)."""
    text = "G5.2 X3.53 Y-1.50 P2\n     X5.33 Y-11.01 P1\nG5.3\nG5 X1 Y1 I1 J0 P0 Q1\nG5.1 X2 I1 J1\n"
    targets = parse(text).targets
    assert [(t.command, t.kind, [(s.axis, s.role.name) for s in t.slots]) for t in targets] == [
        ("G5.2", MotionKind.SPLINE, [("X", "POSITION"), ("Y", "POSITION"), ("P", "WEIGHT")]),
        ("G5.2", MotionKind.SPLINE, [("X", "POSITION"), ("Y", "POSITION"), ("P", "WEIGHT")]),
        ("G5", MotionKind.SPLINE, [("X", "POSITION"), ("Y", "POSITION"), ("I", "START_CONTROL"),
                                   ("J", "START_CONTROL"), ("P", "END_CONTROL"), ("Q", "END_CONTROL")]),
        ("G5.1", MotionKind.SPLINE, [("X", "POSITION"), ("I", "START_CONTROL"), ("J", "START_CONTROL")]),
    ]


def test_probe_grbl_jog_and_marlin_lines():
    text = "G38.2 Z-10 F100\n$J=G91 X10 F100\nN2 G1 X10 E0.4*71\nM117 Moving X10\nM203 X180 E80\n"
    program = parse(text)
    assert [(t.command, t.kind, t.reference) for t in program.targets] == [
        ("G38.2", MotionKind.PROBE, ABS),
        ("$J", MotionKind.LINEAR, REL),
        ("G1", MotionKind.LINEAR, ABS),
    ]
    # The jog's G91 is its own: the next line is still absolute.
    assert program.targets[2].modal.distance is ABS
    assert [s.axis for s in program.targets[2].slots] == ["X", "E"]
    assert [d.code for d in program.diagnostics] == ["checksum"]


def test_modal_state_is_complete_for_a_target():
    text = "G21 G18 G91 G55 G90.1\nG2 X1 Z1 I0 K1\n"
    (target,) = parse(text).targets
    assert target.modal == ModalState(
        units="mm",
        distance=REL,
        arc_distance=ABS,
        plane="ZX",
        coordinate_system="G55",
        motion_mode="G2",
    )


def test_dispatch_reaches_the_gcode_parser():
    program = parse_program(SourceText("G0 X1\n"), Dialect.GCODE)
    assert program.dialect is Dialect.GCODE and len(program.targets) == 1


# --- malformed lines ----------------------------------------------------------------

INVALID = [
    # (line, diagnostic code, column)
    ("G1 X1 (unclosed", "unparsed-motion", 7),
    ("G1 X", "unparsed-motion", 4),  # at the X: a letter alone is a flag, which only Marlin's G28, M84 ... take
    ("Post Process Timed at; 32 Min, 50.0 sec", "unparsed-line", 1),  # a word, neither G-code nor Klipper
    ("G1 X1..2", "unparsed-motion", 7),
    ("X1 Y2", "unparsed-motion", 1),
    ("G0 N10 X1", "unparsed-motion", 4),
    ("G[#1] X1", "unparsed-motion", 1),
    ("#1=", "unparsed-line", 4),
    ("o100 frobnicate", "unparsed-line", 6),
    ("G80 X1", "unparsed-motion", 5),
    ("M3 S1000 \xe2\x82\xac", "unparsed-line", 10),
]


@pytest.mark.parametrize(
    ("line", "code", "column"), INVALID, ids=[i[0] for i in INVALID]
)
def test_a_malformed_line_is_kept_with_a_located_warning(
    line: str, code: str, column: int
):
    text = f"G21\n{line}\nG0 X9\n"
    program = parse(text)
    (diagnostic,) = program.diagnostics
    assert (diagnostic.code, diagnostic.line, diagnostic.column) == (code, 2, column)
    assert diagnostic.severity is Severity.WARNING
    (unparsed,) = [e for e in program.events if e.kind is EventKind.UNPARSED]
    assert (unparsed.line, unparsed.text, unparsed.span) == (2, line, at(text, line))
    # The lines around it are read as usual.
    assert [t.line for t in program.targets] == [3]


def test_strict_grammar_builds_without_conflicts_or_collisions():
    assert build_parser(strict=True) is not None


def test_line_spans_agree_with_source_line_numbers():
    text = "a\r\nb\rc\n\r\r\nd"
    source = SourceText(text)
    spans = list(line_spans(text))
    assert [text[s.start : s.end] for s in spans] == ["a", "b", "c", "", "", "d"]
    assert [source.line_col(s.start)[0] for s in spans] == [1, 2, 3, 4, 5, 6]


# --- properties ------------------------------------------------------------------

_number_text = st.builds(
    lambda sign, whole, dot, frac: (
        sign + whole + dot + frac if (whole or frac) else sign + "0"
    ),
    st.sampled_from(["", "-", "+"]),
    st.sampled_from(["", "0", "1", "12", "007", "250"]),
    st.sampled_from(["", "."]),
    st.sampled_from(["", "5", "25", "0001", "125"]),
).filter(lambda t: re.fullmatch(r"[+-]?(\d+\.?\d*|\.\d+)", t) is not None)


@st.composite
def gcode_lines(draw) -> str:
    """One plain CAM-like line: optional N, a motion code, axis and other words, comments."""
    parts = []
    if draw(st.booleans()):
        parts.append(f"N{draw(st.integers(0, 9999))}")
    parts.append(
        draw(
            st.sampled_from(
                ["", "G0", "G1", "g01", "G2", "G3", "G81", "G91", "G90", "G20", "G21"]
            )
        )
    )
    letters = draw(
        st.lists(st.sampled_from("XYZABCIJKRFSE"), min_size=1, max_size=6, unique=True)
    )
    for letter in letters:
        if draw(st.booleans()):
            letter = letter.lower()
        gap = draw(st.sampled_from(["", " ", "\t"]))
        parts.append(f"{letter}{gap}{draw(_number_text)}")
    if draw(st.booleans()):
        parts.insert(draw(st.integers(1, len(parts))), "(X99 note)")
    sep = draw(st.sampled_from([" ", "", "  "]))
    line = sep.join(p for p in parts if p)
    if draw(st.booleans()):
        line += " ; Y42 trailing"
    return line


def _shape(program) -> list[tuple]:
    return [
        (
            t.line,
            t.command,
            t.kind,
            t.reference,
            t.modal,
            [(s.axis, s.role, s.resolved) for s in t.slots],
        )
        for t in program.targets
    ]


@settings(max_examples=150, deadline=None)
@given(st.lists(gcode_lines(), min_size=1, max_size=8), st.data())
def test_splicing_new_values_reparses_to_the_same_targets_with_those_values(
    lines, data
):
    text = "G1 X0\n" + "\n".join(lines) + "\n"
    before = parse(text)
    literals = [s.value for t in before.targets for s in t.slots if s.resolved]
    new_values = [
        data.draw(st.floats(-9999, 9999, allow_nan=False).map(lambda v: round(v, 3)))
        for _ in literals
    ]
    edits = [
        Edit(lit.span, lit.text, f"{value:.3f}")
        for lit, value in zip(literals, new_values)
    ]
    after = parse(apply_edits(text, edits))
    assert _shape(after) == _shape(before)
    spliced = [s.value for t in after.targets for s in t.slots if s.resolved]
    assert [lit.value for lit in spliced] == pytest.approx(new_values)


@settings(max_examples=300, deadline=None)
@given(gcode_lines())
def test_the_fast_reader_and_lark_agree_on_generated_lines(line):
    text = f"G0 X1\n{line}\n"
    span = Span(6, 6 + len(line))
    fast = fast_block(text, span)
    assert fast is not None, "generated lines are plain"
    assert lark_block(text, span) == fast


@pytest.mark.parametrize("text, kept, warned", [
    ("G0 X1 Y1\nM30\nG0 X2 Y2\nG1 X3\n%\n", 1, [3, 4]),  # after the end: not targets, each warned about
    ("G0 X1 Y1\n/M30\nG0 X2 Y2\n", 2, []),  # a block-deleted M30 may not run: the line after it may
    ("G0 X1 Y1 M2\nG0 X2 Y2\n", 1, [2]),  # the move on the M2 line runs first
    ("#1 = 2\nG0 X#1 Y1\n/M30\nG0 X2 Y2\n", 2, []),  # the runner reads the block-deleted M30 the same way
])
def test_nothing_after_the_programs_m2_or_m30_is_a_target(text, kept, warned):
    program = parse(text)
    assert len(program.targets) == kept
    after = [d for d in program.diagnostics if d.code == "after-end"]
    assert [d.line for d in after] == warned
    for warning in after:
        assert warning.severity is Severity.WARNING and warning.message.startswith("left as written: G")
        assert "Grbl would run it, uncompensated" in warning.message
