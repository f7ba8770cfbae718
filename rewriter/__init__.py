"""rewriter: compensate robot and CNC programs for a calibrated robot's signature.

The pipeline: a lark grammar parses the program (:mod:`rewriter.dialects`) into
a dialect-neutral model of motion targets (:mod:`rewriter.ir`); the
signature's kinematics compute compensated commands; the edits are spliced
into the original text (:mod:`rewriter.text.edits`) so that every other byte comes
back unchanged.

The public API, for use from Python::

    from rewriter import Dialect, RewriteOptions, SourceText, load_signature, rewrite_text

    signature = load_signature("signatures/prexyt-ets.toml")
    result = rewrite_text(SourceText.from_bytes(data, "pick.ngc"), Dialect.GCODE, signature)
    result.text, result.warnings, result.targets

Errors are :class:`RewriterError` subclasses (``rewriter.errors``), each with its ``exit_code``. The names
load on first use, so ``import rewriter`` costs nothing the command line does not need.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

#: Public name -> the module it lives in.
_API = {
    "rewrite_text": "rewriter.pipeline.rewrite",
    "RewriteResult": "rewriter.pipeline.rewrite",
    "RewriteOptions": "rewriter.pipeline.options",
    "Unresolved": "rewriter.pipeline.options",
    "ArcMode": "rewriter.pipeline.options",
    "load_signature": "rewriter.robot.signature",
    "parse_signature": "rewriter.robot.signature",
    "Signature": "rewriter.robot.signature",
    "parse_program": "rewriter.dialects",
    "dialect_for_path": "rewriter.dialects",
    "Dialect": "rewriter.ir",
    "SourceText": "rewriter.text.source",
    "RewriterError": "rewriter.errors",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str) -> Any:
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'rewriter' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
