"""Lines that run with different values (a subroutine called for each hole) on an affine signature.

One literal edit cannot serve every run; on a gantry the correction is one
affine expression around the line's own (rewriter.pipeline.repeated). The
landing is judged from the *output file*: the parser evaluates its
expressions run by run, and the commanded points go through the gantry
equations written out in ``tests/independent.py``.
"""

from __future__ import annotations

import tomllib

import numpy as np
from independent import ROOT, gantry_landing, gcode_moves, parsed, sample

from rewriter.cli import main
from rewriter.ir import Computed, Dialect

GANTRY = ROOT / "signatures" / "cartesian-example.toml"
PREXYT = ROOT / "signatures" / "prexyt-ets.toml"
COUNTERBORES = ROOT / "tests" / "data" / "gantry_counterbores.ngc"


def _rewrite(tmp_path, text: str, *options: str) -> tuple[int, str]:
    source, out = tmp_path / "p.ngc", tmp_path / "out.ngc"
    source.write_text(text)
    code = main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out), "-q", *options])
    return code, out.read_text() if out.exists() else ""


def test_every_run_of_every_line_lands_within_a_micrometre_and_keeps_its_expressions(tmp_path):
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(COUNTERBORES), "-s", str(GANTRY), "-o", str(out), "-q"]) == 0
    intended, commanded = gcode_moves(COUNTERBORES), gcode_moves(out)
    assert len(intended) == len(commanded) == 2 + 3 * 6  # every run of the subroutine's six lines
    data = tomllib.loads(GANTRY.read_text())
    ends = np.array([m.end for m in commanded])
    wanted = np.array([m.end for m in intended])
    assert np.abs(gantry_landing(data, ends) - wanted).max() < 1e-3  # mm
    assert np.abs(gantry_landing(data, wanted) - wanted).max() > 0.05  # what the correction is for
    # One text for every run: the expressions are kept, the parameters and O-words untouched.
    before, after = COUNTERBORES.read_text().splitlines(), out.read_text().splitlines()[1:]  # after the marker
    assert len(before) == len(after)
    for a, b in zip(parsed(COUNTERBORES, Dialect.GCODE).targets, parsed(out, Dialect.GCODE).targets):
        for old, new in zip(a.slots, b.slots):
            if isinstance(old.value, Computed):  # `X[#1 - #4]` -> `X[#1 - #4-0.000119986*[#1 - #4]+...]`
                kept = old.value.text[:-1] if old.value.appendable else "[" + old.value.text
                assert new.value.text.startswith(kept) and new.value.text != old.value.text
    assert [b for b in before if b.lstrip().startswith(("o", "("))] == \
           [a for a in after if a.lstrip().startswith(("o", "("))]


def test_the_arcs_stay_arcs_on_their_intended_path(tmp_path):
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(COUNTERBORES), "-s", str(GANTRY), "-o", str(out), "-q"]) == 0
    data = tomllib.loads(GANTRY.read_text())
    arcs = [(a, b) for a, b in zip(gcode_moves(COUNTERBORES), gcode_moves(out)) if a.kind == "arc"]
    assert len(arcs) == 6 and all(b.kind == "arc" for _, b in arcs)
    for intended, commanded in arcs:
        landed = gantry_landing(data, sample(commanded, 200))
        assert np.linalg.norm(landed - sample(intended, 200), axis=1).max() < 5e-3  # --max-deviation 5 µm


def _lands(tmp_path, text: str) -> str:
    """Rewrite ``text``; assert every run of every target lands within 1 µm (the output file, evaluated run by
    run, through the tests' gantry equations); the rewritten text."""
    source, out = tmp_path / "p.ngc", tmp_path / "out.ngc"
    source.write_text(text)
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out), "-q"]) == 0
    intended, commanded = gcode_moves(source), gcode_moves(out)
    assert len(intended) == len(commanded)
    ends, wanted = np.array([m.end for m in commanded]), np.array([m.end for m in intended])
    assert np.abs(gantry_landing(tomllib.loads(GANTRY.read_text()), ends) - wanted).max() < 1e-3  # mm
    return out.read_text()


def test_a_line_that_leaves_out_an_axis_uses_the_expression_that_set_it(tmp_path):
    # The gantry's X and Y corrections depend on Z (its squareness): the runs of `G1 X#1 Y#2` need the
    # depth of each call, which the line before set as [30 - #3].
    text = COUNTERBORES.read_text().replace("  G1 X#1 Y#2 Z[30 - #3]\n", "  G1 X#1 Y#2\n")
    line = _lands(tmp_path, text).splitlines()[10]
    assert line.startswith("  G1 X[#1-") and "*[30 - #3]" in line and "Z" not in line


