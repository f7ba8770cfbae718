"""The program-units edge: directions of arrival for direction-dependent lead tables."""

import numpy as np

from rewriter.pipeline.correction import _directions


def directions_by_loop(joints: np.ndarray) -> np.ndarray:
    """The rule written out: the sign of each step, a joint at rest keeping its last sign, +1 at first."""
    out = np.ones_like(joints)
    for row in range(1, len(joints)):
        step = np.sign(joints[row] - joints[row - 1])
        out[row] = np.where(step == 0, out[row - 1], step)
    return out


def test_directions_keep_the_last_motion_of_a_joint_at_rest():
    joints = np.array([[0.0, 5.0], [1.0, 5.0], [1.0, 4.0], [1.0, 4.0], [0.5, 6.0], [0.5, 6.0]])
    assert _directions(joints).tolist() == [[1, 1], [1, 1], [1, -1], [1, -1], [-1, 1], [-1, 1]]


def test_vectorised_directions_equal_the_loop_on_random_programs():
    rng = np.random.default_rng(1207)
    joints = np.cumsum(rng.integers(-2, 3, size=(2000, 3)).astype(float), axis=0)
    assert np.array_equal(_directions(joints), directions_by_loop(joints))
