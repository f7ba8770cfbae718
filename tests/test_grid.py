"""The ``grid`` model: its schema, its Newton inverse, and G-code programs landing on 2-D and 3-D maps.

The landing is judged on the rewritten *output*: its words are followed with
``independent.absolute_words`` and the map is interpolated by
``grid_judge`` (written again from the definition), never by the model.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from grid_judge import bilinear, grid_signature, trilinear
from independent import absolute_words

from rewriter.cli import main
from rewriter.errors import SignatureError
from rewriter.robot.kinematics import model_for
from rewriter.robot.kinematics._grid import ErrorMap, GridParameters
from rewriter.robot.signature import parse_signature

RNG = np.random.default_rng(16)
XS, YS = [0.0, 20.0, 50.0, 80.0, 100.0], [0.0, 30.0, 60.0]  # uneven, so a wrong cell search shows


def hidden_2d() -> dict[str, np.ndarray]:
    """An x y map with ex and ey of tens of micrometres, drawn here and nowhere else."""
    return {"ex": RNG.uniform(-0.04, 0.04, (3, 5)), "ey": RNG.uniform(-0.04, 0.04, (3, 5))}


def write_program(tmp_path: Path, points: np.ndarray, letters: str) -> Path:
    lines = ["G21 G90"]
    for k, p in enumerate(points):
        words = " ".join(f"{a}{v:.4f}" for a, v in zip(letters, p))
        lines.append(f"{'G0' if k == 0 else 'G1'} {words} F500")
    lines.append("M2")
    path = tmp_path / "program.ngc"
    path.write_text("\n".join(lines) + "\n")
    return path


def rewrite(tmp_path: Path, program: Path, signature_text: str, *options: str) -> Path:
    signature = tmp_path / "map.toml"
    signature.write_text(signature_text)
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(program), "-s", str(signature), "-o", str(out), "-q", *options]) == 0
    return out


def test_a_2d_map_with_x_and_y_errors_lands_within_the_written_digits(tmp_path):
    hidden = hidden_2d()
    text = grid_signature(2, {"x": XS, "y": YS, **hidden}, [(0.0, 100.0), (0.0, 60.0)])
    intended = np.round(np.column_stack([RNG.uniform(1, 99, 40), RNG.uniform(1, 59, 40)]), 4)  # as written
    program = write_program(tmp_path, intended, "XY")
    out = rewrite(tmp_path, program, text, "--max-deviation", "none")
    commanded, decimals = absolute_words(out, "XY")
    assert decimals == 4 and len(commanded) == len(intended)
    # The machine goes to commanded + e(commanded), e bilinear in the hidden map.
    landed = commanded + np.column_stack([bilinear(XS, YS, hidden[k], commanded[:, 0], commanded[:, 1])
                                          for k in ("ex", "ey")])
    # Rounding the command to 4 decimals moves the landing by at most 0.5e-4 times (1 + the map's slope).
    assert np.max(np.abs(landed - intended)) <= 0.5e-4 * 1.01
    # ...and as written the program misses by the map's size.
    assert np.max(np.abs(commanded - intended)) > 0.01


def test_a_3d_map_with_all_three_errors_lands_within_the_written_digits(tmp_path):
    zs = [-10.0, 0.0, 15.0]
    hidden = {k: RNG.uniform(-0.03, 0.03, (3, 3, 5)) for k in ("ex", "ey", "ez")}
    text = grid_signature(3, {"x": XS, "y": YS, "z": zs, **hidden}, [(0.0, 100.0), (0.0, 60.0), (-10.0, 15.0)])
    intended = np.round(np.column_stack([RNG.uniform(1, 99, 30), RNG.uniform(1, 59, 30), RNG.uniform(-9, 14, 30)]), 4)
    out = rewrite(tmp_path, write_program(tmp_path, intended, "XYZ"), text, "--max-deviation", "none")
    commanded, decimals = absolute_words(out, "XYZ")
    assert decimals == 4
    c = commanded.T
    landed = commanded + np.column_stack([trilinear(XS, YS, zs, hidden[k], *c) for k in ("ex", "ey", "ez")])
    assert np.max(np.abs(landed - intended)) <= 0.5e-4 * 1.02


def test_the_affine_part_offset_and_rotation_is_compensated_with_the_map(tmp_path):
    hidden = hidden_2d()
    text = grid_signature(2, {"x": XS, "y": YS, **hidden}, [(0.0, 100.0), (0.0, 60.0)],
                          identified="rotation = 0.01\noffset = [0.05, -0.03]")
    intended = np.round(np.column_stack([RNG.uniform(5, 95, 20), RNG.uniform(5, 55, 20)]), 4)
    out = rewrite(tmp_path, write_program(tmp_path, intended, "XY"), text, "--max-deviation", "none")
    commanded, _ = absolute_words(out, "XY")
    angle = math.radians(0.01)
    rotation = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    error = np.column_stack([bilinear(XS, YS, hidden[k], commanded[:, 0], commanded[:, 1]) for k in ("ex", "ey")])
    landed = np.array([0.05, -0.03]) + commanded @ rotation.T + error
    assert np.max(np.abs(landed - intended)) <= 0.5e-4 * 1.01


def one_axis_map(ex_middle: float) -> GridParameters:
    """A 2 x 3 node map 1 mm apart in x (SI), whose ex dips to ``ex_middle`` in the middle."""
    lines = (np.array([0.0, 1e-3, 2e-3]), np.array([0.0, 1e-3]))
    errors = np.zeros((3, 2, 2))
    errors[1, :, 0] = ex_middle
    return GridParameters(axes=2, map=ErrorMap(lines, errors, ("ex",)))


def test_newton_converges_on_a_steep_but_monotone_map():
    # Slopes of -0.9 and +0.9: x + ex(x) still rises everywhere, 10 times slower in the first cell.
    params = one_axis_map(-0.9e-3)
    model = model_for("grid", 2)
    commanded = np.column_stack([RNG.uniform(0.0, 2e-3, 500), RNG.uniform(0.0, 1e-3, 500)])
    poses = model.forward(params, commanded)
    solved = model.inverse(params, poses)
    assert solved.converged.all()
    assert np.max(np.abs(model.forward(params, solved.joints) - poses)) <= 1e-12
    # The solution is unique where the map is monotone: it is the commanded point itself.
    assert np.max(np.abs(solved.joints - commanded)) <= 1e-9


def test_newton_reports_a_pose_a_folding_map_cannot_reach():
    # Slope -1.2: x + ex(x) falls from 0 to -0.2 mm and rises again; nothing reaches x = -0.5 mm.
    params = one_axis_map(-1.2e-3)
    model = model_for("grid", 2)
    solved = model.inverse(params, np.array([[-0.5e-3, 0.5e-3], [1.5e-3, 0.5e-3]]))
    assert solved.converged.tolist() == [False, True]


def test_a_solution_off_the_map_is_not_converged_and_says_which_coordinate():
    params = one_axis_map(-0.1e-3)
    model = model_for("grid", 2)
    solved = model.inverse(params, np.array([[2.5e-3, 0.5e-3]]))
    assert not solved.converged[0] and solved.residual[0] <= 1e-12  # solved on the extension, but off the map
    # Past x = 2 mm the last cell's slope (+0.1) goes on: q + 0.1 (q - 2) = 2.5.
    reason = model.outside_reason(params, solved.joints[0], 1e-3, "mm")
    assert reason == f"x = {2.7 / 1.1:.6g} mm is outside the error map (x lines 0 to 2 mm)"
    assert np.isnan(model.forward(params, solved.joints)).all()


def test_a_program_leaving_the_map_fails_at_the_line_and_writes_nothing(tmp_path, capsys):
    text = grid_signature(2, {"x": XS, "y": YS, **hidden_2d()}, [(-50.0, 150.0), (-50.0, 100.0)])
    program = write_program(tmp_path, np.array([[10.0, 10.0], [120.0, 10.0]]), "XY")
    signature = tmp_path / "map.toml"
    signature.write_text(text)
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(program), "-s", str(signature), "-o", str(out)]) == 123
    err = capsys.readouterr().err
    assert f"{program}:3:1: compensation error: G1: x = " in err
    assert " mm is outside the error map (x lines 0 to 100 mm)" in err
    assert not out.exists()


# --- the schema -------------------------------------------------------------------------------------------


def bad(map_lines: dict, axes: int = 3, identified: str = "") -> SignatureError:
    travel = [(0.0, 100.0), (0.0, 60.0), (-10.0, 10.0)][:axes]
    with pytest.raises(SignatureError) as caught:
        parse_signature(grid_signature(axes, map_lines, travel, identified), "bad.toml")
    return caught.value


GOOD_EZ = [[0.0, 0.01, 0.02, 0.01, 0.0]] * 3


@pytest.mark.parametrize("map_lines, axes, key, words", [
    ({"x": [0.0, 50.0, 20.0, 80.0, 100.0], "y": YS, "ez": GOOD_EZ}, 3, "identified.map.x",
     "strictly increasing: entry 2 (20) <= entry 1 (50)"),
    ({"x": XS, "y": [0.0], "ez": [[0.0] * 5]}, 3, "identified.map.y", "at least 2 grid lines"),
    ({"x": XS, "ez": GOOD_EZ}, 3, "identified.map.y", "missing required key"),
    ({"x": XS, "y": YS, "ez": GOOD_EZ[:2]}, 3, "identified.map.ez", "has 2 entries, but there are 3 y lines"),
    ({"x": XS, "y": YS, "ez": [[0.0] * 5, [0.0] * 4, [0.0] * 5]}, 3, "identified.map.ez[1]",
     "has 4 entries, but there are 5 x lines"),
    ({"x": XS, "y": YS, "ez": [[0.0] * 5, 0.0, [0.0] * 5]}, 3, "identified.map.ez[1]", "must be an array of 5"),
    ({"x": XS, "y": YS, "ex": [[0.0, math.nan, 0.0, 0.0, 0.0]] + [[0.0] * 5] * 2}, 3, "identified.map.ex[0][1]",
     "must be finite"),
    ({"x": XS, "y": YS, "ez": [[0.0, 20.0, 0.0, 0.0, 0.0]] + [[0.0] * 5] * 2}, 3, "identified.map.ez",
     "not a survey result"),
    ({"x": XS, "y": YS}, 3, "identified.map", "at least one of ex, ey, ez"),
    ({"x": XS, "y": YS, "exx": GOOD_EZ}, 3, "identified.map.exx", "unknown key"),
    ({"x": XS, "y": YS, "ez": GOOD_EZ}, 2, "identified.map.ez", "a 2-axis machine has no z error"),
    ({"x": XS, "y": YS, "z": [0.0, 1.0], "ex": [GOOD_EZ] * 2}, 2, "identified.map.z", "a 2-axis machine has no z"),
    ({"x": XS, "y": YS, "z": [0.0, 1.0], "ez": GOOD_EZ}, 3, "identified.map.ez", "has 3 entries, but there are 2 z"),
    # ex falls 1.5 mm... no: by 0.009 mm over 0.005 mm of x, a slope of -1.8: the map folds over.
    ({"x": [0.0, 0.005, 1.0], "y": [0.0, 1.0], "ex": [[0.0, -0.009, 0.0]] * 2}, 3, "identified.map", "folds over"),
])
def test_a_bad_map_is_an_error_naming_its_key(map_lines, axes, key, words):
    error = bad(map_lines, axes)
    assert error.key == key, str(error)
    assert words in error.message
    assert str(error).startswith(f"bad.toml: {key}: ")
    assert error.exit_code == 3


def test_the_hash_follows_the_map_and_not_its_spelling():
    travel = [(0.0, 100.0), (0.0, 60.0), (-10.0, 10.0)]
    one = parse_signature(grid_signature(3, {"x": XS, "y": YS, "ez": GOOD_EZ}, travel))
    spelled = grid_signature(3, {"y": [0, 30, 60], "x": [0, 20, 50, 80, 100], "ez": GOOD_EZ}, travel)
    assert parse_signature(spelled).hash == one.hash
    changed = [row[:] for row in GOOD_EZ]
    changed[2] = [0.0, 0.01, 0.02, 0.01, 0.001]
    assert parse_signature(grid_signature(3, {"x": XS, "y": YS, "ez": changed}, travel)).hash != one.hash
    assert not one.is_identity and one.has_tables


def test_signature_show_says_the_maps_extent_nodes_and_largest_error(tmp_path, capsys):
    path = tmp_path / "map.toml"
    path.write_text(grid_signature(3, {"x": XS, "y": YS, "ez": GOOD_EZ}, [(0.0, 100.0), (0.0, 60.0), (-10, 10)]))
    assert main(["signature", "show", str(path)]) == 0
    out = capsys.readouterr().out
    assert "map (identified) x 0..100, y 0..60 mm, 5 x 3 = 15 nodes; max |ez| 0.02 mm" in out
    assert "map (nominal)    none" in out


def test_undo_takes_the_map_off_again(tmp_path):
    hidden = hidden_2d()
    text = grid_signature(2, {"x": XS, "y": YS, **hidden}, [(0.0, 100.0), (0.0, 60.0)])
    intended = np.round(np.column_stack([RNG.uniform(1, 99, 20), RNG.uniform(1, 59, 20)]), 4)
    program = write_program(tmp_path, intended, "XY")
    out = rewrite(tmp_path, program, text, "--max-deviation", "none")
    undone = tmp_path / "undone.ngc"
    assert main(["rewrite", str(out), "-s", str(tmp_path / "map.toml"), "--undo", "-o", str(undone), "-q"]) == 0
    values, _ = absolute_words(undone, "XY")
    # Undo lands the compensated commands through the map and writes that pose: the intended one, within digits.
    assert np.max(np.abs(values - intended)) <= 1.5e-4


def test_a_zero_map_leaves_the_program_byte_identical(tmp_path):
    text = grid_signature(3, {"x": XS, "y": YS, "ez": [[0.0] * 5] * 3}, [(0.0, 100.0), (0.0, 60.0), (-10, 10)])
    points = np.round(np.column_stack([RNG.uniform(1, 99, 10), RNG.uniform(1, 59, 10), RNG.uniform(-9, 9, 10)]), 4)
    program = write_program(tmp_path, points, "XYZ")
    signature = tmp_path / "zero.toml"
    signature.write_text(text)
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(program), "-s", str(signature), "-o", str(out), "-q"]) == 0
    assert not out.exists() or out.read_bytes() == program.read_bytes()
    assert main(["rewrite", str(program), "-s", str(signature), "--check", "-q"]) == 0  # nothing would change
