"""Galil DMC: reading (grammar, statements, values), BG motion groups, control flow, controller arithmetic,
and the Galil rules of tracking (``track.py``) and planning (``plan.py``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rewriter.ir import Program
    from rewriter.text.source import SourceText

EXTENSIONS = (".dmc", ".gal", ".gmc")


def parse(source: SourceText) -> Program:
    """The program's statements and BG groups as the :mod:`rewriter.ir` model."""
    from rewriter.dialects.galil.read import parse_galil  # the grammar loads only for a Galil program

    return parse_galil(source)
