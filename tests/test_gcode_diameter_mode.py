"""Lathe diameter mode (G7): X words are diameters, and they are compensated as diameters.

LinuxCNC (and grblHAL) take an X word as a diameter while G7 is in force and
halve it (interp_convert.cc, ``convert_lathe_diameter_mode``); I K and R stay
radii; G8, the default, ends it. CAM lathe posts start their programs with
G7. Before, G7 was passed over: ``G1 X40`` was corrected as if the tool were
at X40, and the correction written unscaled into a number the controller
halves. Now the X position is half the word, and the corrected X is written
doubled. Judged from the output file, walked by the tests' own reading of
G7/G8 and the words, through the tests' gantry equations.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from independent import ROOT, gantry_data, gantry_landing

from rewriter.cli import EXIT_FAILED, main
from rewriter.dialects import parse_program
from rewriter.ir import Dialect
from rewriter.pipeline.rewrite import RewriteOptions, rewrite_text
from rewriter.robot.signature import load_signature
from rewriter.text.source import SourceText

GANTRY = ROOT / "signatures" / "cartesian-example.toml"


def rewrite(tmp_path: Path, text: str, *args: str, name: str = "in") -> tuple[int, Path]:
    program, out = tmp_path / f"{name}.ngc", tmp_path / f"{name}.out.ngc"
    program.write_text(text)
    return main(["rewrite", str(program), "-s", str(GANTRY), "-o", str(out), *args]), out


def positions(text: str) -> dict[int, np.ndarray]:
    """Line number -> the X Y Z the machine goes to there (X a radius), by a walk of G7/G8 and the words."""
    diameter, relative, at, found = False, False, np.full(3, np.nan), {}
    for number, line in enumerate(text.splitlines(), start=1):
        code = re.sub(r"\(.*?\)|;.*", "", line).upper()
        for g in re.findall(r"G0*(7|8|90|91)(?![\d.])", code):
            diameter, relative = (g == "7", relative) if g in "78" else (diameter, g == "91")
        words = dict(re.findall(r"([XYZ])([-+]?\d*\.?\d+)", code))
        if not words:
            continue
        for k, letter in enumerate("XYZ"):
            if letter in words:
                value = float(words[letter]) / (2 if letter == "X" and diameter else 1)
                at[k] = at[k] + value if relative else value
        found[number] = at.copy()
    return found


def landings(original: str, written: str) -> tuple[np.ndarray, np.ndarray]:
    """The intended points of the original's moves, and where the identified gantry takes the written ones."""
    wanted, got = positions(original), positions(written)
    lines = sorted(wanted)
    commanded = np.array([got[n + 1] for n in lines])  # the marker line comes first in the output
    return np.array([wanted[n] for n in lines]), gantry_landing(gantry_data(), commanded)


def test_x_diameters_are_compensated_as_diameters(tmp_path, capsys):
    text = "G18 G21 G7\nG0 X20 Y0 Z50\nG1 X40 Z40 F100\nG1 Z38\nG1 X30.5\nM2\n"
    code, out = rewrite(tmp_path, text)
    assert code == 0, capsys.readouterr().err
    wanted, landed = landings(text, out.read_text())
    assert np.abs(landed - wanted).max() < 1.5e-4
    assert np.abs(gantry_landing(gantry_data(), wanted) - wanted).max() > 0.04  # there was something to correct
    # The same moves in radius mode: every Y and Z word is the same, every X word half the diameter's.
    radius = text.replace("G7", "G8").replace("X20", "X10").replace("X40", "X20").replace("X30.5", "X15.25")
    code, out8 = rewrite(tmp_path, radius, name="radius")
    assert code == 0
    for d, r in zip(out.read_text().splitlines()[2:], out8.read_text().splitlines()[2:]):
        dw, rw = dict(re.findall(r"([XYZ])(\S+)", d)), dict(re.findall(r"([XYZ])(\S+)", r))
        assert dw.keys() == rw.keys() and all(dw[k] == rw[k] for k in dw if k != "X")
        assert "X" not in dw or abs(float(dw["X"]) - 2 * float(rw["X"])) < 1e-9


