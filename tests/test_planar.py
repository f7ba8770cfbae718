"""Planar RR, RRRRR and PRRRP models (Briot and Bonev 2007) and their input-error sensitivity.

The mechanisms are written again here from their definitions, by other means
than the models use (the RR by complex numbers, the closed chains by the
radical line of their two circles), and the paper's PRRRP finding is checked
with ``rewriter sensitivity`` on its nearly optimal design.
"""

from __future__ import annotations

import itertools
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from independent import absolute_words

from rewriter import cli
from rewriter.robot.kinematics import model_for
from rewriter.robot.kinematics.sensitivity import zone_errors
from rewriter.robot.signature import load_signature

ROOT = Path(__file__).resolve().parents[1]
SIGNATURES = ROOT / "signatures"
PLANAR = {name: SIGNATURES / f"{name}-example.toml" for name in ("rr", "rrrrr", "prrrp")}


# -- independent mechanisms ------------------------------------------------------------------


def meet(c1: np.ndarray, r1: float, c2: np.ndarray, r2: float, pick) -> np.ndarray:
    """Where two circles meet: on their radical line, the root ``pick`` chooses (one point per row)."""
    out = []
    for a, b in zip(np.atleast_2d(c1), np.atleast_2d(c2), strict=True):
        # |p - a|² = r1², |p - b|² = r2²  ->  2 (b - a)·p = r1² - r2² + |b|² - |a|²: a line; p = p0 + t n.
        n = np.array([-(b - a)[1], (b - a)[0]])
        p0 = a + (r1**2 - r2**2 + (b - a) @ (b - a)) / (2 * (b - a) @ (b - a)) * (b - a)
        # |p0 + t n - a|² = r1²: a quadratic in t.
        qa, qb, qc = n @ n, 2 * n @ (p0 - a), (p0 - a) @ (p0 - a) - r1**2
        roots = [(-qb + s * np.sqrt(qb**2 - 4 * qa * qc)) / (2 * qa) for s in (1, -1)]
        out.append(pick([p0 + t * n for t in roots], a, b))
    return np.array(out)


def rr_tool(geometry: dict, joints: np.ndarray) -> np.ndarray:
    t1 = np.radians(joints[..., 0] + geometry["theta1_offset"])
    t2 = np.radians(joints[..., 1] + geometry["theta2_offset"])
    z = geometry["OA"] * np.exp(1j * t1) + geometry["AP"] * np.exp(1j * (t1 + t2))
    tool = np.stack([z.real + geometry["origin"][0], z.imag + geometry["origin"][1]], axis=-1)
    # The model's branch is the elbow with AP turned counterclockwise from OA (0..180°).
    return np.where((np.imag(np.exp(1j * t2)) < 0)[..., None], np.nan, tool)


