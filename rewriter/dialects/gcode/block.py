"""G-code lines to :class:`Block`: the lark grammar, and a fast path for plain lines.

A :class:`Block` is one line's words with their values and byte offsets,
before any modal meaning is given to them. Two readers produce it:

* :func:`lark_block` parses the line with ``grammars/gcode.lark`` (LALR) and
  reads the tree; it handles everything the grammar does.
* :func:`fast_block` reads a *plain* line (letter+number words, comments,
  blanks, an optional ``/`` and leading ``N``) with one regular expression,
  an order of magnitude faster. Most CAM lines are plain.

:class:`BlockReader` chooses: a plain line's *shape* (its letters, and the
code numbers of its G and M words) is parsed with lark the first time it is
seen, and the fast reader is trusted for that shape only when both readers
agree on that line. Lines that are not plain always go to lark. The test
suite checks the two readers agree on the corpus and on generated lines.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import Enum

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedInput

from rewriter.ir import Computed, NumberLiteral, Unresolvable, UnresolvedValue, Value
from rewriter.dialects.grammar import lark_parser
from rewriter.text.source import Span

GRAMMAR = "gcode.lark"


class BlockKind(str, Enum):
    """What sort of line a block is."""

    WORDS = "words"  # words and parameter settings (possibly none)
    OWORD = "oword"  # an O-code statement
    MESSAGE = "message"  # Marlin M117/M118 free text
    JOG = "jog"  # Grbl $J=
    SETTING = "setting"  # Grbl $ command or setting
    PERCENT = "percent"  # % program delimiter
    KLIPPER = "klipper"  # a Klipper extended command or macro; its name (upper-cased) is the setting


@dataclass(slots=True)
class Word:
    """One word: its letter (upper-cased), where the letter is, and its value.

    A plain number is kept as its text and offset (``text``, ``start``) and
    becomes a :class:`NumberLiteral` only when asked for: most words (F, S,
    G, M) never need one, and building it is the costly part of reading.
    Any other value is the :class:`UnresolvedValue` in ``unresolved``, and
    its tree is ``expr``; once the evaluator knows its value (executing the
    line), that is ``computed``.
    """

    letter: str
    offset: int
    written: str
    text: str
    start: int
    unresolved: UnresolvedValue | None = None
    expr: Tree | None = None
    computed: Computed | None = None

    @property
    def value(self) -> Value:
        """The word's value: a literal, a computed value, or why it is neither."""
        if self.computed is not None:
            return self.computed
        if self.unresolved is not None:
            return self.unresolved
        return number_literal(self.text, self.start)

    def evaluated(self, value: Value) -> Word:
        """This word with the value the evaluator gave it: computed, or unresolved with the machine's reason
        (built directly: ``dataclasses.replace`` was a sixth of a parametric program's reading)."""
        computed, unresolved = (value, None) if isinstance(value, Computed) else (None, value)
        return Word(self.letter, self.offset, self.written, self.text, self.start, unresolved, self.expr, computed)

    @property
    def number(self) -> float | None:
        """The value of a plain number or a computed one, or ``None``."""
        if self.computed is not None:
            return self.computed.value
        return (
            None if self.unresolved is not None else float(self.text.translate(_BLANKS))
        )


