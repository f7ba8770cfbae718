"""``rewriter identify`` for six-axis arms and the 3-mPRS: hidden robots, a laser tracker, held-out poses.

The hidden robots are the tests' own (``test_serial_chain``: the chain of
frames with rotation matrices by hand; ``test_mprs3``: eq. 1 solved with
scipy); their parameters, the tracker's place and the reflectors stay in
this file. Identification runs through the command line from the nominal
start file; the identified signature and its ``[provenance]`` are read back
with tomllib and evaluated with the tests' own kinematics on configurations
the fit never saw, against the same prediction from the nominal robot (its
instrument frame and reflectors fitted here with scipy, so the baseline owes
nothing to the code under test).
"""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

import test_mprs3 as mprs3
import test_serial_chain as arm
from rewriter.cli import main

#: A laser tracker's 3-D noise (mm per axis) and a 6-D probe's orientation noise (deg).
TRACKER_MM, PROBE_DEG = 0.02, 0.005
#: Where the tracker stands: 3 m from the arm, turned 38° and slightly tilted (its frame, unknown to identify).
TRACKER_TURN = Rotation.from_euler("ZYX", [38.0, 1.5, -0.8], degrees=True)
TRACKER_SHIFT = np.array([2500.0, -1200.0, -400.0])
#: Three reflector nests on the tool, 70 mm around the tool point (tool frame, mm).
REFLECTORS = np.array([[60.0, 0.0, -30.0], [-30.0, 52.0, -30.0], [-30.0, -52.0, -30.0]])
DEG_PER_COUNT = 2.4 / arm.COUNTS_PER_REV


def hidden_arm(seed: int) -> tuple[dict, np.ndarray]:
    """Every frame (base, links, tool) 1 mm and 0.1° off the nominal, gear ratios 2e-4 off: known only here."""
    rng = np.random.default_rng(seed)
    frames = {name: list(np.array(values, dtype=float) + np.concatenate([rng.normal(0, 1.0, 3), rng.normal(0, 0.1, 3)]))
              for name, values in arm.NOMINAL.items()}
    return frames, rng.normal(0, 2e-4, 6)


def arm_configurations(rng: np.random.Generator, count: int) -> np.ndarray:
    """Joints (deg, whole counts) spread over 70% of each travel, the wrist turned ±120-150°."""
    travels = np.array([(-185, 185), (-146, -5), (-119, 155), (-120, 120), (-125, 125), (-150, 150)], dtype=float)
    middle, half = travels.mean(axis=1), (travels[:, 1] - travels[:, 0]) / 2
    q = rng.uniform(middle - 0.7 * half, middle + 0.7 * half, (count, 6))
    q[:, 4] = np.where(np.abs(q[:, 4]) < 15, 15 * np.sign(q[:, 4] + 1e-9), q[:, 4])  # clear of the wrist singularity
    return np.round(q / DEG_PER_COUNT) * DEG_PER_COUNT


