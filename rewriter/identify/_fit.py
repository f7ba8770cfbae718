"""Least-squares identification of a signature from measured poses, with its covariance.

The steps follow Tan et al. §V (cost, identifiability, then the fit) and
ROSY §6.1 (a minimal parameter set before optimising):

1. **Residuals** over all rows at once: the measured pose minus the pose the
   candidate robot reaches for the commanded joints (nominal drive's counts,
   real drive, forward model; Tan et al. eq. 4), in the instrument's frame
   for ``--frame free``, as the row's :mod:`observation <._observation>`
   sees it (pose components, or a 3-D orientation's rotation vector, or
   reflectors on the tool; ROSY §6 measures reflectors with a laser
   tracker); angles wrapped. Each component is divided by its
   noise level (lengths and angles separately), so metres and radians can be
   summed.
2. **Identifiability** at the start values: the Jacobian's columns are
   scaled to unit norm and factorised by QR with column pivoting (Tan et al.
   eq. 8 uses QR; ROSY uses SVD then a Gauss elimination sorted by
   relevance; pivoted QR does both at once). A column whose part independent
   of the columns before it is below :data:`IDENTIFIABLE_TOL` cannot be told
   apart from them: it is left at its start value, named, and the combination
   it forms is reported. Parameters the user named with ``--free`` and the
   extra unknowns (instrument frame, reflectors) come first and must be
   independent, or the problem is an error.
3. **The fit**: ``scipy.optimize.least_squares`` (Levenberg–Marquardt) on the
   identifiable set; then the noise levels are estimated from the residuals
   (with the degrees of freedom the fit used) and the fit is repeated with
   those weights, so the reported uncertainty is the data's, not a guess.
4. **Covariance** ``s² (JᵀJ)⁻¹`` of the whitened Jacobian at the solution,
   ``s²`` the residual variance per degree of freedom (≈ 1 after step 3).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import NDArray
from scipy.optimize import least_squares

from rewriter.errors import RewriterError
from rewriter.identify._observation import Observation
from rewriter.identify._parameters import ParameterSpace, Unit
from rewriter.robot.kinematics import JointKind

__all__ = ["IDENTIFIABLE_TOL", "Dependency", "Fit", "IdentificationError", "Problem", "identify"]

#: A scaled Jacobian column whose part independent of the fitted ones is below this is not identifiable.
#: 1e-6 means a parameter would be determined a million times worse than if it stood alone.
IDENTIFIABLE_TOL = 1e-6
#: Central-difference step per parameter (SI: m, rad, or relative lead error).
_STEP = 1e-7


class IdentificationError(RewriterError):
    """The data cannot determine what was asked, or the fit failed: no signature is written."""

    exit_code = 4


@dataclass(frozen=True)
class Problem:
    """Measured rows and what to fit.

    Attributes
    ----------
    space : ParameterSpace
    commanded : array (k, n), SI joints as commanded (nominal drive)
    measured : array, SI, what the rows measured in the observation's layout: poses (k, p) with
        unmeasured components NaN, or reflector positions (k, 3 n)
    observation : Observation, what a row sees and the extra unknowns (instrument frame, reflectors)
    """

    space: ParameterSpace
    commanded: NDArray[np.float64]
    measured: NDArray[np.float64]
    observation: Observation


@dataclass(frozen=True)
class Dependency:
    """A parameter the data cannot separate from others, and the combination the data sees."""

    name: str
    #: name -> display-unit change that looks the same to the data as a change of
    #: one ``step`` (display units) of ``name``; empty when the parameter changes no measurement.
    looks_like: dict[str, float]
    step: float
    message: str


@dataclass(frozen=True)
class Fit:
    """The result of :func:`identify` (SI unless said otherwise)."""

    space: ParameterSpace
    start: NDArray[np.float64]
    identified: NDArray[np.float64]
    fitted: tuple[str, ...]  # robot parameters fitted, in space order
    covariance: NDArray[np.float64]  # of ``fitted`` then the extra names (frame, reflectors), SI
    observation: Observation
    extra_start: NDArray[np.float64]  # the instrument frame's and reflectors' values, SI
    extra_identified: NDArray[np.float64]
    dependencies: tuple[Dependency, ...]
    residual_before: NDArray[np.float64]  # (k, c), the observation's columns
    residual_after: NDArray[np.float64]
    noise: dict[str, float]  # estimated 1-sigma per group ("length", "angle")
    evaluations: int
    names_with_frame: tuple[str, ...] = field(default=())

    def std(self) -> dict[str, float]:
        """1-sigma of every fitted name (robot and frame), SI."""
        return dict(zip(self.names_with_frame, np.sqrt(np.diag(self.covariance)), strict=True))


class _Residuals:
    """Whitened residuals and their Jacobian as functions of the free entries."""

    def __init__(self, problem: Problem, free: list[int], base: NDArray[np.float64], weights: NDArray[np.float64]):
        self.problem, self.free, self.base, self.weights = problem, free, base, weights
        self.n_robot = len(problem.space.names)
        # The start robot's poses: every candidate is near it, so a numerical forward model starts there.
        self.near = problem.space.poses(base[: self.n_robot], problem.commanded)

    def full(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        vector = self.base.copy()
        vector[self.free] = x
        return vector

    def raw(self, vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """Measured minus predicted, (k, c) in the observation's columns, SI, angles wrapped."""
        p = self.problem
        poses = p.space.poses(vector[: self.n_robot], p.commanded, self.near)
        return p.observation.residual(vector[self.n_robot:], poses, p.measured)

    def __call__(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return (self.raw(self.full(x)) / self.weights).ravel()

    def jacobian(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        columns = []
        for j in range(x.size):  # a loop over parameters; each evaluation is batched over every row
            dx = np.zeros_like(x)
            dx[j] = _STEP
            columns.append((self(x + dx) - self(x - dx)) / (2 * _STEP))
        return np.stack(columns, axis=-1)


def identify(problem: Problem, free: list[str] | None) -> Fit:
    """Identify ``free`` (default: every parameter the data can identify) from the problem's rows."""
    space = problem.space
    names = list(space.names)
    observation = problem.observation
    start = space.start()
    extra_start = observation.start(space.poses(start, problem.commanded), problem.measured)
    all_names = names + list(observation.extra_names)
    base = np.concatenate([start, extra_start])
    weights = _initial_weights(problem)
    n_res = len(problem.commanded) * len(observation.names)
    candidates = [names.index(n) for n in free] if free is not None else list(range(len(names)))
    forced = list(range(len(names), len(all_names))) + (candidates if free is not None else [])
    optional = [] if free is not None else candidates
    if n_res <= len(forced):
        raise IdentificationError(
            f"{len(problem.commanded)} rows give {n_res} measured values, too few for {len(forced)} free "
            f"parameters ({', '.join(all_names[i] for i in forced)}): measure more poses")
    units = list(space.units) + [_frame_unit(space, k) for k in observation.extra_kinds]
    residuals = _Residuals(problem, forced + optional, base, weights)
    _check_plausible(problem, residuals.raw(base))
    jac = residuals.jacobian(base[forced + optional])
    fitted, dependencies = _identifiable(jac, forced, optional, all_names, units)
    if n_res <= len(fitted):
        raise IdentificationError(f"{n_res} measured values are too few for {len(fitted)} parameters")
    vector, covariance, noise, evaluations = _solve(problem, fitted, base, weights)
    robot_fitted = [i for i in fitted if i < len(names)]
    frame_fitted = [i for i in fitted if i >= len(names)]
    order = robot_fitted + frame_fitted
    permutation = [fitted.index(i) for i in order]
    covariance = covariance[np.ix_(permutation, permutation)]
    return Fit(space, start, vector[: len(names)], tuple(all_names[i] for i in robot_fitted), covariance,
               observation, extra_start, vector[len(names):], tuple(dependencies), residuals.raw(base),
               residuals.raw(vector), noise, evaluations, tuple(all_names[i] for i in order))


def _check_plausible(problem: Problem, raw: NDArray[np.float64]) -> None:
    """Refuse rows the start model misses by a fifth of the workspace: wrong units or a foreign frame.

    A calibration corrects millimetres on a table of decimetres; a measurement in metres for a
    millimetre signature, or in an instrument's frame with ``--frame robot``, misses by far more,
    and a fit to it would be a wrong signature with a plausible-looking residual.
    """
    s = problem.space.signature
    kinds = s.kinematics.joint_kinds
    spans = [a.travel[1] - a.travel[0] for a, k in zip(s.actuators, kinds, strict=True)
             if k is JointKind.PRISMATIC and np.isfinite(a.travel[1] - a.travel[0])]
    if not spans or not any(problem.observation.lengths):
        return
    miss = float(np.sqrt(np.mean(problem.observation.point_errors(raw) ** 2)))
    if miss > 0.2 * max(spans):
        frame = "" if problem.observation.frame is not None else "; if the instrument has its own origin, use --frame free"
        raise IdentificationError(
            f"the measured positions are {miss / s.length_scale:.6g} {s.length_unit} (rms) from where the start "
            f"model puts them, more than a fifth of the largest travel: are the rows in {s.length_unit} and "
            f"{s.angle_unit}, as the signature is{frame}?")


def _frame_unit(space: ParameterSpace, kind: str) -> Unit:
    s = space.signature
    return Unit(s.angle_unit, s.angle_scale) if kind == "angle" else Unit(s.length_unit, s.length_scale)


def _angular(problem: Problem) -> NDArray[np.bool_]:
    return ~np.array(problem.observation.lengths)


def _initial_weights(problem: Problem) -> NDArray[np.float64]:
    """One unit of the file per component: only a start, replaced by the residuals' own scatter."""
    s = problem.space.signature
    return np.where(_angular(problem), s.angle_scale, s.length_scale)


def _identifiable(jac: NDArray[np.float64], forced: list[int], optional: list[int], names: list[str],
                  units: list[Unit]) -> tuple[list[int], list[Dependency]]:
    """Which columns to fit (forced first, then the identifiable optional ones) and what is dropped."""
    columns = forced + optional
    norms = np.linalg.norm(jac, axis=0)
    scaled = jac / np.where(norms > 0, norms, 1.0)
    nf = len(forced)
    dead = [columns[k] for k in range(len(columns)) if norms[k] == 0.0]
    if any(i in forced for i in dead):
        bad = [names[i] for i in dead if i in forced]
        raise IdentificationError(f"{', '.join(bad)} change(s) no measurement of these rows: "
                                  "they cannot be identified from them (leave them out of --free)")
    if nf:
        singular = np.linalg.svd(scaled[:, :nf], compute_uv=False)
        if singular[-1] < IDENTIFIABLE_TOL * max(singular[0], 1.0):
            raise IdentificationError(_forced_message(scaled[:, :nf], [names[i] for i in forced]))
    q = np.linalg.qr(scaled[:, :nf])[0] if nf else np.zeros((scaled.shape[0], 0))
    rest = scaled[:, nf:] - q @ (q.T @ scaled[:, nf:])
    fitted = list(forced)
    if optional:
        r, pivots = scipy.linalg.qr(rest, mode="r", pivoting=True)
        diagonal = np.abs(np.diag(r)) if r.size else np.zeros(0)
        rank = int(np.sum(diagonal > IDENTIFIABLE_TOL))
        fitted += sorted(optional[p] for p in pivots[:rank])
    dependencies = [_dependency(jac, columns, fitted, j, names, units) for j in columns if j not in fitted]
    return fitted, dependencies


def _forced_message(scaled: NDArray[np.float64], names: list[str]) -> str:
    """Name the combination of asked-for parameters that the data cannot see."""
    null = np.linalg.svd(scaled)[2][-1]
    involved = [n for n, v in zip(names, null, strict=True) if abs(v) > 0.05 * np.max(np.abs(null))]
    return (f"the rows cannot separate {', '.join(involved)}: a combination of them changes no measurement. "
            "Free fewer of them (--free), or measure poses that move them differently"
            + (" (with --frame free the instrument's shift and rotation compete with offsets like these)"
               if any(n.startswith("frame_") for n in involved) else ""))


def _dependency(jac: NDArray[np.float64], columns: list[int], fitted: list[int], j: int, names: list[str],
                units: list[Unit]) -> Dependency:
    """What the dropped column ``j`` looks like to the data, as changes of the fitted parameters."""
    col = jac[:, columns.index(j)]
    unit = units[j]
    step = 1e-3 if unit.name == "" else 1.0
    if not np.any(col):
        return Dependency(names[j], {}, step, f"{names[j]} changes no measurement of these rows")
    basis = jac[:, [columns.index(i) for i in fitted]]
    coefficients = np.linalg.lstsq(basis, col, rcond=None)[0]
    contribution = np.abs(coefficients) * np.linalg.norm(basis, axis=0) / np.linalg.norm(col)
    looks_like = {names[i]: float(c * step * unit.scale / units[i].scale)
                  for i, c, w in zip(fitted, coefficients, contribution, strict=True) if w > 1e-3}
    shown = ", ".join(f"{n} by {v:+.6g}{(' ' + units[names.index(n)].name) if units[names.index(n)].name else ''}"
                      for n, v in looks_like.items())
    change = f"{step:g}{(' ' + unit.name) if unit.name else ''}"
    return Dependency(names[j], looks_like, step,
                      f"{names[j]} cannot be told apart from {', '.join(looks_like)}: changing it by {change} "
                      f"looks the same as changing {shown}; left at its start value")


def _solve(problem: Problem, fitted: list[int], base: NDArray[np.float64],
           weights: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], dict[str, float], int]:
    """LM fit, noise re-estimated from the residuals, refit; the covariance at the solution."""
    angular = _angular(problem)
    x = base[fitted].copy()
    evaluations = 0
    for _ in range(3):  # weights from the residuals of the previous pass; 2 passes settle them
        residuals = _Residuals(problem, fitted, base, weights)
        result = least_squares(residuals, x, jac=lambda v, r=residuals: r.jacobian(v), method="lm",
                               x_scale="jac", xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=100 * (len(x) + 1))
        evaluations += int(result.nfev)
        if result.status <= 0 or not np.all(np.isfinite(result.x)):
            raise IdentificationError(f"the least-squares fit did not converge ({result.message}); "
                                      "check that the rows are in the signature's units and the start file is close")
        x = result.x
        weights = _noise_weights(result.fun.reshape(-1, len(angular)) * weights, angular, len(fitted))
    residuals = _Residuals(problem, fitted, base, weights)
    jac = residuals.jacobian(x)
    r = residuals(x)
    dof = r.size - len(fitted)
    s2 = float(r @ r) / dof
    u, singular, vt = np.linalg.svd(jac, full_matrices=False)
    if singular[-1] <= 1e-12 * singular[0]:
        raise IdentificationError("the fitted problem is singular at the solution: the parameters are not "
                                  "identifiable from these rows")
    covariance = (vt.T / singular**2) @ vt * s2
    noise = {"length": float(weights[~angular][0]) if np.any(~angular) else float("nan")}
    if np.any(angular):
        noise["angle"] = float(weights[angular][0])
    return residuals.full(x), covariance, noise, evaluations


def _noise_weights(raw: NDArray[np.float64], angular: NDArray[np.bool_], n_fitted: int) -> NDArray[np.float64]:
    """1-sigma per component group from the residuals (k, c) SI, each group with its share of the dof."""
    weights = np.empty(angular.size)
    total = raw.size
    for group in (angular, ~angular):
        if not np.any(group):
            continue
        values = raw[:, group]
        dof = values.size - n_fitted * values.size / total
        sigma = np.sqrt(np.sum(values**2) / max(dof, 1.0))
        weights[group] = max(sigma, 1e-15)  # a perfect fit (synthetic data without noise) must not divide by 0
    return weights
