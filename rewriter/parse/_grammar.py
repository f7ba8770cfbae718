"""Loading the lark grammars, wherever the package is installed from.

The grammars sit in the repository's top-level ``grammars/`` and are shipped
inside the wheel as ``rewriter/grammars/``; an editable install or a source
checkout reads them from the top-level folder.
"""

from __future__ import annotations

import functools
from importlib import resources
from pathlib import Path

from lark import Lark

_REPO_GRAMMARS = Path(__file__).resolve().parents[2] / "grammars"


@functools.cache
def grammar_text(name: str) -> str:
    """The text of ``grammars/<name>``, from the installed package or the checkout."""
    packaged = resources.files("rewriter").joinpath("grammars", name)
    if packaged.is_file():
        return packaged.read_text(encoding="utf-8")
    return (_REPO_GRAMMARS / name).read_text(encoding="utf-8")


@functools.cache
def lark_parser(name: str, strict: bool = False, **options: object) -> Lark:
    """A cached LALR parser for ``grammars/<name>`` with the given lark options.

    ``strict=True`` makes lark refuse shift/reduce conflicts and colliding
    terminals; the test suite builds every grammar that way once.
    """
    return Lark(grammar_text(name), parser="lalr", strict=strict, **options)