@dataclass(slots=True)
class Block:
    """One line, read but not yet interpreted.

    ``oword`` is ``(name, keyword)`` for an O-code line (name lower-cased,
    as LinuxCNC folds case; keyword ``""`` for a bare program number), and
    ``first`` is the offset of the first token (the line start if none).
    ``assigns`` are the line's parameter settings (each the ``assignment``
    tree) and ``oword_args`` the bracketed expressions after an O-word, for
    the evaluator; tree positions are relative to the line start.
    """

    kind: BlockKind
    span: Span
    first: int
    words: tuple[Word, ...] = ()
    block_delete: bool = False
    line_number: NumberLiteral | None = None
    checksum: bool = False
    assignments: int = 0
    oword: tuple[str, str] | None = None
    setting: str = ""
    assigns: tuple[Tree, ...] = ()
    oword_args: tuple[Tree | Token, ...] = ()
    #: Axes the line leaves out whose last word was an expression: that expression, evaluated now (flow.py).
    carried: tuple[tuple[str, Computed], ...] = ()
    #: Letters written without a value (Marlin's ``G28 X Y``), upper-cased, with their offsets.
    flags: tuple[tuple[str, int], ...] = ()
    #: A computed O-number (``o[150+50] call``): its expression, for the runner; ``oword`` names it as written.
    oword_number: Tree | Token | None = None

    def run(self, words: tuple[Word, ...], carried: tuple[tuple[str, Computed], ...]) -> Block:
        """This line as one run of it executes: its words evaluated, and what it carries."""
        return Block(self.kind, self.span, self.first, words, self.block_delete, self.line_number, self.checksum,
                     self.assignments, self.oword, self.setting, self.assigns, self.oword_args, carried,
                     self.flags, self.oword_number)


class LineSyntaxError(Exception):
    """A line the grammar cannot read; ``offset`` is where reading stopped."""

    def __init__(self, offset: int, message: str) -> None:
        super().__init__(message)
        self.offset = offset
        self.message = message


_BLANKS = str.maketrans("", "", " \t")


def number_literal(text: str, start: int) -> NumberLiteral:
    """The literal ``text`` at ``start``; the value is read as LinuxCNC does, blanks removed."""
    return NumberLiteral(
        text, Span(start, start + len(text)), float(text.translate(_BLANKS))
    )


def build_parser(strict: bool = False) -> Lark:
    """The cached LALR parser for one G-code line, with positions on every node."""
    return lark_parser(GRAMMAR, strict=strict, propagate_positions=True)


# --- the lark reader -------------------------------------------------------------


def lark_block(text: str, span: Span) -> Block:
    """Parse ``text[span]`` with the grammar; :class:`LineSyntaxError` if it cannot."""
    line = text[span.start : span.end]
    try:
        tree = build_parser().parse(line)
    except UnexpectedInput as error:
        pos = _error_position(line, error)
        raise LineSyntaxError(span.start + pos, _describe(line, pos)) from None
    return _TreeReader(line, span.start).start(tree.children[0], span)


def _error_position(line: str, error: UnexpectedInput) -> int:
    token = getattr(error, "token", None)
    if token is not None and token.type == "$END" or error.pos_in_stream is None:
        return len(line)
    return error.pos_in_stream


def _describe(line: str, pos: int) -> str:
    # The character where reading stopped says more than lark's token
    # names, which come from the root lexer and can swallow the rest of the line.
    if pos >= len(line):
        return "unexpected end of line"
    return f"unexpected {line[pos]!r}"


