"""Lathe diameter mode (G7): X words are diameters, so nothing under it may be corrected as radii.

LinuxCNC (and grblHAL) halve an X word as they read it while G7 is in force
(interp_convert.cc, ``convert_lathe_diameter_mode``); G8, the default, ends
it. Before, G7 was passed over: ``G7`` then ``G1 X40`` was corrected as if
the tool were at X40, and the correction was written unscaled into a number
the controller halves, a silent error of about half the correction plus the
gradient over the wrong radius. The rewriter does not follow diameter mode
yet, so the targets under it are refused, named, and left as written under
``--unresolved warn``; both the streaming lane and the whole-file pipeline
decline them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from independent import ROOT, gantry_data, gantry_landing, gcode_moves

from rewriter.cli import EXIT_FAILED, main

GANTRY = ROOT / "signatures" / "cartesian-example.toml"


def rewrite(tmp_path: Path, text: str, *args: str) -> tuple[int, Path]:
    program, out = tmp_path / "in.ngc", tmp_path / "out.ngc"
    program.write_text(text)
    return main(["rewrite", str(program), "-s", str(GANTRY), "-o", str(out), *args]), out


def test_targets_in_diameter_mode_are_refused_by_default(tmp_path, capsys):
    code, out = rewrite(tmp_path, "G18 G21 G7\nG0 X20 Z50 Y0\nG1 X40 Z40\nM2\n")
    err = capsys.readouterr().err
    assert code == EXIT_FAILED and not out.exists()
    for line in (2, 3):
        assert (f"in.ngc:{line}:1: unsupported: G{line - 2}: lathe diameter mode (G7) is in force, in which X words "
                "are diameters") in err
    assert "program the lathe in radius mode (G8)" in err


def test_radius_mode_is_compensated_and_lines_under_g7_come_back_as_written(tmp_path, capsys):
    text = "G18 G21 G8\nG0 X10 Z50 Y0\nG7\nG1 X20 Z40\nG1 Z38\nG8\nG1 X5 Z47\nG1 Z48\nM2\n"
    code, out = rewrite(tmp_path, text, "--unresolved", "warn")
    err = capsys.readouterr().err
    assert code == 0, err
    written, original = out.read_text().splitlines()[1:], text.splitlines()  # after the marker line
    assert written[2:6] == original[2:6]  # G7, the two moves under it, G8: as written
    assert "in.ngc:4:1: warning: not compensated, left as written: G1: lathe diameter mode (G7)" in err
    assert "in.ngc:5:1: warning: not compensated, left as written: G1: lathe diameter mode (G7)" in err
    # The moves in radius mode land where they say on the identified gantry (marker: line 1).
    moves = [m for m in gcode_moves(out) if m.line in (3, 8, 9)]
    wanted = np.array([[10.0, 0.0, 50.0], [5.0, 0.0, 47.0], [5.0, 0.0, 48.0]])
    assert np.abs(gantry_landing(gantry_data(), np.array([m.end for m in moves])) - wanted).max() < 1e-3


def test_a_large_program_switching_to_g7_is_refused_at_its_line_not_streamed(tmp_path, capsys):
    # Long enough for the streaming lane: the G7 line's moves must meet the tracker's rule, not the lane's.
    moves = "".join(f"G1 X{10 + (i % 50) * 0.1:.1f} Z{50 - (i % 70) * 0.1:.1f}\n" for i in range(20_000))
    text = "G18 G21 G8\nG0 X10 Z50 Y0\n" + moves + "G7\nG1 X30 Z49\n" + moves + "M2\n"
    code, out = rewrite(tmp_path, text)
    err = capsys.readouterr().err
    assert code == EXIT_FAILED and not out.exists()
    assert f"in.ngc:{20_004}:1: unsupported: G1: lathe diameter mode (G7) is in force" in err
