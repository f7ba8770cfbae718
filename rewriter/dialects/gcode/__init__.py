"""G-code (RS274/NGC, LinuxCNC, Marlin, GRBL): reading (grammar, blocks, modal groups), the offline
evaluator (parameters, expressions, O-words) and work offsets."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rewriter.ir import ModalState, Program
    from rewriter.text.source import SourceText

EXTENSIONS = (".nc", ".ngc", ".gcode", ".tap", ".cnc")


def parse(source: SourceText, modal: ModalState | None = None) -> Program:
    """The program's blocks, evaluated parameters and O-word flow as the :mod:`rewriter.ir` model
    (``modal``: the state before its first line, for a part of a program)."""
    from rewriter.dialects.gcode.read import parse_gcode  # the grammar loads only for a G-code program

    return parse_gcode(source, modal=modal)