def arm_tool(frames: dict, leads: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Tool transforms (k, 4, 4) of the arm for commanded joints through its real gears."""
    return np.array([arm.tool_transform(frames, row * (1 + leads)) for row in q])


def in_tracker(tools: np.ndarray, turn: Rotation = TRACKER_TURN, shift: np.ndarray = TRACKER_SHIFT) -> np.ndarray:
    out = tools.copy()
    out[:, :3, :3] = turn.as_matrix() @ tools[:, :3, :3]
    out[:, :3, 3] = turn.apply(tools[:, :3, 3]) + shift
    return out


def reflector_points(tools: np.ndarray, reflectors: np.ndarray = REFLECTORS) -> np.ndarray:
    """Reflector positions (k, n, 3) of tool transforms."""
    return tools[:, None, :3, 3] + reflectors @ np.swapaxes(tools[:, :3, :3], 1, 2)


def write_rows(path: Path, header: list[str], joints: np.ndarray, measured: np.ndarray) -> Path:
    lines = [",".join(header)] + [",".join(f"{v:.7f}" for v in (*q, *m)) for q, m in zip(joints, measured)]
    path.write_text("\n".join(lines) + "\n")
    return path


def identified_arm(path: Path) -> tuple[dict, np.ndarray, dict]:
    """Frames (mm, deg) and gear errors of an identified file, and its provenance."""
    data = tomllib.loads(path.read_text())
    frames = {**data["nominal"], **data.get("identified", {})}
    leads = np.array([a.get("lead_error", 0.0) for a in data["actuator"]])
    return frames, leads, data["provenance"]


def instrument(provenance: dict) -> tuple[Rotation, np.ndarray]:
    f = provenance["instrument_frame"]
    return (Rotation.from_rotvec(np.radians([f["frame_rx"], f["frame_ry"], f["frame_rz"]])),
            np.array([f["frame_x"], f["frame_y"], f["frame_z"]]))


def nominal_tracker_fit(tools: np.ndarray, measured: np.ndarray) -> tuple[Rotation, np.ndarray, np.ndarray]:
    """The best the nominal arm can do: its tracker frame and reflectors fitted to the rows (scipy, here)."""
    def residual(x):
        seen = in_tracker(tools, Rotation.from_rotvec(x[3:6]), x[:3])
        return (reflector_points(seen, x[6:].reshape(-1, 3)) - measured).ravel()

    start = np.concatenate([TRACKER_SHIFT + 50.0, (TRACKER_TURN * Rotation.from_euler("z", 5, degrees=True)).as_rotvec(),
                            (REFLECTORS + 5.0).ravel()])
    fit = least_squares(residual, start, x_scale="jac")
    return Rotation.from_rotvec(fit.x[3:6]), fit.x[:3], fit.x[6:].reshape(-1, 3)


@pytest.fixture(scope="module")
def tracker_session(tmp_path_factory) -> dict:
    """60 poses of a hidden arm, three reflectors each, measured by a laser tracker; identified once."""
    folder = tmp_path_factory.mktemp("arm")
    rng = np.random.default_rng(21)
    frames, leads = hidden_arm(5)
    fitted, held_out = arm_configurations(rng, 60), arm_configurations(rng, 40)
    measured = reflector_points(in_tracker(arm_tool(frames, leads, fitted)))
    measured += rng.normal(0, TRACKER_MM, measured.shape)
    start = folder / "kr45-nominal.toml"
    start.write_text(arm.signature_text(arm.NOMINAL, [0.0] * 6))
    header = [f"a{i}" for i in range(1, 7)] + [f"measured_r{j}_{c}" for j in (1, 2, 3) for c in "xyz"]
    csv = write_rows(folder / "tracker.csv", header, fitted, measured.reshape(60, -1))
    out, report = folder / "identified.toml", folder / "report.json"
    code = main(["identify", str(csv), "-s", str(start), "-o", str(out), "--frame", "free", "--report", str(report)])
    return {"code": code, "out": out, "report": report, "frames": frames, "leads": leads, "fitted": fitted,
            "held_out": held_out, "measured": measured}


def test_tracker_identification_predicts_held_out_poses_far_better_than_the_nominal_arm(tracker_session):
    s = tracker_session
    assert s["code"] == 0
    frames, leads, provenance = identified_arm(s["out"])
    turn, shift = instrument(provenance)
    reflectors = np.array(list(provenance["reflectors"].values()))
    truth = reflector_points(in_tracker(arm_tool(s["frames"], s["leads"], s["held_out"])))
    predicted = reflector_points(in_tracker(arm_tool(frames, leads, s["held_out"]), turn, shift), reflectors)
    identified_error = np.linalg.norm(predicted - truth, axis=2)
    nominal_tools = arm_tool(arm.NOMINAL, np.zeros(6), s["fitted"])
    n_turn, n_shift, n_reflectors = nominal_tracker_fit(nominal_tools, s["measured"])
    nominal = reflector_points(in_tracker(arm_tool(arm.NOMINAL, np.zeros(6), s["held_out"]), n_turn, n_shift),
                               n_reflectors)
    nominal_error = np.linalg.norm(nominal - truth, axis=2)
    # Measured: 4.14 mm mean (8.62 max) with the nominal arm, 0.0085 mm mean (0.025 max) identified.
    assert nominal_error.mean() > 1.5
    assert identified_error.mean() < 0.03 and identified_error.max() < 0.08
    assert identified_error.mean() < nominal_error.mean() / 50


def test_tracker_frame_is_recovered(tracker_session):
    _, _, provenance = identified_arm(tracker_session["out"])
    turn, shift = instrument(provenance)
    # The rows cannot tell the tracker's frame from the base's and joint 1's fixed frame, so the identified
    # frame is the tracker's composed with those two, up to what looks like link 2's frame: a turn about A1
    # (a2_rz) and a shift along it (a2_z). A1's axis and the frame's place across it are the frame's own.
    hidden = tracker_session["frames"]
    world = arm.frame(hidden["base"]) @ arm.frame(hidden["a1"])
    expected_turn = TRACKER_TURN * Rotation.from_matrix(world[:3, :3])
    expected_shift = TRACKER_TURN.apply(world[:3, 3]) + TRACKER_SHIFT
    axis = expected_turn.apply([0.0, 0.0, 1.0])
    assert np.degrees(np.arccos(min(1.0, turn.apply([0.0, 0.0, 1.0]) @ axis))) < 0.01
    miss = shift - expected_shift
    assert np.linalg.norm(miss - (miss @ axis) * axis) < 0.1


def test_tracker_report_names_what_position_rows_cannot_identify(tracker_session):
    data = json.loads(tracker_session["report"].read_text())
    left = {d["name"]: d for d in data["not_identifiable"]}
    # The tool frame moves every reflector with it, and the base frame moves like the tracker's.
    assert {f"tool_{e}" for e in ("x", "y", "z", "rx", "ry", "rz")} <= set(left)
    assert {f"base_{e}" for e in ("x", "y", "z", "rx", "ry", "rz")} <= set(left)
    assert any(n.startswith("r") for n in left["tool_x"]["looks_like"])
    assert any(n.startswith("frame_") for n in left["base_x"]["looks_like"])
    fitted = {p["name"] for p in data["parameters"] if p["fitted"]}
    # A minimal model of a six-axis arm has 4 parameters per revolute joint and 6 for the base and the tool
    # frames (30; ROSY §6.1 finds its minimal set the same way); the tracker's frame takes the base's 6 and
    # the reflectors the tool's 6, which leaves 18 frame entries, and the six gear ratios.
    frames = [n for n in fitted if "." not in n and n.split("_")[0] in arm.FRAMES]
    assert len(frames) == 18, sorted(frames)
    assert {f"a{i}.lead_error" for i in range(1, 7)} <= fitted
    assert data["observed"][:3] == ["r1_x", "r1_y", "r1_z"] and len(data["observed"]) == 9
    assert abs(data["noise"]["length_mm"] - TRACKER_MM) < 0.005
    assert data["after"]["residual_rms"] < data["before"]["residual_rms"] / 50


def test_six_d_poses_in_a_turned_instrument_frame(tmp_path):
    """An optical probe measures the tool's pose in its own frame: positions turned, orientations composed."""
    rng = np.random.default_rng(8)
    frames, leads = hidden_arm(6)
    fitted, held_out = arm_configurations(rng, 50), arm_configurations(rng, 30)
    tools = in_tracker(arm_tool(frames, leads, fitted))
    noise = Rotation.from_rotvec(np.radians(rng.normal(0, PROBE_DEG, (50, 3))))
    tools[:, :3, :3] = noise.as_matrix() @ tools[:, :3, :3]
    tools[:, :3, 3] += rng.normal(0, TRACKER_MM, (50, 3))
    poses = np.array([arm.pose_of(t) for t in tools])  # x y z and ZYX A B C, the test's own reading
    start = tmp_path / "start.toml"
    start.write_text(arm.signature_text(arm.NOMINAL, [0.0] * 6))
    header = [f"a{i}" for i in range(1, 7)] + [f"measured_{c}" for c in "xyzabc"]
    csv = write_rows(tmp_path / "poses.csv", header, fitted, poses)
    out = tmp_path / "out.toml"
    assert main(["identify", str(csv), "-s", str(start), "-o", str(out), "--frame", "free"]) == 0
    identified, id_leads, provenance = identified_arm(out)
    turn, shift = instrument(provenance)
    truth = in_tracker(arm_tool(frames, leads, held_out))
    predicted = in_tracker(arm_tool(identified, id_leads, held_out), turn, shift)
    position = np.linalg.norm(predicted[:, :3, 3] - truth[:, :3, 3], axis=1)
    angle = np.degrees(Rotation.from_matrix(np.swapaxes(predicted[:, :3, :3], 1, 2) @ truth[:, :3, :3]).magnitude())
    # Measured: 0.015 mm mean (0.024 max) and 0.0024° at most.
    assert position.mean() < 0.02 and position.max() < 0.06
    assert angle.max() < 0.003  # deg
    assert provenance["residual_rms_angle"] < 2 * PROBE_DEG * np.sqrt(3)


def test_one_angle_of_three_is_a_located_error(tmp_path, capsys):
    start = tmp_path / "start.toml"
    start.write_text(arm.signature_text(arm.NOMINAL, [0.0] * 6))
    csv = tmp_path / "m.csv"
    csv.write_text("# one probe angle\na1,a2,a3,a4,a5,a6,measured_x,measured_y,measured_z,measured_a\n"
                   + "0,-90,90,0,90,0,1000,0,1400,180\n" * 40)
    assert main(["identify", str(csv), "-s", str(start), "-o", str(tmp_path / "o.toml")]) == 123
    err = capsys.readouterr().err
    assert f"{csv}:2:1:" in err and "measured_b, measured_c" in err and "Traceback" not in err


def test_a_reflector_missing_a_coordinate_is_a_located_error(tmp_path, capsys):
    start = tmp_path / "start.toml"
    start.write_text(arm.signature_text(arm.NOMINAL, [0.0] * 6))
    csv = tmp_path / "m.csv"
    csv.write_text("a1,a2,a3,a4,a5,a6,measured_r1_x,measured_r1_y,measured_r1_z,measured_r2_x,measured_r2_y\n"
                   "0,-90,90,0,90,0,1,2,3,4,5\n")
    assert main(["identify", str(csv), "-s", str(start), "-o", str(tmp_path / "o.toml")]) == 123
    err = capsys.readouterr().err
    assert f"{csv}:1:1:" in err and "measured_r2_z" in err


# -- the 3-mPRS --------------------------------------------------------------------------------


def mprs3_configurations(rng: np.random.Generator, count: int) -> np.ndarray:
    """(x_b, y_b mm, yaw_b deg, d1 d2 d3 mm): the plate anywhere, the bases 460-560 mm out."""
    return np.column_stack([rng.uniform(-300, 300, count), rng.uniform(-300, 300, count),
                            rng.uniform(-40, 40, count), rng.uniform(460, 560, (count, 3))])


def mprs3_pose(robot: dict, q: np.ndarray, leads: np.ndarray) -> np.ndarray:
    """The platform pose (mm, deg) for commanded joints through the real drives."""
    real = q * (1 + leads)
    return mprs3.forward(robot, real, [real[0], real[1], 600.0, 0.0, 0.0, real[2]])


def to_instrument(pose: np.ndarray, turn: Rotation, shift: np.ndarray) -> np.ndarray:
    """The pose as an instrument in its own frame reads it, back in the model's terms (tilt vector, yaw).

    ``R = Rz(α) Ry(β) Rz(γ)`` (ZYZ) is ``Rz(α + γ) · [β about (sin γ, cos γ, 0)]``: the yaw and the tilt.
    """
    rotation = turn * Rotation.from_matrix(mprs3.rotation(pose))
    alpha, beta, gamma = rotation.as_euler("ZYZ")
    tilt = np.degrees(beta) * np.array([np.sin(gamma), np.cos(gamma)])
    return np.concatenate([turn.apply(pose[:3]) + shift, tilt, [np.degrees(alpha + gamma)]])


def test_mprs3_pose_measurements_predict_held_out_poses(tmp_path):
    rng = np.random.default_rng(31)
    robot, leads = mprs3.hidden_robot(17)
    leads = np.array(leads)
    leads[:3] = [1e-4, -1.5e-4, 0.5e-4]  # the plate's drives are off too
    fitted, held_out = mprs3_configurations(rng, 60), mprs3_configurations(rng, 30)
    turn, shift = Rotation.from_euler("ZYX", [-25.0, 0.7, 1.1], degrees=True), np.array([-800.0, 1500.0, 40.0])
    measured = np.array([to_instrument(mprs3_pose(robot, q, leads), turn, shift) for q in fitted])
    measured[:, :3] += rng.normal(0, TRACKER_MM, (60, 3))
    measured[:, 3:] += rng.normal(0, PROBE_DEG, (60, 3))
    start = tmp_path / "start.toml"
    start.write_text(mprs3.signature_text(mprs3.NOMINAL, [0.0] * 6))
    header = ["x_b", "y_b", "yaw_b", "d1", "d2", "d3"] + [f"measured_{c}" for c in
                                                         ("x", "y", "z", "tilt_x", "tilt_y", "yaw")]
    csv = write_rows(tmp_path / "m.csv", header, fitted, measured)
    out = tmp_path / "out.toml"
    assert main(["identify", str(csv), "-s", str(start), "-o", str(out), "--frame", "free"]) == 0
    data = tomllib.loads(out.read_text())
    values = {**data["nominal"], **data.get("identified", {})}
    identified = {"l": [values[f"l{i}"] for i in (1, 2, 3)], "a": [values[f"a{i}"] for i in (1, 2, 3)],
                  "rail": [values[f"rail{i}"] for i in (1, 2, 3)], "b": [values[f"b{i}"] for i in (1, 2, 3)]}
    id_leads = np.array([a.get("lead_error", 0.0) for a in data["actuator"]])
    id_turn, id_shift = instrument(data["provenance"])
    errors, nominal_errors = [], []
    for q in held_out:
        truth = to_instrument(mprs3_pose(robot, q, leads), turn, shift)
        guess = to_instrument(mprs3_pose(identified, q, id_leads), id_turn, id_shift)
        errors.append(np.linalg.norm(guess[:3] - truth[:3]))
        nominal_errors.append(np.linalg.norm(mprs3_pose(mprs3.NOMINAL, q, np.zeros(6))[:3]
                                             - mprs3_pose(robot, q, leads)[:3]))
    # Measured: 0.68 mm mean (0.82 max) with the nominal robot (in the robot's frame, the instrument's
    # taken as known), 0.011 mm mean (0.020 max) identified, the instrument's frame unknown.
    assert np.mean(errors) < 0.03 and np.max(errors) < 0.08
    assert np.mean(errors) < np.mean(nominal_errors) / 10


def test_the_shipped_tracker_session_identifies_and_is_its_script_s_output(tmp_path, capsys):
    root = Path(__file__).resolve().parents[1]
    folder = root / "examples" / "identify"
    script = subprocess.run([sys.executable, str(folder / "make_kr45_tracker.py")], capture_output=True, text=True,
                            check=True)
    assert script.stdout == (folder / "kr45_tracker.csv").read_text()
    out = tmp_path / "kr45.toml"
    assert main(["identify", str(folder / "kr45_tracker.csv"), "-s", str(root / "signatures" / "kr45-nominal.toml"),
                 "-o", str(out), "--frame", "free"]) == 0
    provenance = tomllib.loads(out.read_text())["provenance"]
    assert provenance["residual_rms"] < 0.04 and len(provenance["reflectors"]) == 3
    assert "tool_x cannot be told apart from r1_z, r2_z, r3_z" in capsys.readouterr().out


def test_reflector_start_finds_any_tracker_frame_and_the_reflectors_from_exact_rows():
    """Kabsch and the reflectors' least squares, alternated, from reflectors at the tool point."""
    from rewriter.identify._observation import observation_for
    from rewriter.robot.signature import parse_signature

    model = parse_signature(arm.signature_text(arm.NOMINAL, [0.0] * 6)).kinematics
    q = arm_configurations(np.random.default_rng(3), 30)
    tools = arm_tool(arm.NOMINAL, np.zeros(6), q)
    turn, shift = Rotation.from_euler("ZYX", [150.0, 3.0, -2.0], degrees=True), np.array([-900.0, 3100.0, 250.0])
    measured = reflector_points(in_tracker(tools, turn, shift))
    poses = np.array([arm.pose_of(t) for t in tools])
    poses_si = np.concatenate([poses[:, :3] * 1e-3, np.radians(poses[:, 3:])], axis=1)
    start = observation_for(model, (), True, 3).start(poses_si, measured.reshape(30, -1) * 1e-3)
    assert np.linalg.norm(start[:3] * 1e3 - shift) < 1e-6
    assert np.degrees((Rotation.from_rotvec(start[3:6]) * turn.inv()).magnitude()) < 1e-9
    assert np.max(np.abs(start[6:].reshape(3, 3) * 1e3 - REFLECTORS)) < 1e-6
