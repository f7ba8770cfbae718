"""Work offsets in G-code (issue 13, item 4): G54-G59.3, G10 L2/L20, G92/G52/G92.x, G53.

The judge follows the *output file* with LinuxCNC's rule written out again
here (machine = program + system origin + G92 offset) and lands it on the
example gantry's independent model. The robot's frame is the program's frame
at the first robot target.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from independent import ROOT, gantry_data, gantry_landing

from rewriter.cli import EXIT_FAILED, main

GANTRY = ROOT / "signatures" / "cartesian-example.toml"
SYSTEMS = ["G54", "G55", "G56", "G57", "G58", "G59", "G59.1", "G59.2", "G59.3"]


def words(line: str) -> dict[str, float]:
    return {m.group(1).upper(): float(m.group(2))
            for m in re.finditer(r"([A-Za-z])\s*([-+]?\d*\.?\d+)", re.sub(r"\(.*?\)", "", line))}


def robot_targets(text: str, origins: dict[str, np.ndarray] | None = None) -> list[np.ndarray]:
    """The machine-independent robot position of every move (G0/G1, with or without G53), by hand.

    Only what these tests write: absolute moves, ``G10 L2 Pn``, ``G10 L20 Pn``, ``G92``, ``G92.1``,
    ``G5x`` selection, ``G53``. Offsets start at the given origins (G92 at 0).
    """
    origins = {k: np.array(v, dtype=float) for k, v in (origins or {}).items()}
    g92 = np.zeros(3)
    current, program, reference, out = "G54", np.zeros(3), None, []
    for line in text.splitlines():
        w = words(line)
        codes = [c.upper() for c in re.findall(r"[Gg]\s*(\d+(?:\.\d+)?)", re.sub(r"\(.*?\)", "", line))]
        system = next((f"G{c}" for c in codes if f"G{c}" in SYSTEMS), None)
        if system and "10" not in codes:
            machine = program + origins[current] + g92
            current = system
            program = machine - origins[current] - g92
        if "10" in codes:
            name = SYSTEMS[int(w["P"]) - 1] if w.get("P", 0) else current
            given = np.array([w.get(a, np.nan) for a in "XYZ"])
            if int(w["L"]) == 2:
                origins[name] = np.where(np.isnan(given), origins[name], given)
            else:  # L20: the current point gets the given coordinates in system `name`
                machine = program + origins[current] + g92
                origins[name] = np.where(np.isnan(given), origins[name], machine - g92 - given)
                if name == current:
                    program = np.where(np.isnan(given), program, given)
            continue
        if "92" in codes:
            given = np.array([w.get(a, np.nan) for a in "XYZ"])
            g92 = np.where(np.isnan(given), g92, program + g92 - given)
            program = np.where(np.isnan(given), program, given)
            continue
        if "92.1" in codes:
            program = program + g92
            g92 = np.zeros(3)
            continue
        if not any(a in w for a in "XYZ"):
            continue
        given = np.array([w.get(a, np.nan) for a in "XYZ"])
        if "53" in codes:
            machine = np.where(np.isnan(given), program + origins[current] + g92, given)
            program = machine - origins[current] - g92
        else:
            program = np.where(np.isnan(given), program, given)
        machine = program + origins[current] + g92
        if reference is None:
            reference = origins[current] + g92
        out.append(machine - reference)
    return out


PROGRAM = """G21 G90 G54
G92.1
G10 L2 P1 X10 Y20 Z0
G10 L2 P2 X110 Y70 Z0
G0 X10 Y10 Z10
G1 X20 Y20 F100
G55
G0 X10 Y10
G1 X40 Y15
G54
G92 X0 Y0
G0 X5 Y5
G10 L20 P2 X1 Y1
G55
G1 X3 Y4
G54
G92.1
G0 X30 Y30
G53 G0 Z15
G0 Z8
"""


def test_offsets_the_program_sets_are_followed_and_land_every_target(tmp_path, capsys):
    source = tmp_path / "in.ngc"
    source.write_text(PROGRAM)
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out), "--max-deviation", "none"]) == 0, \
        capsys.readouterr().err
    origins = {"G54": [0.0, 0.0, 0.0], "G55": [0.0, 0.0, 0.0]}
    intended = robot_targets(PROGRAM, origins)
    commanded = robot_targets(out.read_text(), origins)
    assert len(intended) == len(commanded) == 9
    landed = np.array([gantry_landing(gantry_data(), c) for c in commanded])
    assert np.abs(landed - np.array(intended)).max() < 1.5e-4
    # As written the gantry misses by tens of micrometres: the offsets did not hide the correction.
    missed = np.array([gantry_landing(gantry_data(), c) for c in intended])
    assert np.abs(missed - np.array(intended)).max() > 0.02


def test_g92_and_g10_l20_numbers_follow_the_compensated_machine(tmp_path, capsys):
    source = tmp_path / "in.ngc"
    source.write_text(PROGRAM)
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out), "--max-deviation", "none"]) == 0
    lines = out.read_text().splitlines()[1:]  # after the marker
    # The machine is at the compensated point when G92 runs: its numbers change by as much.
    assert lines[10].startswith("G92 ") and lines[10] != "G92 X0 Y0"
    assert lines[12].startswith("G10 L20 P2 ") and lines[12] != "G10 L20 P2 X1 Y1"
    # G10 L2 is in machine coordinates, independent of where the machine is: unchanged.
    assert lines[2] == "G10 L2 P1 X10 Y20 Z0"


def test_a_system_whose_origin_nothing_gives_is_an_error_naming_what_to_give(tmp_path, capsys):
    source = tmp_path / "in.ngc"
    source.write_text("G21 G90 G54\nG0 X10 Y10 Z10\nG55\nG0 X20 Y20\n")
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out)]) == EXIT_FAILED
    err = capsys.readouterr().err
    assert "in.ngc:4:1: unresolved target" in err
    assert "the origin of G55, which the program does not set" in err
    assert "[gcode.work_offsets]" in err
    assert not out.exists()


def test_the_signature_can_give_the_work_offsets(tmp_path, capsys):
    signature = tmp_path / "offsets.toml"
    signature.write_text(GANTRY.read_text() + "\n[gcode.work_offsets.G54]\nx = 5.0\ny = 5.0\nz = 0.0\n"
                         "\n[gcode.work_offsets.G55]\nx = 105.0\ny = 55.0\nz = 0.0\n")
    # G92.1 first: LinuxCNC keeps G92 between runs, and a G53 move needs to know it.
    text = "G21 G90 G54 G92.1\nG0 X10 Y10 Z10\nG55\nG0 X20 Y20\nG53 G0 Z30\n"
    source = tmp_path / "in.ngc"
    source.write_text(text)
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(source), "-s", str(signature), "-o", str(out), "--max-deviation", "none"]) == 0, \
        capsys.readouterr().err
    origins = {"G54": [5.0, 5.0, 0.0], "G55": [105.0, 55.0, 0.0]}
    intended, commanded = robot_targets(text, origins), robot_targets(out.read_text(), origins)
    landed = np.array([gantry_landing(gantry_data(), c) for c in commanded])
    assert np.abs(landed - np.array(intended)).max() < 1.5e-4
    assert np.allclose(intended[1], [120.0, 70.0, 10.0])  # G55's X20 is machine 125, robot 120
    assert "warning" not in capsys.readouterr().err


@pytest.mark.parametrize("text, why", [
    ("G21 G90\nG0 X1 Y1 Z1\nG10 L2 P2 X0 Y0 R45\nG55\nG0 X2 Y2\n", "rotates G55 by 45°"),
    ("G21 G90\nG0 X1 Y1 Z1\nG92.1\nG0 X2 Y2\n", "the G92 offset in force when the program starts"),
])
def test_offsets_nothing_here_follows_are_errors_with_the_reason(tmp_path, capsys, text, why):
    source = tmp_path / "in.ngc"
    source.write_text(text)
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(tmp_path / "out.ngc")]) == EXIT_FAILED
    assert why in capsys.readouterr().err


def test_the_signature_can_say_the_g92_offset_a_program_starts_with(tmp_path, capsys):
    # The program clears G92 only after its first move (g76.ngc in the corpus does so): where the frame
    # then goes depends on the offset it started with, which LinuxCNC keeps between runs.
    text = "G21 G90 G54\nG0 X10 Y10 Z10\nG92 Z0\nG0 Z-2\nG92.1\nG0 X20 Y20 Z5\n"
    source, out = tmp_path / "in.ngc", tmp_path / "out.ngc"
    source.write_text(text)
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out)]) == EXIT_FAILED
    assert "[gcode.work_offsets.G92]" in capsys.readouterr().err and not out.exists()
    signature = tmp_path / "cleared.toml"
    signature.write_text(GANTRY.read_text() + "\n[gcode.work_offsets.G92]\nx = 0.0\ny = 0.0\nz = 0.0\n")
    assert main(["rewrite", str(source), "-s", str(signature), "-o", str(out), "--max-deviation", "none"]) == 0, \
        capsys.readouterr().err
    origins = {"G54": [0.0, 0.0, 0.0]}
    intended, commanded = robot_targets(text, origins), robot_targets(out.read_text(), origins)
    assert np.allclose(intended, [[10, 10, 10], [10, 10, 8], [20, 20, 5]])
    landed = np.array([gantry_landing(gantry_data(), c) for c in commanded])
    assert np.abs(landed - np.array(intended)).max() < 1.5e-4
