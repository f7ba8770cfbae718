"""Where a G-code program starts, and where homing leaves the machine (issue 13, items 1 and 2).

Before a program has stated every robot axis nothing can know where the
machine is. The rewriter compensates a move there when the correction of the
axes it commands does not depend on the unstated ones, leaves it as written
with a warning otherwise, and takes ``--start`` or the signature's
``[gcode.home]`` table as the position. Landing is judged from the output
file with the independent models of ``independent.py``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from independent import ROOT, gantry_data, gantry_landing, prexyt_constants, prexyt_landing_of_poses

from rewriter.cli import EXIT_FAILED, main
from rewriter.ir import Dialect
from rewriter.dialects import parse_program
from rewriter.text.source import SourceText

PREXYT = ROOT / "signatures" / "prexyt-ets.toml"
GANTRY = ROOT / "signatures" / "cartesian-example.toml"


def rewrite(tmp_path: Path, text: str, signature: Path, *args: str) -> tuple[int, str]:
    program = tmp_path / "in.ngc"
    program.write_text(text)
    out = tmp_path / "out.ngc"
    code = main(["rewrite", str(program), "-s", str(signature), "-o", str(out), "--max-deviation", "none", *args])
    return code, out.read_text() if out.exists() else ""


def words_after(text: str, letters: str) -> list[np.ndarray]:
    """The absolute position after every motion line, NaN where the program has not said."""
    position = np.full(len(letters), np.nan)
    rows = []
    for target in parse_program(SourceText(text, "out.ngc"), Dialect.GCODE).targets:
        for slot in target.positions():
            if slot.axis in letters:
                position[letters.index(slot.axis)] = slot.value.value
        rows.append(position.copy())
    return rows


def test_a_leading_z_retract_on_a_gantry_is_compensated_without_x_and_y(tmp_path, capsys):
    # The gantry's Z axis leans (xz, yz squareness) but its height depends on the Z drive alone.
    text = "G21 G90\nG0 Z5\nG0 X100 Y50\nG1 X200 Y50 Z1 F300\n"
    code, out = rewrite(tmp_path, text, GANTRY)
    assert code == 0, capsys.readouterr().err
    assert "warning" not in capsys.readouterr().err
    rows = words_after(out, "XYZ")
    data = gantry_data()
    # The first move's landed height, with X and Y anywhere: the gantry's z row has no x or y term.
    for x, y in [(0.0, 0.0), (300.0, 200.0)]:
        landed = gantry_landing(data, np.array([x, y, rows[0][2]]))
        assert abs(landed[2] - 5.0) < 1e-4
    for row, intended in zip(rows[1:], [(100, 50, 5), (200, 50, 1)]):
        assert np.abs(gantry_landing(data, row) - intended).max() < 1e-4
    assert out.splitlines()[2] != "G0 Z5"


def test_a_move_whose_correction_needs_the_unstated_axes_is_left_as_written_with_a_warning(tmp_path, capsys):
    # On the PreXYT, y is corrected by an amount that depends on x and theta (x alone is not: rho1 = x - d1).
    text = "G21 G90\nG0 Y100\nG0 X150 Y100 C0\nG1 X201 Y137.5 F100\n"
    code, out = rewrite(tmp_path, text, PREXYT)
    err = capsys.readouterr().err
    assert code == 0, err
    assert "in.ngc:2:1: warning: left as written: G0" in err
    assert "--start X=...,C=..." in err
    lines = out.splitlines()
    assert lines[2] == "G0 Y100"  # after the marker
    c = prexyt_constants()
    rows = np.array(words_after(out, "XYC")[1:])
    landed = prexyt_landing_of_poses(c, rows)
    assert np.abs(landed[:, :2] - [[150, 100], [201, 137.5]]).max() < 1e-4


def test_start_gives_the_position_the_program_does_not_state(tmp_path, capsys):
    text = "G21 G90\nG0 X150\nG1 X201 Y137.5 F100\n"
    code, out = rewrite(tmp_path, text, PREXYT, "--start", "Y=100,C=0")
    err = capsys.readouterr().err
    assert code == 0, err
    assert "warning" not in err
    c = prexyt_constants()
    rows = np.array(words_after(out, "XYC"))
    # Words the program did not write carry the start position: Y=100, C=0 before any are added.
    rows = np.where(np.isnan(rows), [np.nan, 100.0, 0.0], rows)
    landed = prexyt_landing_of_poses(c, rows)
    assert np.abs(landed[:, :2] - [[150, 100], [201, 137.5]]).max() < 1e-4
    assert np.abs(landed[:, 2]).max() < 1e-4


def test_start_rejects_what_is_not_axis_equals_number(tmp_path, capsys):
    program = tmp_path / "p.ngc"
    program.write_text("G0 X1 Y1 Z1\n")
    with pytest.raises(SystemExit) as exit_:
        main(["rewrite", str(program), "-s", str(GANTRY), "--start", "Y"])
    assert exit_.value.code == 2
    assert "is not AXIS=VALUE" in capsys.readouterr().err


def test_after_g28_the_axes_are_unstated_until_the_program_states_them(tmp_path, capsys):
    text = "G21 G90\nG0 X10 Y10 Z10\nG28\nG1 Z0.3 F300\nG1 X20 Y20\n"
    code, out = rewrite(tmp_path, text, GANTRY)
    err = capsys.readouterr().err
    assert code == 0, err
    assert "warning" not in err  # Z's correction does not depend on X, Y: compensated
    rows = words_after(out, "XYZ")
    assert abs(gantry_landing(gantry_data(), [0.0, 0.0, rows[2][2]])[2] - 0.3) < 1e-4


def test_a_home_table_makes_the_position_after_g28_known(tmp_path, capsys):
    signature = tmp_path / "homed.toml"
    signature.write_text(GANTRY.read_text() + "\n[gcode.home]\nx = 0.0\ny = 300.0\nz = 100.0\n")
    text = "G21 G90\nG28\nG1 X50 F300\n"
    code, out = rewrite(tmp_path, text, signature)
    assert code == 0, capsys.readouterr().err
    rows = np.array(words_after(out, "XYZ"))
    # The added words are the ones the gantry needs to reach (50, 300, 100) from its home.
    command = np.where(np.isnan(rows[0]), [0.0, 300.0, 100.0], rows[0])
    assert np.abs(gantry_landing(gantry_data(), command) - [50, 300, 100]).max() < 1e-4
    assert "Y" in out.splitlines()[-1]


def test_g28_with_axis_words_homes_those_axes_and_leaves_its_words_alone(tmp_path, capsys):
    text = "G21 G90\nG0 X10 Y10 Z10\nG28 X0 Y0\nG1 Z2 F100\nG1 X30 Y30\n"
    code, out = rewrite(tmp_path, text, GANTRY)
    err = capsys.readouterr().err
    assert code == 0, err
    assert "in.ngc:3:1: note: G28" in err
    assert out.splitlines()[3] == "G28 X0 Y0"


def test_marlins_g28_x_y_homes_x_and_y_and_leaves_z_where_the_program_put_it(tmp_path, capsys):
    # Marlin's flag form: letters without values name the axes to home (before, the line was not read and
    # the machine's whole position was forgotten).
    signature = tmp_path / "homed.toml"
    signature.write_text(GANTRY.read_text() + "\n[gcode.home]\nx = 300.0\ny = 200.0\nz = 100.0\n")
    text = "G21 G90\nG0 X310 Y210 Z50\nG28 X Y\nG1 Z20 F300\nG1 X320\nM84 X Y E\n"
    code, out = rewrite(tmp_path, text, signature)
    err = capsys.readouterr().err
    assert code == 0, err
    lines = out.splitlines()
    assert lines[3] == "G28 X Y" and lines[6] == "M84 X Y E"
    rows = np.array(words_after(out, "XYZ"))
    # Every move after G28 X Y states the three axes it needs: X and Y from home, Z from line 2.
    assert len(rows) == 3  # G28 X Y is no target
    assert np.abs(gantry_landing(gantry_data(), rows[1:]) - [[300, 200, 20], [320, 200, 20]]).max() < 1e-4


def test_a_letter_without_a_value_on_a_move_is_a_line_not_read(tmp_path, capsys):
    code, _ = rewrite(tmp_path, "G21 G90\nG0 X1 Y1 Z1\nG1 X Y10\n", GANTRY)
    assert code == EXIT_FAILED
    assert ("in.ngc:3:4: unresolved target: a line not read: X has no value, and only Marlin's G28, M122, M17, "
            "M18, M569, M84 take letters alone") in capsys.readouterr().err


def test_a_probe_or_g53_move_is_left_as_written_and_its_axes_are_stated_again(tmp_path, capsys):
    text = "G21 G90\nG0 X10 Y10 Z10\nG38.2 Z5 F50\nG0 Z20\nG53 G0 Z0\nG0 X20 Y20\nG0 Z8\n"
    code, out = rewrite(tmp_path, text, GANTRY)
    err = capsys.readouterr().err
    assert code == 0, err
    assert "in.ngc:3:1: warning: left as written: G38.2: a probing move ends where the probe trips" in err
    assert "in.ngc:5:5: warning: left as written: G0: G53 moves in machine coordinates" in err
    lines = out.splitlines()
    assert lines[3] == "G38.2 Z5 F50" and lines[5] == "G53 G0 Z0"
    assert lines[4] != "G0 Z20" and lines[7] != "G0 Z8"  # Z stated again: compensated


def test_reprapfirmwares_endstop_moves_are_left_as_written_and_a_g43_h_is_no_endstop_move(tmp_path, capsys):
    # G1 H1 stops at the endstop (RepRapFirmware's homing files); H on a G43 line is a tool number.
    text = "G21 G90\nG0 X10 Y10 Z10\nG1 H1 X-240 F3000\nG0 X20 Y20\nG0 G43 H1 Z8\n"
    code, out = rewrite(tmp_path, text, GANTRY)
    err = capsys.readouterr().err
    assert code == 0, err
    assert "in.ngc:3:1: warning: left as written: G1 H1: RepRapFirmware's H1, H3 and H4 end the move where" in err
    lines = out.splitlines()
    assert lines[3] == "G1 H1 X-240 F3000"
    assert lines[4] != "G0 X20 Y20" and lines[5].startswith("G0 G43 H1 Z") and lines[5] != "G0 G43 H1 Z8"
    landed = gantry_landing(gantry_data(), words_after(out, "XYZ")[-1])
    assert np.abs(landed - [20, 20, 8]).max() < 1e-4


def test_a_position_lost_later_is_still_an_error(tmp_path, capsys):
    # #5061 is a probe result: only the machine knows it, so X is unknown after the line that uses it.
    text = "G21 G90\nG0 X10 Y10 Z10\nG0 X#5061\nG0 Y20\n"
    code, out = rewrite(tmp_path, text, GANTRY)
    assert code == EXIT_FAILED
    assert out == ""
    err = capsys.readouterr().err
    assert "in.ngc:3:1: unresolved target" in err
    assert "in.ngc:4:1: unresolved target: G0: the position of axis X is unknown" in err


def test_the_streaming_lane_and_the_whole_file_pipeline_agree_on_a_program_start(tmp_path, capsys):
    text = "G21 G90\nG0 Z5\n" + "".join(f"G1 X{10 + i} Y{20 + i % 7} Z{i % 3 + 1}\n" for i in range(200))
    program = tmp_path / "in.ngc"
    program.write_text(text)
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(program), "-s", str(GANTRY), "-o", str(out), "-q"]) == 0
    capsys.readouterr()
    assert main(["rewrite", str(program), "-s", str(GANTRY), "--diff"]) == 0
    diff = capsys.readouterr().out
    added = [line[1:] for line in diff.splitlines() if line.startswith("+") and not line.startswith("+++")]
    assert added and all(line in out.read_text().splitlines() for line in added)


def test_a_units_switch_carries_the_compensated_position_in_the_new_units(tmp_path, capsys):
    # X and Y are compensated in inches; after G21 the Z move must keep them where the machine is.
    text = "G20 G90\nG0 X1 Y1 Z1\nG21\nG1 Z10 F100\n"
    code, out = rewrite(tmp_path, text, GANTRY)
    assert code == 0, capsys.readouterr().err
    lines = out.splitlines()[1:]
    position, landed = np.zeros(3), []
    for line in lines[1:]:
        inch = 25.4 if "G21" not in "".join(lines[: lines.index(line) + 1]) else 1.0
        for axis, value in re.findall(r"([XYZ])([-+]?\d*\.?\d+)", line):
            position["XYZ".index(axis)] = float(value) * inch
        if re.search(r"[XYZ]", line):
            landed.append(gantry_landing(gantry_data(), position.copy()))
    assert np.abs(landed[0] - [25.4, 25.4, 25.4]).max() < 5e-4  # 5 decimals in inches: 0.25 µm
    assert np.abs(landed[1] - [25.4, 25.4, 10.0]).max() < 5e-4


def test_a_relative_move_left_as_written_keeps_the_axes_it_moves_known(tmp_path, capsys):
    # X is not stated when the G91 move runs: it is left as written, and moves X by 10 from wherever
    # that is; Z stays known through it, so the later G91 Z move is compensated from the G0 Z5.
    text = "G21 G90\nG0 Z5\nG91 G1 X10 F100\nG90 G0 X20 Y20\nG91 G1 Z-2\n"
    code, out = rewrite(tmp_path, text, GANTRY)
    err = capsys.readouterr().err
    assert code == 0, err
    assert "in.ngc:3:5: warning: left as written: G1" in err
    lines = out.splitlines()[1:]
    assert lines[2] == "G91 G1 X10 F100"
    position, relative, landed = np.zeros(3), False, []
    for line in lines[1:]:
        relative = "G91" in line or (relative and "G90" not in line)
        for axis, value in re.findall(r"([XYZ])([-+]?\d*\.?\d+)", line):
            i = "XYZ".index(axis)
            position[i] = position[i] + float(value) if relative else float(value)
        landed.append(gantry_landing(gantry_data(), position.copy()))
    z_first = float(re.search(r"Z([-+]?\d*\.?\d+)", lines[1]).group(1))
    # G0 X20 Y20 keeps Z at the compensated Z5; the G91 Z-2 (with the X, Y it needs) lands at Z3.
    landed_first = gantry_landing(gantry_data(), [20.0, 20.0, z_first])
    assert abs(landed_first[2] - 5.0) < 1.5e-4
    assert np.abs(landed[-1] - [20.0, 20.0, 3.0]).max() < 1.5e-4


def test_the_summary_counts_the_targets_left_as_written(tmp_path, capsys):
    text = "G21 G90\nG0 Y100\nG0 X150 Y100 C0\n"
    code, _ = rewrite(tmp_path, text, PREXYT)
    assert code == 0
    assert capsys.readouterr().err.splitlines()[-1] == (
        "1 program rewritten, 0 unchanged, 0 failed; 1 target left as written (see the warnings)")


def test_with_q_the_summary_says_where_the_reasons_are(tmp_path, capsys):
    code, _ = rewrite(tmp_path, "G21 G90\nG0 Y100\nG0 X150 Y100 C0\n", PREXYT, "-q")
    assert code == 0
    assert capsys.readouterr().err.splitlines() == [
        "1 program rewritten, 0 unchanged, 0 failed; 1 target left as written (run without -q to see why)"]
