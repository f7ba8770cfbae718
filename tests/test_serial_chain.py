"""Six-axis arms (``serial-chain``): hidden robots rewritten and judged by the test's own kinematics.

The arm is written again here from its definition (ROSY §3.3: frames with
roll-pitch-yaw angles, then each joint's motion about its axis), with
rotation matrices built by hand, an orientation convention read off the
matrix by hand (``R = Rz(A) Ry(B) Rx(C)``) and a controller inverse of its
own (Newton on a numerical Jacobian, from the joints that made the target).
The identified robot's frames and lead errors are drawn here and known only
to the test; the rewritten program is parsed back and every target must be
reached within 1 µm and 1 arc-second.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from independent import absolute_words

from rewriter import cli
from rewriter.errors import SignatureError
from rewriter.robot.signature import load_signature

# -- the arm, by hand ------------------------------------------------------------------------

AXIS_OF = {"x": (0, 1), "-x": (0, -1), "y": (1, 1), "-y": (1, -1), "z": (2, 1), "-z": (2, -1)}
KINDS = ["revolute"] * 6
AXES = ["-z", "y", "y", "-x", "y", "-x"]
# KR45-sized (mm, deg): joint 2 350 ahead and 815 up, 850 upper arm, forearm 145 up and 820 long,
# a 370 mm flange-plus-tool whose z points along the forearm.
NOMINAL = {
    "base": [0, 0, 0, 0, 0, 0], "a1": [0, 0, 0, 0, 0, 0], "a2": [350, 0, 815, 0, 0, 0],
    "a3": [850, 0, 0, 0, 0, 0], "a4": [500, 0, 145, 0, 0, 0], "a5": [320, 0, 0, 0, 0, 0],
    "a6": [0, 0, 0, 0, 0, 0], "tool": [370, 0, 0, 0, 90, 0],
}
FRAMES = list(NOMINAL)
REFERENCE = [0.0, -90.0, 90.0, 0.0, 90.0, 0.0]
#: 20-bit encoders: one count is 2.3e-6°, 0.08 µm at the tool, fine enough for a joint-space program's 1 µm.
COUNTS_PER_REV = 2**20


def rot(axis: int, angle_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    if axis == 0:
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == 1:
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def frame(values) -> np.ndarray:
    """Trans(x, y, z) · Rz(rz) Ry(ry) Rx(rx): roll, pitch and yaw about the fixed axes."""
    t = np.eye(4)
    t[:3, :3] = rot(2, values[5]) @ rot(1, values[4]) @ rot(0, values[3])
    t[:3, 3] = values[:3]
    return t


def tool_transform(frames: dict, joints_deg) -> np.ndarray:
    t = frame(frames["base"])
    for name, axis, q in zip(FRAMES[1:7], AXES, joints_deg):
        index, sign = AXIS_OF[axis]
        motion = np.eye(4)
        motion[:3, :3] = rot(index, sign * q)
        t = t @ frame(frames[name]) @ motion
    return t @ frame(frames["tool"])


def pose_of(t: np.ndarray) -> np.ndarray:
    """x y z (mm) and A B C (deg) with R = Rz(A) Ry(B) Rx(C), read off the matrix."""
    r = t[:3, :3]
    b = math.asin(-r[2, 0])
    a = math.atan2(r[1, 0], r[0, 0])
    c = math.atan2(r[2, 1], r[2, 2])
    return np.array([*t[:3, 3], *np.degrees([a, b, c])])


def rotation_of(pose) -> np.ndarray:
    return rot(2, pose[3]) @ rot(1, pose[4]) @ rot(0, pose[5])


def pose_error(t: np.ndarray, pose) -> tuple[float, float]:
    """Position error (mm) and the angle (arc-seconds) of the rotation between ``t`` and ``pose``."""
    relative = t[:3, :3].T @ rotation_of(pose)
    angle = math.degrees(math.acos(min(1.0, (np.trace(relative) - 1) / 2))) * 3600
    return float(np.linalg.norm(t[:3, 3] - np.asarray(pose[:3]))), angle


def controller_inverse(frames: dict, pose, start) -> np.ndarray:
    """What a controller running the nominal model commands: Newton on a numerical Jacobian from ``start``."""
    q = np.array(start, dtype=float)
    target = np.eye(4)
    target[:3, :3], target[:3, 3] = rotation_of(pose), pose[:3]

    def error(q):
        t = tool_transform(frames, q)
        r = target[:3, :3] @ t[:3, :3].T
        w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / 2  # small-angle rotation
        return np.concatenate([target[:3, 3] - t[:3, 3], np.degrees(w) * 10])

    for _ in range(30):
        e = error(q)
        if np.max(np.abs(e)) < 1e-10:
            break
        jac = np.array([(error(q + h) - error(q - h)) / 2e-6 for h in np.eye(6) * 1e-6]).T
        q = q - np.linalg.solve(jac, e)
    assert np.max(np.abs(error(q))) < 1e-8
    return q


# -- a hidden robot ---------------------------------------------------------------------------


def hidden_robot(seed: int) -> tuple[dict, list[float]]:
    """Frames 0.5 mm and 0.03° off the nominal ones, and lead errors of 1e-4: known only here."""
    rng = np.random.default_rng(seed)
    identified = {}
    for name, values in NOMINAL.items():
        noise = np.concatenate([rng.normal(0, 0.5, 3), rng.normal(0, 0.03, 3)])
        identified[name] = [float(v) for v in np.array(values, dtype=float) + noise]
    return identified, [float(v) for v in rng.normal(0, 1e-4, 6)]


def _array(values) -> str:
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def signature_text(identified: dict, lead_errors, space: str = "cartesian", extra: str = "") -> str:
    words = {"x": "X", "y": "Y", "z": "Z", "a": "A", "b": "B", "c": "C"} if space == "cartesian" else \
        {"a1": "X", "a2": "Y", "a3": "Z", "a4": "A", "a5": "B", "a6": "C"}
    travels = [(-185, 185), (-146, -5), (-119, 155), (-350, 350), (-125, 125), (-350, 350)]
    lines = ['schema = "rewriter-signature/1"', "[robot]", 'serial = "HIDDEN-ARM"', 'model = "serial-chain"',
             'length_unit = "mm"', 'angle_unit = "deg"', "[structure]",
             "kinds = [" + ", ".join(f'"{k}"' for k in KINDS) + "]",
             "axes = [" + ", ".join(f'"{a}"' for a in AXES) + "]", "[nominal]"]
    lines += [f"{name} = {_array(values)}" for name, values in NOMINAL.items()]
    lines += ["[identified]"] + [f"{name} = {_array(values)}" for name, values in identified.items()]
    for i, (error, travel) in enumerate(zip(lead_errors, travels)):
        lines += ["[[actuator]]", f'joint = "a{i + 1}"', f'axis = "{"ABCDEF"[i]}"', "lead = 2.4",
                  f"counts_per_rev = {COUNTS_PER_REV}", f"lead_error = {error!r}", f"travel = [{travel[0]}, {travel[1]}]"]
    lines += ["[gcode]", *(f'{k} = "{v}"' for k, v in words.items()), f'space = "{space}"']
    if space == "cartesian":
        lines += ['orientation = "ZYX"', f"configuration = {_array(REFERENCE)}"]
    return "\n".join(lines) + "\n" + extra


#: Joint configurations (deg) around the reference branch that make the program's targets.
CONFIGURATIONS = [
    [0, -90, 90, 0, 90, 0], [-15, -70, 95, 10, 80, -5], [-15, -65, 100, 10, 78, -5],
    [25, -75, 98, -10, 85, 8], [25, -70, 104, -10, 82, 8], [40, -100, 120, 35, 50, -60],
    [-60, -60, 70, -40, 110, 100], [10, -110, 140, 5, 30, 0],
]


def _program(rows: list[str]) -> str:
    return "G21 G90\n" + "".join(f"G1 {row} F1000\n" for row in rows) + "M2\n"


def cartesian_program() -> tuple[str, np.ndarray]:
    """Targets at the nominal poses of the configurations, rounded as a post-processor writes them."""
    poses = np.round([pose_of(tool_transform(NOMINAL, q)) for q in CONFIGURATIONS], 3)
    # Keep each angle next to the last one written, as a post-processor does (no 360° jumps).
    for k in range(1, len(poses)):
        poses[k, 3:] = poses[k - 1, 3:] + (poses[k, 3:] - poses[k - 1, 3:] + 180) % 360 - 180
    rows = [" ".join(f"{w}{v:.3f}" for w, v in zip("XYZABC", p)) for p in poses]
    return _program(rows), poses


def rewrite(tmp_path: Path, signature: str, program: str, name: str = "arm.ngc") -> tuple[int, Path, Path]:
    sig, source, out = tmp_path / "arm.toml", tmp_path / name, tmp_path / f"out-{name}"
    sig.write_text(signature)
    source.write_text(program)
    # End points are judged here; the path between them is the path check's (tests/test_path_fidelity.py).
    return cli.main(["rewrite", str(source), "-s", str(sig), "-o", str(out), "-q", "--max-deviation", "none"]), source, out


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_cartesian_program_for_a_hidden_arm_lands_within_a_micrometre_and_an_arc_second(tmp_path: Path,
                                                                                         seed: int) -> None:
    identified, lead_errors = hidden_robot(seed)
    program, intended = cartesian_program()
    code, _, out = rewrite(tmp_path, signature_text(identified, lead_errors), program)
    assert code == 0
    commanded, decimals = absolute_words(out, "XYZABC")
    assert commanded.shape == intended.shape and decimals >= 4
    worst_before = worst_after = (0.0, 0.0)
    for pose, command, start in zip(intended, commanded, CONFIGURATIONS):
        # The real robot: the controller's nominal inverse, its counts through the real gears, the hidden frames.
        for written, worst in ((pose, "before"), (command, "after")):
            nominal_joints = controller_inverse(NOMINAL, written, start)
            real_joints = nominal_joints * (1 + np.array(lead_errors))
            position, angle = pose_error(tool_transform(identified, real_joints), pose)
            if worst == "before":
                worst_before = max(worst_before[0], position), max(worst_before[1], angle)
            else:
                worst_after = max(worst_after[0], position), max(worst_after[1], angle)
                # The same branch as the program's: the controller stays near the joints that made it.
                assert np.max(np.abs(nominal_joints - start)) < 1.0
    assert worst_before[0] > 0.3  # the hidden robot is off by tenths of a millimetre as written
    assert worst_after[0] <= 1e-3, worst_after
    assert worst_after[1] <= 1.0, worst_after


def test_joint_space_program_for_a_hidden_arm_lands_on_the_nominal_pose(tmp_path: Path) -> None:
    identified, lead_errors = hidden_robot(7)
    rows = [" ".join(f"{w}{v:.4f}" for w, v in zip("XYZABC", q)) for q in CONFIGURATIONS]
    code, _, out = rewrite(tmp_path, signature_text(identified, lead_errors, space="joint"), _program(rows))
    assert code == 0
    commanded, _ = absolute_words(out, "XYZABC")
    for q, command in zip(CONFIGURATIONS, commanded):
        intended = pose_of(tool_transform(NOMINAL, np.array(q, dtype=float)))
        landing = tool_transform(identified, command * (1 + np.array(lead_errors)))
        position, angle = pose_error(landing, intended)
        assert position <= 1e-3 and angle <= 1.0, (q, position, angle)
        assert np.max(np.abs(command - q)) < 1.0  # same branch: the joints moved by a fraction of a degree


def test_example_program_lands_on_the_shipped_example_signature(tmp_path: Path) -> None:
    root = Path(__file__).resolve().parents[1]
    out = tmp_path / "arm.ngc"
    assert cli.main(["rewrite", str(root / "examples" / "arm_pick.ngc"), "-s",
                     str(root / "signatures" / "kr45-example.toml"), "-o", str(out), "-q"]) == 0
    before, _ = absolute_words(root / "examples" / "arm_pick.ngc", "XYZABC")
    after, _ = absolute_words(out, "XYZABC")
    assert 0.1 < np.max(np.abs(after[:, :3] - before[:, :3])) < 2.0  # corrected by tenths of a millimetre


# -- bad input --------------------------------------------------------------------------------


def _fails(tmp_path: Path, capsys, program: str, space: str = "cartesian", extra: str = "") -> str:
    identified, lead_errors = hidden_robot(1)
    code, _, out = rewrite(tmp_path, signature_text(identified, lead_errors, space, extra), program)
    assert code == 123
    assert not out.exists()
    return capsys.readouterr().err


def test_unreachable_target_is_a_located_error(tmp_path: Path, capsys) -> None:
    _, poses = cartesian_program()
    far = [*poses[0][:1] + 2000, *poses[0][1:]]
    err = _fails(tmp_path, capsys, _program([" ".join(f"{w}{v:.3f}" for w, v in zip("XYZABC", far))]))
    assert "arm.ngc:2:1:" in err and "out of reach" in err and "Traceback" not in err


def test_a_target_at_the_wrist_singularity_names_the_joint_and_how_close(tmp_path: Path, capsys) -> None:
    pose = pose_of(tool_transform(NOMINAL, [10, -80, 95, 0, 0.02, 0]))
    row = " ".join(f"{w}{v:.4f}" for w, v in zip("XYZABC", pose))
    err = _fails(tmp_path, capsys, _program([row]), extra="")
    assert "arm.ngc:2:1:" in err
    assert "singular" in err and "joint a5" in err and "° from a singularity" in err


def test_a_joint_program_through_the_wrist_singularity_is_refused(tmp_path: Path, capsys) -> None:
    err = _fails(tmp_path, capsys, _program(["X10 Y-80 Z95 A0 B0.01 C0"]), space="joint")
    assert "arm.ngc:2:1:" in err and "joint a5" in err and "singularity" in err


def test_a_target_on_the_flipped_wrist_is_a_branch_change_not_a_silent_flip(tmp_path: Path, capsys) -> None:
    # The tool turned so far about the wrist that the reference branch's wrist (A5 > 0) would have to
    # pass A5 = 0 to follow: the joints that keep its orientation are on the other branch.
    pose = pose_of(tool_transform(NOMINAL, [0, -90, 90, 0, -60, 0]))
    row = " ".join(f"{w}{v:.4f}" for w, v in zip("XYZABC", pose))
    err = _fails(tmp_path, capsys, _program([REFERENCE_ROW, row]))
    assert "arm.ngc:3:1:" in err and ("branch change" in err or "singular" in err)
    assert "arm.ngc:2:1:" not in err


REFERENCE_ROW = " ".join(f"{w}{v:.4f}" for w, v in zip("XYZABC", pose_of(tool_transform(NOMINAL, REFERENCE))))


def test_missing_orientation_words_are_located_errors(tmp_path: Path, capsys) -> None:
    err = _fails(tmp_path, capsys, "G21 G90\nG0 X1170 Y0 Z1440\nG1 X1200 F100\n")
    assert "arm.ngc:2:1:" in err and "A B C" in err and "--start" in err


@pytest.mark.parametrize(("edit", "key"), [
    ('axes = ["-z", "y", "y", "-x", "y", "-x"]', 'axes = ["-z", "y", "y", "-x", "w", "-x"]'),
    ('kinds = ["revolute"', 'kinds = ["rotary"'),
    ("a3 = [850.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "a3 = [850.0, 0.0, 0.0, 0.0, 0.0]"),
    ('orientation = "ZYX"', 'orientation = "ZZX"'),
    ("configuration = [0.0, -90.0, 90.0, 0.0, 90.0, 0.0]", "configuration = [0.0, -90.0, 90.0, 0.0, 0.0, 0.0]"),
])
def test_bad_structure_and_options_are_signature_errors(tmp_path: Path, edit: str, key: str) -> None:
    text = signature_text(*hidden_robot(1))
    assert edit in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(edit, key, 1))
    with pytest.raises(SignatureError) as error:
        load_signature(path)
    assert "bad.toml" in str(error.value)


def test_an_identified_frame_angle_far_from_the_nominal_is_refused(tmp_path: Path) -> None:
    identified, lead_errors = hidden_robot(1)
    identified["a3"][4] = 50.0  # a 50° pitch error is another robot, not a calibration
    path = tmp_path / "bad.toml"
    path.write_text(signature_text(identified, lead_errors))
    with pytest.raises(SignatureError, match=r"identified\.a3\[4\].*too far from the nominal"):
        load_signature(path)


def test_signature_show_lists_every_frame_entry(capsys) -> None:
    root = Path(__file__).resolve().parents[1]
    assert cli.main(["signature", "show", str(root / "signatures" / "kr45-example.toml")]) == 0
    out = capsys.readouterr().out
    for entry in ("base_x", "a2_z", "a5_rx", "tool_ry"):
        assert entry in out


def test_galil_joint_program_keeps_its_branch(tmp_path: Path) -> None:
    """Joint space in counts: the identified inverse starts at the commanded joints and stays near them."""
    root = Path(__file__).resolve().parents[1]
    out = tmp_path / "arm.dmc"
    assert cli.main(["rewrite", str(root / "examples" / "arm_pick.dmc"), "-s",
                     str(root / "signatures" / "kr45-example.toml"), "-o", str(out), "-q"]) == 0
    rows = [[int(v) for v in line.split(";")[0][3:].split(",")] for line in out.read_text().splitlines()
            if line.startswith("PA ")]
    written = [[int(v) for v in line.split(";")[0][3:].split(",")] for line in
               (root / "examples" / "arm_pick.dmc").read_text().splitlines() if line.startswith("PA ")]
    change = np.abs(np.array(rows) - np.array(written)) * 2.4 / 16384  # degrees
    assert 0.001 < change.max() < 0.5