def left_of(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> float:
    return (b - a)[0] * (p - a)[1] - (b - a)[1] * (p - a)[0]


def five_bar_tool(g: dict, joints: np.ndarray) -> np.ndarray:
    o = np.array(g["origin"])
    a1, a2 = o + [-g["A1A2"] / 2, 0], o + [g["A1A2"] / 2, 0]
    t1, t2 = np.radians(joints[..., 0] + g["theta1_offset"]), np.radians(joints[..., 1] + g["theta2_offset"])
    b1 = a1 + g["A1B1"] * np.stack([np.cos(t1), np.sin(t1)], axis=-1)
    b2 = a2 + g["A2B2"] * np.stack([np.cos(t2), np.sin(t2)], axis=-1)
    # The assembly mode: P on the left of B1 -> B2.
    p = meet(b1, g["B1P"], b2, g["B2P"], lambda ps, a, b: max(ps, key=lambda p: left_of(a, b, p)))
    # The working mode: B1 left of A1 -> P, B2 right of A2 -> P (elbows outward); others are not the model's.
    outward = [left_of(a1, pi, e1) >= 0 and left_of(a2, pi, e2) <= 0
               for pi, e1, e2 in zip(p, np.atleast_2d(b1), np.atleast_2d(b2), strict=True)]
    return np.where(np.array(outward)[:, None], p, np.nan)


def prrrp_tool(g: dict, joints: np.ndarray) -> np.ndarray:
    o = np.array(g["origin"])
    q = np.atleast_2d(joints)
    a1 = np.stack([q[:, 0] + o[0], np.full(len(q), o[1] - g["a"] / 2)], axis=-1)
    a2 = np.stack([q[:, 1] + o[0], np.full(len(q), o[1] + g["a"] / 2)], axis=-1)
    # Both carriages behind P: the intersection with the larger x, and only when it is ahead of both.
    p = meet(a1, g["A1P"], a2, g["A2P"], lambda ps, a, b: max(ps, key=lambda p: p[0]))
    return np.where((p[:, :1] >= a1[:, :1]) & (p[:, :1] >= a2[:, :1]), p, np.nan)


INDEPENDENT = {"rr": rr_tool, "rrrrr": five_bar_tool, "prrrp": prrrp_tool}


def geometry(path: Path, which: str = "identified") -> dict:
    data = tomllib.loads(path.read_text())
    merged = {"origin": [0.0, 0.0], "theta1_offset": 0.0, "theta2_offset": 0.0, **data["nominal"]}
    return merged | data.get(which, {}) if which == "identified" else merged


def random_joints(path: Path, seed: int, k: int) -> np.ndarray:
    """Seeded joints inside the travels (in the file's units)."""
    travel = np.array([a["travel"] for a in tomllib.loads(path.read_text())["actuator"]])
    rng = np.random.default_rng(seed)
    return travel[:, 0] + (travel[:, 1] - travel[:, 0]) * rng.random((k, 2))


# -- forward, inverse, round trips -------------------------------------------------------------


@pytest.mark.parametrize("name", PLANAR)
@pytest.mark.parametrize("which", ["nominal", "identified"])
def test_forward_matches_the_mechanism_written_again(name: str, which: str) -> None:
    signature = load_signature(PLANAR[name])
    joints = random_joints(PLANAR[name], 101, 200)
    si = joints * np.where(np.array([k == "revolute" for k in signature.kinematics.joint_kinds]),
                           signature.angle_scale, signature.length_scale)
    ours = signature.kinematics.forward(getattr(signature, which), si) / signature.length_scale
    theirs = INDEPENDENT[name](geometry(PLANAR[name], which), joints)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9)  # mm; NaN (another branch) in the same places
    assert np.isfinite(ours).all(axis=-1).mean() > 0.5


@pytest.mark.parametrize("name", PLANAR)
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_inverse_of_forward_returns_the_joints_over_the_whole_travel(name: str, seed: int) -> None:
    signature = load_signature(PLANAR[name])
    model, params = signature.kinematics, signature.identified
    kinds = np.array([k == "revolute" for k in model.joint_kinds])
    joints = random_joints(PLANAR[name], seed, 1000) * np.where(kinds, signature.angle_scale, signature.length_scale)
    poses = model.forward(params, joints)
    # The five-bar's travels also hold inward-elbow configurations: another working mode, no pose.
    on_branch = np.all(np.isfinite(poses), axis=-1)
    assert on_branch.mean() > (0.5 if name == "rrrrr" else 0.999)
    joints, poses = joints[on_branch], poses[on_branch]
    result = model.inverse(params, poses)
    assert result.converged.all()
    # 1e-9 mm, and 1e-9 rad × 1 m of arm for the angles (the inverse is ill-conditioned nowhere in the travels).
    np.testing.assert_allclose(result.joints, joints, rtol=0, atol=1e-11)
    newton = model.inverse_newton(params, poses)
    # Within a fraction of a degree of a five-bar leg's stretched or folded position (where the working
    # mode ends), the Newton start, the closed form of the robot without its origin shift, may be on
    # the other mode, which has no pose: the solve then says it did not converge.
    assert newton.converged.mean() > (0.99 if name == "rrrrr" else 0.9999)
    np.testing.assert_allclose(newton.joints[newton.converged], joints[newton.converged], rtol=0, atol=1e-9)


def test_rr_inverse_keeps_the_positive_elbow_and_rejects_what_it_cannot_reach() -> None:
    model = model_for("rr")
    params = model.parameters({"OA": 0.5, "AP": 0.3, "theta1_offset": 0.0, "theta2_offset": 0.0, "origin": (0, 0)})
    # Reach: |P| in [0.2, 0.8] m.
    result = model.inverse(params, np.array([[0.6, 0.2], [0.9, 0.0], [0.1, 0.0]]))
    assert result.converged.tolist() == [True, False, False]
    assert 0 < result.joints[0, 1] < np.pi


def test_prrrp_carriages_too_far_apart_have_no_pose() -> None:
    model = model_for("prrrp")
    params = model.parameters({"a": 3.0, "A1P": 2.1, "A2P": 2.1, "origin": (0, 0)})
    # |A1A2| = sqrt(3² + 3²) = 4.24 m > 4.2 m: the links cannot meet.
    assert np.isnan(model.forward(params, np.array([0.0, 3.0]))).all()
    assert np.isfinite(model.forward(params, np.array([0.0, 0.5]))).all()
    # Carriage 2 at 2.9 m meets the link, but ahead of P: another working mode, no pose either.
    assert np.isnan(model.forward(params, np.array([0.0, 2.9]))).all()


