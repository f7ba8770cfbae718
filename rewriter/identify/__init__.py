"""From measurements to a signature, with its uncertainty (``rewriter identify``, ``rewriter accuracy``).

* :func:`identify` fits a start signature's geometric parameters and lead
  errors to measured poses (least squares, identifiability first), with the
  parameters' covariance; :mod:`._output` writes the signature and report.
* :func:`landing_covariance` propagates a signature's ``[uncertainty]`` to
  the landing of every rewritten target.
* :mod:`.accuracy` computes ISO 9283 pose accuracy and repeatability.
"""

from __future__ import annotations

from rewriter.identify._fit import IDENTIFIABLE_TOL, Dependency, Fit, IdentificationError, Problem, identify
from rewriter.identify._load import measurement_columns, problem_from_file, problem_from_table
from rewriter.identify._measurements import MEASURED_PREFIX, MeasurementError, read_table
from rewriter.identify._parameters import ParameterSpace

__all__ = [
    "IDENTIFIABLE_TOL",
    "MEASURED_PREFIX",
    "Dependency",
    "Fit",
    "IdentificationError",
    "MeasurementError",
    "ParameterSpace",
    "Problem",
    "identify",
    "measurement_columns",
    "problem_from_file",
    "problem_from_table",
    "read_table",
]
