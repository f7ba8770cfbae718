"""``rewriter simulate`` on arms and the 3-mPRS: the orientation error and the input-error figure per target.

The expected values come from the tests' own kinematics (``test_serial_chain``:
the chain by hand and a controller inverse of its own; ``test_mprs3``: eq. 1
with scipy): the controller runs the nominal model, the hidden robot lands,
and the angle of the rotation between the landed and the intended
orientation is read off the rotation matrices. The input-error figure is
checked against the 2^6 corners of the joint box worked out here.
"""

from __future__ import annotations

import itertools
import math
import re
from pathlib import Path

import numpy as np

import test_mprs3 as mprs3
import test_serial_chain as arm
from rewriter import cli


def simulate(capsys, tmp_path: Path, signature: str, program: str, *extra: str) -> tuple[list[str], list[list[str]], str]:
    (tmp_path / "sig.toml").write_text(signature)
    (tmp_path / "p.ngc").write_text(program)
    code = cli.main(["simulate", str(tmp_path / "p.ngc"), "-s", str(tmp_path / "sig.toml"), "-q",
                     "--max-deviation", "none", *extra])
    captured = capsys.readouterr()
    out = captured.out
    assert code == 0, captured.err
    lines = out.splitlines()
    header = re.split(r"\s{2,}", lines[1].strip())
    rows = []
    for line in lines[2:]:
        if line.startswith("end points"):
            break
        rows.append(re.split(r"\s{2,}", line.strip()))
    return header, rows, out


def column(header: list[str], rows: list[list[str]], name: str) -> np.ndarray:
    return np.array([float(r[header.index(name)]) for r in rows])


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """The angle of the rotation between two rotation matrices."""
    return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(a.T @ b) - 1) / 2))))


def test_arm_orientation_error_per_target_is_the_landed_rotation_angle(tmp_path, capsys):
    hidden, leads = arm.hidden_robot(4)
    program, poses = arm.cartesian_program()
    header, rows, out = simulate(capsys, tmp_path, arm.signature_text(hidden, leads), program)
    before = column(header, rows, "orientation as written [deg]")
    after = column(header, rows, "orientation rewritten [deg]")
    for pose, q, value in zip(poses, arm.CONFIGURATIONS, before):
        commanded = arm.controller_inverse(arm.NOMINAL, pose, q)  # what the nominal controller commands
        landed = arm.tool_transform(hidden, commanded * (1 + np.array(leads)))
        expected = angle_deg(landed[:3, :3], arm.rotation_of(pose))
        assert abs(value - expected) < 2e-6, (value, expected)
    assert before.min() > 0.01  # the hidden arm's frames are 0.03° off: the tool turns visibly as written
    assert after.max() < 1 / 3600  # within an arc-second rewritten (tests/test_serial_chain.py lands them)
    assert f"max {before.max():.6f}" in out.split("orientation (angle of the rotation error):")[1]


def test_arm_input_error_figure_is_the_worst_corner_of_the_joint_box(tmp_path, capsys):
    hidden, leads = arm.hidden_robot(4)
    program, poses = arm.cartesian_program()
    header, rows, _ = simulate(capsys, tmp_path, arm.signature_text(hidden, leads), program, "--input-error", "0.01")
    position = column(header, rows, "±0.01 deg input: position [mm]")
    turn = column(header, rows, "±0.01 deg input: orientation [deg]")
    for pose, q, p_value, t_value in zip(poses, arm.CONFIGURATIONS, position, turn):
        joints = arm.controller_inverse(hidden, pose, q)  # where the identified arm is at the target
        centre = arm.tool_transform(hidden, joints)
        corners = [arm.tool_transform(hidden, joints + 0.01 * np.array(signs))
                   for signs in itertools.product((1, -1), repeat=6)]
        assert abs(p_value - max(np.linalg.norm(c[:3, 3] - centre[:3, 3]) for c in corners)) < 2e-6
        assert abs(t_value - max(angle_deg(c[:3, :3], centre[:3, :3]) for c in corners)) < 2e-6


def test_mprs3_orientation_error_per_target(tmp_path, capsys):
    robot, leads = mprs3.hidden_robot(12)
    intended = np.round([mprs3.nominal_pose(q) for q in mprs3.CONFIGURATIONS], 3)
    rows_text = [" ".join(f"{w}{v:.3f}" for w, v in zip("XYZABC", p)) for p in intended]
    header, rows, _ = simulate(capsys, tmp_path, mprs3.signature_text(robot, leads), mprs3._program(rows_text),
                               "--input-error", "0.001", "--angle-error", "0.0001")
    before = column(header, rows, "orientation as written [deg]")
    for pose, q, value in zip(intended, mprs3.CONFIGURATIONS, before):
        landing = mprs3.forward(robot, mprs3.inverse(mprs3.NOMINAL, pose, q) * (1 + np.array(leads)), pose)
        assert abs(value - mprs3.orientation_error_arcsec(landing, pose) / 3600) < 2e-6
    assert column(header, rows, "orientation rewritten [deg]").max() < 1 / 3600
    # Every base 1 µm and the heading 0.0001° off: at least the micrometre, far below a tenth of a millimetre.
    assert np.all(column(header, rows, "±0.001 mm, ±0.0001 deg input: position [mm]") > 0.001)
    assert np.all(column(header, rows, "±0.001 mm, ±0.0001 deg input: position [mm]") < 0.01)


def test_planar_models_print_no_orientation_columns(capsys):
    root = Path(__file__).resolve().parents[1]
    assert cli.main(["simulate", str(root / "examples" / "prexyt_pick.ngc"), "-s",
                     str(root / "signatures" / "prexyt-ets.toml"), "-q"]) == 0
    assert "orientation" not in capsys.readouterr().out


def test_angle_error_without_input_error_is_refused(tmp_path, capsys):
    program, _ = arm.cartesian_program()
    (tmp_path / "sig.toml").write_text(arm.signature_text(*arm.hidden_robot(4)))
    (tmp_path / "p.ngc").write_text(program)
    assert cli.main(["simulate", str(tmp_path / "p.ngc"), "-s", str(tmp_path / "sig.toml"),
                     "--angle-error", "0.01"]) == 123
    assert "--input-error" in capsys.readouterr().err
