"""The offline RS274/NGC evaluator: parameters, expressions and O-words, LinuxCNC's semantics.

Expected values are computed here with Python's ``math`` from the
definitions in LinuxCNC's manual (``overview.adoc``: "Binary Operators",
"Functions"; ``o-code.adoc``) and ``interp_execute.cc``; the examples are
the manual's own.
"""

from __future__ import annotations

import math

import pytest

from rewriter.ir import Computed, EventKind, Severity, Target, Unresolvable, UnresolvedValue
from rewriter.dialects.gcode.evaluate import EvaluationError
from rewriter.dialects.gcode.flow import MAX_ITERATIONS
from rewriter.dialects.gcode.read import parse_gcode
from rewriter.text.source import SourceText


def parse(text: str):
    return parse_gcode(SourceText(text, "t.ngc"))


def value_of(expression: str, setup: str = "") -> float:
    (target,) = parse(f"{setup}G0 X{expression}\n").targets
    value = target.slots[0].value
    assert isinstance(value, Computed), value
    return value.value


def xs(text: str) -> list[object]:
    """The X value of every target, in the order the program runs them."""
    return [s.value.value if s.resolved else s.value for t in parse(text).targets for s in t.slots if s.axis == "X"]


# --- operators and functions -----------------------------------------------------------

DEG = math.radians


@pytest.mark.parametrize("expression, expected", [
    ("[7+2]", 9.0),
    ("[7-2]", 5.0),
    ("[7*2]", 14.0),
    ("[7/2]", 3.5),
    ("[2**10]", 1024.0),
    ("[2**0.5]", math.sqrt(2)),
    ("[7 MOD 3]", math.fmod(7, 3)),
    ("[-7 MOD 3]", math.fmod(-7, 3) + 3),  # LinuxCNC's MOD is never negative
    ("[7.5 MOD -2]", math.fmod(7.5, -2)),
    ("[-7.5 MOD -2]", math.fmod(-7.5, -2) + 2),
    ("[1 EQ 1.00005]", 1.0),  # EQ compares within 0.0001
    ("[1 EQ 1.0002]", 0.0),
    ("[1 NE 1.00005]", 0.0),
    ("[1 NE 1.0002]", 1.0),
    ("[2 GT 1]", 1.0), ("[1 GT 1]", 0.0),
    ("[1 GE 1]", 1.0), ("[0 GE 1]", 0.0),
    ("[1 LT 2]", 1.0), ("[2 LT 2]", 0.0),
    ("[2 LE 2]", 1.0), ("[3 LE 2]", 0.0),
    ("[2 AND 3]", 1.0), ("[2 AND 0]", 0.0),
    ("[0 OR 0]", 0.0), ("[0 OR -1]", 1.0),
    ("[1 XOR 1]", 0.0), ("[1 XOR 0]", 1.0),
    ("ABS[-2.5]", 2.5),
    ("ACOS[0.5]", math.degrees(math.acos(0.5))),
    ("ASIN[0.5]", math.degrees(math.asin(0.5))),
    ("ATAN[1]/[-1]", math.degrees(math.atan2(1, -1))),
    ("COS[60]", math.cos(DEG(60))),
    ("SIN[30]", math.sin(DEG(30))),
    ("TAN[45]", math.tan(DEG(45))),
    ("EXP[1.5]", math.exp(1.5)),
    ("LN[10]", math.log(10)),
    ("SQRT[2]", math.sqrt(2)),
    ("FIX[-2.5]", float(math.floor(-2.5))),
    ("FUP[-2.5]", float(math.ceil(-2.5))),
    ("FIX[2.5]", 2.0), ("FUP[2.1]", 3.0),
    ("ROUND[2.5]", 3.0), ("ROUND[-2.5]", -3.0), ("ROUND[2.4]", 2.0),  # half away from zero
    ("[abs[-1] + sin[90]]", 2.0),  # case folds
])
def test_operators_and_functions(expression, expected):
    assert value_of(expression) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("expression, expected", [
    ("[1+2*3]", 1 + 2 * 3),
    ("[2*3**2]", 2 * 3**2),
    ("[2**3**2]", (2**3) ** 2),  # one level, left to right
    ("[10-4-3]", (10 - 4) - 3),
    ("[8/2/2]", (8 / 2) / 2),
    ("[2*7 MOD 4]", math.fmod(2 * 7, 4)),  # * and MOD bind alike
    ("[7 MOD 4*2]", math.fmod(7, 4) * 2),
    ("[-2**2]", (-2) ** 2),  # the sign belongs to the number
    ("[-[2]**2]", (-2) ** 2),  # a unary minus binds to its operand
    ("[1+2 GT 2]", float(1 + 2 > 2)),  # + before comparisons
    ("[1 GT 2 OR 3 GT 2]", float(1 > 2 or 3 > 2)),  # comparisons before logic
    ("[1 EQ 1 AND 2 EQ 3]", float(1 == 1 and 2 == 3)),
    ("[1 OR 0 AND 0]", float((1 or 0) and 0)),  # AND OR XOR: one level, left to right
    ("[[1+2]*3]", (1 + 2) * 3),
])
def test_precedence(expression, expected):
    assert value_of(expression) == pytest.approx(expected, abs=1e-12)


