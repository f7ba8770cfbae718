"""Canned cycles (issue 13, item 5): the hole lands, the R level follows the depth axis.

The judge follows the output file's cycles itself (LinuxCNC: plane position and bottom sticky from
block to block while the cycle is in force, R too) and lands each hole's bottom and R level on the
example gantry's independent model.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from independent import ROOT, gantry_data, gantry_landing

from rewriter.cli import EXIT_FAILED, main

GANTRY = ROOT / "signatures" / "cartesian-example.toml"

PROGRAM = """G17 G90 G21
G0 X10 Y10 Z10
G98 G81 X20 Y20 Z1 R5 F100
X30 Y40
G99 G83 X50 Y60 Z2 R6 Q0.5
X70
Y80 Z1.5
G80
G0 Z10
"""


def holes(text: str) -> list[tuple[np.ndarray, float]]:
    """Each cycle block's hole (x, y, bottom) and its R level, followed by hand."""
    position, bottom, r, cycle, out = np.zeros(3), None, None, False, []
    for line in text.splitlines():
        words = {m.group(1).upper(): float(m.group(2)) for m in re.finditer(r"([A-Za-z])([-+]?\d*\.?\d+)", line)}
        codes = {f"G{c}" for c in re.findall(r"G(\d+)", line)}
        if codes & {"G81", "G83"}:
            cycle = True
        elif codes & {"G0", "G1", "G80"}:
            cycle = False
        if not cycle:
            for i, axis in enumerate("XYZ"):
                position[i] = words.get(axis, position[i])
            continue
        xy = [words.get("X", position[0]), words.get("Y", position[1])]
        bottom, r = words.get("Z", bottom), words.get("R", r)
        out.append((np.array([*xy, bottom]), r))
        position[:2] = xy
    return out


def test_a_cycle_lands_every_hole_at_its_bottom_and_its_r_level_on_the_depth_axis(tmp_path, capsys):
    source = tmp_path / "in.ngc"
    source.write_text(PROGRAM)
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out)]) == 0, capsys.readouterr().err
    intended, commanded = holes(PROGRAM), holes(out.read_text())
    assert len(intended) == len(commanded) == 5
    data = gantry_data()
    for (hole, r), (command, r_command) in zip(intended, commanded):
        assert np.abs(gantry_landing(data, command) - hole).max() < 1.5e-4
        # The controller keeps the hole's plane position while it moves to R: the level is what counts.
        assert abs(gantry_landing(data, [command[0], command[1], r_command])[2] - r) < 1.5e-4
    # As written, the holes miss by tens of micrometres.
    missed = max(np.abs(gantry_landing(data, hole) - hole).max() for hole, _ in intended)
    assert missed > 0.02


def test_the_move_after_a_cycle_starts_from_the_retract_level(tmp_path, capsys):
    # G98 from Z10 returns to Z10, G99 stays at R: the G0 after G80 moves from there.
    source = tmp_path / "in.ngc"
    source.write_text(PROGRAM)
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out)]) == 0
    last = out.read_text().splitlines()[-1]
    assert last.startswith("G0 Z") and "X" in last and "Y" in last  # Z10 at the last hole needs X, Y too


def g91_holes(text: str) -> list[tuple[np.ndarray, float]]:
    """Every hole (x, y, bottom) and R level of a G17 program, with LinuxCNC's G91 cycle rules.

    In G91 a cycle block's X/Y step from the hole before, its R from the Z the tool has before the
    block, its Z from R; R and the bottom are worked out once for the block's L holes. After each
    hole the tool is at R (G99), or back at the block's first Z when that is above R (G98).
    """
    position, absolute, cycle, retract, sticky, out = np.zeros(3), True, False, "G98", {}, []
    for line in text.splitlines():
        line = re.sub(r"\(.*?\)", "", line)
        words = {m.group(1).upper(): float(m.group(2)) for m in re.finditer(r"([A-Za-z])([-+]?\d*\.?\d+)", line)}
        codes = {f"G{float(c):g}" for c in re.findall(r"[Gg](\d+(?:\.\d+)?)", line)}
        absolute = False if "G91" in codes else True if "G90" in codes else absolute
        retract = "G99" if "G99" in codes else "G98" if "G98" in codes else retract
        cycle = True if "G81" in codes else False if codes & {"G0", "G1", "G80"} else cycle
        if not cycle:
            for i, axis in enumerate("XYZ"):
                if axis in words:
                    position[i] = words[axis] if absolute else position[i] + words[axis]
            continue
        assert not absolute, "this judge follows G91 cycles only"
        sticky.update({k: words[k] for k in "RZ" if k in words})
        level = position[2]
        clear = level + sticky["R"]
        for _ in range(int(words.get("L", 1))):
            position[0] += words.get("X", 0.0)
            position[1] += words.get("Y", 0.0)
            out.append((np.array([position[0], position[1], clear + sticky["Z"]]), clear))
            position[2] = level if retract == "G98" and level > clear else clear
    return out


G91_PROGRAM = """G17 G90 G21 {retract}
G0 X100 Y100 Z20
G91 G81 X10 Y5 Z-8 R-5 L3 F100
G81 X-20 Y10 L2
G90 G80 G0 Z30
M2
"""


