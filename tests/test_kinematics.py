"""Kinematic models: hand-computed equations, round trips, shapes, batch vs point, Newton vs closed form."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rewriter.robot.kinematics import (
    CartesianParameters,
    JointKind,
    PrexytParameters,
    Table,
    XythetaParameters,
    model_for,
)
from rewriter.robot.signature import Signature, load_signature

ROOT = Path(__file__).resolve().parents[1]
SIGNATURES = {p.stem: p for p in sorted((ROOT / "signatures").glob("*.toml"))}
DATA = Path(__file__).resolve().parent / "data" / "signatures"
ALL = [*SIGNATURES.values(), DATA / "good-prexyt.toml", DATA / "good-cartesian-2axis.toml"]

mm, deg = 1e-3, math.pi / 180


def sample_joints(sig: Signature, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Uniform joints inside every actuator's travel (a revolute joint within ±30°).

    A model that keeps the branch of a reference configuration (a six-axis arm's ``[gcode]
    configuration``) is sampled within ±30° of it, on that branch.
    """
    lo = np.array([a.travel[0] for a in sig.actuators])
    hi = np.array([a.travel[1] for a in sig.actuators])
    revolute = np.array([k is JointKind.REVOLUTE for k in sig.kinematics.joint_kinds])
    centre = getattr(sig.kinematics, "configuration", None)
    centre = np.zeros(len(lo)) if centre is None else centre
    lo = np.where(revolute, np.maximum(lo, centre - 30 * deg), lo)
    hi = np.where(revolute, np.minimum(hi, centre + 30 * deg), hi)
    return lo + (hi - lo) * rng.random(shape + (len(lo),))


# -- PreXYT §2.1 by hand ------------------------------------------------------


def test_prexyt_forward_matches_section_2_equations_by_hand() -> None:
    model = model_for("prexyt")
    params = PrexytParameters(s=400 * mm, d1=100 * mm, d3=2 * mm)
    pose = model.forward(params, np.array([50, 100, 120]) * mm)
    # Eq. (1): θ = atan((ρ3 + d3 - ρ2) / s) = atan((120 + 2 - 100) / 400) = atan(0.055)
    # Eq. (2): x = ρ1 + d1 = 150 mm
    # Eq. (3): y = ρ2 + (ρ1 + d1)·0.055 = 100 + 150·0.055 = 108.25 mm
    np.testing.assert_allclose(pose, [150 * mm, 108.25 * mm, math.atan(0.055)], rtol=0, atol=1e-15)


def test_prexyt_inverse_matches_section_2_equations_by_hand() -> None:
    model = model_for("prexyt")
    params = PrexytParameters(s=400 * mm, d1=100 * mm, d3=2 * mm)
    result = model.inverse(params, np.array([150 * mm, 108.25 * mm, math.atan(0.055)]))
    # Eq. (4): ρ1 = x - d1 = 50; eq. (5): ρ2 = y - x tan θ = 108.25 - 8.25 = 100;
    # eq. (6): ρ3 = y + (s - x) tan θ - d3 = 108.25 + 250·0.055 - 2 = 120 (mm).
    np.testing.assert_allclose(result.joints, np.array([50, 100, 120]) * mm, rtol=0, atol=1e-15)
    assert bool(result.converged)


def test_prexyt_leg1_angle_shears_x_by_the_passive_joint_line() -> None:
    model = model_for("prexyt")
    # tan a = 0.01, θ = 0 (ρ2 = ρ3, d3 = 0): C is at y = ρ2 = 100 on leg 1's line
    # x = ρ1 + d1 - y tan a = 150 - 100·0.01 = 149 mm.
    params = PrexytParameters(s=400 * mm, d1=100 * mm, d3=0.0, leg1_angle=math.atan(0.01))
    pose = model.forward(params, np.array([50, 100, 100]) * mm)
    np.testing.assert_allclose(pose, [149 * mm, 100 * mm, 0.0], rtol=0, atol=1e-15)


def test_prexyt_tool_point_turns_with_the_platform() -> None:
    model = model_for("prexyt")
    params = PrexytParameters(s=400 * mm, d1=100 * mm, d3=0.0, tool_x=10 * mm, tool_y=5 * mm)
    # ρ3 - ρ2 = 400 mm over s = 400 mm: θ = 45°; C = (150, 100 + 150) mm;
    # R(45°)·(10, 5) = ((10 - 5)/√2, (10 + 5)/√2) mm.
    pose = model.forward(params, np.array([50, 100, 500]) * mm)
    r = 1 / math.sqrt(2)
    np.testing.assert_allclose(pose, [(150 + 5 * r) * mm, (250 + 15 * r) * mm, math.pi / 4], atol=1e-15)


# -- XYΘ eq. (2) by hand ------------------------------------------------------


