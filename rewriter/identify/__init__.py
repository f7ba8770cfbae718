"""From measurements to a signature, with its uncertainty (``rewriter identify``, ``rewriter accuracy``).

* :func:`identify` fits a start signature's geometric parameters and lead
  errors to measured poses (least squares, identifiability first), with the
  parameters' covariance; :mod:`._output` writes the signature and report.
* :func:`landing_covariance` propagates a signature's ``[uncertainty]`` to
  the landing of every rewritten target.
* :mod:`.accuracy` computes ISO 9283 pose accuracy and repeatability.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Where each public name lives. They load on first use (PEP 562): the fit needs scipy.optimize, half a
#: second of import that a rewrite, which only reads ``[uncertainty]``, should not pay.
_HOMES = {
    **dict.fromkeys(("IDENTIFIABLE_TOL", "Dependency", "Fit", "IdentificationError", "Problem", "identify"), "_fit"),
    **dict.fromkeys(("measurement_columns", "problem_from_file", "problem_from_table"), "_load"),
    **dict.fromkeys(("MEASURED_PREFIX", "MeasurementError", "read_table"), "_measurements"),
    "ParameterSpace": "_parameters",
}


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{home}"), name)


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