# --- parameters --------------------------------------------------------------------------


def test_numbered_named_local_and_global_parameters():
    setup = "#1 = 2\n#31 = 4\n#<depth> = 1.5\n#<_Global Name> = 10\n"
    assert value_of("[#1*#31+#<depth>]", setup) == 2 * 4 + 1.5
    assert value_of("#<_globalname>", setup) == 10  # names fold case and drop blanks
    assert value_of("#[#1+29]", setup) == 4  # #31 by a computed number
    assert value_of("##1", "#1 = 31\n#31 = 7\n") == 7


def test_settings_on_a_line_take_effect_after_it():
    # overview.adoc: parameter settings on a line are done after all reads on it.
    assert xs("#1 = 1\n#1 = 2 #2 = #1\nG0 X#2\nG0 X#1\n") == [1.0, 2.0]
    assert xs("#1 = 1\n#1 = [#1 + 1] G0 X#1\n") == [1.0]


def test_values_only_the_machine_has_stay_unresolved_with_the_reason():
    text = ("G0 X#5061 Y#<_ini[axis_x]max_limit> Z#<_hal[motion.probe]>\n"
            "G0 X#5221 Y#100 Z#<_x>\n#1 = [#5063 + 1]\nG0 X#1\n")
    details = [s.value.detail for t in parse(text).targets for s in t.slots]
    assert all(isinstance(s.value, UnresolvedValue) and s.value.reason is Unresolvable.PARAMETER
               for t in parse(text).targets for s in t.slots)
    assert "probe result" in details[0] and "INI" in details[1] and "HAL" in details[2]
    assert "work offset" in details[3] and "not set by the program" in details[4]
    assert "machine's state" in details[5] and "probe result" in details[6]


def test_exists():
    assert value_of("EXISTS[#<a>]", "#<a> = 1\n") == 1.0
    assert value_of("EXISTS[#<b>]", "#<a> = 1\n") == 0.0


# --- computed values in the IR ----------------------------------------------------------


def test_a_computed_word_keeps_its_text_span_and_whether_a_correction_can_go_inside():
    text = "#1=2\nG0 X[#1*2] Y#1 Z[#1 GT 1] A-#1\n"
    (target,) = parse(text).targets
    values = {s.axis: s.value for s in target.slots}
    assert all(isinstance(v, Computed) for v in values.values())
    assert [(v.text, v.value, v.appendable) for v in values.values()] == [
        ("[#1*2]", 4.0, True), ("#1", 2.0, False), ("[#1 GT 1]", 1.0, False), ("-#1", -2.0, False)]
    assert all(text[v.span.start:v.span.end] == v.text for v in values.values())
    assert all(s.resolved for s in target.slots)


# --- O-words: the manual's examples -------------------------------------------------------


def test_sub_call_with_arguments_and_return():
    # o-code.adoc "O- Call Example": three arguments in #1..#3; o100 return when #2 > 5.
    text = ("o100 sub\n  o110 if [#2 GT 5]\n    o100 return\n  o110 endif\n  G0 X#1 Y#3\no100 endsub\n"
            "o100 call [100] [2] [325]\nG0 X1 Y1\n")
    program = parse(text)
    assert [(t.line, [s.value.value for s in t.slots]) for t in program.targets] == [(5, [100.0, 325.0]), (8, [1.0, 1.0])]
    returned = text.replace("[100] [2] [325]", "[100] [6] [325]")
    assert [t.line for t in parse(returned).targets] == [8]


def test_arguments_are_local_and_restored_after_the_call():
    text = "#1 = 7\n#40 = 1\no1 sub\n  #1 = 99\n  #40 = 2\no1 endsub\no1 call [5]\nG0 X#1 Y#40\n"
    (target,) = parse(text).targets
    assert [s.value.value for s in target.slots] == [7.0, 2.0]  # #1 restored, #40 global


