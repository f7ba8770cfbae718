"""The correction as an affine map of program values, where the signature makes it exactly one.

A Cartesian gantry with lead errors, squareness and origin offsets (and no
lookup table) corrects every target by the same affine map ``v' = A v + d``
(PreXYT paper §5: a lead error alone is a scale; the gantry's forward map is
``pose = o + A q``, :meth:`KinematicModel.affine_map`). Where that holds, a
value the program computes differently on each run of a line, and a curve
whose shape is fixed by control points (affine maps take a spline's control
polygon to the control polygon of the mapped spline), can be corrected
exactly with one edit: the correction is then the same expression every time.

The map is not derived a second time here: it is read off the one correction
(:func:`rewriter.pipeline.correction.correct`) at the origin and one step
along each coordinate, and checked at one more point, so it is whatever the
rewrite itself computes for any target.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rewriter.pipeline.binding import Binding
from rewriter.pipeline.correction import correct
from rewriter.robot.signature import Signature

#: The program-unit step of the finite differences: the map is exactly affine, so the step only sets the
#: scale of float rounding (a step near a program's own magnitudes).
_STEP = 100.0
#: How far the check point may be from the affine prediction, in program units (far below any written digit).
_CHECK = 1e-9


@dataclass(frozen=True)
class AffineCorrection:
    """``corrected = matrix @ nominal + offset``, program units, robot frame, for one unit system."""

    matrix: np.ndarray  # (n, n)
    offset: np.ndarray  # (n,)

    def __call__(self, nominal: np.ndarray) -> np.ndarray:
        return nominal @ self.matrix.T + self.offset

    @property
    def gain(self) -> np.ndarray:
        """``matrix - I``: what each coordinate adds to each corrected coordinate, per program unit."""
        return self.matrix - np.eye(len(self.matrix))


def affine_correction(binding: Binding, signature: Signature, units: str | None) -> AffineCorrection | None:
    """The program's correction as an affine map in ``units``, or ``None`` when it is not exactly affine."""
    model = signature.kinematics
    if signature.has_tables or model.affine_map(signature.nominal) is None or \
            model.affine_map(signature.identified) is None:
        return None
    n = len(binding.letters)
    probes = np.vstack([np.zeros(n), _STEP * np.eye(n), np.full(n, 0.37 * _STEP)])
    result = correct(binding, signature, probes, units)
    if not result.converged.all():
        return None
    values = result.values
    offset = values[0]
    matrix = (values[1 : n + 1] - offset).T / _STEP
    affine = AffineCorrection(matrix, offset)
    if np.max(np.abs(affine(probes[-1]) - values[-1])) > _CHECK * _STEP:
        return None  # the model said affine but its correction is not (a drive feature it did not declare)
    return affine
