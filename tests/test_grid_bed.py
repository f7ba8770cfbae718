"""A probed bed map compensates a G-code engraving program: Z follows the bed within 1 µm.

The bed is hidden in the test (drawn here); the rewritten output is followed
with ``independent.gcode_moves`` and the bed is interpolated by
``grid_judge.bilinear``, never by the rewriter's code.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from grid_judge import bilinear, grid_signature
from independent import gcode_moves, sample

from rewriter.cli import main

ROOT = Path(__file__).resolve().parents[1]
XS = [0.0, 12.0, 25.0, 37.0, 50.0, 60.0]
YS = [0.0, 10.0, 22.0, 31.0, 40.0]
DEPTH = -0.1

ENGRAVING = """\
G21 G90 G17
G0 X2.0000 Y2.0000
G0 Z1.0000
G1 Z-0.1000 F60
G1 X58.0000 Y3.0000 F300
G1 X57.0000 Y38.0000
G1 X3.0000 Y20.0000
G0 Z1.0000
G0 X40.0000 Y20.0000
G1 Z-0.1000
G3 X40.0000 Y20.0000 I-6.0000 J0.0000
G0 Z1.0000
G0 X30.0000 Y30.0000
G1 Z-0.1000
G0 Z5.0000
M2
"""


def hidden_bed(seed: int) -> np.ndarray:
    """Heights [y][x] in mm: a tilt and a random warp of up to 80 µm, known only to this test."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(XS, YS)
    return 0.0006 * x - 0.0004 * y + rng.uniform(-0.05, 0.05, x.shape)


def rewrite_engraving(tmp_path: Path, heights: np.ndarray, *options: str) -> Path:
    signature = tmp_path / "bed.toml"
    # The map's error is ez = -height: where the bed is higher, the tool is deeper for the same command.
    signature.write_text(grid_signature(3, {"x": XS, "y": YS, "ez": -heights},
                                        [(0.0, 60.0), (0.0, 40.0), (-20.0, 20.0)], serial="TEST-BED"))
    program = tmp_path / "engrave.ngc"
    program.write_text(ENGRAVING)
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(program), "-s", str(signature), "-o", str(out), "-q", *options]) == 0
    return out


def depth_below_bed(points: np.ndarray, heights: np.ndarray) -> np.ndarray:
    """Where the tool really is, relative to the bed under it: commanded z minus the bed's height."""
    return points[:, 2] - bilinear(XS, YS, heights, points[:, 0], points[:, 1])


def test_the_engraving_follows_the_hidden_bed_within_1_um_at_every_target_and_split_point(tmp_path):
    heights = hidden_bed(1)
    out = rewrite_engraving(tmp_path, heights, "--max-deviation", "0.001")
    moves = gcode_moves(out)
    cutting = [m for m in moves if m.kind == "line" and m.end[2] < 0]
    original = [m for m in gcode_moves(tmp_path / "engrave.ngc") if m.kind in ("line", "arc") and m.end[2] < 0]
    assert len(cutting) > len(original) + 20  # the long lines were split, the arc became chords
    ends = np.array([m.end for m in cutting])
    assert np.max(np.abs(depth_below_bed(ends, heights) - DEPTH)) <= 1e-3
    # The rounding of the 4 written decimals is all that is left at the points themselves.
    assert np.max(np.abs(depth_below_bed(ends, heights) - DEPTH)) <= 0.6e-4
    # Between the points the controller runs straight lines: --max-deviation 0.001 holds there too.
    inside = np.concatenate([sample(m, 60) for m in cutting if m.start[2] < 0])  # not the plunges
    assert np.max(np.abs(depth_below_bed(inside, heights) - DEPTH)) <= 1e-3 + 0.6e-4
    # The rapids above the board are compensated as well: 1 mm above the bed, wherever they are.
    above = np.array([m.end for m in moves if m.kind == "rapid" and 0.5 < m.end[2] < 2.0])
    assert np.max(np.abs(depth_below_bed(above, heights) - 1.0)) <= 0.6e-4


def test_as_written_the_engraving_misses_the_bed_by_the_warp(tmp_path):
    heights = hidden_bed(2)
    written = np.array([m.end for m in gcode_moves_of(ENGRAVING, tmp_path) if m.end[2] < 0])
    miss = np.abs(depth_below_bed(written, heights) - DEPTH)
    assert miss.max() > 0.02  # tens of micrometres: isolation cuts come out too shallow or too deep


def gcode_moves_of(text: str, tmp_path: Path):
    path = tmp_path / "as_written.ngc"
    path.write_text(text)
    return gcode_moves(path)


def test_x_and_y_are_not_moved_by_a_height_map(tmp_path):
    out = rewrite_engraving(tmp_path, hidden_bed(3), "--max-deviation", "none", "--arcs", "linearize")
    for move in gcode_moves(out):
        if move.kind != "rapid" or math.isnan(move.end[0]):
            continue
        # Every end point of the output is one the program wrote: the map has no ex or ey.
        assert (round(move.end[0], 4), round(move.end[1], 4)) in {
            (2.0, 2.0), (40.0, 20.0), (30.0, 30.0), (57.0, 38.0), (3.0, 20.0)}


def test_the_shipped_pcb_example_is_compensated_within_the_written_digits(tmp_path, capsys):
    signature = ROOT / "signatures" / "pcb-bedmap.toml"
    assert main(["simulate", str(ROOT / "examples" / "pcb_engrave.ngc"), "-s", str(signature)]) == 0
    table = capsys.readouterr().out
    assert "EXAMPLE-PCB-BED (grid)" in table
    out = tmp_path / "pcb.ngc"
    assert main(["rewrite", str(ROOT / "examples" / "pcb_engrave.ngc"), "-s", str(signature), "-o", str(out),
                 "-q", "--max-deviation", "0.001"]) == 0
    # The example's bed, read back from its probe log independently: heights on a 10 mm grid.
    log = np.loadtxt(ROOT / "examples" / "pcb_probe.txt")
    xs, ys = np.unique(log[:, 0]), np.unique(log[:, 1])
    heights = np.zeros((ys.size, xs.size))
    heights[np.searchsorted(ys, log[:, 1]), np.searchsorted(xs, log[:, 0])] = log[:, 2]
    ends = np.array([m.end for m in gcode_moves(out) if m.kind == "line" and m.end[2] < 0])
    depth = ends[:, 2] - bilinear(xs, ys, heights, ends[:, 0], ends[:, 1])
    assert np.max(np.abs(depth - DEPTH)) <= 0.6e-4
