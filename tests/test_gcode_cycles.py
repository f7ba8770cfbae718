"""Canned cycles (issue 13, item 5): the hole lands, the R level follows the depth axis.

The judge follows the output file's cycles itself (LinuxCNC: plane position and bottom sticky from
block to block while the cycle is in force, R too) and lands each hole's bottom and R level on the
example gantry's independent model.
"""

from __future__ import annotations

import re
import tomllib

import numpy as np
from independent import ROOT, gantry_landing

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


def gantry_data() -> dict:
    data = tomllib.loads(GANTRY.read_text())
    return {**data, "identified": {**data["nominal"], **data["identified"]}}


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


def test_an_incremental_cycle_is_refused_with_the_reason(tmp_path, capsys):
    source = tmp_path / "in.ngc"
    source.write_text("G17 G90 G21\nG0 X10 Y10 Z10\nG91 G81 X5 Z-3 R-5 L4 F100\nG90 G80\n")
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(tmp_path / "out.ngc")]) == EXIT_FAILED
    err = capsys.readouterr().err
    assert "in.ngc:3:5: unsupported: G81: a canned cycle in G91" in err
    assert not (tmp_path / "out.ngc").exists()
