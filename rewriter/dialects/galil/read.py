"""Galil DMC program text to the :mod:`rewriter.ir` model.

Each logical line is parsed on its own with ``grammars/galil.lark``; a line
the grammar rejects is cut at its top-level ``;`` and each piece is tried
again, so one malformed statement costs only itself (an ``UNPARSED`` event
and a warning). The extractor then walks the trees in file order, keeps the
``LM``/``VM``/``CM`` axes that ``LI``/``VP``/``CD`` refer to, and turns every
position-carrying statement into a :class:`~rewriter.ir.Target`.

The rules follow the Galil DMC-4103 command reference entries for each
mnemonic (PA, PR, IP, LI, VP, CR, CD, PV, DP, DE) as summarised in
``shared/reference/galil-dmc.md`` sections 2, 4 and 5.
"""

from __future__ import annotations

import functools
import re

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedInput

from rewriter.dialects.galil.flow import flow_info
from rewriter.dialects.galil.groups import assemble
from rewriter.ir import (
    Diagnostic,
    Dialect,
    Event,
    EventKind,
    Item,
    Program,
    Severity,
)
from rewriter.dialects.galil.text import (
    has_preprocessor_header,
    logical_lines,
    mask_continuations,
    split_statements,
)
from rewriter.dialects.galil.targets import (
    POSITION_COMMANDS,
    ListForms,
    TargetBuilder,
    axis_suffix,
    list_forms,
    parse_axes,
)
from rewriter.dialects.galil.values import node_span
from rewriter.dialects.grammar import lark_parser
from rewriter.text.source import SourceText, Span

__all__ = ["build_parser", "parse_galil"]

_EVENT_COMMANDS: dict[str, EventKind] = {
    **dict.fromkeys(("JP", "JS", "XQ"), EventKind.JUMP),
    **dict.fromkeys(("EN", "RE", "RI"), EventKind.RETURN),
    **dict.fromkeys(("HM", "FI", "FE"), EventKind.HOME),
    **dict.fromkeys(("LM", "VM", "CM", "LE", "VE", "CS", "BG"), EventKind.MODE),
    # What decides when Galil axes start and stop (rewriter.dialects.galil.groups): waits, stops, jog, tracking.
    **dict.fromkeys(("AM", "MC", "ST", "AB", "JG", "PT"), EventKind.MODE),
}
# Per-axis forms of those that take values ("PTA=1", "JGB=-500").
_AXIS_MODE_COMMANDS = frozenset({"PT", "JG"})
# Two-character DMC-4103 mnemonics, to tell "DC=decel" (a command name used as
# a variable) from "T1=5" (a variable that only looks like one).
_COMMANDS = frozenset(
    "AB AC AD AE AF AG AI AL AM AO AP AQ AR AS AT AU AV AW AZ BA BB BC BD BG BI BK BL BM BN"
    " BO BP BQ BR BS BT BV BW BX BZ CA CB CC CD CE CF CI CM CN CO CP CR CS CW DA DC DE DH"
    " DL DM DP DR DT DV EA EB EC ED EG EI EL EM EN EO EP EQ ER ES ET EY FA FE FI FL FV GA"
    " GD GM GR GU HM HS HV HX IA ID IH II IK IL IN IP IT JG JP JS KD KI KP KS LA LB LC LD"
    " LE LI LL LM LS LU LV LZ MB MC MF MG MO MR MT MU MW NB NF NO NZ OA OB OC OE OF OP OT"
    " OV PA PF PL PR PT PV PW QD QH QR QS QU QZ RA RC RD RE RI RL RP RS SA SB SC SD SH SI"
    " SL SM SP ST TB TC TD TE TH TI TK TL TM TN TP TR TS TT TV TW TZ UI UL VA VD VE VF VM"
    " VP VR VS VV WH WT XQ YA YB YC YR YS ZA ZS".split()
)
_BRANCHES = {"if_stmt": "IF", "else_stmt": "ELSE", "endif_stmt": "ENDIF"}
_MOTION_HEAD = re.compile(r"\s*(%s)" % "|".join(sorted(POSITION_COMMANDS)))
_FIRST_WORD = re.compile(r"\s*([A-Za-z_#~^][A-Za-z0-9_]*)")
# Every digit becomes "0" in a line's *shape*. See _shape_tree for why lines of one shape share a tree.
_ZERO_DIGITS = str.maketrans("123456789", "000000000")
# Tokens whose text the extractor reads from the program text at the token's span, never
# from the token: lines of one shape may differ in their digits.
_TEXT_READ_TOKENS = frozenset({"NUMBER", "HASHNAME", "COMMENT", "NO_STMT", "REM_LINE"})
# The start of a comment that runs to the end of the line; REM keeps the character that
# ends the word (the grammar's REM_LINE needs one that is no identifier character).
_WHOLE_LINE_COMMENT = re.compile(r"[ \t]*(?:'|//|NO|REM(?:[^A-Za-z0-9_]|$))")
# Distinct shapes kept; a generated or CAM program has a few hundred, and the bound keeps memory flat.
_SHAPE_CACHE_SIZE = 2048


