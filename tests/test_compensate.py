"""The fake-target core against the PreXYT paper's figures and against its own simulations."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rewriter.robot.compensate import (
    fake_targets,
    intended_poses_from_counts,
    landing_poses_from_commanded_poses,
    landing_poses_from_counts,
)
from rewriter.robot.drive import counts_from_joints
from rewriter.robot.kinematics import JointKind
from rewriter.robot.signature import Signature, load_signature

ROOT = Path(__file__).resolve().parents[1]
SIGNATURES = sorted((ROOT / "signatures").glob("*.toml"))
DATA = Path(__file__).resolve().parent / "data" / "signatures"
ALL = [*SIGNATURES, DATA / "good-prexyt.toml", DATA / "good-cartesian-2axis.toml"]
mm = 1e-3


def ets() -> Signature:
    return load_signature(ROOT / "signatures" / "prexyt-ets.toml")


def intended_poses(sig: Signature, seed: int, k: int) -> np.ndarray:
    """Poses the nominal robot reaches with joints inside the travel (a revolute joint within ±30°)."""
    rng = np.random.default_rng(seed)
    lo = np.array([a.travel[0] for a in sig.actuators])
    hi = np.array([a.travel[1] for a in sig.actuators])
    revolute = np.array([kind is JointKind.REVOLUTE for kind in sig.kinematics.joint_kinds])
    # An arm keeps the branch of its reference configuration: sample around it, on that branch.
    centre = getattr(sig.kinematics, "configuration", None)
    centre = np.zeros(len(lo)) if centre is None else centre
    lo = np.where(revolute, np.maximum(lo, centre - 0.5), lo)
    hi = np.where(revolute, np.minimum(hi, centre + 0.5), hi)
    # Keep 1 % away from the ends so the compensated joints stay inside too.
    span = hi - lo
    joints = lo + 0.01 * span + 0.98 * span * rng.random((k, len(lo)))
    return sig.kinematics.forward(sig.nominal, joints)


def test_ets_target_commanded_through_the_nominal_model_lands_about_1_mm_away() -> None:
    # By hand (PreXYT §2.1 and §5): the nominal inverse of (201, 137.5) mm, θ = 0, is
    # ρ = (201 - 115, 137.5, 137.5) mm; the real screws travel ρ·(1 + lead_error):
    # ρ1 = 86·(1 - 0.690e-3) = 85.94066, ρ2 = 137.5·(1 - 0.454e-3) = 137.437575,
    # ρ3 = 137.5·(1 - 0.358e-3) = 137.450775 mm. The identified robot puts them at
    # x = ρ1 + 116.007 = 201.94766 mm, tan θ = (ρ3 + 0.704 - ρ2) / 393.517 = 0.7172 / 393.517,
    # y = ρ2 + x tan θ. Error ≈ (0.948, 0.306) mm, |e| ≈ 0.996 mm, θ ≈ 0.104°.
    rho1, rho2, rho3 = 86 * (1 - 0.690e-3), 137.5 * (1 - 0.454e-3), 137.5 * (1 - 0.358e-3)
    x = rho1 + 116.007
    tan_t = (rho3 + 0.704 - rho2) / 393.517
    expected = np.array([x * mm, (rho2 + x * tan_t) * mm, math.atan(tan_t)])
    target = np.array([201 * mm, 137.5 * mm, 0.0])
    landed = landing_poses_from_commanded_poses(ets(), target)
    np.testing.assert_allclose(landed, expected, rtol=0, atol=1e-12)
    miss = math.hypot(*(landed[:2] - target[:2])) / mm
    # The paper measured 1.116 mm there before calibration (Table 2). Our signature
    # holds only what the paper identified (s, d1, d3, leads), so it explains most
    # but not all of that: between 0.9 mm (the d1 change less the lead error) and
    # the measured 1.116 mm. Computed: 0.9957 mm.
    assert 0.9 < miss < 1.116
    assert miss == pytest.approx(0.9957, abs=1e-4)


def test_ets_target_through_the_fake_target_core_lands_on_it() -> None:
    target = np.array([201 * mm, 137.5 * mm, 0.0])
    fake = fake_targets(ets(), target)
    assert bool(fake.converged)
    np.testing.assert_allclose(landing_poses_from_commanded_poses(ets(), fake.fake_poses), target, rtol=0, atol=1e-12)
    np.testing.assert_allclose(landing_poses_from_counts(ets(), fake.counts), target, rtol=0, atol=1e-12)
    # The fake target differs from the target by about the landing error, the other way.
    assert math.hypot(*(fake.fake_poses[:2] - target[:2])) / mm == pytest.approx(1.0, abs=0.1)


def test_ets_real_joints_are_the_identified_inverse_by_hand() -> None:
    # Identified §2.1 eqs. (4)-(6) at θ = 0: ρ1 = 201 - 116.007, ρ2 = 137.5, ρ3 = 137.5 - 0.704 mm;
    # counts through the real screw: ρ / (1 + lead_error) / 5.080 mm · 8000.
    fake = fake_targets(ets(), np.array([201 * mm, 137.5 * mm, 0.0]))
    rho = np.array([201 - 116.007, 137.5, 137.5 - 0.704]) * mm
    np.testing.assert_allclose(fake.real_joints, rho, rtol=0, atol=1e-15)
    lead_error = np.array([-0.690e-3, -0.454e-3, -0.358e-3])
    np.testing.assert_allclose(fake.counts, rho / (1 + lead_error) / (5.080 * mm) * 8000, rtol=1e-13)


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.stem)
def test_fake_counts_land_the_real_robot_on_the_intended_poses(path: Path) -> None:
    sig = load_signature(path)
    poses = intended_poses(sig, 42, 2000)
    fake = fake_targets(sig, poses)
    assert fake.converged.all()
    tol = 1e-9 * sig.length_scale
    error = sig.kinematics.pose_difference(landing_poses_from_counts(sig, fake.counts), poses)
    assert np.max(np.abs(error)) <= tol
    error = sig.kinematics.pose_difference(landing_poses_from_commanded_poses(sig, fake.fake_poses), poses)
    assert np.max(np.abs(error)) <= tol


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.stem)
def test_fake_poses_are_what_the_nominal_model_means_by_the_counts(path: Path) -> None:
    sig = load_signature(path)
    fake = fake_targets(sig, intended_poses(sig, 43, 300))
    np.testing.assert_allclose(intended_poses_from_counts(sig, fake.counts), fake.fake_poses, rtol=0, atol=1e-15)


def test_direction_dependent_tables_are_compensated_per_point() -> None:
    sig = load_signature(DATA / "good-cartesian-2axis.toml")
    poses = intended_poses(sig, 44, 1000)
    direction = np.random.default_rng(45).choice([-1, 1], size=poses.shape)
    fake = fake_targets(sig, poses, direction)
    landed = landing_poses_from_counts(sig, fake.counts, direction)
    assert np.max(np.abs(landed - poses)) <= 1e-9 * sig.length_scale
    # The same counts arriving from the other side miss by the table difference.
    other = landing_poses_from_counts(sig, fake.counts, -direction)
    assert np.max(np.abs(other - poses)) > 1e-6 * sig.length_scale
    landed = landing_poses_from_commanded_poses(sig, fake.fake_poses, direction)
    assert np.max(np.abs(landed - poses)) <= 1e-9 * sig.length_scale


def test_an_identity_signature_changes_nothing() -> None:
    sig = load_signature(ROOT / "signatures" / "prexyt-nominal.toml")
    poses = intended_poses(sig, 46, 500)
    fake = fake_targets(sig, poses)
    np.testing.assert_allclose(fake.fake_poses, poses, rtol=0, atol=1e-15)
    nominal_counts = counts_from_joints(sig.actuators, sig.kinematics.inverse(sig.nominal, poses).joints, real=False)
    np.testing.assert_array_equal(fake.counts, nominal_counts)
    np.testing.assert_allclose(landing_poses_from_commanded_poses(sig, poses), poses, rtol=0, atol=1e-15)


@pytest.mark.parametrize("shape", [(), (5,), (2, 3)], ids=["0dims", "1dim", "Ndims"])
def test_fake_targets_keep_the_batch_shape(shape: tuple[int, ...]) -> None:
    sig = ets()
    poses = intended_poses(sig, 47, int(np.prod(shape, dtype=int))).reshape(shape + (3,))
    fake = fake_targets(sig, poses)
    assert fake.real_joints.shape == fake.counts.shape == fake.fake_poses.shape == shape + (3,)
    assert fake.converged.shape == fake.residual.shape == shape
