"""The gantry and XYΘ-stage examples land on their targets, judged independently.

As in test_rewrite_landing.py, the output file is read with the parser only
and the identified machine is evaluated with its model written out here from
its definition: the gantry from the squareness convention stated in its
signature, the stage from eq. (2) of Tan et al. with linear lookup tables.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
from independent import ROOT, absolute_words, gantry_landing

from rewriter.cli import main


def rewrite(tmp_path: Path, example: str, signature: str) -> Path:
    out = tmp_path / example
    # End points only: the interiors are test_path_fidelity.py's subject.
    assert main(["rewrite", str(ROOT / "examples" / example), "-s", str(ROOT / "signatures" / signature),
                 "-o", str(out), "-q", "--max-deviation", "none"]) == 0
    return out


def test_gantry_pocket_lands_within_the_last_printed_digit(tmp_path):
    data = tomllib.loads((ROOT / "signatures" / "cartesian-example.toml").read_text())
    out = rewrite(tmp_path, "gantry_pocket.ngc", "cartesian-example.toml")
    intended, _ = absolute_words(ROOT / "examples" / "gantry_pocket.ngc", "XYZ")
    commanded, decimals = absolute_words(out, "XYZ")

    def landed(command: np.ndarray) -> np.ndarray:
        return gantry_landing(data, command)

    assert decimals == 4
    assert np.abs(landed(commanded) - intended).max() <= 10.0**-decimals
    # As written, the 0.015° squareness alone puts the far corner about 60 µm off.
    assert np.linalg.norm(landed(intended) - intended, axis=1).max() > 0.05


def stage_forward(p: dict, joints: np.ndarray) -> np.ndarray:
    """Tan et al., eq. (2): the XYΘ stage's forward kinematics in µm and degrees, plus Θ itself."""
    X, Y, theta = joints.T
    table = lambda key, at: np.interp(at, p[key]["at"], p[key]["error"]) if key in p else 0.0  # noqa: E731
    xi, alpha, t = np.radians(p["xi"]), np.radians(p["alpha"]), np.radians(theta)
    dx, dy = X - table("ex", X), Y - table("ey", Y)
    xp = dx * np.cos(xi) - dy * np.sin(xi + alpha) + p["x_r"] + table("hax", theta) \
        - p["x_r"] * np.cos(t) - p["y_r"] * np.sin(t)
    yp = dx * np.sin(xi) + dy * np.cos(xi + alpha) + p["y_r"] + table("hay", theta) \
        + p["x_r"] * np.sin(t) - p["y_r"] * np.cos(t)
    return np.stack([xp, yp, theta], axis=-1)


def test_xytheta_stage_program_lands_within_the_last_printed_digit(tmp_path):
    data = tomllib.loads((ROOT / "signatures" / "xytheta-femto.toml").read_text())
    nominal, identified = data["nominal"], {**data["nominal"], **data["identified"]}
    out = rewrite(tmp_path, "femto_align.ngc", "xytheta-femto.toml")
    original, _ = absolute_words(ROOT / "examples" / "femto_align.ngc", "XYC")
    commanded, decimals = absolute_words(out, "XYC")
    um = np.array([1000.0, 1000.0, 1.0])  # the program's X, Y are in mm (G21), C in degrees
    intended = stage_forward(nominal, original * um)
    landed = stage_forward(identified, commanded * um)
    # The words are written to the drives' resolution (issue 13, item 9): X and Y step 0.05 µm, so
    # the last printed digit is 0.01 µm; C steps 1 µ° (6 decimals), which turns the 12 mm
    # rotation-centre arm by about 0.0002 µm.
    assert decimals >= 5  # trailing zeros are not printed
    assert np.abs(landed[:, :2] - intended[:, :2]).max() <= 0.01 + 0.002
    before = stage_forward(identified, original * um)
    assert np.hypot(*(before - intended)[:, :2].T).max() > 20  # tens of µm uncompensated, as in §VI
