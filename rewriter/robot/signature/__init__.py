"""Robot signatures: load, validate, hold as immutable SI data, hash.

A signature file (TOML, schema ``rewriter-signature/1``) says what
calibration found out about one physical robot: nominal and identified
geometry, its drives' leads, lead errors and error tables, and how G-code
words map onto it. :func:`load_signature` validates it and converts units
once; every problem is a :class:`~rewriter.errors.SignatureError` naming the
file and the key.
"""

from __future__ import annotations

from rewriter.robot.drive import Actuator
from rewriter.robot.signature._schema import ANGLE_UNITS, LENGTH_UNITS, SCHEMA, load_signature, parse_signature
from rewriter.robot.signature._types import GcodeMapping, ParameterCovariance, Signature

__all__ = [
    "ANGLE_UNITS",
    "LENGTH_UNITS",
    "SCHEMA",
    "Actuator",
    "GcodeMapping",
    "ParameterCovariance",
    "Signature",
    "load_signature",
    "parse_signature",
]
