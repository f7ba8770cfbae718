"""The drive layer: counts <-> joints, nominal and real, tables and directions, exact inverses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rewriter.robot.drive import Actuator, counts_from_joints, joints_from_counts, travel_violations
from rewriter.robot.kinematics import Table

mm = 1e-3
LEAD = 5.08 * mm


def screw(lead_error: float = 0.0, table: Table | None = None, reverse: Table | None = None) -> Actuator:
    return Actuator("rho1", "A", LEAD, 8000, lead_error, (0.0, 0.3), table, reverse)


FORWARD = Table(np.array([0.0, 100.0, 200.0, 300.0]) * mm, np.array([0.0, 4.0, -2.0, 1.0]) * 1e-6)
REVERSE = Table(np.array([0.0, 150.0, 300.0]) * mm, np.array([8.0, 10.0, 7.0]) * 1e-6)


def test_nominal_drive_is_counts_over_counts_per_rev_times_lead() -> None:
    # 8000 counts = one revolution = one 5.08 mm lead; 12000 counts = 7.62 mm.
    joints = joints_from_counts([screw()], np.array([[8000.0], [12000.0], [-4000.0]]), real=False)
    np.testing.assert_allclose(joints[:, 0], [5.08 * mm, 7.62 * mm, -2.54 * mm], rtol=1e-15)


def test_real_drive_scales_by_one_plus_the_lead_error() -> None:
    # PreXYT §5: actuator 1's real lead is 5.080 · (1 - 0.690e-3) = 5.0764948 mm.
    joints = joints_from_counts([screw(-0.690e-3)], np.array([8000.0]), real=True)
    assert joints[0] == pytest.approx(5.0764948 * mm, rel=1e-14)


def test_real_drive_adds_the_interpolated_table_at_the_nominal_position() -> None:
    # 100 mm nominal is 100/5.08·8000 counts; halfway between 100 mm (4 µm) and 200 mm (-2 µm)
    # the table gives 1 µm, so 150 mm nominal is 150·(1 + 1e-4) mm + 1 µm.
    counts = np.array([150 * mm / LEAD * 8000])
    joints = joints_from_counts([screw(1e-4, FORWARD)], counts, real=True)
    assert joints[0] == pytest.approx(150 * mm * (1 + 1e-4) + 1e-6, rel=1e-14)


def test_reverse_table_applies_only_where_the_direction_is_negative() -> None:
    counts = np.array([[150 * mm / LEAD * 8000]] * 2)
    joints = joints_from_counts([screw(0.0, FORWARD, REVERSE)], counts, real=True, direction=np.array([[1], [-1]]))
    # Forward: 150 mm + 1 µm; reverse table at 150 mm: 10 µm.
    np.testing.assert_allclose(joints[:, 0], [150 * mm + 1e-6, 150 * mm + 10e-6], rtol=1e-14)


def test_outside_a_table_its_end_values_hold() -> None:
    counts = np.array([[-10 * mm / LEAD * 8000], [400 * mm / LEAD * 8000]])
    joints = joints_from_counts([screw(0.0, FORWARD)], counts, real=True)
    np.testing.assert_allclose(joints[:, 0], [-10 * mm + 0.0, 400 * mm + 1e-6], rtol=1e-14)


def test_real_drive_inverse_round_trips_to_1e_9_counts_with_direction_dependent_tables() -> None:
    rng = np.random.default_rng(2024)
    actuators = [
        screw(-0.690e-3, FORWARD, REVERSE),
        Actuator("rho2", "B", LEAD, 8000, -0.454e-3, (0.0, 0.3), None, REVERSE),
        Actuator("rho3", "C", LEAD, 8000, 0.0, (0.0, 0.3), FORWARD, None),
    ]
    counts = rng.uniform(-20000, 0.35 / LEAD * 8000, (4000, 3))  # inside and past the tables
    direction = rng.choice([-1.0, 1.0], size=counts.shape)
    joints = joints_from_counts(actuators, counts, real=True, direction=direction)
    back = counts_from_joints(actuators, joints, real=True, direction=direction)
    assert np.max(np.abs(back - counts)) <= 1e-9
    again = joints_from_counts(actuators, back, real=True, direction=direction)
    assert np.max(np.abs(again - joints)) <= 1e-15


def test_nominal_inverse_is_exact() -> None:
    counts = np.random.default_rng(1).uniform(-1e5, 1e5, (100, 1))
    back = counts_from_joints([screw()], joints_from_counts([screw()], counts, real=False), real=False)
    np.testing.assert_allclose(back, counts, rtol=1e-15)


def test_direction_broadcasts_per_joint() -> None:
    actuators = [screw(0.0, FORWARD, REVERSE)] * 2
    counts = np.full((5, 2), 150 * mm / LEAD * 8000)
    joints = joints_from_counts(actuators, counts, real=True, direction=np.array([1, -1]))
    np.testing.assert_allclose(joints[:, 0], 150 * mm + 1e-6, rtol=1e-14)
    np.testing.assert_allclose(joints[:, 1], 150 * mm + 10e-6, rtol=1e-14)


@pytest.mark.parametrize("shape", [(), (6,), (2, 3, 4)], ids=["0dims", "1dim", "Ndims"])
def test_drive_keeps_the_batch_shape(shape: tuple[int, ...]) -> None:
    actuators = [screw(1e-4, FORWARD), screw(-2e-4, None, REVERSE)]
    counts = np.random.default_rng(9).uniform(0, 40000, shape + (2,))
    joints = joints_from_counts(actuators, counts, real=True)
    assert joints.shape == counts.shape
    assert counts_from_joints(actuators, joints, real=True).shape == counts.shape


def test_a_revolute_drive_uses_radians_per_revolution() -> None:
    rotary = Actuator("theta", "C", 2 * math.pi, 360_000_000, 0.0, (-math.pi, math.pi))
    # 1 count = 1 micro-degree.
    one_degree = joints_from_counts([rotary], np.array([1_000_000.0]), real=False)[0]
    assert one_degree == pytest.approx(math.radians(1.0), rel=1e-15)


def test_travel_violations_flag_joints_outside_their_range() -> None:
    joints = np.array([[0.0], [0.3], [-1e-9], [0.3 + 1e-9]])
    assert travel_violations([screw()], joints)[:, 0].tolist() == [False, False, True, True]


def test_counts_of_the_wrong_width_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"\(\.\.\., 1\)"):
        joints_from_counts([screw()], np.zeros((3, 2)), real=False)
