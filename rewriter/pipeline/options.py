"""How to rewrite: the policies a user chooses, as types.

The command line parses its flags straight into these (``type=Unresolved``), so the pipeline never compares
strings.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

#: Galil controllers take at most 80 characters a line (DMC-40x0/41x3; error 60 otherwise).
GALIL_LINE_LENGTH = 80
#: The default largest deviation of a rewritten path from the intended one: 5 µm, below the
#: repeatability of the machines the papers measure (PreXYT: 30 µm multidirectional, §4).
DEFAULT_MAX_DEVIATION = 5e-6


class Unresolved(StrEnum):
    """What a target whose position cannot be known offline does to its program (``--unresolved``)."""

    ERROR = "error"  # the program fails, with the target's place and reason
    WARN = "warn"  # the target runs as written, with a warning; the rest is compensated


class ArcMode(StrEnum):
    """What becomes of G-code arcs (``--arcs``)."""

    KEEP = "keep"  # arcs stay arcs where the corrected arc stays within the deviation bound
    LINEARIZE = "linearize"  # every arc becomes chords on the intended arc


@dataclass(frozen=True)
class RewriteOptions:
    """How to rewrite: policy for unresolved targets, force, undo, controller limits."""

    unresolved: Unresolved = Unresolved.ERROR
    force: bool = False
    undo: bool = False
    line_length: int = GALIL_LINE_LENGTH
    max_deviation: float | None = DEFAULT_MAX_DEVIATION  # SI; None: end points only, no splitting
    arcs: ArcMode = ArcMode.KEEP
    identity_shortcut: bool = True  # an identity signature returns the program untouched, never an error
    report: bool = False  # predict landing errors and path deviations per target (--report, simulate)
    start: tuple[tuple[str, float], ...] = ()  # --start: G-code words and values where the machine starts
    mark: bool = True  # False: no provenance marker (the head of a program the streaming lane goes on with)
