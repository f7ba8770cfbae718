"""``rewriter sensitivity``: worst corners of the uncertainty zone (Briot and Bonev 2007, §3).

The figures are checked against what the paper derives by geometry (a
Cartesian robot: √2·E from ±E on two axes) and against a brute-force maximum
over a dense sampling of the input box, computed here without the corner rule.
"""

from __future__ import annotations

import itertools
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from rewriter import cli
from rewriter.robot.kinematics.sensitivity import corner_signs, zone_errors
from rewriter.robot.signature import load_signature, parse_signature

ROOT = Path(__file__).resolve().parents[1]
SIGNATURES = ROOT / "signatures"

GANTRY_2AX = """\
schema = "rewriter-signature/1"
[robot]
serial = "TEST-PP-2AX"
model = "cartesian"
length_unit = "mm"
angle_unit = "deg"
[nominal]
xy = 0.0
origin = [0.0, 0.0]
[identified]
xy = {xy}
[[actuator]]
joint = "x"
axis = "X"
lead = 5.0
counts_per_rev = 2000
travel = [{lo}, {hi}]
[[actuator]]
joint = "y"
axis = "Y"
lead = 5.0
counts_per_rev = 2000
travel = [0.0, 1000.0]
"""


def gantry(tmp_path: Path, xy: float = 0.0, lo: float = 0.0, hi: float = 1000.0) -> Path:
    path = tmp_path / "pp.toml"
    path.write_text(GANTRY_2AX.format(xy=xy, lo=lo, hi=hi))
    return path


