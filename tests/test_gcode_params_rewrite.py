"""A parametric G-code program is rewritten and stays parametric; bad input is refused.

The landing is judged from the *output file*: its expressions are evaluated
by the parser (the offline evaluator), and the commanded poses are run
through the PreXYT equations written out in ``tests/independent.py``.
"""

from __future__ import annotations

import math
from decimal import Decimal

import numpy as np
import pytest
from independent import ROOT, prexyt_pose_errors

from rewriter.pipeline import plan as plan_module
from rewriter.cli import main
from rewriter.pipeline.columnar import Declined, rewrite_file
from rewriter.text.edits import Edit
from rewriter.errors import VerificationError
from rewriter.ir import Computed, Dialect
from rewriter.dialects.gcode.read import parse_gcode
from rewriter.pipeline.plan import corrected_expression
from rewriter.pipeline.options import RewriteOptions, Unresolved
from rewriter.pipeline.rewrite import rewrite_text
from rewriter.robot.signature import load_signature
from rewriter.text.source import SourceText, Span

PREXYT = ROOT / "signatures" / "prexyt-ets.toml"
GANTRY = load_signature(ROOT / "signatures" / "cartesian-example.toml")

# Every coordinate is an expression: numbered, named local and global parameters, functions,
# a subroutine called once with arguments, a taken and an untaken branch, a comparison.
PARAMETRIC = """\
G21 G90 G17
#1 = 160
#2 = 90
#3 = 0.01
#<step> = 20
#<_turn> = 2.5
G0 X[#1] Y[#2] C#<_turn>
G1 X[#1+#<step>] Y[#2+#<step>*2] C[#<_turn>*2] F1000
G1 X[2019*#3+#1] Y[#2+40*SIN[30]] C-#<_turn>
o100 sub
  G1 X[#1+#2/10] Y[#2*2-100] C[#3 GT 0]
o100 endsub
o100 call [200] [110] [1]
o101 if [#<step> GT 10]
  G1 X[#1+ABS[-55]] Y[#2+#<step>**2/10] C[ATAN[1]/[1]/10]
o101 else
  G1 X200 Y100 C0
o101 endif
#1 = [#1 + 50]
G1 X#1 Y[#2 + 60] C[-#<_turn> MOD 2]
M2
"""


def poses(program) -> tuple[np.ndarray, list[Computed]]:
    """(x, y, theta) of every target, as the program runs; and the values as written."""
    rows, values = [], []
    for target in program.targets:
        words = {s.axis: s.value for s in target.slots}
        rows.append([words[a].value for a in "XYC"])
        values += [words[a] for a in "XYC"]
    return np.array(rows), values


def test_a_parametric_program_lands_within_a_micrometre_and_keeps_its_expressions(tmp_path):
    source, out = tmp_path / "parametric.ngc", tmp_path / "out.ngc"
    source.write_text(PARAMETRIC)
    assert main(["rewrite", str(source), "-s", str(PREXYT), "-o", str(out), "-q", "--max-deviation", "none"]) == 0
    before = parse_gcode(SourceText(PARAMETRIC, "in"))
    after = parse_gcode(SourceText(out.read_text(), "out"))
    intended, written = poses(before)
    commanded, rewritten = poses(after)
    assert len(intended) == 6
    xy, theta, as_written = prexyt_pose_errors(commanded, intended)
    assert xy < 1e-3 and theta < 1e-4  # mm, degrees
    assert as_written > 0.5
    # Each expression is kept, the correction added to it; the parameter settings are untouched.
    for old, new in zip(written, rewritten):
        assert isinstance(old, Computed) and isinstance(new, Computed)
        kept = old.text[:-1] if old.appendable else "[" + old.text
        assert new.text.startswith(kept) and new.text != old.text, (old.text, new.text)
    settings = [line for line in PARAMETRIC.splitlines() if "=" in line or line.startswith("o")]
    assert settings == [line for line in out.read_text().splitlines() if "=" in line or line.startswith("o")]


@pytest.mark.parametrize("text, appendable, written, expected", [
    ("[2019*#3+#5]", True, "10.00123", "[2019*#3+#5+0.00123]"),
    ("#1004", False, "9.9979", "[#1004-0.0021]"),
    ("-#1", False, "-9.999", "[-#1+0.0010]"),
    ("[#1 GT 2]", False, "10.0012", "[[#1 GT 2]+0.0012]"),
    ("SIN[30]", False, "10.0001", "[SIN[30]+0.0001]"),
])
def test_a_computed_value_gains_the_correction_inside_or_around_its_brackets(text, appendable, written, expected):
    value = -10.0 if text == "-#1" else 10.0
    computed = Computed(text, Span(5, 5 + len(text)), value, appendable)
    places = max(4, len(written.partition(".")[2]))
    edit, executed = corrected_expression(computed, Decimal(written), places)
    assert edit == Edit(computed.span, text, expected)
    assert executed == Decimal(written)