def test_xytheta_nominal_model_mirrors_x_and_y_at_zero_rotation() -> None:
    model = model_for("xytheta-serial")
    params = XythetaParameters(x_r=9000e-6, y_r=7000e-6)  # ξ = 180°, α = 0
    # Eq. (2) with cos ξ = -1, sin ξ = 0, Θ = 0: x = -X + x_R - x_R = -X, y = -Y.
    pose = model.forward(params, np.array([1000e-6, 2000e-6, 0.0]))
    np.testing.assert_allclose(pose, [-1000e-6, -2000e-6, 0.0], atol=1e-18)


def test_xytheta_rotation_moves_the_point_about_the_rotation_centre() -> None:
    model = model_for("xytheta-serial")
    params = XythetaParameters(x_r=9000e-6, y_r=7000e-6)
    # Θ = 90°: x = -X + x_R - y_R, y = -Y + y_R + x_R (eq. (2)).
    pose = model.forward(params, np.array([1000e-6, 2000e-6, math.pi / 2]))
    expected = [(-1000 + 9000 - 7000) * 1e-6, (-2000 + 7000 + 9000) * 1e-6, math.pi / 2]
    np.testing.assert_allclose(pose, expected, atol=1e-15)


def test_xytheta_lookup_tables_enter_equation_2_as_written() -> None:
    model = model_for("xytheta-serial")
    ex = Table([0.0, 100e-6], [0.0, 2e-6])
    hay = Table([-0.1, 0.1], [-4e-6, 4e-6])
    params = XythetaParameters(x_r=0.0, y_r=0.0, ex=ex, hay=hay)
    # X = 50 µm: ex = 1 µm, so x = -(50 - 1) µm; Θ = 0.05 rad: hay = 2 µm, y = -Y + 2 µm.
    pose = model.forward(params, np.array([50e-6, 10e-6, 0.05]))
    np.testing.assert_allclose(pose, [-49e-6, -8e-6, 0.05], atol=1e-18)


# -- Cartesian squareness -----------------------------------------------------


def test_cartesian_axis_angles_are_ninety_degrees_plus_the_squareness_errors() -> None:
    params = CartesianParameters(xy=0.002, xz=-0.001, yz=0.003)
    axes = params.axes2base()
    gram = axes.T @ axes
    np.testing.assert_allclose(np.diag(gram), 1.0, atol=1e-15)
    np.testing.assert_allclose(
        np.degrees(np.arccos([gram[0, 1], gram[0, 2], gram[1, 2]])),
        90 + np.degrees([0.002, -0.001, 0.003]),
        atol=1e-12,
    )


def test_cartesian_forward_adds_the_origin_offset() -> None:
    model = model_for("cartesian", 2)
    params = CartesianParameters(xy=0.0, origin_x=1e-3, origin_y=-2e-3, axes=2)
    np.testing.assert_allclose(model.forward(params, [0.1, 0.2]), [0.101, 0.198], atol=1e-16)


# -- round trips, shapes, batch vs point ----------------------------------------


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.stem)
@pytest.mark.parametrize("which", ["nominal", "identified"])
def test_forward_of_inverse_returns_the_pose_to_1e_9_length_units(path: Path, which: str) -> None:
    sig = load_signature(path)
    params = getattr(sig, which)
    rng = np.random.default_rng(8381)
    poses = sig.kinematics.forward(sig.nominal, sample_joints(sig, rng, (500,)))
    result = sig.kinematics.inverse(params, poses)
    assert result.converged.all()
    error = sig.kinematics.pose_difference(sig.kinematics.forward(params, result.joints), poses)
    assert np.max(np.abs(error)) <= 1e-9 * sig.length_scale
    assert np.max(result.residual) <= 1e-9 * sig.length_scale


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.stem)
def test_inverse_of_forward_returns_the_joints(path: Path) -> None:
    sig = load_signature(path)
    rng = np.random.default_rng(17)
    joints = sample_joints(sig, rng, (500,))
    back = sig.kinematics.inverse(sig.identified, sig.kinematics.forward(sig.identified, joints)).joints
    assert np.max(np.abs(back - joints)) <= 1e-9 * sig.length_scale


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.stem)
def test_batch_results_equal_point_by_point_results(path: Path) -> None:
    sig = load_signature(path)
    model, params = sig.kinematics, sig.identified
    joints = sample_joints(sig, np.random.default_rng(3), (20,))
    poses = model.forward(params, joints)
    inverse = model.inverse(params, poses).joints
    for i in range(len(joints)):
        np.testing.assert_array_equal(model.forward(params, joints[i]), poses[i])
        np.testing.assert_array_equal(model.inverse(params, poses[i]).joints, inverse[i])


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.stem)
def test_forward_and_inverse_0dims(path: Path) -> None:
    sig = load_signature(path)
    joints = sample_joints(sig, np.random.default_rng(5), ())
    pose = sig.kinematics.forward(sig.identified, joints)
    result = sig.kinematics.inverse(sig.identified, pose)
    assert pose.shape == (len(sig.kinematics.pose_names),)
    assert result.joints.shape == joints.shape and result.converged.shape == () and result.residual.shape == ()


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.stem)
def test_forward_and_inverse_1dim(path: Path) -> None:
    sig = load_signature(path)
    joints = sample_joints(sig, np.random.default_rng(6), (7,))
    result = sig.kinematics.inverse(sig.identified, sig.kinematics.forward(sig.identified, joints))
    assert result.joints.shape == (7, joints.shape[-1]) and result.converged.shape == (7,)


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.stem)
def test_forward_and_inverse_ndims(path: Path) -> None:
    sig = load_signature(path)
    joints = sample_joints(sig, np.random.default_rng(7), (2, 3, 4))
    poses = sig.kinematics.forward(sig.identified, joints)
    result = sig.kinematics.inverse(sig.identified, poses)
    assert poses.shape == (2, 3, 4, len(sig.kinematics.pose_names))
    assert result.joints.shape == joints.shape and result.residual.shape == (2, 3, 4)
    flat = sig.kinematics.inverse(sig.identified, poses.reshape(-1, poses.shape[-1])).joints
    np.testing.assert_array_equal(result.joints.reshape(flat.shape), flat)


