"""The screened deviation measure (:func:`rewriter.robot.path.peaks`): cheaper, and no decision changes.

A screened measure looks at every piece's 7 coarse samples first and at all
23 only where the coarse peak is not far inside the tolerance. These tests
check that it decides exactly as the full measure on real segments that
need splitting, that it measures in full every piece it cannot clear, and
that it is used only for models whose deviations are smooth.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rewriter.pipeline.binding import binding_for
from rewriter.pipeline.interior import PathMaps
from rewriter.ir import Dialect
from rewriter.cli import main
from rewriter.robot.path import Arc, Screen, interior_samples, peaks, subdivide
from rewriter.robot.signature import load_signature

ROOT = Path(__file__).resolve().parents[1]
PREXYT = load_signature(ROOT / "signatures" / "prexyt-ets.toml")
FEMTO = load_signature(ROOT / "signatures" / "xytheta-femto.toml")
SPIN = ROOT / "tests" / "data" / "signatures" / "spinning-xytheta.toml"
LENGTHS = np.zeros(3)  # turn scale of three length coordinates: nothing turns


def bulges(heights: list[float], calls: list[tuple[list[int], int]]):
    """A distance function: piece i is a parabola of peak ``heights[i]`` at u = 0.45; records its calls."""

    def distance(rows: np.ndarray, u: np.ndarray) -> np.ndarray:
        calls.append((rows.tolist(), len(u)))
        shape = np.clip(1 - ((u - 0.45) / 0.55) ** 2, 0, None)
        return np.array(heights)[rows, None] * shape[None, :]

    return distance


def test_pieces_the_screen_cannot_clear_are_measured_at_every_sample():
    calls: list[tuple[list[int], int]] = []
    worst, at = peaks(bulges([1.0, 10.0, 0.1], calls), 3, Screen(2.0, LENGTHS))
    assert calls == [([0, 1, 2], 7), ([1], 23)]
    full_worst, full_at = peaks(bulges([1.0, 10.0, 0.1], []), 3)
    assert worst[1] == full_worst[1] and at[1] == full_at[1]  # the piece in doubt: the full measure
    # The cleared pieces keep their coarse peak, a lower bound of the full one, far under the screen.
    assert np.all(worst[[0, 2]] <= full_worst[[0, 2]]) and np.all(worst[[0, 2]] < 2.0)


def test_the_coarse_samples_are_among_the_full_ones():
    u = interior_samples()
    assert len(u) == 23 and set(u[2::3].tolist()) <= set(u.tolist())
    assert np.allclose(u[2::3], np.arange(1, 8) / 8, rtol=0, atol=1e-15)


def test_a_spike_between_coarse_samples_is_what_the_screen_would_miss():
    """Why models with lookup tables are not screened: a piecewise-linear error can peak between samples."""

    def spike(rows: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.where(np.isclose(u, 1 / 24), 5.0, 0.01)[None, :].repeat(len(rows), axis=0)

    assert peaks(spike, 1)[0][0] == 5.0
    assert peaks(spike, 1, Screen(1.0, LENGTHS))[0][0] == 0.01
    assert not PathMaps(binding_for(FEMTO, Dialect.GCODE), FEMTO).smooth
    assert FEMTO.has_tables and not PREXYT.has_tables


def test_a_screened_subdivision_splits_where_the_full_measure_does():
    """Real PreXYT segments that need splitting (long, rotating) and some that do not (short)."""
    maps = PathMaps(binding_for(PREXYT, Dialect.GCODE), PREXYT)
    assert maps.smooth
    rng = np.random.default_rng(7)
    corner, size = np.array([140.0, 110.0, -10.0]), np.array([120.0, 100.0, 20.0])
    starts, ends = corner + size * rng.random((40, 3)), corner + size * rng.random((40, 3))  # 0-4 µm deviations unsplit
    ends[20:] = starts[20:] + (ends[20:] - starts[20:]) * 0.01  # short CAM-like moves
    args = (starts, ends, [None] * 40, 0.3e-6, lambda v: maps.intended(v, "mm"), lambda v: maps.command(v, "mm"),
            lambda c: maps.landing(c, "mm"), maps.lengths)
    screened, full = subdivide(*args, turn_scale=maps.turn_scale()).splits, subdivide(*args).splits
    assert screened == full
    assert sum(map(bool, full)) >= 8, "some segments should need splits"
    assert not any(full[20:]), "the short moves should need none"


def test_pieces_that_turn_far_are_never_screened():
    """A deviation that repeats with each turn aliases at the coarse samples: over 8 turns all seven read
    the same phase. Arcs sweeping more than a quarter turn, and moves turning a rotary axis as far, are
    measured at all 23 samples (found in review: an 8-turn helix collapsed to a plunge)."""
    screen = Screen(1.0, np.array([0.0, 0.0, np.pi / 180]))  # x, y in mm, theta in degrees
    starts, ends = np.zeros((4, 3)), np.array([[1.0, 1.0, 80.0], [1.0, 1.0, 100.0], [0, 0, 0], [0, 0, 0]])
    sweeps = np.array([0.0, 0.0, 1.5, 16 * np.pi])
    assert screen.allows(starts, ends, 1.0, sweeps).tolist() == [True, False, True, False]
    assert screen.allows(starts, ends, 0.5, sweeps).tolist() == [True, True, True, False]  # half of 100°


def test_an_eight_turn_arc_splits_as_the_full_measure_does():
    maps = PathMaps(binding_for(PREXYT, Dialect.GCODE), PREXYT)
    start, end = np.array([[220.0, 140.0, 0.0]]), np.array([[220.0, 140.0, 0.0]])
    arc = [Arc((0, 1), np.array([200.0, 140.0]), -16 * np.pi)]  # G2 ... I-20 J0 P8
    args = (start, end, arc, 5e-6, lambda v: maps.intended(v, "mm"), lambda v: maps.command(v, "mm"),
            lambda c: maps.landing(c, "mm"), maps.lengths)
    full = subdivide(*args).splits
    assert len(full[0]) > 100
    assert subdivide(*args, turn_scale=maps.turn_scale()).splits == full


def test_a_rotary_move_of_eight_turns_is_split_on_a_table_free_stage(tmp_path):
    """C0 to C2880 on an XY-theta stage without tables: the offset tool point circles eight times."""
    source, out, report = tmp_path / "spin.ngc", tmp_path / "out.ngc", tmp_path / "r.json"
    source.write_text("G0 X0 Y0 C0\nG1 X1 Y1 C2880 F100\n")
    assert main(["rewrite", str(source), "-s", str(SPIN), "-o", str(out), "--max-deviation", "5",
                 "--report", str(report), "-q"]) == 0
    lines = out.read_text().splitlines()
    assert len(lines) > 20, "the eight-turn move must be split"
