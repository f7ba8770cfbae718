"""The 3-mPRS (Lin et al.): hidden robots rewritten and judged with the paper's equations, written here.

Eq. 1 is written again below (limb lengths and the spherical joints' planes),
and solved with scipy's ``least_squares`` rather than the model's Newton
solve; the tilt is the rotation vector's horizontal part, built by
Rodrigues' formula by hand. The identified robot is drawn in the test.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from independent import absolute_words
from scipy.optimize import least_squares

from rewriter import cli
from rewriter.errors import SignatureError
from rewriter.robot.signature import parse_signature

ROOT = Path(__file__).resolve().parents[1]
R_A, L, H = 150.0, 600.0, 120.0  # mm: ball joints' radius, limbs, revolute joints' height

NOMINAL = {
    "l": [L, L, L],
    "a": [[R_A * math.cos(math.radians(120 * i)), R_A * math.sin(math.radians(120 * i)), 0.0] for i in range(3)],
    "rail": [0.0, 120.0, 240.0],
    "b": [[0.0, 0.0, H]] * 3,
}
#: (x_b, y_b mm, yaw_b deg, d1, d2, d3 mm) that make the targets.
CONFIGURATIONS = [
    [0, 0, 0, 500, 500, 500], [100, -50, 0, 480, 510, 500], [100, -50, 15, 520, 500, 490],
    [250, 120, 30, 500, 520, 530], [250, 120, 30, 470, 470, 470], [-80, 40, -20, 540, 530, 555],
]


def rz(angle_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rotation(pose) -> np.ndarray:
    """R = Rz(yaw) · R_xy: R_xy turns by |tilt| about the horizontal axis tilt/|tilt| (Rodrigues)."""
    w = np.radians([pose[3], pose[4], 0.0])
    angle = np.linalg.norm(w)
    tilt = np.eye(3)
    if angle > 0:
        k = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]) / angle
        tilt = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k
    return rz(pose[5]) @ tilt


def equations(robot: dict, joints, pose) -> np.ndarray:
    """Eq. 1 per limb: |A_i - B_i| = l_i and (A_i - B_i)·u_i = 0, with B_i on its rail of the moving base."""
    xb, yb, yaw_b, *d = joints
    out = []
    for i in range(3):
        t = rz(robot["rail"][i]) @ [1, 0, 0]
        u = rz(robot["rail"][i]) @ [0, -1, 0]
        b_local = (d[i] + robot["b"][i][0]) * t - robot["b"][i][1] * u + [0, 0, robot["b"][i][2]]
        b = np.array([xb, yb, 0.0]) + rz(yaw_b) @ b_local
        a = np.asarray(pose[:3]) + rotation(pose) @ robot["a"][i]
        out += [np.linalg.norm(a - b) - robot["l"][i], (a - b) @ (rz(yaw_b) @ u)]
    return np.array(out)


def forward(robot: dict, joints, guess) -> np.ndarray:
    fit = least_squares(lambda pose: equations(robot, joints, pose), guess, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    assert np.max(np.abs(fit.fun)) < 1e-9
    return fit.x


def inverse(robot: dict, pose, guess) -> np.ndarray:
    fit = least_squares(lambda q: equations(robot, q, pose), guess, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    assert np.max(np.abs(fit.fun)) < 1e-9
    return fit.x


def nominal_pose(q) -> np.ndarray:
    return forward(NOMINAL, q, [q[0], q[1], 600.0, 0.0, 0.0, q[2]])


def hidden_robot(seed: int) -> tuple[dict, list[float]]:
    rng = np.random.default_rng(seed)
    robot = {"l": [v + rng.normal(0, 0.5) for v in NOMINAL["l"]],
             "a": [list(np.array(a) + rng.normal(0, 0.3, 3)) for a in NOMINAL["a"]],
             "rail": [NOMINAL["rail"][0]] + [v + rng.normal(0, 0.08) for v in NOMINAL["rail"][1:]],
             "b": [list(np.array(b) + rng.normal(0, 0.3, 3)) for b in NOMINAL["b"]]}
    return robot, [0.0, 0.0, 0.0, *(float(v) for v in rng.normal(0, 2e-4, 3))]


def _list(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def signature_text(robot: dict, lead_errors, space: str = "cartesian") -> str:
    lines = ['schema = "rewriter-signature/1"', "[robot]", 'serial = "HIDDEN-3MPRS"', 'model = "mprs3"',
             'length_unit = "mm"', 'angle_unit = "deg"']
    for section, values in (("nominal", NOMINAL), ("identified", robot)):
        lines.append(f"[{section}]")
        for i in range(3):
            lines += [f"l{i + 1} = {values['l'][i]!r}", f"a{i + 1} = {_list(values['a'][i])}",
                      f"rail{i + 1} = {values['rail'][i]!r}", f"b{i + 1} = {_list(values['b'][i])}"]
    travels = [(-5000, 5000), (-5000, 5000), (-360, 360), (350, 700), (350, 700), (350, 700)]
    # Fine steps (0.1 um, 1e-5 deg): the joint-space program's words are written to one step.
    leads = [(1.0, 10000), (1.0, 10000), (0.36, 36000), (1.0, 10000), (1.0, 10000), (1.0, 10000)]
    for name, axis, error, travel, (lead, counts) in zip(("x_b", "y_b", "yaw_b", "d1", "d2", "d3"), "XYCUVW",
                                                         lead_errors, travels, leads):
        lines += ["[[actuator]]", f'joint = "{name}"', f'axis = "{axis}"', f"lead = {lead}",
                  f"counts_per_rev = {counts}", f"lead_error = {error!r}", f"travel = [{travel[0]}, {travel[1]}]"]
    words = dict(zip(("x", "y", "z", "tilt_x", "tilt_y", "yaw"), "XYZABC")) if space == "cartesian" else \
        dict(zip(("x_b", "y_b", "yaw_b", "d1", "d2", "d3"), "XYCUVW"))
    lines += ["[gcode]", *(f'{k} = "{v}"' for k, v in words.items()), f'space = "{space}"']
    return "\n".join(lines) + "\n"


def rewrite(tmp_path: Path, signature: str, program: str) -> tuple[int, Path]:
    (tmp_path / "sig.toml").write_text(signature)
    (tmp_path / "p.ngc").write_text(program)
    out = tmp_path / "out.ngc"
    code = cli.main(["rewrite", str(tmp_path / "p.ngc"), "-s", str(tmp_path / "sig.toml"), "-o", str(out), "-q",
                     "--max-deviation", "none"])
    return code, out


def _program(rows) -> str:
    return "G21 G90\n" + "".join(f"G1 {r} F1000\n" for r in rows) + "M2\n"


def orientation_error_arcsec(pose_a, pose_b) -> float:
    relative = rotation(pose_a).T @ rotation(pose_b)
    return math.degrees(math.acos(min(1.0, (np.trace(relative) - 1) / 2))) * 3600


@pytest.mark.parametrize("seed", [11, 12])
def test_cartesian_program_for_a_hidden_3mprs_lands_within_a_micrometre_and_an_arc_second(tmp_path: Path,
                                                                                          seed: int) -> None:
    robot, lead_errors = hidden_robot(seed)
    intended = np.round([nominal_pose(q) for q in CONFIGURATIONS], 3)
    rows = [" ".join(f"{w}{v:.3f}" for w, v in zip("XYZABC", p)) for p in intended]
    code, out = rewrite(tmp_path, signature_text(robot, lead_errors), _program(rows))
    assert code == 0
    commanded, _ = absolute_words(out, "XYZABC")
    before = after = 0.0
    for pose, command, q in zip(intended, commanded, CONFIGURATIONS):
        for written in (pose, command):
            controller = inverse(NOMINAL, written, q)  # the nominal model's joints
            real = controller * (1 + np.array(lead_errors))
            landing = forward(robot, real, pose)
            position = float(np.linalg.norm(landing[:3] - pose[:3]))
            if written is pose:
                before = max(before, position)
            else:
                after = max(after, position)
                assert orientation_error_arcsec(landing, pose) <= 1.0
    assert before > 0.2
    assert after <= 1e-3


def test_joint_space_program_for_a_hidden_3mprs_lands_on_the_nominal_poses(tmp_path: Path) -> None:
    robot, lead_errors = hidden_robot(13)
    rows = [" ".join(f"{w}{v:.4f}" for w, v in zip("XYCUVW", q)) for q in CONFIGURATIONS]
    code, out = rewrite(tmp_path, signature_text(robot, lead_errors, space="joint"), _program(rows))
    assert code == 0
    commanded, _ = absolute_words(out, "XYCUVW")
    for q, command in zip(CONFIGURATIONS, commanded):
        intended = nominal_pose(q)
        landing = forward(robot, command * (1 + np.array(lead_errors)), intended)
        assert np.linalg.norm(landing[:3] - intended[:3]) <= 1e-3
        assert orientation_error_arcsec(landing, intended) <= 1.0


def test_eq2_is_the_exact_inverse_of_the_nominal_robot() -> None:
    sig = parse_signature(signature_text(*hidden_robot(1)))
    q = np.array([CONFIGURATIONS[2]], dtype=float)
    q_si = np.concatenate([q[:, :2] * 1e-3, np.radians(q[:, 2:3]), q[:, 3:] * 1e-3], axis=1)
    pose = nominal_pose(q[0])
    pose_si = np.concatenate([pose[:3] * 1e-3, np.radians(pose[3:])])[None]
    np.testing.assert_allclose(sig.kinematics.eq2_joints(sig.nominal, pose_si), q_si, atol=1e-9)


def test_a_pose_out_of_reach_names_the_limb(tmp_path: Path, capsys) -> None:
    code, out = rewrite(tmp_path, signature_text(*hidden_robot(1)), _program(["X0 Y0 Z900 A0 B0 C0"]))
    assert code == 123 and not out.exists()
    err = capsys.readouterr().err
    assert "p.ngc:2:1:" in err and "out of reach: limb 1" in err and "Traceback" not in err


@pytest.mark.parametrize(("old", "new", "message"), [
    ("l1 = 600.0", "l1 = -600.0", "nominal.l1: must be positive"),
    ("rail2 = 120.0", "rail2 = 'a'", "nominal.rail2: must be a number"),
])
def test_bad_parameters_are_signature_errors(old: str, new: str, message: str) -> None:
    text = signature_text(*hidden_robot(1))
    assert old in text
    with pytest.raises(SignatureError, match=message):
        parse_signature(text.replace(old, new, 1), "3mprs.toml")


def test_an_identified_rail_angle_far_from_nominal_is_refused() -> None:
    robot, errors = hidden_robot(1)
    robot["rail"][1] = 190.0
    with pytest.raises(SignatureError, match=r"identified\.rail2.*too far from the nominal"):
        parse_signature(signature_text(robot, errors), "3mprs.toml")


def test_the_example_program_is_compensated(tmp_path: Path) -> None:
    out = tmp_path / "m.ngc"
    assert cli.main(["rewrite", str(ROOT / "examples" / "mprs3_moves.ngc"), "-s",
                     str(ROOT / "signatures" / "mprs3-example.toml"), "-o", str(out), "-q"]) == 0
    assert out.read_text() != (ROOT / "examples" / "mprs3_moves.ngc").read_text()