def test_an_axis_the_correction_moves_gets_a_word_with_the_expression_that_set_it(tmp_path):
    # Moving Y alone moves the corrected X (X's correction depends on Y): X is written again, as #1 was.
    text = COUNTERBORES.read_text().replace("  G1 X#1 Y#2 Z[30 - #3]\n",
                                            "  G1 X#1 Y#2 Z[30 - #3]\n  G1 Y[#2 + 5]\n")
    line = _lands(tmp_path, text).splitlines()[11]
    assert line.startswith("  G1 Y[#2 + 5+") and " X[#1+" in line and "-0.000119986*#1-" in line


def test_a_left_out_axis_whose_expression_has_changed_since_is_refused_with_the_reason(tmp_path, capsys):
    # #3 changes after Z was set: [30 - #3] is no longer where Z is, so it cannot stand for Z.
    text = COUNTERBORES.read_text().replace("  G1 X#1 Y#2 Z[30 - #3]\n",
                                            "  G1 X#1 Y#2 Z[30 - #3]\n  #3 = [#3 + 0.5]\n  G1 X[#1 + 1] Y#2\n")
    code, written = _rewrite(tmp_path, text)
    err = capsys.readouterr().err
    assert code != 0 and written == ""
    assert f"{tmp_path / 'p.ngc'}:12:1: compensation error: G1: the line is executed 3 times" in err
    assert "the X correction differs between runs" in err  # X depends on Z through the squareness
    assert "Traceback" not in err


def test_with_unresolved_warn_the_refused_line_runs_as_written_and_the_rest_is_compensated(tmp_path, capsys):
    text = COUNTERBORES.read_text().replace("  G1 X#1 Y#2 Z[30 - #3]\n",
                                            "  G1 X#1 Y#2 Z[30 - #3]\n  #3 = [#3 + 0.5]\n  G1 X[#1 + 1] Y#2\n")
    code, written = _rewrite(tmp_path, text, "--unresolved", "warn")
    assert code == 0
    lines = written.splitlines()[1:]  # after the marker
    assert lines[11] == "  G1 X[#1 + 1] Y#2" and lines[12] != "  G0 X#1 Y#2 Z35"
    assert "left as written" in capsys.readouterr().err


def test_a_parallel_table_is_not_affine_so_the_lines_are_refused(tmp_path, capsys):
    text = "G21 G90\nG0 X160 Y90 C0\no1 sub\nG1 X[#1] Y100 C0 F100\no1 endsub\no1 call [170]\no1 call [180]\nM2\n"
    source = tmp_path / "p.ngc"
    source.write_text(text)
    assert main(["rewrite", str(source), "-s", str(PREXYT), "-o", str(tmp_path / "o.ngc"), "-q"]) != 0
    err = capsys.readouterr().err
    assert "executed 2 times with different values" in err and "correction is affine" in err


def test_undo_refuses_an_expression_correction_and_says_what_to_do(tmp_path, capsys):
    out, undone = tmp_path / "out.ngc", tmp_path / "undone.ngc"
    assert main(["rewrite", str(COUNTERBORES), "-s", str(GANTRY), "-o", str(out), "-q"]) == 0
    assert main(["rewrite", str(out), "-s", str(GANTRY), "-o", str(undone), "--undo", "-q"]) != 0
    err = capsys.readouterr().err
    assert "out.ngc:7:1: compensation error: G0: the line is executed 3 times" in err
    assert "rewrite the original program instead" in err and not undone.exists()


def test_a_deepening_loop_keeps_its_arcs_round_and_on_their_path(tmp_path):
    # The helical circle's corrected end misses its start (X and Y depend on Z): it gains I, X and a P word
    # in one insertion. The quarter arcs leave Z out and are out of square by ~4 µm on a 15 mm radius: the
    # centre moves onto the corrected chord's bisector, as for an arc that runs once; the R form gets the R
    # that puts it there.
    loop = ROOT / "tests" / "data" / "gantry_deepening_loop.ngc"
    text = _lands(tmp_path, loop.read_text())
    circle = text.splitlines()[7]  # after the marker and the header comment
    assert circle.endswith(" P2") and " I[" in circle and " X[" in circle
    data = tomllib.loads(GANTRY.read_text())
    arcs = [(a, b) for a, b in zip(gcode_moves(loop), gcode_moves(tmp_path / "out.ngc")) if a.kind == "arc"]
    assert len(arcs) == 9 and all(b.kind == "arc" for _, b in arcs)
    assert text.splitlines()[10].endswith(" R14.9997")
    for intended, commanded in arcs:
        landed = gantry_landing(data, sample(commanded, 400))
        assert np.linalg.norm(landed - sample(intended, 400), axis=1).max() < 5e-3  # --max-deviation 5 µm