# -- sensitivity: the paper's PRRRP, brute force, singularities -----------------------------------

PAPER_PRRRP = """\
schema = "rewriter-signature/1"
[robot]
serial = "TEST-PRRRP-PAPER"
model = "prrrp"
length_unit = "mm"
angle_unit = "deg"
[nominal]
a = {a}
A1P = {link}
A2P = {link}
[[actuator]]
joint = "rho1"
axis = "A"
lead = 10.0
counts_per_rev = 4000
travel = [{lo}, {hi}]
[[actuator]]
joint = "rho2"
axis = "B"
lead = 10.0
counts_per_rev = 4000
travel = [{lo}, {hi}]
"""


def paper_prrrp(tmp_path: Path, a: float = 3000.0, link: float = 2100.0, lo: float = -1900.0,
                hi: float = 400.0) -> Path:
    path = tmp_path / "prrrp.toml"
    path.write_text(PAPER_PRRRP.format(a=a, link=link, lo=lo, hi=hi))
    return path


def test_nearly_optimal_prrrp_errs_by_about_its_input_error_over_the_square(tmp_path: Path, capsys) -> None:
    # §3.2: a = 3 m, A_iP = 2.1 m (eq. 4), ±100 µm inputs: the maximal error is virtually 100 µm
    # everywhere in the 1 m x 1 m desired workspace (both carriages moving alike move P by E along x).
    args = ["sensitivity", "-s", str(paper_prrrp(tmp_path)), "--input-error", "0.1",
            "--workspace", "x=0:1000,y=-500:500", "--grid", "31", "--json"]
    assert cli.main(args) == 0
    result = json.loads(capsys.readouterr().out)
    position = result["position_error"]
    assert position["max"] == pytest.approx(0.1, rel=0.01)
    assert position["mean"] == pytest.approx(0.1, rel=0.01)
    assert position["std"] < 0.001
    assert result["grid"]["configurations"] == 31 * 31
    # ... against the Cartesian robot's √2·E ≈ 141 µm: the parallel robot averages its input errors.
    assert position["max"] < 0.1 * np.sqrt(2) * 0.75


def brute_force(tool, g: dict, joints: np.ndarray, deltas: np.ndarray, per_axis: int = 41) -> float:
    """The largest position change over a dense grid of the input box (interior and faces), by the independent tool."""
    offsets = np.array(list(itertools.product(*[np.linspace(-d, d, per_axis) for d in deltas])))
    return float(np.max(np.linalg.norm(tool(g, joints + offsets) - tool(g, joints[None, :]), axis=-1)))


@pytest.mark.parametrize("name", PLANAR)
@pytest.mark.parametrize("seed", [4, 5])
def test_worst_corner_equals_the_brute_force_maximum_over_the_input_box(name: str, seed: int) -> None:
    signature = load_signature(PLANAR[name])
    model = signature.kinematics
    revolute = np.array([k == "revolute" for k in model.joint_kinds])
    units = np.where(revolute, signature.angle_scale, signature.length_scale)
    deltas = np.where(revolute, 0.05, 0.1)  # ±0.05° or ±0.1 mm
    g = geometry(PLANAR[name], "nominal")
    candidates = random_joints(PLANAR[name], seed, 50)
    on_branch = np.isfinite(INDEPENDENT[name](g, candidates)).all(axis=-1)
    for joints in candidates[on_branch][:5]:
        zone = zone_errors(model, signature.nominal, joints * units, deltas * units)
        assert not zone.singular
        expected = brute_force(INDEPENDENT[name], g, joints, deltas)
        # The corners are among the samples: the brute force can exceed them only by the zone's curvature.
        assert zone.position / signature.length_scale == pytest.approx(expected, rel=1e-6, abs=1e-9)


def test_five_bar_is_less_sensitive_than_the_rr_arm_on_their_squares(capsys) -> None:
    # The paper's first pair: the RRRRR errs less than the RR arm of the same workspace size.
    results = {}
    for name, box in (("rr", "x=100:1100,y=-500:500"), ("rrrrr", "x=-500:500,y=220:1220")):
        assert cli.main(["sensitivity", "-s", str(PLANAR[name]), "--input-error", "0.01",
                         "--workspace", box, "--json", "--grid", "21"]) == 0
        results[name] = json.loads(capsys.readouterr().out)["position_error"]
    assert results["rrrrr"]["max"] < results["rr"]["max"]
    assert results["rrrrr"]["mean"] < results["rr"]["mean"]
    # RR: at full stretch-free reach the error of ±E on both joints is at most E (2 OA + AP), in mm per degree.
    assert results["rr"]["max"] < np.radians(0.01) * (2 * 671 + 671)


