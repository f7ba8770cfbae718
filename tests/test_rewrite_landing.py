"""A rewritten program lands on its intended targets, judged from the output file.

These tests are about end points, so they ask for no splitting
(``--max-deviation none``); interiors are test_path_fidelity.py's. The judge
here is independent of the rewrite path: it reads the *output
file* with the parser only, follows absolute/relative positions itself, and
evaluates the PreXYT with the paper's own §2 equations written out below
(not ``rewriter.robot.kinematics``), with the drive of §3/§5: travel =
counts / 8000 * 5.080 mm * (1 + lead error).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from independent import (
    ROOT,
    absolute_words,
    galil_absolute_counts,
    prexyt_constants,
    prexyt_forward,
    prexyt_inverse,
)

from rewriter.cli import main

PREXYT = ROOT / "signatures" / "prexyt-ets.toml"


@pytest.mark.parametrize("example", ["prexyt_pick.dmc", "prexyt_square.dmc"])
def test_rewritten_galil_program_lands_within_one_count(tmp_path, example):
    out = tmp_path / example
    assert main(["rewrite", str(ROOT / "examples" / example), "-s", str(PREXYT), "-o", str(out), "-q", "--max-deviation", "none"]) == 0
    c = prexyt_constants()
    step = c["mm_per_count"]
    real_step = step * (1 + np.array(c["lead_error"]))
    original = galil_absolute_counts(ROOT / "examples" / example)
    rewritten = galil_absolute_counts(out)
    intended = prexyt_forward(c["nominal"], original * step)
    # The counts the identified robot needs, exactly; the program may differ by rounding only.
    exact = prexyt_inverse(c["identified"], intended) / real_step
    assert np.abs(rewritten - exact).max() <= 0.5 + 1e-6
    # As written, the identified robot misses by about a millimetre (the paper: 1.116 mm at
    # {201, 137.5}, Table 2); rewritten, by well under a micrometre.
    landed_before = prexyt_forward(c["identified"], original * real_step)
    landed_after = prexyt_forward(c["identified"], rewritten * real_step)
    before = np.hypot(*(landed_before - intended)[:, :2].T)
    after = np.hypot(*(landed_after - intended)[:, :2].T)
    assert before.min() > 0.9 and before.max() < 1.3
    assert after.max() < 2 * np.linalg.norm(real_step)


@pytest.mark.parametrize("example", ["prexyt_pick.ngc", "prexyt_square.ngc"])
def test_rewritten_cartesian_gcode_lands_within_the_last_printed_digit(tmp_path, example):
    out = tmp_path / example
    assert main(["rewrite", str(ROOT / "examples" / example), "-s", str(PREXYT), "-o", str(out), "-q", "--max-deviation", "none"]) == 0
    c = prexyt_constants()
    step = c["mm_per_count"]
    intended, _ = absolute_words(ROOT / "examples" / example, "XYC")
    commanded, decimals = absolute_words(out, "XYC")
    # A Cartesian controller runs the nominal model to counts; the real drive and robot do the rest.
    counts = prexyt_inverse(c["nominal"], commanded) / step
    landed = prexyt_forward(c["identified"], counts * step * (1 + np.array(c["lead_error"])))
    last_digit = 10.0**-decimals
    assert decimals == 4
    # A rounding of half a digit in C moves the far leg by s * 0.5e-4 deg: about 3.4e-4 mm at most.
    lever = c["nominal"]["s"] * math.radians(0.5 * last_digit)
    assert np.abs(landed[:, :2] - intended[:, :2]).max() <= last_digit + lever
    assert np.abs(landed[:, 2] - intended[:, 2]).max() <= last_digit
    uncompensated = prexyt_forward(c["identified"], prexyt_inverse(c["nominal"], intended)
                                   * (1 + np.array(c["lead_error"])))
    assert np.hypot(*(uncompensated - intended)[:, :2].T).min() > 0.9


def test_output_differs_only_in_number_spans_and_the_marker_line(tmp_path):
    source = ROOT / "examples" / "prexyt_pick.dmc"
    out = tmp_path / "out.dmc"
    assert main(["rewrite", str(source), "-s", str(PREXYT), "-o", str(out), "-q", "--max-deviation", "none"]) == 0
    before = source.read_bytes().split(b"\n")
    after = out.read_bytes().split(b"\n")
    assert after[0].startswith(b"REM compensated by rewriter") and len(after) == len(before) + 1
    for old, new in zip(before, after[1:]):
        # With every signed run of digits replaced by a placeholder, the lines must be equal.
        assert re.sub(rb"-?\d+", b"#", old) == re.sub(rb"-?\d+", b"#", new)


def _random_walk(rng: np.random.Generator, moves: int, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Absolute positions of a bounded random walk, shape (moves + 1, 3)."""
    points = [(low + high) / 2]
    for _ in range(moves):
        step = rng.uniform(-1, 1, 3) * (high - low) / 20
        points.append(np.clip(points[-1] + step, low, high))
    return np.array(points)


