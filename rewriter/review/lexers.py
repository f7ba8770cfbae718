"""Syntax highlighting of program lines, with the changed numbers marked.

Pygments ships a ``GcodeLexer``, but it reads a ``( )`` comment as plain text
and a ``;`` comment as code, and has no Galil lexer at all; the two small
lexers here cover what the review page shows: words, numbers, comments,
labels and parameters. A line is highlighted on its own (the page renders
at most a few thousand of them) and its tokens are cut where a mark starts
or ends, so a marked number keeps its colour inside the mark.
"""

from __future__ import annotations

import html
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import cache

from pygments.lexer import RegexLexer, bygroups
from pygments.token import STANDARD_TYPES, Comment, Keyword, Name, Number, Operator, Punctuation, String, Text

from rewriter.ir import Dialect

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


class NgcLexer(RegexLexer):
    """RS-274/NGC as CAM, LinuxCNC, Grbl and Marlin write it."""

    name = "G-code (rewriter)"
    aliases = ["ngc-rewriter"]
    tokens = {
        "root": [
            (r"\([^)\r\n]*\)?", Comment),
            (r";.*", Comment),
            (r"^%.*", Comment.Preproc),
            (r"/", Comment.Preproc),  # block delete
            (r"[Nn]\s*\d+", Name.Label),
            (r"[GgMm]\s*\d+(?:\.\d+)?", Keyword),
            (r"[Oo]\s*(?:\d+|<[^>]*>)", Name.Function),
            (r"#<?[A-Za-z0-9_]*>?|#\d+", Name.Variable),
            (r"(?i)\b(?:sub|endsub|if|else|elseif|endif|while|endwhile|do|call|return|repeat|endrepeat)\b",
             Keyword.Reserved),
            (r"[A-Za-z]", Name.Attribute),
            (_NUMBER, Number),
            (r"[\[\]*/+\-=<>]", Operator),
            (r"\s+", Text.Whitespace),
            (r".", Text),
        ],
    }


class GalilLexer(RegexLexer):
    """Galil DMC: two-letter commands, labels, comments, strings and axis masks."""

    name = "Galil DMC (rewriter)"
    aliases = ["galil-rewriter"]
    tokens = {
        "root": [
            (r"(?i)^\s*(REM|NO)\b.*", Comment),
            (r"'.*", Comment),
            (r"(?i)(NO|REM)(\s.*)?$", Comment),
            (r"^##.*", Comment.Preproc),
            (r"#[A-Za-z_][A-Za-z0-9_]*", Name.Label),
            (r'"[^"\r\n]*"?', String),
            (r"(;)(\s*)", bygroups(Punctuation, Text.Whitespace)),
            (r"(?i)\b(?:IF|ELSE|ENDIF|JP|JS|EN|WT|AM|BG|ST|MG)\b", Keyword.Reserved),
            (r"\b[A-Z]{2}\b", Keyword),
            (r"\b[A-Za-z_][A-Za-z0-9_]*\[?", Name.Variable),
            (_NUMBER, Number),
            (r"[,=<>+\-*/&|()\[\]~^]", Operator),
            (r"\s+", Text.Whitespace),
            (r".", Text),
        ],
    }


@cache
def lexer_for(dialect: Dialect) -> RegexLexer:
    return GalilLexer() if dialect is Dialect.GALIL else NgcLexer()


def style_css(scope: str) -> str:
    """The colour rules for the token classes, scoped under ``scope`` (a CSS selector)."""
    from pygments.formatters import HtmlFormatter

    return HtmlFormatter(style="default").get_style_defs(scope)


@dataclass(frozen=True)
class Mark:
    """Characters ``[start, end)`` of a line to mark, and the HTML attributes of the mark."""

    start: int
    end: int
    attributes: str  # e.g. class="chg" data-t="3"


def highlight(line: str, dialect: Dialect, marks: Sequence[Mark] = ()) -> str:
    """One program line as HTML: escaped, token spans, the marks around their characters."""
    tokens = _tokens(line, dialect)
    cuts = sorted({0, len(line), *(m.start for m in marks), *(m.end for m in marks)})
    out: list[str] = []
    marks = sorted(marks, key=lambda m: m.start)
    open_mark: Mark | None = None
    position = 0
    for kind, text in tokens:
        for piece_start, piece in _cut(position, text, cuts):
            piece_end = piece_start + len(piece)
            if open_mark is not None and piece_start >= open_mark.end:
                out.append("</span>")
                open_mark = None
            if open_mark is None:
                open_mark = next((m for m in marks if m.start <= piece_start < m.end), None)
                if open_mark is not None:
                    out.append(f"<span {open_mark.attributes}>")
            # Inside a mark the mark's colour is what counts: no token span (a CAM page has 10^4 marks).
            out.append(html.escape(piece, quote=False) if open_mark is not None else _span(kind, piece))
            position = piece_end
    if open_mark is not None:
        out.append("</span>")
    return "".join(out)


def _tokens(line: str, dialect: Dialect) -> list[tuple[object, str]]:
    """Tokens of one line whose texts add up to the line exactly (pygments appends a newline)."""
    tokens = list(lexer_for(dialect).get_tokens_unprocessed(line))
    return [(kind, text) for _, kind, text in tokens if text]


def _cut(start: int, text: str, cuts: Iterable[int]) -> list[tuple[int, str]]:
    """``text`` (at ``start``) split at every cut that falls inside it."""
    end = start + len(text)
    inner = [c for c in cuts if start < c < end]
    bounds = [start, *inner, end]
    return [(a, text[a - start:b - start]) for a, b in zip(bounds, bounds[1:])]


def _span(kind: object, text: str) -> str:
    escaped = html.escape(text, quote=False)
    if kind in Text:  # plain text and white space carry no colour
        return escaped
    while kind is not None and kind not in STANDARD_TYPES:
        kind = kind.parent
    css = STANDARD_TYPES.get(kind, "")
    return f'<span class="{css}">{escaped}</span>' if css else escaped