def test_the_sawtooth_while_loop_runs_ten_times():
    # o-code.adoc "While Endwhile Example": G1 Y[#1/10] X1 runs 10 times with different values.
    text = ("G0 X1 Y0\n#1 = 0\nF25\no101 while [#1 LT 10]\n  G1 X0\n  G1 Y[#1/10] X1\n  #1 = [#1+1]\n"
            "o101 endwhile\nM2\n")
    program = parse(text)
    targets = [i for i in program.items if isinstance(i, Target)]
    # Every run is a target of its own, with that run's values (the rewrite decides what one edit can do).
    assert [t.line for t in targets] == [1] + [5, 6] * 10
    assert not [i for i in program.items if not isinstance(i, Target) and i.kind is EventKind.JUMP]
    sawtooth = [t for t in targets if t.line == 6]
    assert [[s.value.value for s in t.slots] for t in sawtooth] == [[k / 10, 1.0] for k in range(10)]
    assert all(s.resolved for t in targets for s in t.slots)


def test_do_while_with_continue():
    # o-code.adoc "Do While Example", with a move per pass to watch it run.
    text = ("#1 = 0\no100 do\n  o110 if [#1 EQ 2]\n    #1 = 3\n    o100 continue\n  o110 endif\n"
            "  #1 = [#1 + 1]\no100 while [#1 LT 3]\nG0 X#1\nM2\n")
    assert xs(text) == [3.0]


def test_if_elseif_else():
    # o-code.adoc "If ElseIf Else EndIf Example", with X words for F.
    text = "#2 = {}\no102 if [#2 GT 5]\n  G0 X100\no102 elseif [#2 LT 2]\n  G0 X200\no102 else\n  G0 X150\no102 endif\n"
    assert [xs(text.format(v)) for v in (6, 1, 3)] == [[100.0], [200.0], [150.0]]


def test_repeat_and_break():
    # o-code.adoc "Example with repeat": G91 moves, 5 times.
    text = "G91\no103 repeat [5]\nG0 X1 Y1\no103 endrepeat\nG90\nG0 X#<_value_returned>\n"
    program = parse(text)
    runs = [t for t in program.targets if t.line == 3]
    # The same increments every run: a target per run, followed by the tracker like any G91 move.
    assert len(runs) == 5 and all(s.resolved and s.value.value == 1.0 for t in runs for s in t.slots)
    broken = "#1 = 0\no1 repeat [5]\n#1 = [#1 + 1]\no2 if [#1 EQ 2]\no1 break\no2 endif\no1 endrepeat\nG0 X#1\n"
    assert xs(broken) == [2.0]


def test_return_values():
    # o-code.adoc "Subroutine return values": #<_value> after the call.
    text = "o123 sub\no123 endsub [3 * 4]\no123 call\nG0 X#<_value> Y#<_value_returned>\n"
    (target,) = parse(text).targets
    assert [s.value.value for s in target.slots] == [12.0, 1.0]


def test_recursion_that_ends():
    text = "o1 sub\n  o2 if [#1 GT 0]\n    #<_n> = [#<_n> + 1]\n    o1 call [#1 - 1]\n  o2 endif\no1 endsub\n" \
           "#<_n> = 0\no1 call [9]\nG0 X#<_n>\n"
    assert xs(text) == [9.0]


def test_lines_that_do_not_run_are_left_as_written_with_a_note():
    text = "o100 sub\n  G1 X5\no100 endsub\no101 if [0]\n  G1 X6\no101 endif\nG0 X1\nM2\nG0 X2\n"
    program = parse(text)
    assert [t.line for t in program.targets] == [7]
    notes = [(d.line, d.severity) for d in program.diagnostics if d.code == "not-executed"]
    assert notes == [(2, Severity.NOTE), (5, Severity.NOTE), (9, Severity.NOTE)]
    assert not any(isinstance(i, type(program.events[0])) and i.kind is EventKind.BRANCH for i in program.items)


def test_a_flow_on_a_machine_value_is_read_in_file_order():
    text = "#1 = 2\no1 if [#5061 GT 0]\n  G0 X#1\no1 endif\nG0 X3\n"
    program = parse(text)
    assert [t.line for t in program.targets] == [3, 5]
    assert isinstance(program.targets[0].slots[0].value, UnresolvedValue)
    assert [e.kind for e in program.events] == [EventKind.BRANCH, EventKind.BRANCH]


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize("text, where, words", [
    ("#1 = 0\nG0 X[10/#1]\n", (2, 9), ["division by zero", "10/#1"]),
    ("G0 X[10 MOD 0]\n", (1, 13), ["MOD by zero"]),
    ("G0 X#<nowhere>\n", (1, 5), ["#<nowhere>", "read before it is set"]),
    ("G0 X[SQRT[-1]]\n", (1, 6), ["SQRT", "negative"]),
    ("G0 X[ACOS[2]]\n", (1, 6), ["ACOS"]),
    ("G0 X[LN[0]]\n", (1, 6), ["LN"]),
    ("G0 X[[-8]**0.5]\n", (1, 6), ["non-integer power"]),
    ("G0 X[0**-1]\n", (1, 6), ["zero to a negative power"]),
    ("G0 X[10**400]\n", (1, 6), ["overflows"]),
    ("G0 X#6000\n", (1, 5), ["out of range"]),
    ("o200 call\n", (1, 1), ["o200", "no subroutine"]),
    ("o1 sub\no1 call\no1 endsub\no1 call\n", (2, 1), ["deeper than LinuxCNC's 10 levels"]),
    ("o1 while [1]\no1 endwhile\n", (2, 1), [f"{MAX_ITERATIONS} iterations"]),
    ("o1 do\no1 while [1 GT 0]\n", (2, 1), [f"{MAX_ITERATIONS} iterations"]),
    ("o1 if [1]\n", (1, 1), ["never closed"]),
    ("o1 endif\n", (1, 1), ["does not close"]),
    ("o1 break\n", (1, 1), ["outside an o1 loop"]),
])
def test_bad_input_is_a_located_error(text, where, words):
    with pytest.raises(EvaluationError) as caught:
        parse(text)
    error = caught.value
    assert (error.location.line, error.location.column) == where
    assert str(error).startswith(f"t.ngc:{where[0]}:{where[1]}: evaluation error:")
    for word in words:
        assert word in error.message


