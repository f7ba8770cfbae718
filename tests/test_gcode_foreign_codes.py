"""G codes the rewriter does not know, and codes of other controllers (Fanuc, Haas, Marlin).

Before, an unknown G code was passed over and its line's axis words taken
as a move in the modal motion: ``G68 X0 Y0 R45`` (a Fanuc rotation) became a
move to the origin, ``G65 P9010 X1. Y2.`` (a macro call's arguments) had its
arguments "compensated", and the targets under a rotation or polar mode were
corrected as if neither were in force. Each case is judged from the command
line and the output file.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from independent import ROOT, gantry_data, gantry_landing, gcode_moves

from rewriter.cli import EXIT_FAILED, main

GANTRY = ROOT / "signatures" / "cartesian-example.toml"
START = "G21 G90 G17\nG0 X10 Y20 Z5\n"


def rewrite(tmp_path: Path, text: str, *args: str, signature: Path = GANTRY) -> tuple[int, Path]:
    program, out = tmp_path / "in.ngc", tmp_path / "out.ngc"
    program.write_text(text)
    return main(["rewrite", str(program), "-s", str(signature), "-o", str(out), "--max-deviation", "none",
                 *args]), out


def test_targets_under_a_fanuc_rotation_are_refused_naming_it(tmp_path, capsys):
    text = START + "G68 X0 Y0 R45.\nG1 X30 F100\nG1 Y40\nG69\nG1 X5 Y5 Z1\n"
    code, out = rewrite(tmp_path, text)
    err = capsys.readouterr().err
    assert code == EXIT_FAILED and not out.exists()
    assert "in.ngc:4:1: unsupported: G1: G68 at 3:1 (coordinate rotation on Fanuc and Haas" in err
    assert "in.ngc:5:1: unsupported: G1: G68 at 3:1" in err
    # No error on the G68 line itself (its warning says what it is), nor after G69 ends it (the line states every axis).
    assert not re.search(r"in\.ngc:[37]:\d+: (unsupported|unresolved)", err)


def test_under_warn_the_lines_under_a_rotation_come_back_as_written_and_the_rest_is_compensated(tmp_path, capsys):
    text = START + "G68 X0 Y0 R45.\nG1 X30 F100\nG69\nG1 X5 Y5 Z1\nG1 X6\n"
    code, out = rewrite(tmp_path, text, "--unresolved", "warn")
    err = capsys.readouterr().err
    assert code == 0, err
    lines = out.read_text().splitlines()[1:]  # after the marker
    original = text.splitlines()
    assert lines[2:5] == original[2:5]  # G68 (its X0 Y0 are no move), the G1 under it, G69
    assert lines[1] != original[1] and lines[5] != original[5] and lines[6] != original[6]
    assert "in.ngc:3:1: warning: G68 is coordinate rotation on Fanuc and Haas controllers" in err
    data = gantry_data()
    moves = [m for m in gcode_moves(out) if m.line in (3, 7, 8)]  # the marker is line 1
    wanted = np.array([[10.0, 20.0, 5.0], [5.0, 5.0, 1.0], [6.0, 5.0, 1.0]])
    assert np.abs(gantry_landing(data, np.array([m.end for m in moves])) - wanted).max() < 1e-3


def test_polar_mode_of_fanuc_is_not_read_as_cartesian_words(tmp_path, capsys):
    text = START + "G16\nG1 X10 Y45 F100\nG15\nG1 X5 Y5 Z1\n"
    code, out = rewrite(tmp_path, text)
    err = capsys.readouterr().err
    assert code == EXIT_FAILED and not out.exists()
    assert "in.ngc:4:1: unsupported: G1: G16 at 3:1 (polar coordinates on Fanuc and Haas" in err


def test_an_unknown_code_with_axis_words_is_no_move_and_its_words_are_kept(tmp_path, capsys):
    # Fanuc's G65 macro call: X and Y are the macro's arguments.
    text = START + "G65 P9010 X1. Y2.\nG1 X30 F100\n"
    code, out = rewrite(tmp_path, text)
    err = capsys.readouterr().err
    assert code == EXIT_FAILED and not out.exists()
    assert ("in.ngc:3:1: unresolved target: a line not read: G65 is not a LinuxCNC, Marlin or Grbl code the "
            "rewriter knows, so its axis words may be a move, arguments or a setting; the machine may be "
            "anywhere after it") in err
    assert "in.ngc:4:1: unresolved target: G1: the position of axis Y is unknown (after the unparsed" in err
    code, out = rewrite(tmp_path, text, "--unresolved", "warn")
    assert code == 0
    assert out.read_text().splitlines()[3:] == text.splitlines()[2:]


def test_an_unknown_code_without_axis_words_is_said_once_and_the_program_is_compensated(tmp_path, capsys):
    text = START + "G187 P3\nG1 X30 F100\nG187 P1\nG1 Y40\n"
    code, out = rewrite(tmp_path, text)
    err = capsys.readouterr().err
    assert code == 0, err
    assert err.count("G187 is not a LinuxCNC, Marlin or Grbl code") == 1
    assert "in.ngc:3:1: warning: G187" in err
    data = gantry_data()
    ends = np.array([m.end for m in gcode_moves(out)])
    wanted = np.array([[10.0, 20.0, 5.0], [30.0, 20.0, 5.0], [30.0, 40.0, 5.0]])
    assert np.abs(gantry_landing(data, ends) - wanted).max() < 1e-3
    assert np.abs(gantry_landing(data, wanted) - wanted).max() > 0.04  # what it corrects


def test_marlin_bed_levelling_leaves_the_machine_where_no_program_says(tmp_path, capsys):
    # With a home table the position after G28 is known; G29 probes the bed and ends where it ends, so the
    # next move that states only X cannot be corrected on a gantry whose X correction depends on Y.
    signature = tmp_path / "homed.toml"
    signature.write_text(GANTRY.read_text() + "\n[gcode.home]\nx = 300.0\ny = 200.0\nz = 50.0\n")
    homed = "G21 G90\nG28\nG1 X310 F300\nG1 Y210 Z5\n"
    code, _ = rewrite(tmp_path, homed, signature=signature)
    assert code == 0 and "left as written" not in capsys.readouterr().err
    code, out = rewrite(tmp_path, homed.replace("G28\n", "G28\nG29 ; mesh bed levelling\n"), signature=signature)
    err = capsys.readouterr().err
    assert code == 0, err
    assert "in.ngc:4:1: warning: left as written: G1: " in err and "after G29 at 3:1" in err
    assert out.read_text().splitlines()[4] == "G1 X310 F300"