def run_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict:
    assert cli.main(["sensitivity", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def run_error(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    assert cli.main(["sensitivity", *args]) == 123
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and "internal error" not in captured.err
    return captured.err


def test_cartesian_robot_gives_the_papers_141_um_from_100_um_inputs(tmp_path: Path, capsys) -> None:
    # §3.2: a PP robot with orthogonal axes, ±100 µm on each, errs by √2·100 µm ≈ 141 µm everywhere.
    result = run_json(capsys, "-s", str(gantry(tmp_path)), "--input-error", "0.1")
    position = result["position_error"]
    assert position["max"] == pytest.approx(0.1 * np.sqrt(2), abs=1e-9)
    assert position["mean"] == pytest.approx(0.1 * np.sqrt(2), abs=1e-9)
    assert position["std"] < 1e-9
    assert position["max_over_input_error"] == pytest.approx(np.sqrt(2), abs=1e-8)
    assert result["grid"]["configurations"] == 21 * 21
    assert len(result["points"]) == 21 * 21


def test_shipped_three_axis_gantry_gives_sqrt3_e(capsys) -> None:
    result = run_json(capsys, "-s", str(SIGNATURES / "cartesian-example.toml"), "--input-error", "0.1",
                      "--grid", "5")
    assert result["position_error"]["max"] == pytest.approx(0.1 * np.sqrt(3), abs=1e-9)
    assert result["orientation_error"] is None


def test_squareness_error_changes_the_worst_corner_as_geometry_says(tmp_path: Path, capsys) -> None:
    # Axes at 90° + xy: the diagonal through the acute angle is longer, |e_x + e_y| = 2 cos((90° + xy)/2).
    xy = 0.5
    result = run_json(capsys, "-s", str(gantry(tmp_path, xy=xy)), "--input-error", "0.1", "--identified")
    angle = np.radians(90.0 + xy)
    longer = 0.1 * max(2 * np.cos(angle / 2), 2 * np.sin(angle / 2))
    assert result["position_error"]["max"] == pytest.approx(longer, abs=1e-9)
    assert result["parameters"] == "identified"


def brute_force(model, params, joints: np.ndarray, deltas: np.ndarray, per_axis: int = 21):
    """The largest position and angle change over a dense grid of the whole input box (faces and interior)."""
    steps = [np.linspace(-d, d, per_axis) for d in deltas]
    offsets = np.array(list(itertools.product(*steps)))
    nominal = model.forward(params, joints)
    moved = model.forward(params, joints[None, :] + offsets) - nominal
    positional = np.array([k == "prismatic" for k in model.pose_kinds])
    return np.max(np.linalg.norm(moved[:, positional], axis=-1)), np.max(np.abs(moved[:, ~positional]), initial=0.0)


@pytest.mark.parametrize("seed", range(4))
def test_worst_corner_matches_a_brute_force_over_the_prexyt_input_box(seed: int) -> None:
    signature = load_signature(SIGNATURES / "prexyt-ets.toml")
    rng = np.random.default_rng(seed)
    joints = np.array([rng.uniform(20e-3, 150e-3), rng.uniform(20e-3, 280e-3), rng.uniform(20e-3, 280e-3)])
    deltas = np.array([1e-4, 1e-4, 1e-4])
    zone = zone_errors(signature.kinematics, signature.identified, joints, deltas)
    position, angle = brute_force(signature.kinematics, signature.identified, joints, deltas)
    # The corners are among the brute force's samples, so it can only be larger, and only by the curvature.
    assert zone.position == pytest.approx(position, rel=1e-6)
    assert zone.orientation == pytest.approx(angle, rel=1e-6)
    assert not zone.singular


def test_corner_signs_are_every_combination() -> None:
    signs = corner_signs(3)
    assert signs.shape == (8, 3)
    assert {tuple(s) for s in signs} == set(itertools.product((1, -1), repeat=3))


def test_orientation_is_reported_and_the_angle_error_is_required_for_mixed_joints(capsys) -> None:
    femto = str(SIGNATURES / "xytheta-femto.toml")
    err = run_error(capsys, "-s", femto, "--input-error", "0.1")
    assert "--angle-error" in err and "theta" in err
    result = run_json(capsys, "-s", femto, "--input-error", "0.1", "--angle-error", "0.001",
                      "--workspace", "x=-1000:1000,y=-1000:1000,theta=0", "--grid", "5")
    assert result["input_errors"] == {"X": 0.1, "Y": 0.1, "theta": 0.001}
    assert result["orientation_error"]["max"] == pytest.approx(0.001, rel=1e-6)
    assert result["grid"]["space"] == "workspace" and result["grid"]["configurations"] == 25


def test_text_output_names_the_figures(tmp_path: Path, capsys) -> None:
    assert cli.main(["sensitivity", "-s", str(gantry(tmp_path)), "--input-error", "0.1", "--grid", "3"]) == 0
    out = capsys.readouterr().out
    assert "position error [mm]: max 0.141421" in out
    assert "(1.4142 x the input error)" in out
    assert "worst of the 4 corners" in out


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--input-error", "0"], "--input-error must be a positive number"),
        (["--input-error", "-0.1"], "--input-error must be a positive number"),
        (["--input-error", "0.1", "--grid", "1"], "--grid must be at least 2"),
        (["--input-error", "0.1", "--workspace", "x=0:10"], "--workspace does not give y"),
        (["--input-error", "0.1", "--workspace", "x=0:10,q=1"], "'q=1' is not NAME=LO:HI"),
        (["--input-error", "0.1", "--workspace", "x=10:0,y=0"], "LO <= HI"),
        (["--input-error", "0.1", "--workspace", "x=0:a,y=0"], "'0:a' is not LO:HI"),
        (["--input-error", "0.1", "--workspace", "x=-5:10,y=0"], "joint x is at -5 mm, outside its travel"),
        (["--input-error", "0.1", "--grid", "1000"], "lower --grid"),
    ],
)
def test_bad_input_is_a_message_not_a_traceback(tmp_path: Path, capsys, args: list[str], expected: str) -> None:
    err = run_error(capsys, "-s", str(gantry(tmp_path)), *args)
    assert expected in err


def test_a_travel_no_wider_than_the_zone_is_refused_naming_the_actuator(tmp_path: Path, capsys) -> None:
    err = run_error(capsys, "-s", str(gantry(tmp_path, lo=0.0, hi=0.2)), "--input-error", "0.1")
    assert "actuator[0].travel" in err and "joint x travels [0, 0.2] mm" in err


def test_plot_without_matplotlib_says_how_to_install_it(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # makes `import matplotlib` fail
    err = run_error(capsys, "-s", str(gantry(tmp_path)), "--input-error", "0.1", "--grid", "3",
                    "--plot", str(tmp_path / "map.png"))
    assert "pip install matplotlib" in err
    assert not (tmp_path / "map.png").exists()


@pytest.mark.parametrize("signature", ["prexyt-ets.toml", "cartesian-example.toml"])
def test_plot_writes_a_png(tmp_path: Path, capsys, signature: str) -> None:
    pytest.importorskip("matplotlib", reason="matplotlib is optional (pip install 'rewriter[plot]')")
    out = tmp_path / "map.png"
    args = ["sensitivity", "-s", str(SIGNATURES / signature), "--input-error", "0.001", "--grid", "4",
            "--plot", str(out)]
    assert cli.main(args) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_numeric_core_takes_batches() -> None:
    signature = parse_signature(GANTRY_2AX.format(xy=0.0, lo=0.0, hi=1000.0))
    joints = np.zeros((3, 4, 2))
    zone = zone_errors(signature.kinematics, signature.nominal, joints, np.array([1e-4, 2e-4]))
    assert zone.position.shape == (3, 4)
    assert zone.worst_corner.shape == (3, 4, 2)
    assert np.allclose(zone.position, np.hypot(1e-4, 2e-4))
