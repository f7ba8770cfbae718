"""Classifying one Galil argument: a rewritable literal, or why it is not one.

An argument reaches here as the flat item list of a grammar ``expr``
(``operand, binop, operand, ...``) or as a lone ``query``/``star``/
``prefixed`` node. Only a lone, optionally signed decimal literal with the
sign written against the digits becomes a :class:`NumberLiteral`; anything
else is an :class:`UnresolvedValue` with the reason a reader can act on
(reference section 7, items 8, 15 and 18: flagging is the common case).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from lark import Token, Tree

from rewriter.ir import NumberLiteral, Unresolvable, UnresolvedValue, Value
from rewriter.text.source import Span

Node = Tree | Token

# Why a lone primary is not a literal, keyed by its grammar rule.
_PRIMARY_REASONS: dict[str, tuple[Unresolvable, str]] = {
    "hex": (Unresolvable.HEX, "hexadecimal literal"),
    "var": (Unresolvable.VARIABLE, "user variable"),
    "by_ref": (Unresolvable.VARIABLE, "variable passed by reference"),
    "operand_ref": (Unresolvable.OPERAND, "controller operand"),
    "axis_var": (Unresolvable.AXIS_VARIABLE, "axis variable"),
    "stack_var": (Unresolvable.STACK_VARIABLE, "subroutine stack argument"),
    "template": (Unresolvable.TEMPLATE, "template placeholder"),
    "string": (Unresolvable.OTHER, "string"),
    "func": (Unresolvable.EXPRESSION, "function call"),
    "paren": (Unresolvable.EXPRESSION, "parenthesised expression"),
    "label_ref": (Unresolvable.OTHER, "label reference"),
}

# Why a lone argument node other than an operand is not a literal.
_NODE_REASONS: dict[str, tuple[Unresolvable, str]] = {
    "query": (Unresolvable.QUERY, "'?' asks for the value"),
    "star": (Unresolvable.OTHER, "'*' (all)"),
    "prefixed": (Unresolvable.OTHER, "relation-prefixed argument"),
    "arg": (Unresolvable.OTHER, "argument with a format specifier"),
}

_NAMED_TOKENS = {"NAME", "OPERAND", "HASHNAME", "ASSIGN_HEAD"}


def node_span(node: Node, base: int) -> Span:
    """The absolute span of a token or a (non-empty) tree parsed at offset ``base``."""
    if isinstance(node, Token):
        assert node.start_pos is not None and node.end_pos is not None
        return Span(base + node.start_pos, base + node.end_pos)
    return Span(base + node.meta.start_pos, base + node.meta.end_pos)


def items_span(items: Sequence[Node], base: int) -> Span:
    """The span from the first to the last of ``items``."""
    return Span(node_span(items[0], base).start, node_span(items[-1], base).end)


def tokens(node: Node) -> Iterable[Token]:
    """Every token under ``node`` (placeholders skipped)."""
    if isinstance(node, Token):
        yield node
    elif isinstance(node, Tree):
        for child in node.children:
            if child is not None:
                yield from tokens(child)


def is_template(node: Node) -> bool:
    """True when ``node`` holds a ``${X}``, ``{{X}}`` or ``\\x\\`` macro: not DMC until expanded."""
    return any(
        tok.type == "TEMPLATE" or (tok.type in _NAMED_TOKENS and "${" in tok) for tok in tokens(node)
    )


@dataclass(frozen=True, slots=True)
class ValueForm:
    """What one argument is, apart from its digits: where it lies and why it is no literal.

    It depends only on the parse tree, so lines that share a tree (same
    shape, see ``rewriter.dialects.galil.read``) share their forms; :meth:`at` turns
    a form into the :class:`~rewriter.ir.Value` of one line's text.
    """

    start: int  # offsets in the parsed piece
    end: int
    reason: Unresolvable | None  # None: a plain decimal literal
    detail: str = ""

    def at(self, text: str, base: int) -> Value:
        """The value this form has in ``text`` for a piece parsed at offset ``base``."""
        span = Span(base + self.start, base + self.end)
        written = text[span.start : span.end]
        if self.reason is None:
            return NumberLiteral(written, span, float(written))
        return UnresolvedValue(written, span, self.reason, self.detail)


def classify(items: Sequence[Node], text: str, base: int) -> Value:
    """The value of one argument given as its flat ``expr`` items (or one node).

    ``text`` is the whole program text and ``base`` the offset the parsed
    piece started at, so spans index ``text`` directly.
    """
    return form_of(items).at(text, base)


def form_of(items: Sequence[Node]) -> ValueForm:
    """The :class:`ValueForm` of one argument given as its flat ``expr`` items (or one node)."""
    span = items_span(items, 0)
    if any(is_template(item) for item in items):
        return ValueForm(span.start, span.end, Unresolvable.TEMPLATE, "template placeholder")
    if len(items) > 1:
        return ValueForm(span.start, span.end, Unresolvable.EXPRESSION, "expression")
    item = items[0]
    assert isinstance(item, Tree)
    reason, detail = _NODE_REASONS[item.data] if item.data in _NODE_REASONS else _operand_reason(item)
    return ValueForm(span.start, span.end, reason, detail)


def _operand_reason(operand: Tree) -> tuple[Unresolvable | None, str]:
    """Why a lone ``operand`` (``[sign] primary``) is no literal; ``(None, "")`` when it is one."""
    sign, primary = operand.children
    assert isinstance(primary, Tree)
    if primary.data == "number":
        if sign is not None and node_span(sign, 0).end != node_span(primary, 0).start:
            # "- 50": Galil reads it, but the sign is not part of one literal.
            return Unresolvable.OTHER, "space between sign and digits"
        return None, ""
    reason, what = _PRIMARY_REASONS.get(primary.data, (Unresolvable.OTHER, primary.data))
    if primary.data in {"var", "stack_var"} and primary.children[-1] is not None:
        what = "array element"
    return reason, what