def test_a_correction_that_rounds_to_nothing_leaves_the_expression_alone():
    computed = Computed("[#1*2]", Span(0, 6), 4.0, True)
    assert corrected_expression(computed, Decimal("4.00001"), 4) == (None, Decimal("4.0"))


def test_the_read_back_evaluates_the_output_expressions(monkeypatch):
    """A spelling that does not say what the plan says is caught by _verify, which evaluates it."""
    real = plan_module.corrected_expression

    def off_by_a_digit(value, written, places):
        edit, executed = real(value, written, places)
        if edit is None:
            return edit, executed
        return Edit(edit.span, edit.old_text, edit.new_text[:-1] + "+0.001]"), executed

    monkeypatch.setattr(plan_module, "corrected_expression", off_by_a_digit)
    source = SourceText(PARAMETRIC, "p.ngc")
    with pytest.raises(VerificationError):
        rewrite_text(source, Dialect.GCODE, load_signature(PREXYT), RewriteOptions(max_deviation=None))


@pytest.mark.parametrize("text, where", [
    ("G21 G90\n#1 = 0\nG0 X[160/#1] Y90 C0\n", ":3:10:"),
    ("G21 G90\nG0 X#<x> Y90 C0\n", ":2:5:"),
    ("G21 G90\no7 call\n", ":2:1:"),
    ("G21 G90\no1 sub\no1 call\no1 endsub\no1 call\n", ":3:1:"),
    ("G21 G90\no1 while [1]\nG0 X160 Y90 C0\no1 endwhile\n", ":4:1:"),
])
def test_bad_input_is_refused_with_its_place_and_nothing_is_written(tmp_path, capsys, text, where):
    source, out = tmp_path / "bad.ngc", tmp_path / "out.ngc"
    source.write_text(text)
    assert main(["rewrite", str(source), "-s", str(PREXYT), "-o", str(out)]) != 0
    err = capsys.readouterr().err
    assert f"{source}{where} evaluation error:" in err
    assert "Traceback" not in err and not out.exists()


@pytest.mark.parametrize("line", ["#1 = 12", "o1 if [1]\no1 endif", "G1 X[10+2] Y20", "G1 X#1 Y20"])
def test_the_lane_declines_parameters_expressions_and_o_words(tmp_path, line):
    path = tmp_path / "p.ngc"
    path.write_text(f"G21 G90\nG0 X10 Y10 Z10\n{line}\nG1 X25 Y25 Z12 F100\nM30\nG0 X1 Y1 Z1\n")
    with pytest.raises(Declined):
        rewrite_file(path, tmp_path / "out.ngc", GANTRY, 5e-6)
    assert not (tmp_path / "out.ngc").exists()


def test_a_line_run_twice_is_not_edited(tmp_path):
    text = "G21 G90\nG0 X160 Y90 C0\no1 sub\nG1 X[#1] Y100 C0 F100\no1 endsub\no1 call [170]\no1 call [180]\nG1 X200 Y120 C1\n"
    source = SourceText(text, "twice.ngc")
    result = rewrite_text(source, Dialect.GCODE, load_signature(PREXYT),
                          RewriteOptions(max_deviation=None, unresolved=Unresolved.WARN))
    lines = result.text.splitlines()
    assert "G1 X[#1] Y100 C0 F100" in lines  # unchanged
    assert any("executed 2 times with different values" in w for w in result.warnings)
    assert lines[-1] != "G1 X200 Y120 C1"  # the last target is absolute and complete: compensated
    assert math.isfinite(float(lines[-1].split()[1][1:]))


def test_undo_takes_the_added_corrections_off_again(tmp_path):
    source, out, undone = tmp_path / "p.ngc", tmp_path / "out.ngc", tmp_path / "undone.ngc"
    source.write_text(PARAMETRIC)
    common = ["-s", str(PREXYT), "-q", "--max-deviation", "none"]
    assert main(["rewrite", str(source), "-o", str(out), *common]) == 0
    assert main(["rewrite", str(out), "-o", str(undone), "--undo", *common]) == 0
    # `X[#1]` and `X#1` are compensated alike (`X[#1-0.9487]`); undone, the brackets go.
    assert undone.read_text() == PARAMETRIC.replace("X[#1] Y[#2] ", "X#1 Y#2 ")
