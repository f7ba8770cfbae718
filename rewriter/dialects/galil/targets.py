"""Galil position-carrying statements to :class:`~rewriter.ir.Target`.

The per-command rules come from the DMC-4103 command reference entries,
summarised in ``shared/reference/galil-dmc.md`` section 4:

* ``PA``/``PR``/``IP``/``DP``/``DE``/``LI``: list slot *i* is axis
  ``"ABCDEFGH"[i]``; ``LI`` keeps the absolute axis order, so
  ``LM CD; LI ,,100,200`` puts 100 on C (reference section 4, LI row).
* ``VP n0,n1``: the first and second axis of the current ``VM`` plane.
* ``CR r,θ0,Δθ``: radius (counts), start angle and sweep (degrees).
* ``CD``: increments on the ``CM`` axes in order; the ``=t`` suffix is a time,
  and an all-zero ``CD ...=0`` (or ``=-1``) ends (pauses) contour mode.
* ``PVm=p,v,t``: only ``p`` is a position; ``PVm=,,0`` leaves PVT mode.

``<o``/``>p`` after ``LI``/``VP``/``CR`` are segment speeds (reference
section 5), so the position of the last slot stops at the first top-level
``<`` or ``>``.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Sequence

from lark import Token, Tree

from rewriter.ir import (
    Event,
    EventKind,
    Item,
    ModalState,
    MotionKind,
    NumberLiteral,
    Reference,
    Role,
    Slot,
    Target,
    Unresolvable,
    UnresolvedValue,
    Value,
)
from rewriter.dialects.galil.values import Node, ValueForm, classify, form_of, node_span, tokens
from rewriter.text.source import SourceText, Span

#: Mnemonics whose numbers are positions (or CR's radius and angles).
POSITION_COMMANDS = frozenset({"PA", "PR", "IP", "LI", "VP", "CR", "DP", "DE", "PV", "CD"})

_KIND: dict[str, tuple[MotionKind, Reference]] = {
    "PA": (MotionKind.INDEPENDENT, Reference.ABSOLUTE),
    "PR": (MotionKind.INDEPENDENT, Reference.RELATIVE),
    "IP": (MotionKind.INDEPENDENT, Reference.RELATIVE),
    "LI": (MotionKind.SEGMENT, Reference.RELATIVE),
    "VP": (MotionKind.VECTOR, Reference.SEQUENCE),
    "CR": (MotionKind.CIRCLE, Reference.RELATIVE),
    "DP": (MotionKind.DEFINE, Reference.ABSOLUTE),
    "DE": (MotionKind.DEFINE, Reference.ABSOLUTE),
    "PV": (MotionKind.PVT, Reference.RELATIVE),
    "CD": (MotionKind.CONTOUR, Reference.RELATIVE),
}
_AXES = "ABCDEFGH"
# X, Y, Z, W "may be used interchangeably" with A, B, C, D (DMC-1700 manual ch. 5).
_ALIASES = {"X": "A", "Y": "B", "Z": "C", "W": "D"}
_VIRTUAL = "MN"  # VM/PA virtual axes (DMC-4103 VM, PA entries)
_CR_ROLES = (Role.RADIUS, Role.START_ANGLE, Role.SWEEP)
_SEGMENT_SPEED = {"<", ">"}
_NO_AXIS_FORM = {"VP", "CR"}  # no "VPA=" form in the command reference
_AXIS_VARIABLE = re.compile(r"~[a-h]")
_TEMPLATE_AXIS = re.compile(r"\$\{[^}]*\}")
#: A list statement's written slots as (index, form), and whether a ``<``/``>``/``=`` suffix was cut.
ListForms = tuple[tuple[tuple[int, ValueForm], ...], bool]


def canonical_axis(letter: str) -> str | None:
    """``A``..``H`` (``X``/``Y``/``Z``/``W`` mapped to ``A``..``D``), ``M``/``N``, else ``None``."""
    letter = _ALIASES.get(letter, letter)
    return letter if len(letter) == 1 and letter in _AXES + _VIRTUAL else None


def axis_suffix(suffix: str) -> str | None:
    """The axis a per-axis head names (``PAX`` → ``A``), kept as written when it is
    ``~a``, ``*`` or a ``${X}`` template, or ``None`` when ``suffix`` is no axis."""
    axis = canonical_axis(suffix)
    if axis is not None:
        return axis
    if suffix == "*" or _AXIS_VARIABLE.fullmatch(suffix) or _TEMPLATE_AXIS.fullmatch(suffix):
        return suffix
    return None


def parse_axes(args: Sequence[Tree | None], text: str, base: int) -> tuple[str, ...]:
    """The axes an ``LM``/``VM``/``CM`` mask names, in order (``VM XY`` → ``("A", "B")``).

    ``~a`` axis variables and anything else that is not an axis letter are kept
    as written, so a later slot mapped to them is reported as unresolvable.
    """
    axes: list[str] = []
    for arg in args:
        if arg is None:
            continue
        span = node_span(arg, base)
        written = text[span.start : span.end].strip()
        for part in re.findall(r"~[a-h]|\$\{[^}]*\}|.", written):
            if not part.isspace():
                axes.append(canonical_axis(part) or part)
    return tuple(axes)


class TargetBuilder:
    """Builds targets, tracking the ``LM``/``VM``/``CM`` axes in file order."""

    def __init__(self, source: SourceText) -> None:
        self.source = source
        self.text = source.text
        self.mode_axes: dict[str, tuple[str, ...]] = {}
        self.last_axes: tuple[str, ...] = ()

    def set_axes(self, mnemonic: str, axes: tuple[str, ...]) -> None:
        """Record the axes of an ``LM``, ``VM`` or ``CM`` statement."""
        self.mode_axes[mnemonic] = axes
        self.last_axes = axes

    def from_list(
        self,
        mnemonic: str,
        head: Token,
        span: Span,
        forms: ListForms,
        base: int,
        terminator: bool = False,
    ) -> Item:
        """A list-form statement: ``PA 1000,,-50``, ``VP 1,2<5``, ``CD 1,2=3``.

        ``forms`` are the statement's :func:`list_forms`; ``terminator`` says a
        ``CD`` already had its ``=t`` suffix (``CD =0``).
        """
        slot_forms, suffix_seen = forms
        values = [(index, form.at(self.text, base)) for index, form in slot_forms]
        if mnemonic == "CD" and (suffix_seen or terminator) and all(_is_zero(value) for _, value in values):
            # "CD 0,0=0" ends contour mode, "CD 0,0=-1" pauses it (DMC-4103 CD).
            return self._event(head, span, base, "CD")
        slots = [self._list_slot(mnemonic, index, value) for index, value in values]
        return self._target(mnemonic, head, span, base, slots)

    def from_axis_form(
        self,
        mnemonic: str,
        suffix: str,
        head: Token,
        span: Span,
        args: Sequence[Tree | None],
        base: int,
    ) -> Item:
        """A per-axis statement: ``PAX=1000``, ``PVA=p,v,t``, ``PR~a=5``."""
        first = args[0] if args else None
        items = _core_items(first) if first is not None else []
        if mnemonic in _NO_AXIS_FORM or not items:
            # "PVA=,,0" leaves PVT mode; "PAA=" alone, "VPA=..." are no targets.
            return self._event(head, span, base, mnemonic)
        axis = axis_suffix(suffix) or suffix
        value = _axis_value(axis, classify(items, self.text, base))
        slot = Slot(axis, Role.POSITION, value, None, str(head))
        return self._target(mnemonic, head, span, base, [slot])

    # ---- helpers --------------------------------------------------------------

    def _list_slot(self, mnemonic: str, index: int, value: Value) -> Slot:
        if mnemonic == "CR":
            if index < len(_CR_ROLES):
                role = _CR_ROLES[index]
                return Slot(role.value, role, value, index, mnemonic)
            return Slot("", Role.POSITION, _no_axis(value, "CR takes three numbers"), index, mnemonic)
        axis, why = self._list_axis(mnemonic, index)
        if axis is None:
            return Slot("", Role.POSITION, _no_axis(value, why), index, mnemonic)
        return Slot(axis, Role.POSITION, _axis_value(axis, value), index, mnemonic)

    def _list_axis(self, mnemonic: str, index: int) -> tuple[str | None, str]:
        """The axis of list slot ``index``, or ``None`` and why there is none."""
        if mnemonic in ("VP", "CD"):
            mode = "VM" if mnemonic == "VP" else "CM"
            axes = self.mode_axes.get(mode)
            if axes is None:
                return None, f"no {mode} before this {mnemonic}: its axes are unknown"
            limit = min(2, len(axes)) if mnemonic == "VP" else len(axes)
            if index >= limit:
                return None, f"slot {index + 1} is beyond the {mode} axes {''.join(axes)}"
            return axes[index], ""
        if mnemonic == "PV":
            return None, "PV takes one axis: write PVA=p,v,t"
        if index >= len(_AXES):
            return None, f"slot {index + 1} has no axis"
        return _AXES[index], ""

    def _target(
        self, mnemonic: str, head: Token, span: Span, base: int, slots: list[Slot]
    ) -> Target:
        line, column = self.source.line_col(base + (head.start_pos or 0))
        kind, reference = _KIND[mnemonic]
        return Target(line, column, span, mnemonic, kind, reference, tuple(slots), _modal(self.last_axes))

    def _event(self, head: Token, span: Span, base: int, command: str) -> Event:
        line, column = self.source.line_col(base + (head.start_pos or 0))
        text = self.text[span.start : span.end]
        return Event(line, column, span, EventKind.MODE, command, text)


@functools.lru_cache(maxsize=256)
def _modal(axes: tuple[str, ...]) -> ModalState:
    """The modal state of a Galil target (frozen: one per set of LM/VM/CM axes serves every target)."""
    return ModalState(units="counts", motion_axes=axes)


def list_forms(mnemonic: str, args: Sequence[Tree | None]) -> ListForms:
    """The forms of the written slots of a list statement, and whether a suffix was cut.

    Text-independent (see :class:`ValueForm`), so the extractor computes it
    once per shared parse tree.
    """
    forms: list[tuple[int, ValueForm]] = []
    suffix_seen = False
    for index, arg in enumerate(args):
        if arg is None:
            continue
        items, suffix = _position_items(mnemonic, arg)
        suffix_seen = suffix_seen or suffix
        if items:
            forms.append((index, form_of(items)))
    return tuple(forms), suffix_seen


_STOPS = {"=": {"CD"}, "<": {"LI", "VP", "CR"}, ">": {"LI", "VP", "CR"}}


def _position_items(mnemonic: str, arg: Tree) -> tuple[list[Node], bool]:
    """The items of ``arg`` that are the position, and whether a suffix was cut."""
    items = _core_items(arg)
    for at, item in enumerate(items):
        op = _operator(item)
        if op is not None and mnemonic in _STOPS.get(op, ()):
            return items[:at], True
    if len(items) == 1 and isinstance(items[0], Tree) and items[0].data == "prefixed":
        op = _operator(items[0].children[0])
        if op is not None and mnemonic in _STOPS.get(op, ()):
            return [], True  # "CD =0", "VP <5": only the suffix is written
    return items, False


def _core_items(arg: Tree) -> list[Node]:
    """The flat items of an ``arg`` (format specifiers dropped), or ``[]`` for none."""
    cores = [child for child in arg.children if isinstance(child, Tree)]
    if not cores:
        return []
    core = cores[0]
    if any(isinstance(child, Token) for child in arg.children):
        # "{F4.2}" around a position: only MG formats numbers like that.
        return [arg]
    return list(core.children) if core.data == "expr" else [core]


def _operator(node: Node) -> str | None:
    """The operator text of a ``binop``/``relop`` node, else ``None``."""
    if isinstance(node, Tree) and node.data in ("binop", "relop"):
        return next(iter(tokens(node))).value
    return None


def _is_zero(value: Value) -> bool:
    return isinstance(value, NumberLiteral) and value.value == 0


def _axis_value(axis: str, value: Value) -> Value:
    """``value``, made unresolvable when ``axis`` is known only at run time."""
    problem = _axis_problem(axis)
    if problem is None:
        return value
    reason, why = problem
    if isinstance(value, UnresolvedValue):
        why = f"{why}; value: {value.detail}"
    return UnresolvedValue(value.text, value.span, reason, why)


@functools.cache  # a program names a handful of axes, once per slot
def _axis_problem(axis: str) -> tuple[Unresolvable, str] | None:
    """Why a slot on ``axis`` cannot be compensated, or ``None`` for a plain axis."""
    if _AXIS_VARIABLE.fullmatch(axis):
        return Unresolvable.AXIS_VARIABLE, f"axis {axis} is chosen at run time"
    if "${" in axis or "{{" in axis:
        return Unresolvable.TEMPLATE, f"axis {axis} is a template placeholder"
    if axis == "*":
        return Unresolvable.OTHER, "'*' applies the value to every axis"
    if canonical_axis(axis) is None:
        return Unresolvable.OTHER, f"{axis!r} is not an axis"
    return None


def _no_axis(value: Value, why: str) -> Value:
    detail = why if isinstance(value, NumberLiteral) else f"{why}; value: {value.detail}"
    reason = value.reason if isinstance(value, UnresolvedValue) else Unresolvable.OTHER
    return UnresolvedValue(value.text, value.span, reason, detail)
