"""Program values in, corrected program values out, for a whole program at once.

This is the edge between program units and the kinematics' SI: it converts
a batch of absolute target values (counts, or G-code lengths and angles in
the block's units) to SI, runs the fake-target core of
:mod:`rewriter.robot.compensate`, and converts back. The semantics per space
(issue 4): a joint-space program's intended pose is the nominal model of its
joint values through the nominal drive, and the rewritten value is the real
inverse through the real drive; a Cartesian program gets the fake target,
the nominal model's pose of the joints the real robot needs. ``undo`` maps a
compensated program back to the nominal one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rewriter.robot import compensate, drive
from rewriter.pipeline.binding import Binding, Space
from rewriter.robot.signature import Signature


@dataclass(frozen=True)
class Correction:
    """Corrected values for k targets and what the robot does with them.

    Attributes
    ----------
    values : array, shape (k, n), program units
        The new absolute value of every robot coordinate.
    intended : array, shape (k, p), SI
        The pose each target means (what the nominal robot reaches).
    real_joints : array, shape (k, n), SI
        The joints the identified robot takes to reach it (travel is checked on these).
    converged : array of bool, shape (k,)
    residual : array, shape (k,), SI
    reasons : object array (k,) of str or None, or None
        Why a target has no solution, where the model says (out of reach, singular, a branch change).
    """

    values: np.ndarray
    intended: np.ndarray
    real_joints: np.ndarray
    converged: np.ndarray
    residual: np.ndarray
    reasons: np.ndarray | None = None


def _directions(joints: np.ndarray) -> np.ndarray:
    """±1 per target and joint: the sign of the motion that arrives there.

    A joint that does not move keeps the direction it last moved in, so a
    direction-dependent lead table is read on the side the screw was driven.
    The forward fill is vectorised: this runs over every target of a program.
    """
    signs = np.sign(np.diff(joints, axis=0, prepend=joints[:1]))
    signs[0] = np.where(signs[0] == 0, 1.0, signs[0])
    rows = np.arange(len(signs))[:, None]
    last_move = np.maximum.accumulate(np.where(signs != 0, rows, 0), axis=0)
    return np.take_along_axis(signs, last_move, axis=0)


#: Each row's units, or one unit system (or None, unset) for every row.
Units = list[str | None] | str | None


def _scales(binding: Binding, units: Units, shape: tuple[int, ...]) -> np.ndarray:
    """SI per program unit for each row's units: one lookup per distinct unit system."""
    if units is None or isinstance(units, str):
        return binding.si_scale(units)
    distinct = {u: binding.si_scale(u) for u in set(units)}
    if len(distinct) == 1:
        return next(iter(distinct.values()))
    return np.array([distinct[u] for u in units]).reshape(shape)


def to_si(binding: Binding, values: np.ndarray, units: Units) -> np.ndarray:
    """Program values (k, n) to SI (counts stay counts)."""
    return values * _scales(binding, units, values.shape)


def from_si(binding: Binding, values: np.ndarray, units: Units) -> np.ndarray:
    """SI values (k, n) back to program units."""
    return values / _scales(binding, units, values.shape)


def counts_of(binding: Binding, signature: Signature, si: np.ndarray) -> np.ndarray:
    """Controller counts for SI joint values through the nominal drive (counts stay counts)."""
    if binding.space is Space.COUNTS:
        return si
    return drive.counts_from_joints(signature.actuators, si, real=False)


def intended_poses(binding: Binding, signature: Signature, values: np.ndarray,
                   units: Units) -> np.ndarray:
    """The poses (k, p), SI, the nominal robot takes for program values (k, n): what they mean."""
    si = to_si(binding, values, units)
    if binding.space is Space.CARTESIAN:
        return si
    return compensate.intended_poses_from_counts(signature, counts_of(binding, signature, si))


def landing_poses(binding: Binding, signature: Signature, values: np.ndarray, units: Units,
                  direction: np.ndarray | None = None) -> np.ndarray:
    """Where the identified robot goes (k, p), SI, for program commands (k, n)."""
    si = to_si(binding, values, units)
    if binding.space is Space.CARTESIAN:
        return compensate.landing_poses_from_commanded_poses(signature, si)
    return compensate.landing_poses_from_counts(signature, counts_of(binding, signature, si), direction)


def correct(binding: Binding, signature: Signature, values: np.ndarray,
            units: Units, undo: bool = False) -> Correction:
    """Correct k absolute targets, shape (k, n), given in program units."""
    si = to_si(binding, values, units)
    if binding.space is Space.CARTESIAN:
        out, intended, joints, ok, residual, reasons = cartesian_fake_targets(signature, si, undo)
    else:
        new_counts, intended, joints, ok, residual, reasons = _joint(signature, counts_of(binding, signature, si),
                                                                     undo)
        out = new_counts if binding.space is Space.COUNTS else drive.joints_from_counts(
            signature.actuators, new_counts, real=False)
    return Correction(from_si(binding, out, units), intended, joints, ok, residual, reasons)


def _joint(signature: Signature, counts: np.ndarray, undo: bool):
    direction = _directions(counts)
    if undo:
        # The compensated counts land where the real robot goes; the nominal program names that pose.
        intended = compensate.landing_poses_from_counts(signature, counts, direction)
        # Started at the real joints, so a numeric inverse stays on the program's branch.
        real = drive.joints_from_counts(signature.actuators, counts, real=True, direction=direction)
        inverse = signature.kinematics.inverse(signature.nominal, intended, real)
        nominal = drive.counts_from_joints(signature.actuators, inverse.joints, real=False)
        return nominal, intended, inverse.joints, inverse.converged, inverse.residual, inverse.reasons
    intended = compensate.intended_poses_from_counts(signature, counts, direction)
    # The commanded joints start the identified inverse: it keeps their branch (a six-axis arm has several).
    commanded = drive.joints_from_counts(signature.actuators, counts, real=False)
    fake = compensate.fake_targets(signature, intended, direction, commanded)
    return fake.counts, intended, fake.real_joints, fake.converged, fake.residual, fake.reasons


def cartesian_fake_targets(signature: Signature, poses: np.ndarray, undo: bool):
    """Fake targets for intended poses (SI, one row each), or with ``undo`` the poses commands land on:
    (commanded or landed poses, intended poses, real joints, converged, residual, the model's reasons or None)."""
    if undo:
        intended = compensate.landing_poses_from_commanded_poses(signature, poses)
        inverse = signature.kinematics.inverse(signature.identified, intended)
        return intended, intended, inverse.joints, inverse.converged, inverse.residual, inverse.reasons
    fake = compensate.fake_targets(signature, poses)
    direction = _directions(fake.real_joints)
    if np.any(direction < 0):
        fake = compensate.fake_targets(signature, poses, direction)
    return fake.fake_poses, poses, fake.real_joints, fake.converged, fake.residual, fake.reasons


def landing_error(binding: Binding, signature: Signature, values: np.ndarray,
                  units: Units, intended: np.ndarray) -> np.ndarray:
    """Where the identified robot lands for commands ``values`` (k, n), minus ``intended``.

    Returns the pose error, shape (k, p), SI.
    """
    direction = None
    if binding.space is not Space.CARTESIAN:
        direction = _directions(counts_of(binding, signature, to_si(binding, values, units)))
    return landing_poses(binding, signature, values, units, direction) - intended
