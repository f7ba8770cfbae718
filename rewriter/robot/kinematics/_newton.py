"""A batched damped Newton (Levenberg–Marquardt) solve for ``f(x) = target``.

Every point of the batch is solved at once: the Jacobians are stacked as
``(..., p, n)`` arrays and the normal equations are solved with one
``numpy.linalg.solve`` call per iteration, never a Python loop over points.
Like pinocchio's inverse-kinematics example, the solver states its tolerance,
iteration cap and damping, and reports per point whether it converged.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

__all__ = ["DEFAULT_DAMPING", "DEFAULT_MAX_ITER", "DEFAULT_TOL", "damped_newton", "numeric_jacobian"]

#: Converged when every component of ``f(x) - target`` is at most this (SI: m or rad).
#: 1e-12 m is 1e-9 mm, the accuracy the fake-target core promises for mm signatures.
DEFAULT_TOL = 1e-12
#: Iteration cap. Quadratic convergence from a closed-form starting point needs 3–5.
DEFAULT_MAX_ITER = 50
#: Levenberg damping added to ``JᵀJ``; small, so a regular point keeps Newton's
#: quadratic rate, but it keeps the step finite at a singular point.
DEFAULT_DAMPING = 1e-12

Function = Callable[[NDArray[np.float64]], NDArray[np.float64]]


def numeric_jacobian(f: Function, x: NDArray[np.float64], step: NDArray[np.float64]) -> NDArray[np.float64]:
    """Central-difference Jacobian of a batched function.

    Parameters
    ----------
    f : callable, ``(..., n) -> (..., p)``
    x : array, shape (..., n)
    step : array, shape (n,)
        The difference step per component (same units as ``x``).

    Returns
    -------
    jac : array, shape (..., p, n)
        ``jac[..., i, j] = d f_i / d x_j``; truncation error ``O(step**2)``.
    """
    columns = []
    for j in range(x.shape[-1]):  # a loop over components, not over points
        dx = np.zeros(x.shape[-1])
        dx[j] = step[j]
        columns.append((f(x + dx) - f(x - dx)) / (2.0 * step[j]))
    return np.stack(columns, axis=-1)


def damped_newton(
    f: Function,
    jacobian: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    target: NDArray[np.float64],
    x0: NDArray[np.float64],
    *,
    difference: Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]] | None = None,
    tol: float = DEFAULT_TOL,
    max_iter: int = DEFAULT_MAX_ITER,
    damping: float = DEFAULT_DAMPING,
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64]]:
    """Solve ``f(x) = target`` for a whole batch by damped Newton steps.

    Each iteration takes ``dx = (JᵀJ + damping·I)⁻¹ Jᵀ r`` with
    ``r = target - f(x)``, for the points that have not converged yet (the
    converged ones are frozen, so a point's result does not depend on the rest
    of the batch).

    Parameters
    ----------
    f : callable, ``(..., n) -> (..., p)``
    jacobian : callable, ``(..., n) -> (..., p, n)``
    target : array, shape (..., p)
    x0 : array, shape (..., n)
        Starting point, e.g. the closed-form solution of a nearby model.
    difference : callable, optional
        ``difference(a, b)`` for ``a - b`` in the output space (to wrap angles).
    tol, max_iter, damping : float, int, float
        See the module constants.

    Returns
    -------
    x : array, shape (..., n)
    converged : bool array, shape (...)
        ``max |f(x) - target| <= tol`` (NaN counts as not converged).
    residual : array, shape (...)
        ``max |f(x) - target|`` per point (SI).
    """
    diff = difference if difference is not None else np.subtract
    x = np.array(x0, dtype=np.float64, copy=True)
    n = x.shape[-1]
    for _ in range(max_iter):
        r = diff(target, f(x))
        active = ~(np.max(np.abs(r), axis=-1) <= tol)
        if not np.any(active):
            break
        jac = jacobian(x[active])
        jt = np.swapaxes(jac, -1, -2)
        lhs = jt @ jac + damping * np.eye(n)
        x[active] += np.linalg.solve(lhs, (jt @ r[active][..., None]))[..., 0]
    residual = np.max(np.abs(diff(target, f(x))), axis=-1)
    return x, residual <= tol, residual