def shape_of(text: str) -> str:
    """The shape of one line (or piece): its digits as ``0``, and the text of a
    whole-line comment (``'``, ``//``, ``REM``, ``NO``) as ``0``s too.

    Such a comment is one token to the end of the line whatever it says
    (``COMMENT``, ``REM_LINE``, ``NO_STMT`` in the grammar), so only its
    length and indent change the tree.
    """
    shape = text.translate(_ZERO_DIGITS)
    head = _WHOLE_LINE_COMMENT.match(shape)
    return shape if head is None else shape[: head.end()] + "0" * (len(shape) - head.end())


def build_parser(strict: bool = False) -> Lark:
    """The cached LALR parser for one Galil line (``grammars/galil.lark``).

    ``strict=True`` makes lark refuse grammar conflicts and colliding
    terminals (it needs ``interegular``); the tests build it that way.
    """
    return lark_parser(
        "galil.lark",
        strict=strict,
        start="line",
        lexer="contextual",
        propagate_positions=True,
        maybe_placeholders=True,
    )


def parse_galil(source: SourceText, share_trees: bool = True, program_warnings: bool = True) -> Program:
    """Parse a Galil DMC program into a :class:`~rewriter.ir.Program`.

    Never raises on program text: what the grammar cannot read becomes an
    ``UNPARSED`` event with an ``unparsed-line`` or ``unparsed-motion``
    warning. Every :class:`~rewriter.ir.NumberLiteral` span indexes
    ``source.text`` exactly. ``share_trees=False`` parses every line with
    lark instead of sharing the tree of lines of one shape; the result is
    the same (the tests hold the two paths to that), only slower.

    ``program_warnings=False`` leaves out the warnings that need the whole
    program (settings no ``BG`` starts, jumps to missing labels, unmatched
    ``IF``), each a pass over every item: a rewrite's read-back of its own
    output has already given them for the input, and the tracker reads only
    the per-line ``unparsed-motion`` ones, which stay.
    """
    return _Extractor(source, share_trees).run(program_warnings)


