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

from rewriter.cli import main
from rewriter.ir import Dialect, Reference
from rewriter.parse import parse_program
from rewriter.source import SourceText

ROOT = Path(__file__).resolve().parents[1]


def absolute_words(path: Path, letters: str) -> tuple[np.ndarray, int]:
    """Absolute values of the given words after each move, and the most decimals printed."""
    program = parse_program(SourceText.from_bytes(path.read_bytes(), str(path)), Dialect.GCODE)
    position = np.full(len(letters), np.nan)
    rows, decimals = [], 0
    for target in program.targets:
        for slot in target.positions():
            if slot.axis in letters:
                i = letters.index(slot.axis)
                relative = target.reference is Reference.RELATIVE
                position[i] = position[i] + slot.value.value if relative else slot.value.value
                decimals = max(decimals, len(slot.value.text.partition(".")[2]))
        rows.append(position.copy())
    return np.array(rows), decimals


def rewrite(tmp_path: Path, example: str, signature: str) -> Path:
    out = tmp_path / example
    assert main(["rewrite", str(ROOT / "examples" / example), "-s", str(ROOT / "signatures" / signature),
                 "-o", str(out), "-q"]) == 0
    return out


def gantry_axes(xy: float, xz: float, yz: float) -> np.ndarray:
    """Unit axis directions with the angle X-Y = 90° + xy (X-Z, Y-Z likewise); X along x, Y in xy."""
    xy, xz, yz = np.radians([xy, xz, yz])
    ex = np.array([1.0, 0.0, 0.0])
    ey = np.array([-np.sin(xy), np.cos(xy), 0.0])
    a = -np.sin(xz)  # ex . ez = cos(90° + xz)
    b = (-np.sin(yz) - ey[0] * a) / ey[1]  # ey . ez = cos(90° + yz)
    ez = np.array([a, b, np.sqrt(1 - a * a - b * b)])
    return np.stack([ex, ey, ez])


def test_gantry_pocket_lands_within_the_last_printed_digit(tmp_path):
    data = tomllib.loads((ROOT / "signatures" / "cartesian-example.toml").read_text())
    out = rewrite(tmp_path, "gantry_pocket.ngc", "cartesian-example.toml")
    intended, _ = absolute_words(ROOT / "examples" / "gantry_pocket.ngc", "XYZ")
    commanded, decimals = absolute_words(out, "XYZ")
    scale = 1 + np.array([a["lead_error"] for a in data["actuator"]])
    ident = data["identified"]

    def landed(command: np.ndarray) -> np.ndarray:
        # The controller's nominal model is the identity; the real drive stretches each axis.
        return np.array(ident["origin"]) + (command * scale) @ gantry_axes(ident["xy"], ident["xz"], ident["yz"])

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
    # The last printed digit is 0.1 µm on X and Y; a rounding of C by 0.5e-4° turns the
    # 12 mm rotation-centre arm by about 0.01 µm.
    assert decimals == 4
    assert np.abs(landed[:, :2] - intended[:, :2]).max() <= 0.1 + 0.02
    before = stage_forward(identified, original * um)
    assert np.hypot(*(before - intended)[:, :2].T).max() > 20  # tens of µm uncompensated, as in §VI