def test_a_program_switching_between_g8_and_g7_lands_every_move(tmp_path, capsys):
    text = ("G18 G21 G8\nG0 X10 Y0 Z50\nG7\nG1 X30 Z40 F100\nG1 Z38\nG91 G1 X-4 Z-1\nG90 G8\nG1 X5 Z47\nG1 Z48\n"
            "G7 G1 X12\nM2\n")
    code, out = rewrite(tmp_path, text)
    assert code == 0, capsys.readouterr().err
    wanted, landed = landings(text, out.read_text())
    assert len(wanted) == 7
    assert np.abs(landed - wanted).max() < 1.5e-4


def test_an_arc_in_diameter_mode_keeps_its_radius_words(tmp_path, capsys):
    # X in diameters, I and K in radius (LinuxCNC): from X20 (r 10) Z50 a quarter circle about (r 10, Z45).
    text = "G18 G21 G7\nG0 X20 Y0 Z50\nG2 X30 Z45 I0 K-5 F100\nG1 Z40\nM2\n"
    code, out = rewrite(tmp_path, text)
    assert code == 0, capsys.readouterr().err
    written = out.read_text()
    wanted, landed = landings(text, written)
    assert np.abs(landed - wanted).max() < 1.5e-4
    arc = re.search(r"G2 X(\S+) Z(\S+) I(\S+) K(\S+)", written)
    start = positions(written)[3]  # the G0's end, as written (X a radius)
    end = np.array([float(arc[1]) / 2, float(arc[2])])
    centre = start[[0, 2]] + np.array([float(arc[3]), float(arc[4])])
    assert abs(np.linalg.norm(end - centre) - np.linalg.norm(start[[0, 2]] - centre)) < 1e-3  # a circle in radii


@pytest.mark.parametrize(("line", "what"), [
    ("G81 X20 Z30 R45", "a canned cycle"),
    ("G92 X10", "an offset set by G92"),
    ("#1 = 10\nG1 X#1", "a computed X word"),
])
def test_what_diameter_mode_is_not_followed_in_yet_is_refused_by_name(tmp_path, capsys, line, what):
    code, out = rewrite(tmp_path, f"G18 G21 G7\nG0 X20 Y0 Z50\n{line}\nM2\n")
    err = capsys.readouterr().err
    assert code == EXIT_FAILED and not out.exists()
    assert f"{what} in lathe diameter mode (G7), in which X words are diameters, is not followed yet" in err


def test_a_long_program_in_diameter_mode_gives_the_whole_file_pipelines_bytes(tmp_path, capsys):
    # The streaming lane declines G7 lines (their parts go to the whole-file pipeline): the command line's
    # output is the whole-file pipeline's, and lands.
    moves = "".join(f"G1 X{20 + (i % 50) * 0.2:.1f} Z{50 - (i % 70) * 0.1:.1f}\n" for i in range(5_000))
    text = "G18 G21 G8\nG0 X10 Y0 Z50\n" + moves + "G7\n" + moves + "M2\n"
    code, out = rewrite(tmp_path, text)
    assert code == 0, capsys.readouterr().err
    source = SourceText(text, "in.ngc")
    assert parse_program(source, Dialect.GCODE).targets  # (the reader takes it)
    whole = rewrite_text(source, Dialect.GCODE, load_signature(GANTRY), RewriteOptions())
    assert out.read_text() == whole.text
    wanted, landed = landings(text, whole.text)
    assert np.abs(landed - wanted).max() < 1.5e-4


def test_a_line_run_with_different_values_in_diameter_mode_is_refused_not_respelled_as_a_radius(tmp_path, capsys):
    # A G91 step in a subroutine called twice lands at two places; the expression that would serve both runs is
    # written in the word's units, which G7 makes diameters: not followed yet, and said.
    text = "G18 G21 G7\nG0 X20 Y0 Z50\no100 sub\nG91 G1 X2 Z-1\nG90\no100 endsub\no100 call\no100 call\nM2\n"
    code, out = rewrite(tmp_path, text)
    err = capsys.readouterr().err
    assert code == EXIT_FAILED and not out.exists()
    assert "in.ngc:4:1: compensation error: G1: the line is executed 2 times with different values" in err
    assert "in lathe diameter mode (G7) a line run with different values is not corrected by an expression yet" in err
