"""Fanuc-style subprograms: ``M98 P<n> L<k>`` runs the lines after ``O<n>`` k times, each up to ``M99``.

LinuxCNC, Mach3 and Fanuc share the form (GRBL-Plotter's wiki shows the same
programs). The rewriter follows the calls offline; where it cannot (a
subprogram stored on the machine), the program is read in file order and the
M98 is a barrier: where the machine is after it is not known. Landing is
judged from the output file, whose runs the test follows itself.
"""

from __future__ import annotations

import re

import numpy as np
from independent import ROOT, gantry_data, gantry_landing

from rewriter.cli import EXIT_FAILED, main
from rewriter.dialects import parse_program
from rewriter.ir import Dialect
from rewriter.text.source import SourceText

GANTRY = ROOT / "signatures" / "cartesian-example.toml"
# A pocket row: the subprogram steps 10 mm in X (G91) and cuts down and up; called three times.
PROGRAM = """O0001 (MAIN)
G90 G21 G17
G0 X20 Y30 Z20
M98 P1000 L3
G0 Z10
M30
O1000 (STEP AND PLUNGE)
G91 G1 X10 F300
G1 Z-6
G0 Z6
G90
M99
"""


def rewrite(tmp_path, text, *args):
    program, out = tmp_path / "in.ngc", tmp_path / "out.ngc"
    program.write_text(text)
    code = main(["rewrite", str(program), "-s", str(GANTRY), "-o", str(out), "--max-deviation", "none", *args])
    return code, out


def number(line: str, letter: str) -> float:
    return float(re.search(rf"{letter}(-?[\d.]+)", line).group(1))


def test_a_subprogram_called_three_times_lands_on_every_run(tmp_path, capsys):
    code, out = rewrite(tmp_path, PROGRAM)
    assert code == 0, capsys.readouterr().err
    lines = out.read_text().splitlines()[1:]  # after the marker
    start = np.array([number(lines[2], a) for a in "XYZ"])
    step = np.array([number(lines[7], "X"), 0.0, 0.0])
    plunge = np.array([0.0, 0.0, number(lines[8], "Z")])
    rise = np.array([0.0, 0.0, number(lines[9], "Z")])
    # The runs as the controller makes them: start, then per run a step, a plunge and a rise.
    commanded, wanted, at = [start], [[20.0, 30.0, 20.0]], start
    for k in range(1, 4):
        for move, z in ((step, 20.0), (plunge, 14.0), (rise, 20.0)):
            at = at + move
            commanded.append(at)
            wanted.append([20.0 + 10 * k, 30.0, z])
    data = gantry_data()
    landed = gantry_landing(data, np.array(commanded))
    assert np.abs(landed - wanted).max() < 1e-3  # mm
    assert np.abs(gantry_landing(data, np.array(wanted)) - wanted).max() > 0.04  # what it corrects
    assert lines[10:] == PROGRAM.splitlines()[10:]  # G90, M99


def test_a_subprogram_not_in_the_file_makes_its_call_a_barrier(tmp_path, capsys):
    text = PROGRAM.replace("M98 P1000 L3", "M98 P2000").replace("G0 Z10", "G0 X50")
    code, out = rewrite(tmp_path, text)
    err = capsys.readouterr().err
    assert code == EXIT_FAILED and not out.exists()
    assert "in.ngc:5:1: unresolved target: G0: the position of axis Y is unknown (after jump M98 at 4:1)" in err
    code, out = rewrite(tmp_path, text, "--unresolved", "warn")
    err = capsys.readouterr().err
    assert code == 0
    assert ("in.ngc:4:1: warning: the program's flow depends on M98 P2000, whose subprogram O2000 is not in "
            "this file") in err
    assert out.read_text().splitlines()[5] == "G0 X50"  # left as written


def test_m99_in_the_main_program_is_not_followed(tmp_path, capsys):
    code, out = rewrite(tmp_path, "G90 G21\nO0001\nG0 X1 Y1 Z1\nM99\n", "--unresolved", "warn")
    err = capsys.readouterr().err
    assert code == 0, err
    assert "an M99 outside a called subprogram (the main program starts over)" in err


def test_a_subroutine_called_by_a_computed_o_number_is_followed_and_lands(tmp_path):
    # LinuxCNC's interp_test_sub.ngc: o100 calls o[150+50] with its arguments plus one, two and three.
    text = ("G21 G90\no100 sub\no[150+50] call [100+#1] [200+#2] [10+#3]\no100 endsub\n"
            "o200 sub\nG0 X#1 Y#2 Z#3\no200 endsub\no100 call [.1] [.2] [.3]\no100 call [.4] [.5] [.6]\nM2\n")
    code, out = rewrite(tmp_path, text)
    assert code == 0
    written = out.read_text()
    assert "X[#1" in written  # one line, two runs: written as an expression of its arguments
    runs = parse_program(SourceText(written, "out.ngc"), Dialect.GCODE).targets
    commanded = np.array([[s.value.value for s in t.positions()] for t in runs])
    landed = gantry_landing(gantry_data(), commanded)
    assert np.abs(landed - [[100.1, 200.2, 10.3], [100.4, 200.5, 10.6]]).max() < 1e-4