@pytest.mark.parametrize("retract", ["G98", "G99"])
def test_an_incremental_cycle_lands_each_of_its_l_holes_written_out_where_they_need_it(tmp_path, retract):
    text = G91_PROGRAM.format(retract=retract)
    source, out, report = tmp_path / "in.ngc", tmp_path / "out.ngc", tmp_path / "report.json"
    source.write_text(text)
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out), "--report", str(report)]) == 0
    intended, commanded = g91_holes(text), g91_holes(out.read_text())
    assert len(intended) == len(commanded) == 5
    data = gantry_data()
    for (hole, r), (command, r_command) in zip(intended, commanded):
        assert np.abs(gantry_landing(data, command) - hole).max() < 1.5e-4
        assert abs(gantry_landing(data, [command[0], command[1], r_command])[2] - r) < 1.5e-4
    # The squareness makes the first block's holes need their own steps (the first starts from Z20,
    # the others from the level the cycle leaves): its L becomes 1 and the two holes after its first
    # follow as blocks of their own, which the report counts. The second block's two holes start
    # from a hole at the same depth: in G98 one step serves both, and it keeps its L2; in G99 the
    # second comes down from an R level on another spot of the squareness, and is written out too.
    lines = out.read_text().splitlines()
    assert [line.endswith("L1 F100") for line in lines[3:6]] == [True, False, False]
    kept = retract == "G98"
    assert lines[6].startswith("G81 X") and lines[6].endswith(" L2" if kept else " L1")
    assert len(lines) == len(text.splitlines()) + 3 + (not kept)
    targets = json.loads(report.read_text())["programs"][0]["targets"]
    assert [t["lines_added"] for t in targets if t["line"] in (3, 4)] == [0, 1, 1, 0, 0 if kept else 1]


def test_an_incremental_cycle_keeps_its_l_where_every_hole_needs_the_same_steps(tmp_path):
    # A gantry whose only error is where its origin is: the correction is a shift, the steps stay.
    shifted = tmp_path / "shifted.toml"
    shifted.write_text(GANTRY.read_text().replace("xy = 0.015", "xy = 0.0").replace("xz = -0.006", "xz = 0.0")
                       .replace("yz = 0.004", "yz = 0.0").replace("lead_error = 0.120e-3", "lead_error = 0.0")
                       .replace("lead_error = -0.080e-3", "lead_error = 0.0")
                       .replace("lead_error = 0.050e-3", "lead_error = 0.0"))
    text = G91_PROGRAM.format(retract="G98")
    source, out = tmp_path / "in.ngc", tmp_path / "out.ngc"
    source.write_text(text)
    assert main(["rewrite", str(source), "-s", str(shifted), "-o", str(out)]) == 0
    written = out.read_text().splitlines()
    assert "G91 G81 X10 Y5 Z-8 R-5 L3 F100" in written and "G81 X-20 Y10 L2" in written
    assert written[2] == "G0 X99.95 Y100.03 Z20"  # the shift is in the first absolute move


def test_an_incremental_cycle_whose_l_is_a_parameter_is_unresolved(tmp_path, capsys):
    source = tmp_path / "in.ngc"
    source.write_text("G17 G90 G21\n#1=4\nG0 X10 Y10 Z10\nG91 G81 X5 Z-3 R-5 L#1 F100\nG90 G80\n")
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(tmp_path / "out.ngc")]) == EXIT_FAILED
    assert "in.ngc:4:5: unresolved target: G81: its L (how many holes) is not a plain number" in \
        capsys.readouterr().err
    assert not (tmp_path / "out.ngc").exists()

@pytest.mark.parametrize("cycle", ["G71 P1 Q3 D0.5 F900 I0.5 K0.5", "G72 P1 Q3 D0.5", "G70 P1 Q3"])
def test_a_lathe_cycle_on_contour_lines_p_to_q_and_without_axis_words_is_refused_too(tmp_path, capsys, cycle):
    # The Fanuc-style form cuts from where the machine is, along the lines N1 to N3: before, a cycle line
    # without X or Z was read as no motion, and the program came back "unchanged" with its cycle uncompensated.
    # (A contour that is a subroutine is compensated: tests/test_gcode_lathe_cycles.py.)
    source = tmp_path / "lathe.ngc"
    source.write_text(f"G18 G90 G21\nG0 X25 Y0 Z1\n{cycle}\nN1 G0 X5\nN2 G1 Z-10\nN3 G1 X25\nM2\n")
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(tmp_path / "out.ngc")]) == EXIT_FAILED
    assert f"lathe.ngc:3:1: unsupported: {cycle.split()[0]}: a lathe cycle cuts a path" in capsys.readouterr().err
    assert not (tmp_path / "out.ngc").exists()


def test_from_below_r_the_retract_level_is_r_whether_or_not_g98_or_g99_is_set(tmp_path, capsys):
    # LinuxCNC raises the tool to R first and takes R as the level to go back to: G98 and G99 agree.
    text = "G17 G90 G21\nG0 X10 Y10 Z4\nG81 X20 Y20 Z1 R5 F100\nX30 Y40\nG80\nG1 X50 Y50 F100\n"
    source, out = tmp_path / "in.ngc", tmp_path / "out.ngc"
    source.write_text(text)
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out)]) == 0, capsys.readouterr().err
    data = gantry_data()
    lines = out.read_text().splitlines()
    r_level = float(re.search(r"R([-+]?\d*\.?\d+)", lines[3]).group(1))  # the tool stays at R: Z is not written
    words = {m.group(1): float(m.group(2)) for m in re.finditer(r"([XYZ])([-+]?\d*\.?\d+)", lines[-1])}
    assert "Z" not in words  # the G1 starts at R (Z5), whose X and Y corrections it carries
    assert np.abs(gantry_landing(data, [words["X"], words["Y"], r_level]) - [50, 50, 5]).max() < 1.5e-4
    # From above R, which level it is depends on the mode: without one the G1 after it is left as written.
    source.write_text(text.replace("Z4", "Z8"))
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out)]) == 0
    assert "depends on G98/G99, which the program has not set" in capsys.readouterr().err
    assert out.read_text().splitlines()[-1] == "G1 X50 Y50 F100"
