"""LinuxCNC's lathe cycles G70, G71, G72: the start point and the contour are compensated.

A cycle rapids to its X Z, reads the lines of subroutine Q as a contour of
segments in X and Z starting there, and cuts passes the controller works
out from it (interp_g7x.cc). The rewriter compensates the start point and
the contour's lines, once for every cycle that reads them, and forgets X
and Z after the cycle (it ends where the controller's passes end). Judged
from the output file: its contour points and start points, read back with
the tests' own walk of the lines, land on the programmed ones through the
tests' gantry equations.

The example gantry's Y errors (an origin 30 µm off, XY and YZ squareness)
need a Y move at every X Z point, which a lathe cycle cannot make: that is
refused by name. A lathe's signature has no such coupling; the tests use
the example gantry with those errors zeroed as one.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from independent import ROOT, gantry_data, gantry_landing, lathe_contour

from rewriter.cli import EXIT_FAILED, main

GANTRY = ROOT / "signatures" / "cartesian-example.toml"

#: A turned pawn-like contour (LinuxCNC's G7x conventions: X radius, G18, I K from the start).
CONTOUR = """\
O100 SUB
  G0 X0.5 Z3
  G2 X2.5 Z1 I2.0 K0.0
  G1 X3.0 Z-1.0
  G1 Z-4.0
  X2.25 Z-5.25
  G3 X6.0 Z-9.0 I0.0 K-3.75
  G1 X10 A0.2
  G1 Z-20
  G0 X15.0
