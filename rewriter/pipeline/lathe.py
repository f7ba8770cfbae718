"""LinuxCNC's lathe cycles G70, G71, G72 (and G71.1 G71.2 G72.1 G72.2): what of them is compensated.

A cycle ``G71 Q100 X15 Z3 D1 I0.5 R0.3`` rapids to its start point (its X
Z, or where the machine is), reads the lines of subroutine ``o100`` as a
contour of straight and circular segments in X and Z starting there, and
cuts passes the controller works out from that contour, its stock
allowance and depth of cut; G70 follows the contour itself, its last pass
at distance E from it (interp_g7x.cc ``convert_g7x``, ``do_g70``,
``do_g71``).

The rewriter compensates the start point as a rapid and the contour's
lines as the path the tool finishes on: the controller then lays its
passes along the corrected contour, and the finishing pass lands where the
CAD contour is. Nothing else of a pass is a number in the program, so
roughing passes inside the stock are not corrected beyond the contour
they follow; a pass at distance d from the contour is the corrected
contour's offset, which differs from the offset's correction by the
correction's gradient times d. Where a cycle ends is the controller's own
geometry, so X and Z are unknown after it until a line states them.

The flow's runner (rewriter.dialects.gcode.flow) reads the contour lines
after the cycle's line, between two ``PROFILE`` events; what LinuxCNC reads
differently from an ordinary run of those lines is refused here, by name.
"""

from __future__ import annotations

from dataclasses import dataclass

from rewriter.ir import MotionKind, Reference, Role, Target
from rewriter.pipeline.binding import Binding

#: What a contour line may be: LinuxCNC takes G0 and G1 as straight segments, G2 and G3 as arcs.
CONTOUR_KINDS = (MotionKind.RAPID, MotionKind.LINEAR, MotionKind.ARC_CW, MotionKind.ARC_CCW)


@dataclass
class Cycle:
    """A lathe cycle whose contour is being read, and why it is refused ('' when it is compensated)."""

    command: str
    line: int
    column: int
    refused: str = ""

    @property
    def where(self) -> str:
        return f"the {self.command} at {self.line}:{self.column}"


def cycle_refusal(target: Target, binding: Binding) -> str:
    """Why the cycle's own line is not compensated, or ''."""
    if binding.index("X") is None or binding.index("Z") is None:
        return "a lathe cycle moves X and Z, which are not both axes of the robot's signature"
    if target.reference is not Reference.ABSOLUTE:
        return f"LinuxCNC runs {target.command} only in absolute distance mode (G90)"
    if target.modal.cutter is not None and not target.command.startswith("G70"):
        return f"LinuxCNC refuses {target.command} with cutter compensation ({target.modal.cutter}) on"
    return _other_axes(target, binding, "cycle's line")


def contour_refusal(target: Target, binding: Binding, cycle: Cycle) -> str:
    """Why a line of the cycle's contour is not compensated, or ''."""
    if cycle.refused:
        return f"a line of the contour of {cycle.where}, which is not compensated ({cycle.refused})"
    if target.kind not in CONTOUR_KINDS:
        return (f"a {target.kind.value} in the contour of {cycle.where}, which reads only G0 G1 G2 G3 lines (a line "
                "without a motion code is in the cycle's)")
    if target.reference is not Reference.ABSOLUTE:
        return f"{cycle.where} reads its contour's numbers as absolute, unlike this line in G91"
    if target.kind in (MotionKind.ARC_CW, MotionKind.ARC_CCW):
        if target.modal.plane != "ZX":
            return f"{cycle.where} reads arcs in X and Z (I K), but this one is in the {target.modal.plane} plane"
        radius = [s for s in target.slots if s.role is Role.RADIUS and s.resolved and s.value.value < 0]
        if radius:  # interp_g7x.cc squares R: the larger arc an R-word names elsewhere is its smaller one here
            return f"{cycle.where} reads a negative R as the smaller arc, unlike an arc outside a lathe cycle"
    return _other_axes(target, binding, "contour line")


def _other_axes(target: Target, binding: Binding, what: str) -> str:
    """A robot axis word other than X and Z: the cycle does not read it."""
    others = [s.word or s.axis for s in target.positions()
              if binding.index(s.axis) is not None and s.axis.upper() not in ("X", "Z")]
    return f"a lathe cycle reads only X and Z, not the {others[0]} word of this {what}" if others else ""