def test_a_zone_reaching_a_branch_boundary_is_an_error_naming_the_singularity(tmp_path: Path, capsys) -> None:
    # 3 m of travel puts some carriage pairs where a link stands across its guide (P no longer ahead of
    # the carriage): a serial singularity, where the model's branch ends. ±40 mm zones reach it.
    path = paper_prrrp(tmp_path, lo=-3000.0, hi=0.0)
    assert cli.main(["sensitivity", "-s", str(path), "--input-error", "40", "--grid", "41"]) == 123
    err = capsys.readouterr().err
    assert "reaches a singularity" in err and "from perpendicular to its guide (serial singularity)" in err
    assert "configuration rho1=" in err and "--workspace" in err and "Traceback" not in err


def test_the_rr_arm_stretched_at_the_edge_of_a_workspace_is_an_error(tmp_path: Path, capsys) -> None:
    # At |P| = OA + AP the arm is straight: half the zone's corners would need the other elbow.
    text = PLANAR["rr"].read_text().replace("travel = [-62.0, 65.0]", "travel = [-110.0, 70.0]")
    path = tmp_path / "rr.toml"
    path.write_text(text)
    args = ["sensitivity", "-s", str(path), "--input-error", "0.01", "--workspace", "x=1000:1342,y=0"]
    assert cli.main(args) == 123
    err = capsys.readouterr().err
    assert "reaches a singularity" in err and "from stretched or folded" in err


def test_a_workspace_the_robot_cannot_reach_names_the_pose(tmp_path: Path, capsys) -> None:
    args = ["sensitivity", "-s", str(PLANAR["rr"]), "--input-error", "0.01", "--workspace", "x=0:2000,y=0"]
    assert cli.main(args) == 123
    err = capsys.readouterr().err
    assert "is not reachable" in err and "x=" in err and "Traceback" not in err


def test_singularity_descriptions_say_how_close(tmp_path: Path) -> None:
    rr = model_for("rr")
    params = rr.parameters({"OA": 0.5, "AP": 0.3, "theta1_offset": 0.0, "theta2_offset": 0.0, "origin": (0, 0)})
    assert "2° from stretched or folded" in rr.singularity(params, np.radians([10.0, 2.0]))
    prrrp = model_for("prrrp")
    params = prrrp.parameters({"a": 3.0, "A1P": 2.1, "A2P": 2.1, "origin": (0, 0)})
    # Carriages level: P is sqrt(2.1² - 1.5²) ahead, each link 1.5 m across; the links meet at 2·atan(1.5/1.47).
    between = np.degrees(2 * np.arctan2(1.5, np.sqrt(2.1**2 - 1.5**2)))
    assert f"A1P and A2P are {180 - between:.3g}° from collinear" in prrrp.singularity(params, np.zeros(2))
    assert "cannot meet" in prrrp.singularity(params, np.array([0.0, 3.0]))


# -- the example programs land, judged independently ---------------------------------------------


def rr_joints(g: dict, pose: np.ndarray) -> np.ndarray:
    """The RR inverse by the law of cosines (elbow with AP counterclockwise from OA), in degrees."""
    d = pose - np.array(g["origin"])
    r2 = np.sum(d**2, axis=-1)
    t2 = np.arccos((r2 - g["OA"] ** 2 - g["AP"] ** 2) / (2 * g["OA"] * g["AP"]))
    t1 = np.angle(d[:, 0] + 1j * d[:, 1]) - np.angle(g["OA"] + g["AP"] * np.exp(1j * t2))
    wrap = lambda a: (a + 180.0) % 360.0 - 180.0  # noqa: E731
    return np.stack([wrap(np.degrees(t1) - g["theta1_offset"]), np.degrees(t2) - g["theta2_offset"]], axis=-1)