class _Extractor:
    """One pass over a program: parse each line, collect items and diagnostics."""

    def __init__(self, source: SourceText, share_trees: bool = True) -> None:
        self.source = source
        self.share_trees = share_trees
        self.text = source.text
        self.parser = build_parser()
        self.items: list[Item] = []
        self.diagnostics: list[Diagnostic] = []
        self.preprocessor = has_preprocessor_header(source.text)
        self.targets = TargetBuilder(source)
        # What the walk found out about the nodes of the tree being walked, by node id;
        # shared by every line of a shape (it lives as long as the tree).
        self.memo: dict[int, ListForms] = {}

    def run(self, program_warnings: bool = True) -> Program:
        """Parse every logical line and return the program."""
        masked = mask_continuations(self.text)
        for span in logical_lines(masked):
            line = masked[span.start : span.end]
            if line.strip():
                self._line(line, span.start)
        items = tuple(self.items)
        diagnostics = tuple(self.diagnostics)
        if program_warnings:
            # Settings no BG starts are the program's to hear about (rewriter.dialects.galil.groups).
            diagnostics += (*assemble(items).diagnostics, *flow_info(items).diagnostics)
        return Program(self.source, Dialect.GALIL, items, tuple(sorted(diagnostics, key=_line_order)))

    # ---- lines and pieces -------------------------------------------------

    def _line(self, line: str, base: int) -> None:
        try:
            tree = self._parse(line)
        except UnexpectedInput:
            for piece in split_statements(line):
                self._piece(line[piece.start : piece.end], base + piece.start)
            return
        self._walk_line(tree, base)

    def _piece(self, piece: str, base: int) -> None:
        try:
            tree = self._parse(piece)
        except UnexpectedInput as error:
            self._unparsed(piece, base, error)
            return
        self._walk_line(tree, base)

    def _parse(self, text: str) -> Tree:
        """The tree of ``text``: shared with every text of the same shape, else with the same text.

        Raises lark's ``UnexpectedInput`` like ``Lark.parse`` when ``text`` is not DMC.
        """
        if not self.share_trees:
            self.memo = {}
            return self.parser.parse(text)
        tree, self.memo = _shape_tree(shape_of(text)) or _text_tree(text)
        return tree

    def _walk_line(self, tree: Tree, base: int) -> None:
        for child in tree.children:
            if isinstance(child, Token):
                self._line_token(child, base)
            elif isinstance(child, Tree):
                for node in child.children:
                    if isinstance(node, Token):
                        self._comment(node, base)
                    elif node is not None:
                        self._statement(node, base)

    def _line_token(self, token: Token, base: int) -> None:
        if token.type == "HASHNAME":
            span = node_span(token, base)
            self._event(token, span, EventKind.LABEL, self.text[span.start : span.end])
        elif token.type == "COMMENT":
            self._comment(token, base)
        # REM_LINE and PREPROC_LINE are PC-side text: nothing to report.

    # ---- statements ---------------------------------------------------------

    def _statement(self, stmt: Tree, base: int) -> None:
        span = node_span(stmt, base)
        head = stmt.children[0]
        assert isinstance(head, Token)
        if stmt.data == "command":
            self._command(stmt, head, span, base)
        elif stmt.data == "assign":
            self._assign(stmt, head, span, base)
        elif stmt.data in _BRANCHES:
            self._event(head, span, EventKind.BRANCH, _BRANCHES[stmt.data])
        elif stmt.data == "no_stmt":
            self._scan_comment(self.text[span.start : span.end], span.start)
        elif stmt.data == "backslash":
            self._backslash(head, span)

    def _command(self, stmt: Tree, head: Token, span: Span, base: int) -> None:
        mnemonic = str(head)
        if mnemonic in POSITION_COMMANDS:
            self._add(self.targets.from_list(mnemonic, head, span, self._list_forms(mnemonic, stmt), base))
            return
        kind = _EVENT_COMMANDS.get(mnemonic)
        if kind is None:
            return
        if mnemonic in ("LM", "VM", "CM"):
            self.targets.set_axes(mnemonic, parse_axes(_arglist(stmt.children[1]), self.text, base))
        self._event(head, span, kind, mnemonic)

    def _list_forms(self, mnemonic: str, stmt: Tree) -> ListForms:
        """The :func:`list_forms` of a command statement, worked out once per tree node."""
        forms = self.memo.get(id(stmt))
        if forms is None:
            forms = self.memo[id(stmt)] = list_forms(mnemonic, _arglist(stmt.children[1]))
        return forms

    def _assign(self, stmt: Tree, head: Token, span: Span, base: int) -> None:
        name = str(head)
        mnemonic, suffix = name[:2], name[2:]
        indexed = stmt.children[1] is not None
        if mnemonic in POSITION_COMMANDS and not indexed and axis_suffix(suffix) is not None:
            args = _arglist(stmt.children[2])
            self._add(self.targets.from_axis_form(mnemonic, suffix, head, span, args, base))
        elif mnemonic in _AXIS_MODE_COMMANDS and not indexed and axis_suffix(suffix) is not None:
            self._event(head, span, EventKind.MODE, mnemonic)
        elif name in _COMMANDS and not indexed:
            self._command_as_variable(name, head, span, base)
        elif mnemonic in POSITION_COMMANDS and suffix[:1].isdigit():
            self._note(
                head,
                base,
                "looks-like-command",
                f"'{name}=' assigns the variable {name}, it is not a {mnemonic} command"
                f" (write '{mnemonic} ...=...' with a space if a command was meant)",
            )

    def _command_as_variable(self, name: str, head: Token, span: Span, base: int) -> None:
        """``DC=decel``: a two-character command name used with ``=`` and no axis."""
        if name == "CD":
            # "CD =0" ends contour mode like "CD 0,0=0" (DMC-4103 CD).
            self._add(self.targets.from_list("CD", head, span, ((), False), base, terminator=True))
            return
        if name in POSITION_COMMANDS:
            text = self.text[span.start : span.end]
            self._warn_unparsed(span.start, text, f"'{name}=' names no axis")
            return
        self._note(
            head,
            base,
            "ambiguous-assignment",
            f"'{name}=' uses the command name {name} as a variable; name the axis"
            f" ('{name}A=') or rename the variable",
        )

    def _backslash(self, head: Token, span: Span) -> None:
        line, column = self.source.line_col(span.start)
        self.items.append(Event(line, column, span, EventKind.UNPARSED, "\\", "\\"))
        self.diagnostics.append(
            Diagnostic(
                line,
                column,
                Severity.WARNING,
                "stray-backslash",
                "a '\\' ends a terminal download and is an error inside a program file;"
                " delete this line",
            )
        )

    # ---- comments -----------------------------------------------------------

    def _comment(self, token: Token, base: int) -> None:
        span = node_span(token, base)
        start, comment = span.start, self.text[span.start : span.end]
        if comment.startswith("//"):
            if not self.preprocessor:
                self._note(
                    token,
                    base,
                    "slash-comment",
                    "'//' comments need the gclib preprocessor (two '##' header lines);"
                    " use ' or NO for the controller",
                )
            return
        self._scan_comment(comment, start)

    def _scan_comment(self, comment: str, start: int) -> None:
        """Warn about a downloaded comment whose text after a ';' is a motion command.

        The controller ends ``'`` and ``NO`` comments at ``;`` (reference 1.1,
        APO's checkGalilCode rejects them), so ``'PA 0;PR 500`` may move.
        """
        offset = comment.find(";")
        while offset != -1:
            end = comment.find(";", offset + 1)
            piece = comment[offset + 1 : end if end != -1 else len(comment)]
            if self._is_motion(piece):
                at = start + offset + 1 + (len(piece) - len(piece.lstrip()))
                line, column = self.source.line_col(at)
                self.diagnostics.append(
                    Diagnostic(
                        line,
                        column,
                        Severity.WARNING,
                        "comment-may-execute",
                        f"the controller may end this comment at ';' and run"
                        f" '{piece.strip()}'; remove the ';' from the comment",
                    )
                )
            offset = end

    def _is_motion(self, piece: str) -> bool:
        """True when ``piece`` parses as one position-carrying statement."""
        if not _MOTION_HEAD.match(piece):
            return False
        try:
            tree = self.parser.parse(piece)
        except UnexpectedInput:
            return False
        stmts = tree.children[0]
        if not isinstance(stmts, Tree) or not isinstance(stmts.children[0], Tree):
            return False
        head = stmts.children[0].children[0]
        return isinstance(head, Token) and head[:2] in POSITION_COMMANDS

    # ---- items and diagnostics ----------------------------------------------

    def _add(self, item: Item) -> None:
        self.items.append(item)

    def _event(self, head: Token, span: Span, kind: EventKind, command: str) -> None:
        line, column = self.source.line_col(span.start)
        text = self.text[span.start : span.end]
        self.items.append(Event(line, column, span, kind, command, text))

    def _note(self, token: Token, base: int, code: str, message: str) -> None:
        line, column = self.source.line_col(base + (token.start_pos or 0))
        self.diagnostics.append(Diagnostic(line, column, Severity.NOTE, code, message))

    def _unparsed(self, piece: str, base: int, error: UnexpectedInput) -> None:
        lead = len(piece) - len(piece.lstrip())
        text = piece.strip()
        self._warn_unparsed(base + lead, text, _why(text, self._error_column(error, base)))

    def _error_column(self, error: UnexpectedInput, base: int) -> int:
        """The 1-based column the grammar stopped at, or 0 at the end of the statement."""
        token = getattr(error, "token", None)
        if isinstance(token, Token) and token.type == "$END":
            return 0
        pos = getattr(error, "pos_in_stream", None)
        return self.source.line_col(base + pos)[1] if isinstance(pos, int) and pos >= 0 else 0

    def _warn_unparsed(self, start: int, text: str, why: str) -> None:
        line, column = self.source.line_col(start)
        motion = _MOTION_HEAD.match(text)
        command = motion.group(1) if motion else _first_word(text)
        span = Span(start, start + len(text))
        self.items.append(Event(line, column, span, EventKind.UNPARSED, command, text))
        if motion:
            code = "unparsed-motion"
            tail = (
                f"its {command} positions are NOT compensated; rewrite it with plain"
                " literals or fix the syntax"
            )
        else:
            code = "unparsed-line"
            tail = "it is kept unchanged; fix it if the controller should run it"
        self.diagnostics.append(
            Diagnostic(line, column, Severity.WARNING, code, f"cannot read {text!r}: {why}; {tail}")
        )


