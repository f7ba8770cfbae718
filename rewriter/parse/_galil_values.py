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

from lark import Token, Tree

from rewriter.ir import NumberLiteral, Unresolvable, UnresolvedValue, Value
from rewriter.source import Span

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


def classify(items: Sequence[Node], text: str, base: int) -> Value:
    """The value of one argument given as its flat ``expr`` items (or one node).

    ``text`` is the whole program text and ``base`` the offset the parsed
    piece started at, so spans index ``text`` directly.
    """
    span = items_span(items, base)
    written = text[span.start : span.end]
    if any(is_template(item) for item in items):
        return UnresolvedValue(written, span, Unresolvable.TEMPLATE, "template placeholder")
    if len(items) > 1:
        return UnresolvedValue(written, span, Unresolvable.EXPRESSION, "expression")
    item = items[0]
    assert isinstance(item, Tree)
    if item.data == "query":
        return UnresolvedValue(written, span, Unresolvable.QUERY, "'?' asks for the value")
    if item.data == "star":
        return UnresolvedValue(written, span, Unresolvable.OTHER, "'*' (all)")
    if item.data == "prefixed":
        return UnresolvedValue(written, span, Unresolvable.OTHER, "relation-prefixed argument")
    if item.data == "arg":
        return UnresolvedValue(written, span, Unresolvable.OTHER, "argument with a format specifier")
    return _classify_operand(item, written, span)


def _classify_operand(operand: Tree, written: str, span: Span) -> Value:
    """A lone ``operand``: ``[sign] primary``."""
    sign, primary = operand.children
    assert isinstance(primary, Tree)
    if primary.data == "number":
        if sign is not None and node_span(sign, 0).end != node_span(primary, 0).start:
            # "- 50": Galil reads it, but the sign is not part of one literal.
            return UnresolvedValue(written, span, Unresolvable.OTHER, "space between sign and digits")
        return NumberLiteral(written, span, float(written))
    reason, what = _PRIMARY_REASONS.get(primary.data, (Unresolvable.OTHER, primary.data))
    if primary.data in {"var", "stack_var"} and primary.children[-1] is not None:
        what = "array element"
    return UnresolvedValue(written, span, reason, what)
