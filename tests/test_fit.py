"""``rewriter fit``: spheres, circles and lines recovered from noisy points (Lin et al. eqs. 3-7).

The points are drawn here on known shapes, with Gaussian noise; the fitted
centre, radius, normal and direction must come back within a few noise
standard errors, and the residuals must be the noise.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rewriter import cli
from rewriter.identify import fits

NOISE = 0.02  # mm, a camera system's


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def sphere_points(rng, centre, radius, k=200, cap=70.0):
    """Points on a spherical cap of half-angle ``cap`` degrees (a limb swinging about its ball joint)."""
    polar = np.radians(rng.uniform(0, cap, k))
    azimuth = rng.uniform(0, 2 * np.pi, k)
    unit = np.stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)], axis=1)
    return centre + radius * unit @ _random_rotation(rng).T + rng.normal(0, NOISE, (k, 3))


def circle_points(rng, centre, radius, normal_rotation, k=150, arc=90.0):
    t = np.radians(rng.uniform(0, arc, k))
    local = np.stack([radius * np.cos(t), radius * np.sin(t), np.zeros(k)], axis=1)
    return centre + local @ normal_rotation.T + rng.normal(0, NOISE, (k, 3))


def write_csv(path: Path, points: np.ndarray, groups=None) -> Path:
    header = "x,y,z" + (",group" if groups is not None else "")
    rows = [",".join(f"{v:.6f}" for v in p) + (f",{g}" if groups is not None else "")
            for p, g in zip(points, groups if groups is not None else [None] * len(points))]
    path.write_text("# marker track\n" + header + "\n" + "\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize("seed", range(5))
def test_a_sphere_is_recovered_from_a_noisy_cap(seed: int) -> None:
    rng = np.random.default_rng(seed)
    centre, radius = rng.uniform(-500, 500, 3), rng.uniform(200, 700)
    fit = fits.fit_sphere(sphere_points(rng, centre, radius))
    assert np.linalg.norm(fit.centre - centre) < 10 * NOISE
    assert abs(fit.radius - radius) < 10 * NOISE
    assert abs(np.sqrt(np.mean(fit.residuals**2)) - NOISE) < 0.3 * NOISE


@pytest.mark.parametrize("seed", range(5))
def test_a_circle_is_recovered_in_its_plane(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    rotation = _random_rotation(rng)
    centre, radius = rng.uniform(-500, 500, 3), rng.uniform(100, 400)
    fit = fits.fit_circle(circle_points(rng, centre, radius, rotation))
    assert np.linalg.norm(fit.centre - centre) < 10 * NOISE
    assert abs(fit.radius - radius) < 10 * NOISE
    assert min(np.linalg.norm(fit.normal - rotation[:, 2]), np.linalg.norm(fit.normal + rotation[:, 2])) < 1e-3
    assert np.sqrt(np.mean(fit.out_of_plane**2)) < 1.5 * NOISE


def test_rails_120_degrees_apart_are_recovered_with_their_angles(tmp_path: Path, capsys) -> None:
    rng = np.random.default_rng(7)
    points, groups = [], []
    for i, angle in enumerate(np.radians([0.0, 120.3, 239.6])):
        direction = np.array([np.cos(angle), np.sin(angle), 0.0])
        travel = np.linspace(300, 800, 60)
        points.append(travel[:, None] * direction + np.array([0, 0, 100]) + rng.normal(0, NOISE, (60, 3)))
        groups += [i + 1] * 60
    path = write_csv(tmp_path / "rails.csv", np.concatenate(points), groups)
    assert cli.main(["fit", "line", str(path), "--json", str(tmp_path / "rails.json")]) == 0
    out = capsys.readouterr().out
    assert "3 groups" in out and "angle between group 1 and group 2: 120.3" in out
    data = json.loads((tmp_path / "rails.json").read_text())
    angles = [f["angle_to_next_deg"] for f in data["fits"]]
    np.testing.assert_allclose(angles, [120.3, 119.3, 120.4], atol=0.02)
    assert all(f["residual"]["rms"] < 2 * NOISE for f in data["fits"])


def test_the_sphere_command_prints_centre_radius_and_residuals(tmp_path: Path, capsys) -> None:
    rng = np.random.default_rng(3)
    path = write_csv(tmp_path / "limb.csv", sphere_points(rng, np.array([10.0, -20.0, 550.0]), 420.0))
    assert cli.main(["fit", "sphere", str(path)]) == 0
    out = capsys.readouterr().out
    assert "200 points, sphere" in out and "radius 42" in out and "residual (distance from the sphere): rms 0.0" in out


@pytest.mark.parametrize(("text", "message"), [
    ("x,y,z\n1,2,3\n1,2,oops\n", "points.csv:3:5"),
    ("x,y\n1,2\n", "missing column"),
    ("x,y,z\n0,0,0\n1,0,0\n0,1,0\n1,1,0\n2,1,0\n", "cannot fit a sphere"),
])
def test_bad_points_are_located_errors(tmp_path: Path, capsys, text: str, message: str) -> None:
    path = tmp_path / "points.csv"
    path.write_text(text)
    assert cli.main(["fit", "sphere", str(path)]) == 123
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
