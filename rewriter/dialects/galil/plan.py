"""Planning a Galil ``BG`` group: edits in the statements that set each axis.

Each robot axis the group sets keeps its literal where the program wrote it
(``PAA=``, a slot of ``PA a,b,c``, a ``PR`` on another line) and gets its
compensated value there: absolute for ``PA``, the difference of quantised
compensated positions for ``PR``. A robot axis that ``BG`` starts but no
setting of the group names, and that the identified robot must move, gets a
``PAm=`` statement added right after the group's last setting: an absolute
setting needs no base, never touches a statement another group also uses,
and reads as what it is in a diff. An axis ``BG`` does not start cannot be
added (that would change what the program moves), so it is an error.
"""

from __future__ import annotations

from decimal import Decimal
from typing import TYPE_CHECKING

import numpy as np

from rewriter.text.edits import Edit
from rewriter.errors import CompensationError
from rewriter.dialects.galil.expr import corrected_text
from rewriter.ir import NumberLiteral
from rewriter.text.numbers import format_like, quantize
from rewriter.text.source import Span
from rewriter.pipeline.track import Point

if TYPE_CHECKING:
    from rewriter.dialects.galil.track import GroupPlan
    from rewriter.pipeline.plan import Planner


def _setting_edit(value: object, written: Decimal, evaluated: int | None) -> Edit:
    """The new text of one setting: a literal rewritten, or an expression with the correction appended.

    Appending ``+d`` is exact under Galil's left-to-right evaluation: it is the
    last operation, so it adds ``d`` to whatever the expression evaluates to.
    """
    if isinstance(value, NumberLiteral):
        return Edit(value.span, value.text, format_like(float(written), value.text, integer=True))
    assert evaluated is not None  # an expression the tracker evaluated
    return Edit(value.span, value.text, corrected_text(value.text, int(written) - evaluated))


def plan_group(planner: Planner, point: Point, values: np.ndarray) -> tuple[list[Edit], tuple[Decimal, ...]]:
    """Edits of a group's settings and the added ones, and where the group leaves the robot."""
    group: GroupPlan = point.group
    edits: list[Edit] = []
    commanded: list[Decimal] = []
    added: list[str] = []
    missing: list[str] = []
    for index, value in enumerate(values):
        base = planner._base(point, index)
        quantised = quantize(value, 0)
        slot = point.given.get(index)
        if slot is not None:
            relative = index in group.relative
            written = quantised - base if relative else quantised
            planner._check_range(point.target, slot.word or slot.axis, slot.value.span.start, written)
            edits.append(_setting_edit(slot.value, written, group.expressions.get(index)))
            commanded.append((base if relative else 0) + written)
            continue
        letter = planner.binding.letters[index]
        if quantised == base and index not in group.repeats:
            commanded.append(base)
        elif index in group.started:
            added.append(f"PA{letter}={int(quantised)}")
            commanded.append(quantised)
        else:
            missing.append(letter or "?")
            commanded.append(quantised)
    if added:
        edits.append(Edit(Span(group.insert_at, group.insert_at), "", "".join(";" + a for a in added)))
    if missing:
        target = point.target
        planner.errors.append(CompensationError(
            planner.source.location(target.span.start),
            f"BG starts only some of the robot's axes, but on the identified robot axes {', '.join(missing)} "
            f"must move as well to reach the target of this move",
            f"start them with this BG (BG {''.join(planner.binding.axes)}); the rewriter adds their targets"))
    return edits, tuple(commanded)