@functools.lru_cache(maxsize=_SHAPE_CACHE_SIZE)
def _shape_tree(shape: str) -> tuple[Tree, dict[int, ListForms]] | None:
    """The parse tree of every line whose :func:`shape_of` is ``shape`` (and its memo), or ``None``.

    The grammar treats all ten digits alike: every terminal pattern that
    matches one digit matches each of them (``\\d``, ``[0-9A-Fa-f]``,
    ``[A-Za-z0-9_]``, negated classes without digits) and no keyword
    contains one. So two lines that differ only in which digits they have
    lex into tokens of the same types at the same offsets and parse into
    the same tree, with different text in the tokens that hold digits; a
    whole-line comment is one token whatever its text. Sharing the tree is
    exact when those tokens are ones whose text the extractor reads from the
    program (``_TEXT_READ_TOKENS``). Hence ``None`` (parse the line itself)
    when a digit sits in any other token (a variable ``x2``, a command
    ``T1``, a string) or the shape does not parse.
    """
    try:
        tree = build_parser().parse(shape)
    except UnexpectedInput:
        return None
    zeros_in_read_tokens = sum(
        token.count("0")
        for token in tree.scan_values(lambda v: isinstance(v, Token) and v.type in _TEXT_READ_TOKENS)
    )
    # Tokens are disjoint pieces of the line, so equal counts put every "0" in such a token.
    return (tree, {}) if zeros_in_read_tokens == shape.count("0") else None


