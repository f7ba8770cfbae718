"""How sure a rewritten target is: the signature's covariance propagated to where the robot lands.

The rewriter commands ``c(θ̂)``, the fake-target solution for the identified
parameters ``θ̂``, so that the model robot lands on the intended pose ``P``.
The real robot has parameters ``θ = θ̂ - δ`` with ``δ ~ N(0, Σ)`` (``Σ`` the
``[uncertainty]`` covariance). Since ``L(c(θ), θ) = P`` for every θ, to first
order the landing error is ``L_c · ∂c/∂θ · δ``, so its covariance is

    G Σ Gᵀ + L_c Q L_cᵀ,   G = L_c · ∂c/∂θ,

where ``∂c/∂θ`` is the corrected command's (counts') numerical Jacobian with
respect to the parameters (the fake-target solution run again per perturbed
parameter, every target at once), ``L_c`` the landing pose's Jacobian with
respect to the counts, and ``Q = I/12`` counts² the drive's resolution (a
command lands anywhere within its count, uniformly). Parameters the
covariance does not name are taken as exact.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rewriter.robot import compensate
from rewriter.identify._parameters import ParameterSpace
from rewriter.robot.kinematics import JointKind
from rewriter.robot.signature import Signature

if TYPE_CHECKING:
    from rewriter.pipeline.report import ProgramReport

__all__ = ["LandingUncertainty", "landing_uncertainty", "report_sigmas", "with_parameters"]

#: Central-difference step per parameter in SI (m, rad, relative) and per count.
_PARAMETER_STEP = 1e-7
_COUNT_STEP = 0.5


@dataclass(frozen=True)
class LandingUncertainty:
    """The landing covariance of k targets, SI (m², rad²).

    Attributes
    ----------
    covariance : array (k, p, p)
        Parameters and resolution together.
    from_parameters, from_resolution : array (k, p, p)
        The two parts.
    """

    covariance: NDArray[np.float64]
    from_parameters: NDArray[np.float64]
    from_resolution: NDArray[np.float64]
    lengths: tuple[int, ...]

    def position_sigma(self) -> NDArray[np.float64]:
        """Per target, the RMS distance of the landing from the intended point (m): sqrt of the position trace."""
        block = self.covariance[:, list(self.lengths)][:, :, list(self.lengths)]
        return np.sqrt(np.trace(block, axis1=1, axis2=2))


def with_parameters(signature: Signature, vector: NDArray[np.float64]) -> Signature:
    """The signature with another identified parameter vector (``ParameterSpace`` order, SI)."""
    geometry, actuators = ParameterSpace.of(signature).robot(vector)
    return replace(signature, identified=geometry, actuators=actuators)


def _landing(signature: Signature, counts: NDArray[np.float64], direction: ArrayLike | None) -> NDArray[np.float64]:
    return compensate.landing_poses_from_counts(signature, counts, direction)


def landing_uncertainty(signature: Signature, poses: ArrayLike, direction: ArrayLike | None = None) -> LandingUncertainty:
    """Landing covariance of the rewritten commands for intended poses (k, p), SI.

    Without an ``[uncertainty]`` section only the resolution part is non-zero.
    """
    targets = np.atleast_2d(np.asarray(poses, dtype=np.float64))
    model = signature.kinematics
    counts = compensate.fake_targets(signature, targets, direction).counts
    k, p, n = len(targets), len(model.pose_names), len(model.joint_names)
    landing_by_count = np.empty((k, p, n))
    for j in range(n):  # a loop over joints; each evaluation is batched over every target
        dc = np.zeros(n)
        dc[j] = _COUNT_STEP
        plus, minus = _landing(signature, counts + dc, direction), _landing(signature, counts - dc, direction)
        landing_by_count[:, :, j] = model.pose_difference(plus, minus) / (2 * _COUNT_STEP)
    resolution = landing_by_count @ np.swapaxes(landing_by_count, 1, 2) / 12.0
    from_parameters = np.zeros((k, p, p))
    if signature.uncertainty is not None:
        gain = landing_by_count @ _command_jacobian(signature, targets, direction)
        from_parameters = gain @ signature.uncertainty.covariance @ np.swapaxes(gain, 1, 2)
    lengths = tuple(i for i, kind in enumerate(model.pose_kinds) if kind is JointKind.PRISMATIC)
    return LandingUncertainty(from_parameters + resolution, from_parameters, resolution, lengths)


def _command_jacobian(signature: Signature, targets: NDArray[np.float64],
                      direction: ArrayLike | None) -> NDArray[np.float64]:
    """``∂counts/∂θ`` (k, n, m) for the covariance's names, by central differences on the fake-target solution."""
    space = ParameterSpace.of(signature)
    base = space.start()
    columns = []
    for name in signature.uncertainty.names:
        step = np.zeros_like(base)
        step[space.names.index(name)] = _PARAMETER_STEP
        plus = compensate.fake_targets(with_parameters(signature, base + step), targets, direction).counts
        minus = compensate.fake_targets(with_parameters(signature, base - step), targets, direction).counts
        columns.append((plus - minus) / (2 * _PARAMETER_STEP))
    return np.stack(columns, axis=-1)


def report_sigmas(signature: Signature, pose_names: tuple[str, ...], report: ProgramReport) -> list[float] | None:
    """Per target of a ``target_report``, the landing's position 1-sigma in the length unit (None without
    an ``[uncertainty]`` section)."""
    if signature.uncertainty is None or not report.targets:
        return None
    model = signature.kinematics
    scales = np.array([signature.angle_scale if k is JointKind.REVOLUTE else signature.length_scale
                       for k in model.pose_kinds])
    poses = np.array([[t.intended_pose[n] for n in pose_names] for t in report.targets]) * scales
    return (landing_uncertainty(signature, poses).position_sigma() / signature.length_scale).tolist()