def five_bar_joints(g: dict, pose: np.ndarray) -> np.ndarray:
    """Each elbow where its circles meet, outward: B1 left of A1 -> P, B2 right of A2 -> P; degrees."""
    o = np.array(g["origin"])
    a1, a2 = o + [-g["A1A2"] / 2, 0], o + [g["A1A2"] / 2, 0]
    b1 = meet(np.tile(a1, (len(pose), 1)), g["A1B1"], pose, g["B1P"],
              lambda ps, a, b: max(ps, key=lambda p: left_of(a, b, p)))
    b2 = meet(np.tile(a2, (len(pose), 1)), g["A2B2"], pose, g["B2P"],
              lambda ps, a, b: min(ps, key=lambda p: left_of(a, b, p)))
    wrap = lambda a: (a + 180.0) % 360.0 - 180.0  # noqa: E731
    t1 = np.degrees(np.arctan2(b1[:, 1] - a1[1], b1[:, 0] - a1[0])) - g["theta1_offset"]
    t2 = np.degrees(np.arctan2(b2[:, 1] - a2[1], b2[:, 0] - a2[0])) - g["theta2_offset"]
    return np.stack([wrap(t1), wrap(t2)], axis=-1)


def prrrp_joints(g: dict, pose: np.ndarray) -> np.ndarray:
    """Each carriage a link's length behind P along its guide."""
    x, y = pose[:, 0] - g["origin"][0], pose[:, 1] - g["origin"][1]
    return np.stack([x - np.sqrt(g["A1P"] ** 2 - (y + g["a"] / 2) ** 2),
                     x - np.sqrt(g["A2P"] ** 2 - (y - g["a"] / 2) ** 2)], axis=-1)


INDEPENDENT_INVERSE = {"rr": rr_joints, "rrrrr": five_bar_joints, "prrrp": prrrp_joints}


@pytest.mark.parametrize("name", PLANAR)
def test_example_program_lands_within_the_last_printed_digit(tmp_path: Path, name: str) -> None:
    data = tomllib.loads(PLANAR[name].read_text())
    example, out = ROOT / "examples" / f"{name}_square.ngc", tmp_path / f"{name}_square.ngc"
    # End points only: the interiors are test_path_fidelity.py's subject.
    assert cli.main(["rewrite", str(example), "-s", str(PLANAR[name]), "-o", str(out), "-q",
                     "--max-deviation", "none"]) == 0
    nominal, identified = geometry(PLANAR[name], "nominal"), geometry(PLANAR[name], "identified")
    scale = 1 + np.array([a.get("lead_error", 0.0) for a in data["actuator"]])

    def landed(words: np.ndarray) -> np.ndarray:
        # The controller runs the nominal inverse; the real drives scale the joints; the real robot moves.
        return INDEPENDENT[name](identified, INDEPENDENT_INVERSE[name](nominal, words) * scale)

    intended, _ = absolute_words(example, "XY")
    commanded, decimals = absolute_words(out, "XY")
    assert decimals == 4
    assert np.abs(landed(commanded) - intended).max() <= 10.0**-decimals
    # As written, the illustrative calibration errors put the targets 0.1-0.4 mm off.
    assert np.linalg.norm(landed(intended) - intended, axis=1).max() > 0.1


def test_identify_plan_chooses_only_configurations_the_five_bar_can_take() -> None:
    from rewriter.identify.plan import plan_poses

    signature = load_signature(PLANAR["rrrrr"])
    plan = plan_poses(signature, 12)
    assert len(plan.joints) == 12
    # Its travels also hold inward-elbow configurations, which have no pose; none may be chosen.
    assert np.isfinite(signature.kinematics.forward(signature.nominal, plan.joints)).all()


def test_a_target_out_of_the_five_bars_reach_is_a_located_error(tmp_path: Path, capsys) -> None:
    program = tmp_path / "far.ngc"
    program.write_text("G21 G90\nG0 X0 Y600\nG1 X0 Y2000 F1000\nM2\n")  # 2 m up: beyond A1B1 + B1P = 1.4 m
    args = ["rewrite", str(program), "-s", str(PLANAR["rrrrr"]), "-o", str(tmp_path / "out.ngc"),
            "--max-deviation", "none"]
    assert cli.main(args) == 123
    err = capsys.readouterr().err
    assert f"{program}:3:1: compensation error: G1: the inverse kinematics did not converge" in err
    assert not (tmp_path / "out.ngc").exists()


def test_a_target_out_of_the_rr_arms_reach_is_a_located_error(tmp_path: Path, capsys) -> None:
    program = tmp_path / "far.ngc"
    program.write_text("G21 G90\nG0 X600 Y0\nG1 X2000 Y0 F1000\nM2\n")  # beyond OA + AP = 1342 mm
    args = ["rewrite", str(program), "-s", str(PLANAR["rr"]), "-o", str(tmp_path / "out.ngc"),
            "--max-deviation", "none"]
    assert cli.main(args) == 123
    assert f"{program}:3:1: compensation error" in capsys.readouterr().err
