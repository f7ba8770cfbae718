"""A rewritten program lands on its intended targets, judged from the output file.

The judge here is independent of the rewrite path: it reads the *output
file* with the parser only, follows absolute/relative positions itself, and
evaluates the PreXYT with the paper's own §2 equations written out below
(not ``rewriter.kinematics``), with the drive of §3/§5: travel =
counts / 8000 * 5.080 mm * (1 + lead error).
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from rewriter.cli import main
from rewriter.ir import Dialect, NumberLiteral, Reference
from rewriter.parse import parse_program
from rewriter.source import SourceText

ROOT = Path(__file__).resolve().parents[1]
PREXYT = ROOT / "signatures" / "prexyt-ets.toml"


def prexyt_constants() -> dict:
    """The shipped signature's numbers, read with tomllib (not the rewriter's loader)."""
    data = tomllib.loads(PREXYT.read_text())
    return {
        "nominal": data["nominal"], "identified": {**data["nominal"], **data["identified"]},
        "mm_per_count": [a["lead"] / a["counts_per_rev"] for a in data["actuator"]],
        "lead_error": [a["lead_error"] for a in data["actuator"]],
    }


def prexyt_forward(p: dict, rho: np.ndarray) -> np.ndarray:
    """Bonev et al. 2011 §2.1: theta = atan((rho3+d3-rho2)/s), x = rho1+d1, y = rho2+x*tan(theta)."""
    r1, r2, r3 = rho.T
    slope = (r3 + p["d3"] - r2) / p["s"]
    x = r1 + p["d1"]
    return np.stack([x, r2 + x * slope, np.degrees(np.arctan(slope))], axis=-1)


def prexyt_inverse(p: dict, pose: np.ndarray) -> np.ndarray:
    """§2.1 eq. 4-6: rho1 = x-d1, rho2 = y-x tan(theta), rho3 = y+(s-x) tan(theta)-d3."""
    x, y, theta = pose.T
    t = np.tan(np.radians(theta))
    return np.stack([x - p["d1"], y - x * t, y + (p["s"] - x) * t - p["d3"]], axis=-1)


def galil_absolute_counts(path: Path) -> np.ndarray:
    """Absolute A/B/C counts of every PA/LI target, followed by hand (DP 0 at the start)."""
    program = parse_program(SourceText.from_bytes(path.read_bytes(), str(path)), Dialect.GALIL)
    position = np.zeros(3)
    rows = []
    for target in program.targets:
        if target.command not in ("PA", "LI"):
            continue
        for slot in target.positions():
            assert isinstance(slot.value, NumberLiteral)
            axis = "ABC".index(slot.axis)
            relative = target.reference is Reference.RELATIVE
            position[axis] = position[axis] + slot.value.value if relative else slot.value.value
        rows.append(position.copy())
    return np.array(rows)


def gcode_absolute_poses(path: Path) -> tuple[np.ndarray, int]:
    """Absolute X/Y/C of every move, and the most decimals printed in the file's moves."""
    program = parse_program(SourceText.from_bytes(path.read_bytes(), str(path)), Dialect.GCODE)
    position = np.full(3, np.nan)
    rows, decimals = [], 0
    for target in program.targets:
        for slot in target.positions():
            if slot.axis in "XYC":
                axis = "XYC".index(slot.axis)
                value = slot.value.value
                relative = target.reference is Reference.RELATIVE
                position[axis] = position[axis] + value if relative else value
                decimals = max(decimals, len(slot.value.text.partition(".")[2]))
        rows.append(position.copy())
    return np.array(rows), decimals


@pytest.mark.parametrize("example", ["prexyt_pick.dmc", "prexyt_square.dmc"])
def test_rewritten_galil_program_lands_within_one_count(tmp_path, example):
    out = tmp_path / example
    assert main(["rewrite", str(ROOT / "examples" / example), "-s", str(PREXYT), "-o", str(out), "-q"]) == 0
    c = prexyt_constants()
    step = np.array(c["mm_per_count"])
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
    assert main(["rewrite", str(ROOT / "examples" / example), "-s", str(PREXYT), "-o", str(out), "-q"]) == 0
    c = prexyt_constants()
    step = np.array(c["mm_per_count"])
    intended, _ = gcode_absolute_poses(ROOT / "examples" / example)
    commanded, decimals = gcode_absolute_poses(out)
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
    assert main(["rewrite", str(source), "-s", str(PREXYT), "-o", str(out), "-q"]) == 0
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
    step = np.array(c["mm_per_count"])
    counts = np.round(_random_walk(np.random.default_rng(41), 10_000, np.array([20, 100, 100]) / step,
                                   np.array([150, 200, 200]) / step))
    deltas = np.diff(counts, axis=0).astype(int)
    lines = ["DP 0,0,0", "PA {},{},{}".format(*counts[0].astype(int))]
    lines += ["PR {},{},{};BG ABC;AM ABC".format(*d) for d in deltas]
    program = write_program(tmp_path / "walk.dmc", lines)
    out = tmp_path / "out.dmc"
    assert main(["rewrite", str(program), "-s", str(PREXYT), "-o", str(out), "-q"]) == 0
    rewritten = galil_absolute_counts_pr(out)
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
    assert main(["rewrite", str(program), "-s", str(PREXYT), "-o", str(out), "-q"]) == 0
    commanded, decimals = gcode_absolute_poses(out)
    intended = np.cumsum(np.vstack([poses[:1], deltas]), axis=0)
    counts = prexyt_inverse(c["nominal"], commanded) / np.array(c["mm_per_count"])
    landed = prexyt_forward(c["identified"], counts * np.array(c["mm_per_count"]) * (1 + np.array(c["lead_error"])))
    last_digit = 10.0**-decimals
    lever = c["nominal"]["s"] * math.radians(0.5 * last_digit)
    assert np.abs(landed[:, :2] - intended[:, :2]).max() <= last_digit + lever  # no drift at the end


def write_program(path: Path, lines: list[str]) -> Path:
    path.write_bytes(("\n".join(lines) + "\n").encode())
    return path


def galil_absolute_counts_pr(path: Path) -> np.ndarray:
    """Absolute counts after each PA/PR of a program, accumulated here from the output text."""
    program = parse_program(SourceText.from_bytes(path.read_bytes(), str(path)), Dialect.GALIL)
    position = np.zeros(3)
    rows = []
    for target in program.targets:
        if target.command not in ("PA", "PR"):
            continue
        values = np.zeros(3)
        for slot in target.positions():
            values["ABC".index(slot.axis)] = slot.value.value
        position = position + values if target.command == "PR" else values
        rows.append(position.copy())
    return np.array(rows)