def test_wrong_last_axis_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        model_for("prexyt").forward(PrexytParameters(0.4, 0.1, 0.0), np.zeros((4, 2)))


# -- the damped Newton solve --------------------------------------------------


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.stem)
def test_newton_solve_agrees_with_the_closed_form(path: Path) -> None:
    sig = load_signature(path)
    model, params = sig.kinematics, sig.identified
    poses = model.forward(sig.nominal, sample_joints(sig, np.random.default_rng(11), (200,)))
    closed = model.inverse(params, poses).joints
    newton = model.inverse_newton(params, poses, tol=1e-9 * sig.length_scale)
    assert newton.converged.all()
    assert np.max(np.abs(newton.joints - closed)) <= 1e-9 * sig.length_scale


def test_newton_solve_handles_a_sheared_prexyt_with_a_tool_offset() -> None:
    model = model_for("prexyt")
    params = PrexytParameters(s=0.3935, d1=0.116, d3=0.0007, leg1_angle=0.3 * deg, tool_x=0.02, tool_y=-0.01)
    joints = np.random.default_rng(12).uniform(0.0, 0.17, (300, 3))
    result = model.inverse_newton(params, model.forward(params, joints))
    assert result.converged.all()
    np.testing.assert_allclose(result.joints, joints, rtol=0, atol=1e-12)


def test_newton_reports_a_nan_pose_as_not_converged() -> None:
    model = model_for("prexyt")
    params = PrexytParameters(s=0.394, d1=0.115, d3=0.0)
    poses = np.array([[0.2, 0.1, 0.0], [np.nan, 0.1, 0.0]])
    for result in (model.inverse(params, poses), model.inverse_newton(params, poses)):
        assert result.converged.tolist() == [True, False]


def test_newton_stops_at_its_iteration_cap_and_says_so() -> None:
    model = model_for("prexyt")
    params = PrexytParameters(s=0.394, d1=0.115, d3=0.0)
    far = np.array([[10.0, -10.0, 10.0]])  # a start metres away
    result = model.inverse_newton(params, np.array([[0.2, 0.1, 0.3]]), initial=far, max_iter=1)
    assert not result.converged[0] and result.residual[0] > 1e-12


# -- parameter vectors and the identification Jacobian -------------------------


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.stem)
def test_parameters_flatten_to_one_vector_and_back(path: Path) -> None:
    params = load_signature(path).identified
    vector = params.to_vector()
    assert vector.ndim == 1 and vector.size == len(params.vector_names)
    assert params.from_vector(vector) == params
    assert params.from_vector(vector + 1e-6) != params


def test_forward_jacobian_matches_the_papers_derivatives() -> None:
    model = model_for("prexyt")
    params = PrexytParameters(s=0.394, d1=0.115, d3=0.001)
    q = np.array([[0.05, 0.10, 0.12]])
    jac = model.forward_jacobian(params, q)  # (1, 3 poses, 6 parameters)
    assert jac.shape == (1, 3, 6)
    x = 0.05 + 0.115
    dz = 0.12 + 0.001 - 0.10
    # From eqs. (1)-(3): dx/dd1 = 1, dy/dd1 = dz/s, dθ/dd3 = s / (s² + dz²), dy/dd3 = x / s.
    assert jac[0, 0, 1] == pytest.approx(1.0, rel=1e-8)
    assert jac[0, 1, 1] == pytest.approx(dz / 0.394, rel=1e-6)
    assert jac[0, 2, 2] == pytest.approx(0.394 / (0.394**2 + dz**2), rel=1e-7)
    assert jac[0, 1, 2] == pytest.approx(x / 0.394, rel=1e-7)
