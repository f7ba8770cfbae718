"""Rewritten programs follow the intended path between their end points (issue 5).

Every check reads the *output file*, follows it with the controller's own
interpolation (straight lines in command space, arcs in their plane) and
runs it through the independent machine models of tests/independent.py.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from independent import (
    ROOT,
    SIGNATURES,
    Move,
    distance_to_polyline,
    galil_absolute_counts,
    gantry_landing,
    gcode_moves,
    prexyt_constants,
    prexyt_fake_poses,
    prexyt_landing_of_counts,
    prexyt_landing_of_poses,
    prexyt_meaning_of_counts,
    radius_mismatch,
    sample,
)
from rewriter.cli import main
from rewriter.errors import EXIT_FAILED

PREXYT = str(SIGNATURES / "prexyt-ets.toml")
GANTRY = str(SIGNATURES / "cartesian-example.toml")
FEMTO = str(SIGNATURES / "xytheta-femto.toml")
CORPUS = ROOT.parent / "shared" / "corpus" / "gcode"


def rewrite(tmp_path: Path, name: str, program: bytes, signature: str, *options: str) -> Path:
    source, out = tmp_path / name, tmp_path / ("out-" + name)
    source.write_bytes(program)
    assert main(["rewrite", str(source), "-s", signature, "-o", str(out), "-q", *options]) == 0
    return out


# --- a long straight move with rotation on the PreXYT -------------------------------------------

LONG = b"G21 G90\nG0 X130 Y120 C-10\nG1 X280 Y200 C12 F600\n"
A, B = np.array([130.0, 120.0, -10.0]), np.array([280.0, 200.0, 12.0])


def prexyt_line_deviation(commands: np.ndarray, samples: int = 400) -> float:
    """Largest distance (mm) of the real path from the segment A-B when the controller runs
    straight lines through ``commands`` (the commanded poses, A's first)."""
    c = prexyt_constants()
    intended = A[:2] + np.outer(np.linspace(0, 1, 2), B[:2] - A[:2])
    worst = 0.0
    for p, q in zip(commands, commands[1:]):
        path = p + np.outer(np.linspace(0, 1, samples), q - p)
        real = prexyt_landing_of_poses(c, path)[:, :2]
        worst = max(worst, distance_to_polyline(real, intended).max())
    return worst


def output_commands(out: Path) -> np.ndarray:
    moves = gcode_moves(out, "XYC")
    return np.array([moves[0].end] + [m.end for m in moves[1:]])


def test_a_long_rotating_line_is_split_until_it_stays_within_2_um(tmp_path):
    c = prexyt_constants()
    # As written, the identified robot misses the whole line by about a millimetre.
    assert prexyt_line_deviation(np.array([A, B])) > 0.9
    # With the end points compensated only, the middle still bows away from the line:
    # 8.27 µm at the worst, measured with this test's own model when it was written.
    ends_only = output_commands(rewrite(tmp_path, "long.ngc", LONG, PREXYT, "--max-deviation", "none"))
    assert len(ends_only) == 2
    assert 0.0080 < prexyt_line_deviation(ends_only) < 0.0085
    split = output_commands(rewrite(tmp_path, "long.ngc", LONG, PREXYT, "--max-deviation", "0.002"))
    assert prexyt_line_deviation(split) <= 0.002
    # Brute force: the fewest equal pieces that stay within 2 µm, with exact fake targets.
    fewest = next(k for k in range(1, 40) if prexyt_line_deviation(
        prexyt_fake_poses(c, A + np.outer(np.linspace(0, 1, k + 1), B - A))) <= 0.002)
    pieces = len(split) - 1
    assert fewest > 1 and pieces <= 2 * fewest


def test_added_lines_carry_only_axis_words_and_the_original_keeps_its_feed(tmp_path):
    out = rewrite(tmp_path, "long.ngc", LONG, PREXYT, "--max-deviation", "0.002").read_bytes()
    lines = out.split(b"\n")
    assert lines[3].startswith(b"G1 X") and lines[3].endswith(b" F600")
    added = lines[4:-1]
    assert added and all(line.split()[0][:1] == b"X" and b"F" not in line and b"G" not in line for line in added)
    # The last added line carries the move's end: the fake target of B, to the printed digit.
    x, y, c = (float(w[1:]) for w in added[-1].split())
    assert np.allclose([x, y, c], prexyt_fake_poses(prexyt_constants(), B), atol=0.6e-4)


def test_relative_moves_are_split_in_relative_terms(tmp_path):
    program = b"G21 G90\nG0 X130 Y120 C-10\nG91 G1 X150 Y80 C22 F600\nG90\n"
    out = rewrite(tmp_path, "rel.ngc", program, PREXYT, "--max-deviation", "0.002")
    commands = output_commands(out)
    assert len(commands) > 2 and prexyt_line_deviation(commands) <= 0.002


# --- arcs on the gantry -------------------------------------------------------------------------

def test_a_move_to_split_on_the_line_that_ends_the_program_is_refused_with_what_to_do(tmp_path, capsys):
    """The pieces would be new lines after the M2 (found by the fuzz campaign: an internal verification error)."""
    source, out = tmp_path / "in.ngc", tmp_path / "out.ngc"
    source.write_bytes(LONG.replace(b"F600", b"F600 M2"))
    assert main(["rewrite", str(source), "-s", PREXYT, "-o", str(out)]) == EXIT_FAILED
    err = capsys.readouterr().err
    assert "in.ngc:3:1: compensation error: G1: this move must be split" in err and "its line ends the program" in err
    assert "put the M2 or M30 on a line of its own" in err and not out.exists()
    assert main(["rewrite", str(source), "-s", PREXYT, "-o", str(out), "--max-deviation", "none"]) == 0


START = b"G21 G90 G17\nG0 X100 Y100 Z50\n"
ARCS = {
    "g17_ijk": START + b"G3 X80 Y120 I-20 J0 F500\n",
    "g17_r": START + b"G2 X140 Y100 R20 F500\n",
    "g17_r_over_180": START + b"G3 X120 Y80 R-20 F500\n",
    "g18": START + b"G18 G2 X120 Z50 I10 K0 F500\n",
    "g19": START + b"G19 G3 Y120 Z50 J10 K0 F500\n",
    "g90_1_absolute_centre": START + b"G90.1 G2 X100 Y140 I100 J120 F500\n",
    "helical_two_turns": START + b"G3 X100 Y100 Z40 I0 J20 P2 F500\n",
    "full_circle": START + b"G2 I20 J0 F500\n",
    "modal_arcs": START + b"G2 X120 Y120 I20 J0 F500\nX140 Y100 I0 J-20\nG1 X150\n",
    "inch": b"G20 G90 G17\nG0 X4 Y4 Z2\nG3 X3.5 Y4.5 I-0.5 J0 F20\n",
    # R-form half circles: an R rounded above the corrected half chord would move the centre off the chord by
    # sqrt(2 r dR), tens of microns; written short of it, the controller makes the half circle on the chord.
    "r_half_circles": START + b"G3 X100 Y110 R5 F500\nG2 X100 Y100 R-5\nG3 X90 Y100 R5\n",
    "inch_r_half_circles": b"G20 G90 G17\nG0 X4 Y4 Z2\nG3 X4 Y5 R0.5 F20\nG2 X4 Y4 R-.5\n",
}


def arc_path_deviation(original: Path, out: Path, data: dict) -> tuple[float, list[Move]]:
    """Largest distance (mm) of the gantry's real path, running ``out``, from ``original``'s path."""
    def mm(moves: list[Move]) -> float:
        return 25.4 if moves[0].units == "in" else 1.0

    intended_moves = gcode_moves(original)
    written = gcode_moves(out)
    scale = mm(intended_moves)
    intended = np.concatenate([sample(m, 2000) for m in intended_moves[1:]]) * scale
    real = np.concatenate([gantry_landing(data, sample(m, 60) * scale) for m in written[1:]])
    return float(distance_to_polyline(real, intended).max()), written


@pytest.mark.parametrize("name", sorted(ARCS))
@pytest.mark.parametrize("mode, tolerance", [("linearize", "0.002"), ("keep", "0.002"), ("keep", "0.01")])
def test_arcs_stay_on_path_and_every_emitted_arc_passes_the_radius_check(tmp_path, name, mode, tolerance):
    data = tomllib.loads(Path(GANTRY).read_text())
    tol_mm = float(tolerance)
    out = rewrite(tmp_path, f"{name}.ngc", ARCS[name], GANTRY, "--arcs", mode, "--max-deviation", tolerance)
    deviation, moves = arc_path_deviation(tmp_path / f"{name}.ngc", out, data)
    assert deviation <= tol_mm * 1.02  # 2% for the sampling of the intended arc
    limit = 0.0002 if moves[0].units == "in" else 0.002  # LinuxCNC's start/end radius check
    arcs = [m for m in moves if m.kind == "arc"]
    assert all(radius_mismatch(m) <= limit for m in arcs)
    if mode == "linearize":
        assert not arcs
    if mode == "keep" and tolerance == "0.01":
        # The gantry's 0.015° squareness is a shear: over a 20 mm radius it bends a circle by
        # about 20 * 2.6e-4 / 2 = 2.6 µm, within 10 µm, so the arcs stay arcs.
        assert len(arcs) == sum(1 for m in gcode_moves(tmp_path / f"{name}.ngc") if m.kind == "arc")


def test_a_kept_arc_has_its_centre_moved_with_the_correction(tmp_path):
    out = rewrite(tmp_path, "a.ngc", ARCS["g17_ijk"], GANTRY, "--max-deviation", "0.01").read_bytes()
    line = out.split(b"\n")[3]
    assert line.startswith(b"G3 X") and b" I-" in line and b" J" in line and line.endswith(b"F500")


def test_linearized_modal_arcs_become_g1_and_the_mode_is_restored_after(tmp_path):
    program = START + b"G2 X120 Y120 I20 J0 F500\nX140 Y100 I0 J-20\nG0 Z60\nG2 X160 Y80 I20 J0\n"
    out = rewrite(tmp_path, "m.ngc", program, GANTRY, "--arcs", "linearize", "--max-deviation", "0.002")
    lines = out.read_bytes().decode().splitlines()[1:]  # after the marker
    # No arc word is left outside the comments that say which arc each run of chords was.
    assert not any(re.search(r"G0*[23](?![\d.])|[IJ]-?\d", line.split(";")[0]) for line in lines)
    assert sum(" ; rewriter linearized " in line for line in lines) == 3
    assert lines[2].startswith("G1 X")
    # Z on this gantry is tilted, so the rapid gains X and Y words; the arc after it was
    # written with its own G2, which is now G1.
    rapid = next(n for n, line in enumerate(lines) if line.startswith("G0 Z59.99"))
    assert lines[rapid + 1].startswith("G1 X")


# --- Galil coordinated motion ------------------------------------------------------------------


def test_galil_li_segments_are_split_on_the_micro_stage(tmp_path):
    program = b"DP 0,0,0\nLM ABC\nLI 40000,20000,1000000\nLE\nBGS;AM S\n"
    out = rewrite(tmp_path, "li.dmc", program, FEMTO, "--max-deviation", "0.5")  # µm
    lines = out.read_bytes().split(b"\n")
    assert sum(line.startswith(b"LI ") for line in lines) > 10
    # The absolute end point is the same as the compensated single segment's.
    single = rewrite(tmp_path, "li.dmc", program, FEMTO, "--max-deviation", "none")
    assert np.array_equal(galil_absolute_counts(out)[-1], galil_absolute_counts(single)[-1])


def test_galil_li_on_the_prexyt_stays_within_tolerance_without_splitting(tmp_path):
    c = prexyt_constants()
    program = b"DP 0,0,0\nPA 23622,243832,77577;BG ABC;AM ABC\nLM ABC\nLI 236221,-47022,285488\nLE\nBGS;AM S\n"
    out = rewrite(tmp_path, "li.dmc", program, PREXYT, "--max-deviation", "0.002")
    counts = galil_absolute_counts(out)
    original = galil_absolute_counts(tmp_path / "li.dmc")
    intended = prexyt_meaning_of_counts(c, original[0] + np.outer(np.linspace(0, 1, 4000), original[1] - original[0]))
    worst = 0.0
    for p, q in zip(counts, counts[1:]):
        real = prexyt_landing_of_counts(c, p + np.outer(np.linspace(0, 1, 200), q - p))
        worst = max(worst, distance_to_polyline(real[:, :2], intended[:, :2]).max())
    # In joint space the PreXYT's correction is nearly affine: 0.4 µm, one segment is enough.
    assert len(counts) == 2 and worst <= 0.002


def test_galil_vp_sequences_on_the_gantry_stay_on_path(tmp_path):
    data = tomllib.loads(Path(GANTRY).read_text())
    program = b"DP 0,0,0\nPA 20000,20000,20000;BG ABC;AM ABC\nVM AB\nVP 200000,120000\nVE\nBGS;AM S\n"
    out = rewrite(tmp_path, "vp.dmc", program, GANTRY, "--max-deviation", "0.0005")
    mm_per_count = 5.0 / 2000
    text = out.read_bytes().decode()
    vps = [tuple(int(v) for v in line[3:].split(",")) for line in text.splitlines() if line.startswith("VP ")]
    pa = [int(v) for v in text.splitlines()[2].split(";")[0][3:].split(",")]
    origin = np.array(pa[:2])
    commands = np.array([origin] + [origin + np.array(v) for v in vps]) * mm_per_count
    z = pa[2] * mm_per_count
    a, b = np.array([50.0, 50.0]), np.array([50.0 + 500.0, 50.0 + 300.0])
    worst = 0.0
    for p, q in zip(commands, commands[1:]):
        path = p + np.outer(np.linspace(0, 1, 200), q - p)
        real = gantry_landing(data, np.column_stack([path, np.full(len(path), z)]))
        worst = max(worst, distance_to_polyline(real[:, :2], np.array([a, b])).max())
    assert worst <= 0.0005 + mm_per_count * (1 + 2e-4) / 2  # the tolerance, plus half a count of rounding


def test_galil_cr_arcs_become_vp_segments_on_the_intended_arc(tmp_path):
    data = tomllib.loads(Path(GANTRY).read_text())
    program = b"DP 0,0,0\nPA 20000,20000,20000;BG ABC;AM ABC\nVM AB\nCR 10000,-90,180\nVE\nBGS;AM S\n"
    out = rewrite(tmp_path, "cr.dmc", program, GANTRY, "--max-deviation", "0.002")
    mm_per_count = 5.0 / 2000
    lines = out.read_bytes().decode().splitlines()
    assert not any(line.startswith("CR") for line in lines)
    pa = [int(v) for v in lines[2].split(";")[0][3:].split(",")]
    vps = [np.array([int(v) for v in line[3:].split(",")]) for line in lines if line.startswith("VP ")]
    commands = np.array([pa[:2]] + [np.array(pa[:2]) + v for v in vps]) * mm_per_count
    z = pa[2] * mm_per_count
    # CR 10000,-90,180 from (20000, 20000): centre (20000, 30000), radius 10000 counts, half a turn CCW.
    angles = np.radians(-90 + 180 * np.linspace(0, 1, 4000))
    intended = (np.array([20000, 30000]) + 10000 * np.column_stack([np.cos(angles), np.sin(angles)])) * mm_per_count
    worst = 0.0
    for p, q in zip(commands, commands[1:]):
        path = p + np.outer(np.linspace(0, 1, 60), q - p)
        real = gantry_landing(data, np.column_stack([path, np.full(len(path), z)]))
        worst = max(worst, distance_to_polyline(real[:, :2], intended).max())
    assert len(vps) > 10 and worst <= 0.002 + mm_per_count / 2
    end = gantry_landing(data, np.array([*commands[-1], z]))[:2]
    assert np.abs(end - np.array([20000, 40000]) * mm_per_count).max() <= mm_per_count


# --- the corpus ---------------------------------------------------------------------------------


@pytest.mark.skipif(not CORPUS.is_dir(), reason="../shared/corpus is not beside the checkout")
@pytest.mark.parametrize("mode", ["keep", "linearize"])
def test_the_gcode_corpus_rewrites_for_the_gantry_and_parses_back(tmp_path, mode, capsys):
    # Corpus programs use their own work coordinates (negative Z, inches...): give the gantry
    # the travel to take them, and leave what cannot be known or compensated as written.
    wide = Path(GANTRY).read_text().replace("travel = [0.0, 600.0]", "travel = [-100000.0, 100000.0]") \
        .replace("travel = [0.0, 400.0]", "travel = [-100000.0, 100000.0]").replace("travel = [0.0, 150.0]",
                                                                                 "travel = [-100000.0, 100000.0]")
    signature = tmp_path / "wide.toml"
    signature.write_text(wide)
    out = tmp_path / "out"
    code = main(["rewrite", str(CORPUS), "-s", str(signature), "-o", str(out), "--arcs", mode,
                 "--unresolved", "warn", "-q", "--jobs", "2"])
    err = capsys.readouterr().err
    assert code == 0, err[-3000:]
    programs = sorted(p for p in CORPUS.rglob("*") if p.suffix.lower() in (".ngc", ".nc", ".gcode", ".tap", ".cnc"))
    for path in programs:
        assert (out / path.relative_to(CORPUS)).is_file()
    assert main(["parse", str(out / "stellabee1.ngc")]) == 0


def test_angle_units_of_theta_are_the_signatures(tmp_path):
    # C is in degrees for the PreXYT signature: a 10° move is 10, not 10 rad.
    out = rewrite(tmp_path, "t.ngc", b"G21 G90\nG0 X150 Y100 C0\nG1 C10 F100\n", PREXYT)
    commands = output_commands(out)
    assert math.isclose(commands[-1][2], 10, abs_tol=0.5)


EXAMPLES = [("prexyt_pick.dmc", "prexyt-ets"), ("prexyt_square.dmc", "prexyt-ets"),
            ("prexyt_pick.ngc", "prexyt-ets"), ("prexyt_square.ngc", "prexyt-ets"),
            ("femto_align.ngc", "xytheta-femto"), ("gantry_pocket.ngc", "cartesian-example"),
            ("gantry_arcs.ngc", "cartesian-example"), ("gantry_slot.dmc", "cartesian-example")]


@pytest.mark.parametrize("example, signature", EXAMPLES)
def test_every_example_stays_within_the_default_tolerance(tmp_path, example, signature):
    report = tmp_path / "report.json"
    sig = SIGNATURES / f"{signature}.toml"
    assert main(["rewrite", str(ROOT / "examples" / example), "-s", str(sig), "--check", "--report",
                 str(report), "-q"]) == 1
    unit = tomllib.loads(sig.read_text())["robot"]["length_unit"]
    default = {"mm": 0.005, "um": 5.0}[unit]  # 5 µm
    data = json.loads(report.read_text())["programs"][0]
    paths = [t["path_deviation_after"] for t in data["targets"] if t["interior"] != "none"]
    assert all(p <= default for p in paths), (example, max(paths))
    assert data["path_deviation_after"] <= default


def test_a_move_splitting_cannot_bring_within_the_tolerance_is_an_error(tmp_path, capsys):
    """An 8-turn helical bore, linearized: 4096 chords still leave it more than 5 µm off (the gantry's
    error repeats with each turn). The rewrite must say so rather than write it (found in review)."""
    source, out = tmp_path / "bore.ngc", tmp_path / "out.ngc"
    source.write_bytes(b"G21 G90 G17\nG0 X100 Y100 Z20\nG1 X110 Y100 F500\nG2 X110 Y100 Z12 I-5 J0 P8\nG1 X100 Y100\n")
    assert main(["rewrite", str(source), "-s", GANTRY, "--arcs", "linearize", "-o", str(out)]) == 123
    err = capsys.readouterr().err
    assert f"{source}:4:1: compensation error: G2: 4096 pieces still leave this move" in err
    assert not out.exists()


def test_an_input_arc_whose_radii_disagree_is_an_input_error_not_an_internal_one(tmp_path, capsys):
    source, out = tmp_path / "bad.ngc", tmp_path / "out.ngc"
    source.write_bytes(b"G21 G90 G17\nG0 X100 Y100 Z10\nG2 X110 Y100 I3 J0\n")  # r0 = 3, r1 = 7
    assert main(["rewrite", str(source), "-s", GANTRY, "-o", str(out)]) == 123
    err = capsys.readouterr().err
    assert f"{source}:3:1: unsupported: G2: the arc's start and end radii differ by 4," in err
    assert "internal error" not in err and not out.exists()


# A centre-format arc whose end radius is 0.09 mm short of its start radius: LinuxCNC refuses radii that
# differ by more than 0.0283 mm *and* 0.1% of the radius (interp_arc.cc), so at 0.09% this is a spiral it
# runs, the radius shrinking evenly with the angle.
SPIRAL = START + b"G2 X300 Y100 I100.045 J0 F500\nG1 X300 Y120\n"


@pytest.mark.parametrize("mode", ["linearize", "keep"])
def test_a_spiral_linuxcnc_accepts_is_compensated_along_the_spiral(tmp_path, mode):
    data = tomllib.loads(Path(GANTRY).read_text())
    out = rewrite(tmp_path, "spiral.ngc", SPIRAL, GANTRY, "--arcs", mode)
    intended = gcode_moves(tmp_path / "spiral.ngc")[1]
    assert radius_mismatch(intended) == pytest.approx(0.09)
    deviation, _ = arc_path_deviation(tmp_path / "spiral.ngc", out, data)
    assert deviation <= 0.005 * 1.02


def test_an_arc_beyond_linuxcncs_spiral_tolerance_is_refused(tmp_path, capsys):
    source, out = tmp_path / "bad.ngc", tmp_path / "out.ngc"
    source.write_bytes(START + b"G2 X300 Y100 I100.2 J0 F500\n")  # 0.4 mm: 0.2% of the radius
    assert main(["rewrite", str(source), "-s", GANTRY, "-o", str(out)]) == 123
    assert f"{source}:3:1: unsupported: G2: the arc's start and end radii differ by 0.4," in capsys.readouterr().err
    assert not out.exists()


def test_a_spiral_stays_a_spiral_where_the_correction_is_a_similarity(tmp_path):
    # Square axes and equal X and Y leads: the correction in the plane is a scale and a shift.
    text = Path(GANTRY).read_text().replace("xy = 0.015", "xy = 0.0").replace("xz = -0.006", "xz = 0.0") \
        .replace("yz = 0.004", "yz = 0.0").replace("lead_error = -0.080e-3", "lead_error = 0.120e-3")
    signature = tmp_path / "similar.toml"
    signature.write_text(text)
    data = tomllib.loads(text)
    out = rewrite(tmp_path, "spiral.ngc", SPIRAL, str(signature), "--arcs", "keep")
    deviation, written = arc_path_deviation(tmp_path / "spiral.ngc", out, data)
    assert deviation <= 0.005 * 1.02
    arcs = [m for m in written if m.kind == "arc"]
    assert len(arcs) == 1 and radius_mismatch(arcs[0]) == pytest.approx(0.09 / (1 + 0.12e-3), abs=2e-4)