def test_ten_thousand_relative_galil_moves_do_not_drift(tmp_path):
    c = prexyt_constants()
    step = c["mm_per_count"]
    counts = np.round(_random_walk(np.random.default_rng(41), 10_000, np.array([20, 100, 100]) / step,
                                   np.array([150, 200, 200]) / step))
    deltas = np.diff(counts, axis=0).astype(int)
    lines = ["DP 0,0,0", "PA {},{},{};BG ABC;AM ABC".format(*counts[0].astype(int))]
    lines += ["PR {},{},{};BG ABC;AM ABC".format(*d) for d in deltas]
    program = write_program(tmp_path / "walk.dmc", lines)
    out = tmp_path / "out.dmc"
    assert main(["rewrite", str(program), "-s", str(PREXYT), "-o", str(out), "-q", "--max-deviation", "none"]) == 0
    rewritten = galil_absolute_counts(out)
    intended = prexyt_forward(c["nominal"], counts * step)
    exact = prexyt_inverse(c["identified"], intended) / (step * (1 + np.array(c["lead_error"])))
    assert len(rewritten) == len(exact)
    assert np.abs(rewritten - exact).max() <= 0.5 + 1e-6  # at the 10,000th move as at the first


def test_ten_thousand_g91_moves_do_not_drift(tmp_path):
    c = prexyt_constants()
    poses = _random_walk(np.random.default_rng(42), 10_000, np.array([140, 100, -5]), np.array([260, 200, 5]))
    poses = np.round(poses, 3)
    deltas = np.round(np.diff(poses, axis=0), 3)
    lines = ["G21", "G90 G1 X{:.3f} Y{:.3f} C{:.3f} F1000".format(*poses[0]), "G91"]
    lines += ["X{:.3f} Y{:.3f} C{:.3f}".format(*d) for d in deltas]
    program = write_program(tmp_path / "walk.ngc", lines)
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(program), "-s", str(PREXYT), "-o", str(out), "-q", "--max-deviation", "none"]) == 0
    commanded, decimals = absolute_words(out, "XYC")
    intended = np.cumsum(np.vstack([poses[:1], deltas]), axis=0)
    counts = prexyt_inverse(c["nominal"], commanded) / np.array(c["mm_per_count"])
    landed = prexyt_forward(c["identified"], counts * np.array(c["mm_per_count"]) * (1 + np.array(c["lead_error"])))
    last_digit = 10.0**-decimals
    lever = c["nominal"]["s"] * math.radians(0.5 * last_digit)
    assert np.abs(landed[:, :2] - intended[:, :2]).max() <= last_digit + lever  # no drift at the end


def write_program(path: Path, lines: list[str]) -> Path:
    path.write_bytes(("\n".join(lines) + "\n").encode())
    return path