@functools.lru_cache(maxsize=_SHAPE_CACHE_SIZE)
def _text_tree(text: str) -> tuple[Tree, dict[int, ListForms]]:
    """The parse tree (and memo) of a line that shares no shape: a comment, a label,
    a line with digits in names. Kept, because the check of a rewrite reads the
    same lines again. Raises ``UnexpectedInput`` (not cached) when ``text`` is no DMC.
    """
    return build_parser().parse(text), {}


def _line_order(diagnostic: Diagnostic) -> tuple[int, int]:
    return diagnostic.line, diagnostic.column


def _arglist(node: object) -> list[Tree | None]:
    """The argument slots of an ``arglist`` node, ``None`` for an empty slot."""
    assert isinstance(node, Tree) and node.data == "arglist"
    return [child if isinstance(child, Tree) else None for child in node.children]


def _first_word(text: str) -> str:
    match = _FIRST_WORD.match(text)
    return match.group(1) if match else ""


def _why(text: str, column: int) -> str:
    """A short cause for a statement the grammar rejected."""
    if text.count('"') % 2:
        return "unterminated string"
    if text.count("(") != text.count(")"):
        return "unbalanced parentheses"
    if text.count("[") != text.count("]"):
        return "unbalanced brackets"
    if not text[:1].isascii():
        return "this is not DMC text"
    if text[:1].islower():
        return "a lower-case statement head is not a DMC command"
    if text.startswith("#"):
        return "a label must stand alone or be followed by ';'"
    return f"unexpected text at column {column}" if column else "the statement ends too early"