def test_errors_only_where_the_program_runs():
    assert xs("o1 sub\nG0 X[1/0]\no1 endsub\nG0 X1\n") == [1.0]


@pytest.mark.parametrize("line", ["M98 P100", "M99", "o1 goto"])
def test_a_subprogram_not_in_the_file_an_m99_in_the_main_program_and_gotos_are_not_followed(line):
    program = parse(f"#1 = 5\nG0 X#1\n{line}\nG0 X2\n")
    assert [d.code for d in program.diagnostics if d.severity is Severity.WARNING] == ["flow-not-followed"]
    assert isinstance(program.targets[0].slots[0].value, UnresolvedValue)  # file order: parameters unknown


@pytest.mark.parametrize("line", ["o200 callsub [1]", "o2 if [#1 GT 0] (a comment):w"])
def test_an_o_word_line_the_grammar_cannot_read_stops_the_flow_being_followed(line):
    # LinuxCNC's nestedcall.ngc has an O<g20sub> callsub; ngcgui's backlash.ngc has an editor's :w after an if.
    # Before, the subroutine seemed never called (its move "not reached", left as written) or the if's
    # endif was an error at the wrong line.
    program = parse(f"#1 = 5\no200 sub\nG0 X#1\no200 endsub\n{line}\no2 endif\nG0 X2\n")
    (warning,) = [d for d in program.diagnostics if d.code == "flow-not-followed"]
    assert warning.line == 5 and "the O-word line 5" in warning.message
    assert isinstance(program.targets[0].slots[0].value, UnresolvedValue)  # the sub's move: not known, not skipped


def test_a_computed_o_number_calls_the_subroutine_it_names():
    # LinuxCNC's interp_test_sub.ngc: o[150+50] call; and the multipass idiom, O#<sub> call.
    assert xs("o200 sub\nG0 X#1\no200 endsub\no[150+50] call [3]\n#<s> = 200\nO#<s> call [4]\n") == [3.0, 4.0]


@pytest.mark.parametrize("text, words", [
    ("o200 sub\nG0 X1\no200 endsub\no[200.5] call\n", ["o[200.5] call", "not a whole number"]),
])
def test_a_computed_o_number_that_is_no_whole_number_is_a_located_error(text, words):
    with pytest.raises(EvaluationError) as caught:
        parse(text)
    assert caught.value.location.line == 4 and all(w in caught.value.message for w in words)


def test_a_computed_o_number_on_anything_but_a_call_or_from_the_machine_is_not_followed():
    for text in ("o[100] sub\nG0 X#1\no[100] endsub\nG0 X1\n", "o200 sub\nG0 X1\no200 endsub\no[#5061] call\n"):
        program = parse("#1 = 2\n" + text)
        assert [d.code for d in program.diagnostics if d.severity is Severity.WARNING] == ["flow-not-followed"]


def test_an_o_number_is_a_number():
    # LinuxCNC reads O0100 and O100 as the same O-word (its G71test1_L2R.ngc opens one and closes the other).
    assert xs("O0100 sub\nG0 X[#1 * 2]\nO100 endsub\nO00100 call [4]\n") == [8.0]


def test_a_long_running_program_is_stopped_by_the_line_bound(monkeypatch):
    from rewriter.dialects.gcode import flow as _gcode_flow

    monkeypatch.setattr(_gcode_flow, "MAX_EXTRA_LINES", 50)
    with pytest.raises(EvaluationError, match="more than 50 lines"):
        parse("o1 repeat [100]\nG0 X1\nG0 X2\no1 endrepeat\n")
