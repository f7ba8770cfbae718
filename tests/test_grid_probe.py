"""``rewriter signature from-probe``: regular and scattered probe logs become bed maps that load."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from grid_judge import bilinear

from rewriter.cli import main
from rewriter.robot.signature import load_signature

ROOT = Path(__file__).resolve().parents[1]


def bed(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A smooth warped board, in mm: tilt plus a bow of 40 µm."""
    return 0.0007 * x - 0.0003 * y + 0.04 * np.sin(np.pi * x / 80) * np.sin(np.pi * y / 50)


def from_probe(tmp_path: Path, log_text: str, *options: str) -> dict:
    log = tmp_path / "probe.txt"
    log.write_text(log_text)
    out = tmp_path / "map.toml"
    assert main(["signature", "from-probe", str(log), "-o", str(out), *options]) == 0
    load_signature(out)  # the whole signature loads
    return tomllib.loads(out.read_text())


def test_a_linuxcnc_log_on_a_grid_gives_that_grid_with_repeats_averaged(tmp_path, capsys):
    rng = np.random.default_rng(5)
    xs, ys = np.array([0.0, 20.0, 40.0, 60.0, 80.0]), np.array([0.0, 25.0, 50.0])
    rows = [(x, y, bed(x, y)) for y in ys for x in xs]
    rows.append((40.0, 25.0, bed(40.0, 25.0) + 0.002))  # probed twice: 2 µm apart
    rows[7] = (40.0, 25.0, bed(40.0, 25.0) - 0.002)
    order = rng.permutation(len(rows))  # a log need not run row by row
    # LinuxCNC's PROBEOPEN writes the nine axes X Y Z A B C U V W of each probe, 6 decimals; the x y a probe
    # trips at are within a few digits of the commanded ones.
    text = "".join(f"{rows[i][0] + rng.uniform(-2e-6, 2e-6):.6f} {rows[i][1]:.6f} {rows[i][2]:.6f} "
                   "0.000000 0.000000 0.000000 0.000000 0.000000 0.000000\n" for i in order)
    data = from_probe(tmp_path, "; probe run\n\n" + text)
    grid = data["identified"]["map"]
    assert grid["x"] == pytest.approx(xs, abs=1e-5) and grid["y"] == pytest.approx(ys)
    expected = -bed(*np.meshgrid(xs, ys))  # ez = -height, [y][x]; the repeated node averages to bed(40, 25)
    assert np.array(grid["ez"]) == pytest.approx(expected, abs=1e-6)
    assert data["robot"]["model"] == "grid" and data["provenance"]["grid"] == "as probed"
    assert "16 points on their 5 x 3 grid (x 0..80, y 0..50 mm)" in capsys.readouterr().out


def test_a_bcnc_log_in_inches_gives_an_inch_signature(tmp_path):
    text = "".join(f"{x:g} {y:g} {0.001 * x - 0.0005 * y:.6f}\n" for y in (0.0, 1.0) for x in (0.0, 1.5, 3.0))
    data = from_probe(tmp_path, text, "--length-unit", "in")
    assert data["robot"]["length_unit"] == "in"
    expected = [[0.0, -0.0015, -0.003], [0.0005, -0.001, -0.0025]]
    assert np.array(data["identified"]["map"]["ez"]) == pytest.approx(np.array(expected))


def test_scattered_points_are_fitted_on_a_regular_grid_that_follows_the_bed(tmp_path, capsys):
    rng = np.random.default_rng(7)
    points = np.column_stack([rng.uniform(0, 80, 120), rng.uniform(0, 50, 120)])
    text = "".join(f"{x:.4f} {y:.4f} {bed(x, y):.6f}\n" for x, y in points)
    data = from_probe(tmp_path, text, "--nodes", "17,11")
    grid = data["identified"]["map"]
    xs, ys, ez = np.array(grid["x"]), np.array(grid["y"]), np.array(grid["ez"])
    assert ez.shape == (11, 17) and np.allclose(np.diff(xs), np.diff(xs)[0])  # regular
    assert data["provenance"]["grid"] == "fitted (thin-plate spline)"
    # Inside the probed area the map's bilinear surface follows the true bed to a few micrometres (between the
    # nodes the bed's bow is cut by chords 5 mm apart; the spline itself reproduces the probed points).
    inner = points[(points[:, 0] > 15) & (points[:, 0] < 65) & (points[:, 1] > 10) & (points[:, 1] < 40)]
    fitted = -bilinear(xs, ys, ez, inner[:, 0], inner[:, 1])
    assert np.max(np.abs(fitted - bed(inner[:, 0], inner[:, 1]))) <= 3e-3
    out = capsys.readouterr().out
    assert "120 points fitted on 17 x 11 nodes" in out and "extrapolated beyond the probed area" in out


def test_a_plane_probed_at_scattered_points_is_fitted_exactly(tmp_path):
    rng = np.random.default_rng(8)
    points = np.column_stack([rng.uniform(0, 30, 25), rng.uniform(0, 20, 25)])
    text = "".join(f"{x:.4f} {y:.4f} {0.002 * x - 0.001 * y:.7f}\n" for x, y in points)
    grid = from_probe(tmp_path, text)["identified"]["map"]
    xs, ys = np.meshgrid(grid["x"], grid["y"])
    assert np.array(grid["ez"]) == pytest.approx(-(0.002 * xs - 0.001 * ys), abs=1e-6)


@pytest.mark.parametrize("text, where, words", [
    ("1 2 0.01\n3 4\n", ":2:4:", "has 2 number(s); a probed point is x y z"),
    ("1 2 0.01\n1 x 0.02\n", ":2:3:", "'x' is not a finite number"),
    ("1 2 0.01\n1 2 nan\n", ":2:5:", "'nan' is not a finite number"),
])
def test_a_bad_line_is_an_error_at_its_place_and_nothing_is_written(tmp_path, capsys, text, where, words):
    log = tmp_path / "probe.txt"
    log.write_text(text)
    out = tmp_path / "map.toml"
    assert main(["signature", "from-probe", str(log), "-o", str(out)]) == 123
    err = capsys.readouterr().err
    assert f"{log}{where} probe log error: {words}" in err
    assert not out.exists()


@pytest.mark.parametrize("text, words", [
    ("# nothing probed\n", "no probed points"),
    ("0 0 0\n10 0 0.01\n20 0 0.02\n", "lie on a line"),
    ("0 0 -40\n10 0 -40\n0 10 -40\n10 10 -40\n", "probe in the work coordinates, with Z0 touched off on the bed"),
])
def test_a_log_that_makes_no_bed_map_is_refused(tmp_path, capsys, text, words):
    log = tmp_path / "probe.txt"
    log.write_text(text)
    assert main(["signature", "from-probe", str(log), "-o", str(tmp_path / "map.toml")]) == 123
    assert words in capsys.readouterr().err
    assert not (tmp_path / "map.toml").exists()


def test_the_example_probe_log_gives_the_shipped_pcb_bed_map(tmp_path):
    out = tmp_path / "pcb.toml"
    assert main(["signature", "from-probe", str(ROOT / "examples" / "pcb_probe.txt"), "-o", str(out),
                 "--serial", "EXAMPLE-PCB-BED"]) == 0
    shipped = (ROOT / "signatures" / "pcb-bedmap.toml").read_text()
    assert tomllib.loads(out.read_text()) == tomllib.loads(shipped)
    assert load_signature(out).hash == load_signature(ROOT / "signatures" / "pcb-bedmap.toml").hash