class _TreeReader:
    """Reads one line's tree into a :class:`Block`; offsets become file offsets."""

    def __init__(self, line: str, base: int) -> None:
        self.line = line
        self.base = base

    def start(self, node: Tree | Token, span: Span) -> Block:
        if isinstance(node, Token):
            kind = BlockKind.PERCENT if node.type == "PERCENT" else BlockKind.SETTING
            setting = str(node) if kind is BlockKind.SETTING else ""
            return Block(kind, span, self.base + node.start_pos, setting=setting)
        if node.data == "jog":
            words = tuple(self.word(c) for c in node.children[1:] if c.data == "word")
            flags = tuple(self.flag(c) for c in node.children[1:] if c.data == "flag")
            return Block(
                BlockKind.JOG, span, self.base + node.children[0].start_pos, words, flags=flags
            )
        return self.block(node, span)

    def block(self, node: Tree, span: Span) -> Block:
        fields: dict[str, object] = {"kind": BlockKind.WORDS}
        words: list[Word] = []
        flags: list[tuple[str, int]] = []
        assigns: list[Tree] = []
        for child in node.children:
            if isinstance(child, Token):
                if child.type == "SLASH":
                    fields["block_delete"] = True
                elif child.type == "LINENO":
                    fields["line_number"] = self.lineno(child)
                elif child.type == "CHECKSUM":
                    fields["checksum"] = True
            elif child.data == "word":
                words.append(self.word(child))
            elif child.data == "flag":
                flags.append(self.flag(child))
            elif child.data == "assignment":
                assigns.append(child)
            elif child.data == "oword":
                fields["kind"] = BlockKind.OWORD
                fields["oword"] = self.oword(child)
                fields["oword_args"] = tuple(
                    c for c in child.children[2:]
                    if not (isinstance(c, Token) and c.type in ("LSQB", "RSQB"))
                )
            elif child.data == "oword_indirect":
                fields["kind"] = BlockKind.OWORD
                fields["oword"], fields["oword_number"], fields["oword_args"] = self.oword_indirect(child)
            elif child.data == "message":
                fields["kind"] = BlockKind.MESSAGE
            elif child.data == "klipper":
                fields["kind"] = BlockKind.KLIPPER
                fields["setting"] = str(child.children[0]).upper()
        first = self.base + node.meta.start_pos if node.children else span.start
        return Block(
            span=span,
            first=first,
            words=tuple(words),
            flags=tuple(flags),
            assignments=len(assigns),
            assigns=tuple(assigns),
            **fields,
        )  # type: ignore[arg-type]

    def lineno(self, token: Token) -> NumberLiteral:
        # The literal is the digits after N (and any blanks between).
        digits = re.search(r"[\d.]", str(token))
        assert digits is not None
        return number_literal(
            str(token)[digits.start() :], self.base + token.start_pos + digits.start()
        )

    def word(self, node: Tree) -> Word:
        letter, value = node.children
        if isinstance(value, Token):  # Prusa's text or version argument: a value, never a number
            start = self.base + value.start_pos
            unresolved = UnresolvedValue(str(value), Span(start, start + len(value)), Unresolvable.OTHER,
                                         "text, not a number" if value.type == "TEXT" else "a version, not a number")
            return Word(str(letter).upper(), self.base + letter.start_pos, str(letter), str(value), start,
                        unresolved)
        start, end = value.meta.start_pos, value.meta.end_pos
        text = self.line[start:end]
        plain = value.data == "number"
        unresolved = None if plain else self.unresolved(value, text)
        return Word(
            str(letter).upper(),
            self.base + letter.start_pos,
            str(letter),
            text,
            self.base + start,
            unresolved,
            None if plain else value,
        )

    def flag(self, node: Tree) -> tuple[str, int]:
        (letter,) = node.children
        return str(letter).upper(), self.base + letter.start_pos

    def unresolved(self, node: Tree, text: str) -> UnresolvedValue:
        start = self.base + node.meta.start_pos
        span = Span(start, start + len(text))
        if node.data == "param":
            return UnresolvedValue(text, span, Unresolvable.PARAMETER)
        if node.data == "signed" and _is_param(node.children[1]):
            return UnresolvedValue(
                text, span, Unresolvable.PARAMETER, "negated parameter"
            )
        detail = "function" if node.data == "func" else "expression"
        return UnresolvedValue(text, span, Unresolvable.EXPRESSION, detail)

    def oword_indirect(self, node: Tree) -> tuple[tuple[str, str], Tree | Token, tuple[Tree | Token, ...]]:
        """``o[150+50] call [1]``: (its number as written, keyword), the number's expression, the arguments."""
        keyword_at = next(i for i, c in enumerate(node.children) if isinstance(c, Token) and c.type == "O_KEYWORD")
        number = [c for c in node.children[1:keyword_at] if not (isinstance(c, Token) and c.type in ("LSQB", "RSQB"))]
        first, last = node.children[1], node.children[keyword_at - 1]
        start = first.start_pos if isinstance(first, Token) else first.meta.start_pos
        end = last.end_pos if isinstance(last, Token) else last.meta.end_pos
        arguments = tuple(c for c in node.children[keyword_at + 1:]
                          if not (isinstance(c, Token) and c.type in ("LSQB", "RSQB")))
        written = self.line[start:end].translate(_BLANKS).lower()
        return (written, str(node.children[keyword_at]).lower()), number[0], arguments

    def oword(self, node: Tree) -> tuple[str, str]:
        name = str(node.children[0])[1:].translate(_BLANKS).lower()
        if name.isdigit():
            name = str(int(name))  # a number, as LinuxCNC reads it: O0100 and O100 are one O-word
        keyword = str(node.children[1]).lower() if len(node.children) > 1 else ""
        return name, keyword


