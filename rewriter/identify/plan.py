"""Which poses to measure: a D-optimal choice of N poses inside the travels (``identify --plan N``).

Candidates are joint configurations drawn uniformly inside every actuator's
travel (5% kept clear of each end). Each candidate contributes the rows of
the identification Jacobian it would give (every pose component measured;
lengths per length unit, angles per angle unit). N of them are chosen to
maximise ``det(JᵀJ)`` of the column-scaled Jacobian, which is maximising
Tan et al.'s O1 (eq. 12, the m-th root of the product of the singular
values): greedily, each step adding the candidate that raises ``log det`` the
most (a rank update), then exchange passes that swap a chosen pose for a
candidate while that still helps (Fedorov's exchange). O1 is the index
maximised because it is invariant to the units of the parameters once the
columns are scaled, and it never rewards a set that leaves one parameter
unobserved; O2–O4 (eqs. 13–15) are reported beside it, and against a random
set of the same size, so the gain can be seen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rewriter.identify._fit import Problem, _Residuals
from rewriter.identify._observation import Observation, observation_for
from rewriter.identify._parameters import ParameterSpace
from rewriter.robot.signature import Signature

__all__ = ["Plan", "observability", "plan_poses"]

_CANDIDATES = 1500


@dataclass(frozen=True)
class Plan:
    """The chosen joint configurations (SI, commanded through the nominal drive) and their indices."""

    joints: NDArray[np.float64]
    indices: dict[str, float]
    random_indices: dict[str, float]
    parameters: tuple[str, ...]


def observability(jacobian: NDArray[np.float64]) -> dict[str, float]:
    """Tan et al. eqs. 12–15 on the column-scaled Jacobian."""
    norms = np.linalg.norm(jacobian, axis=0)
    s = np.linalg.svd(jacobian / np.where(norms > 0, norms, 1.0), compute_uv=False)
    m = s.size
    product_root = float(np.exp(np.mean(np.log(np.maximum(s, 1e-300)))))
    return {"O1": product_root / m, "O2": float(s[-1] / s[0]), "O3": float(s[-1]), "O4": float(s[-1] ** 2 / s[0])}


def _observation(signature: Signature, frame_free: bool) -> Observation:
    """Every pose component measured (the planned poses are measured whole)."""
    model = signature.kinematics
    return observation_for(model, tuple(range(len(model.pose_names))), frame_free)


def _candidate_rows(signature: Signature, joints: NDArray[np.float64], frame_free: bool) -> NDArray[np.float64]:
    """Jacobian rows per candidate, shape (c, p, m), lengths per length unit, angles per angle unit."""
    space = ParameterSpace.of(signature)
    observation = _observation(signature, frame_free)
    # Measured where the start model goes: the Jacobian is taken at a zero residual, as at the solution.
    problem = Problem(space, joints, space.poses(space.start(), joints), observation)
    weights = np.where(observation.lengths, signature.length_scale, signature.angle_scale)
    base = np.concatenate([space.start(), np.zeros(len(observation.extra_names))])
    free = list(range(base.size))
    residuals = _Residuals(problem, free, base, weights)
    return residuals.jacobian(base).reshape(len(joints), len(observation.names), base.size)


def plan_poses(signature: Signature, count: int, frame_free: bool = False, seed: int = 0) -> Plan:
    """Choose ``count`` poses maximising O1 (D-optimality) among random candidates inside the travels."""
    rng = np.random.default_rng(seed)
    lo = np.array([a.travel[0] for a in signature.actuators])
    hi = np.array([a.travel[1] for a in signature.actuators])
    margin = 0.05 * (hi - lo)
    candidates = rng.uniform(lo + margin, hi - margin, (_CANDIDATES, len(lo)))
    # A parallel robot's travels also hold configurations it cannot close on (or closes on another
    # branch than its model's): they have no pose, so they cannot be measured poses.
    candidates = candidates[np.all(np.isfinite(signature.kinematics.forward(signature.nominal, candidates)), axis=-1)]
    rows = _candidate_rows(signature, candidates, frame_free)
    usable = np.all(np.isfinite(rows), axis=(1, 2))  # a difference step off the branch: no derivative
    candidates, rows = candidates[usable], rows[usable]
    norms = np.linalg.norm(rows.reshape(-1, rows.shape[-1]), axis=0)
    rows = rows / np.where(norms > 0, norms, 1.0)
    chosen = _greedy(rows, count)
    chosen = _exchange(rows, chosen)
    names = ParameterSpace.of(signature).names + _observation(signature, frame_free).extra_names
    randomly = rng.choice(len(candidates), size=count, replace=False)
    return Plan(candidates[chosen], observability(_stack(rows, chosen)), observability(_stack(rows, randomly)),
                tuple(names))


def _stack(rows: NDArray[np.float64], chosen) -> NDArray[np.float64]:
    return rows[list(chosen)].reshape(-1, rows.shape[-1])


def _log_det(rows: NDArray[np.float64], chosen) -> float:
    j = _stack(rows, chosen)
    sign, value = np.linalg.slogdet(j.T @ j + 1e-12 * np.eye(j.shape[1]))
    return float(value) if sign > 0 else -np.inf


def _greedy(rows: NDArray[np.float64], count: int) -> list[int]:
    """Add, one at a time, the candidate that raises log det(JᵀJ + εI) the most (batched over candidates)."""
    m = rows.shape[-1]
    information = 1e-9 * np.eye(m)
    chosen: list[int] = []
    for _ in range(count):
        inverse = np.linalg.inv(information)
        # det(M + AᵀA) / det(M) = det(I + A M⁻¹ Aᵀ) for each candidate's rows A (p x m).
        gain = np.linalg.slogdet(np.eye(rows.shape[1]) + rows @ inverse @ np.swapaxes(rows, 1, 2))[1]
        gain[chosen] = -np.inf
        best = int(np.argmax(gain))
        chosen.append(best)
        information = information + rows[best].T @ rows[best]
    return chosen


def _exchange(rows: NDArray[np.float64], chosen: list[int], passes: int = 2) -> list[int]:
    """Swap a chosen pose for the best candidate while log det improves (a few passes; each swap is checked)."""
    chosen = list(chosen)
    for _ in range(passes):
        improved = False
        for position in range(len(chosen)):
            rest = chosen[:position] + chosen[position + 1:]
            j = _stack(rows, rest)
            information = j.T @ j + 1e-12 * np.eye(rows.shape[-1])
            inverse = np.linalg.inv(information)
            gain = np.linalg.slogdet(np.eye(rows.shape[1]) + rows @ inverse @ np.swapaxes(rows, 1, 2))[1]
            gain[rest] = -np.inf
            best = int(np.argmax(gain))
            if best != chosen[position] and _log_det(rows, rest + [best]) > _log_det(rows, chosen) + 1e-9:
                chosen[position] = best
                improved = True
        if not improved:
            break
    return chosen