O100 ENDSUB
"""
PROGRAM = ("G18 G21 G90 F400\nG0 X20 Y0 Z10\n" + CONTOUR
           + "G71 Q100 X15 Z3 D1 I1 R0.3\nG70 Q100 X16 Z3 D0.5 P2\nG0 X20 Z10\nM2\n")


def _signature(directory: Path, lathe: bool) -> Path:
    """The example gantry with travels wide enough for any contour (only the semantics count), and as a lathe
    would be: no error that couples Y with X and Z."""
    text, count = re.subn(r"(?m)^travel = \[.*\]$", "travel = [-100000.0, 100000.0]", GANTRY.read_text())
    assert count == 3
    if lathe:
        text, count = re.subn(r"(?ms)^(\[identified\]\n)xy = [^\n]*\n(xz = [^\n]*\n)yz = [^\n]*\norigin = [^\n]*\n",
                              r"\1xy = 0.0\n\2yz = 0.0\norigin = [0.050, 0.0, 0.0]\n", text)
        assert count == 1
    path = directory / ("lathe.toml" if lathe else "gantry.toml")
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def lathe(tmp_path_factory) -> Path:
    return _signature(tmp_path_factory.mktemp("signature"), lathe=True)


@pytest.fixture(scope="module")
def gantry(tmp_path_factory) -> Path:
    return _signature(tmp_path_factory.mktemp("signature"), lathe=False)


def rewrite(tmp_path: Path, text: str, signature: Path, *args: str) -> tuple[int, Path]:
    program, out = tmp_path / "in.ngc", tmp_path / "out.ngc"
    program.write_text(text)
    return main(["rewrite", str(program), "-s", str(signature), "-o", str(out), *args]), out


def starts(text: str) -> list[tuple[float, float]]:
    return [(float(m.group(1)), float(m.group(2))) for m in re.finditer(r"G7[01] Q100 X(\S+) Z(\S+)", text)]


def test_the_contour_and_the_start_points_land_where_the_program_says(lathe, tmp_path, capsys):
    code, out = rewrite(tmp_path, PROGRAM, lathe)
    err = capsys.readouterr().err
    assert code == 0, err
    written = out.read_text()
    data = gantry_data(lathe)

    def landed(points: list[tuple[float, float]]) -> np.ndarray:
        return gantry_landing(data, np.array([[x, 0.0, z] for x, z in points]))[:, [0, 2]]

    wanted = lathe_contour(PROGRAM, "100", (15.0, 3.0))
    got = lathe_contour(written, "100", starts(written)[0])
    assert len(got) == len(wanted) == 9
    assert np.abs(landed(got) - np.array(wanted)).max() < 1.5e-4
    assert np.abs(landed(starts(written)) - np.array(starts(PROGRAM))).max() < 1.5e-4
    assert np.abs(np.array(got) - np.array(wanted)).max() > 0.04  # it was corrected (the origin is 50 µm off)
    # The cycles' other words, the A word and the comment-free skeleton of every line stay as written.
    assert "D1 I1 R0.3" in written and "D0.5 P2" in written and "A0.2" in written
    skeleton = [re.sub(r"[XZIK][-+]?\d*\.?\d+", "", line).split() for line in PROGRAM.splitlines()]
    assert [re.sub(r"[XZIK][-+]?\d*\.?\d+", "", line).split() for line in written.splitlines()[1:]] == skeleton


def test_the_contour_is_one_edit_for_every_cycle_that_reads_it(lathe, tmp_path, capsys):
    code, out = rewrite(tmp_path, PROGRAM, lathe)
    assert code == 0, capsys.readouterr().err
    body = out.read_text().split("O100 SUB\n")[1].split("O100 ENDSUB")[0]
    assert body.count("\n") == CONTOUR.count("\n") - 2  # no line added or lost inside the subroutine


def test_after_a_cycle_x_and_z_are_unknown_until_a_line_states_them(lathe, tmp_path, capsys):
    text = PROGRAM.replace("G0 X20 Z10\nM2", "G1 Z8\nG0 X20 Z10\nM2")
    code, out = rewrite(tmp_path, text, lathe)
    err = capsys.readouterr().err
    assert code == EXIT_FAILED and not out.exists()
    assert ("in.ngc:16:1: unresolved target: G1: the position of axis X is unknown (after the G70 at 15:1, "
            "whose passes end where the controller's geometry puts them)") in err
    assert "in.ngc:17:" not in err  # the line after states both


def test_a_correction_that_needs_y_is_refused_since_a_cycle_moves_x_and_z_alone(gantry, tmp_path, capsys):
    code, out = rewrite(tmp_path, PROGRAM, gantry)
    err = capsys.readouterr().err
    assert code == EXIT_FAILED and not out.exists()
    assert ("in.ngc:14:1: compensation error: G71: on the identified robot this line, part of the G71 at 14:1, "
            "must move Y as well, which a lathe cycle does not (it reads only X and Z)") in err
    assert "in.ngc:6:1: compensation error: G1: on the identified robot this line, part of the G71 at 14:1" in err


@pytest.mark.parametrize(("change", "line", "message"), [
    (("G71 Q100", "G91 G71 Q100"), 14, "LinuxCNC runs G71 only in absolute distance mode (G90)"),
    (("G1 Z-20", "G1 Z-20 Y1"), 11, "a lathe cycle reads only X and Z, not the Y word of this contour line"),
    (("G3 X6.0 Z-9.0 I0.0 K-3.75", "G3 X6.0 Z-9.0 R-3.75"), 9,
     "reads a negative R as the smaller arc, unlike an arc outside a lathe cycle"),
    (("  G0 X0.5 Z3", "  X0.5 Z3"), 4, "which reads only G0 G1 G2 G3 lines (a line without a motion code is in the "
                                      "cycle's)"),
])
def test_what_linuxcnc_reads_otherwise_is_refused_by_name(lathe, tmp_path, capsys, change, line, message):
    code, out = rewrite(tmp_path, PROGRAM.replace(*change), lathe)
    err = capsys.readouterr().err
    assert code == EXIT_FAILED and not out.exists()
    assert re.search(rf"in\.ngc:{line}:\d+: unsupported: .*{re.escape(message)}", err), err


@pytest.mark.parametrize("contour", [
    CONTOUR.replace("  G1 Z-20\n", "  O101 REPEAT [2]\n  G1 Z-20\n  O101 ENDREPEAT\n"),  # LinuxCNC reads it once
    CONTOUR.replace("  G1 Z-20\n", "  #1 = 5\n  G1 Z-20\n"),  # read, not run, by the cycle
    CONTOUR.replace("  G1 Z-20\n", "  G81 Z-20 R2\n"),  # a code the cycle does not read
    CONTOUR.replace("  G1 Z-20\n", "  G1 Z-20\n  M2\n"),  # which would end the program here
])
def test_a_contour_linuxcnc_would_read_without_running_is_not_followed(lathe, tmp_path, capsys, contour):
    code, out = rewrite(tmp_path, PROGRAM.replace(CONTOUR, contour), lathe)
    err = capsys.readouterr().err
    assert code == EXIT_FAILED and not out.exists()
    assert "unsupported: G71: a lathe cycle cuts a path the controller works out from its contour" in err


def test_a_contour_defined_after_the_cycle_is_not_followed(lathe, tmp_path, capsys):
    # LinuxCNC looks the subroutine up when it meets the cycle ("Q routine not found").
    text = "G18 G21 G90 F400\nG0 X20 Y0 Z10\nG71 Q100 X15 Z3 D1 I1 R0.3\n" + CONTOUR + "M2\n"
    code, out = rewrite(tmp_path, text, lathe)
    err = capsys.readouterr().err
    assert code == EXIT_FAILED and not out.exists()
    assert "in.ngc:3:1: unsupported: G71: a lathe cycle cuts a path" in err
    assert "a subroutine defined after the cycle or not at all" in err


def test_in_diameter_mode_the_contour_is_written_in_diameters_and_lands(lathe, tmp_path, capsys):
    # CAM lathe posts write G7: every X word is a diameter (I K stay radii), the contour's too.
    def doubled(match: re.Match) -> str:
        return f"X{float(match.group(1)) * 2:g}"

    text = "G7\n" + re.sub(r"X([-+]?\d*\.?\d+)", doubled, PROGRAM)
    code, out = rewrite(tmp_path, text, lathe)
    assert code == 0, capsys.readouterr().err
    written = out.read_text()
    start = starts(written)[0]
    got = [(x / 2, z) for x, z in lathe_contour(written, "100", start)]
    landed = gantry_landing(gantry_data(lathe), np.array([[x, 0.0, z] for x, z in got]))[:, [0, 2]]
    assert np.abs(landed - np.array(lathe_contour(PROGRAM, "100", (15.0, 3.0)))).max() < 1.5e-4
    assert abs(start[0] / 2 - 15.0) > 0.04  # the start point too, in diameter