def _is_param(node: Tree | Token) -> bool:
    return isinstance(node, Tree) and node.data == "param"


# --- the fast reader -------------------------------------------------------------

# A plain line: blanks, ( ) and ; comments, and words whose value is a
# number written without blanks inside it. O (O-codes), @ ^ (polar), #, [,
# $, %, * and numbers with inner blanks all go to the grammar instead.
_PLAIN_TOKEN = re.compile(
    r"(?P<ws>[ \t]+)"
    r"|(?P<comment>\([^()\r\n]*\)|;[^\r\n]*)"
    r"|(?P<letter>[a-np-zA-NP-Z])[ \t]*(?P<number>[+-]?(?:\d+\.?\d*|\.\d+))(?![ \t]*[\d.])"
    r"|(?P<other>.)"
)
_BLOCK_DELETE = re.compile(r"[ \t]*/")
_MAX_SHAPES = 20_000
_MESSAGE = re.compile(r"m[ \t]*11[78]", re.IGNORECASE)


def fast_block(text: str, span: Span) -> Block | None:
    """Read a plain line without lark, or ``None`` when the line is not plain."""
    pos = span.start
    block_delete = False
    match = _BLOCK_DELETE.match(text, pos, span.end)
    if match:
        block_delete, pos = True, match.end()
    words: list[Word] = []
    line_number: NumberLiteral | None = None
    first = -1
    for token in _PLAIN_TOKEN.finditer(text, pos, span.end):
        group = token.lastgroup
        if group == "ws" or group == "comment":
            continue
        if group == "other":
            return None
        letter = token.group("letter")
        if first < 0:
            first = token.start()
        if letter in "nN":
            if words or line_number is not None:
                return None  # N after the first word: let the grammar report it
            line_number = number_literal(token.group("number"), token.start("number"))
            continue
        words.append(
            Word(
                letter.upper(),
                token.start(),
                letter,
                token.group("number"),
                token.start("number"),
            )
        )
    if block_delete:
        first = match.end() - 1  # type: ignore[union-attr]
    return Block(
        BlockKind.WORDS,
        span,
        first if first >= 0 else span.start,
        tuple(words),
        block_delete,
        line_number,
    )


def shape_of(block: Block) -> tuple[object, ...]:
    """What decides a plain block's structure: letters, G/M code numbers, N and ``/``."""
    letters = tuple(
        w.letter + w.text if w.letter in "GM" else w.letter for w in block.words
    )
    return (block.block_delete, block.line_number is not None, letters, tuple(f for f, _ in block.flags))


class BlockReader:
    """Reads lines, with the fast path for plain line shapes lark has vouched for.

    ``shapes`` maps a shape to whether the fast reader is trusted for it; it
    is shared by every file this reader reads.
    """

    def __init__(self, use_fast_path: bool = True) -> None:
        self.use_fast_path = use_fast_path
        self.shapes: dict[tuple[object, ...], bool] = {}

    def read(self, text: str, span: Span) -> Block:
        """The block of the line ``text[span]``; :class:`LineSyntaxError` if unreadable."""
        if not self.use_fast_path:
            return lark_block(text, span)
        fast = fast_block(text, span)
        if fast is None or _MESSAGE.search(text, span.start, span.end):
            return lark_block(text, span)
        shape = shape_of(fast)
        trusted = self.shapes.get(shape)
        if trusted is None:
            try:
                slow = lark_block(text, span)
            except LineSyntaxError:
                self.shapes[shape] = False
                raise
            trusted = slow == fast
            # Bounded: a file of ever-new shapes just keeps paying for lark.
            if len(self.shapes) < _MAX_SHAPES:
                self.shapes[shape] = trusted
            return slow
        return fast if trusted else lark_block(text, span)
