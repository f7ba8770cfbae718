"""Loading the lark grammars, wherever the package is installed from.

The grammars sit in the repository's top-level ``grammars/`` and are shipped
inside the wheel as ``rewriter/grammars/``; an editable install or a source
checkout reads them from the top-level folder.

Building an LALR parser (grammar analysis, tables, lark's terminal-collision
check with ``interegular``) takes a few hundred milliseconds, more than the
rest of a rewrite of a typical Galil program. So a built parser is saved with
``Lark.save`` in a per-user cache folder and loaded from there next time
(lark's "cache" idea, done here with an atomic write so that parallel
``--jobs`` workers never read a half-written file). The file name holds a
hash of the grammar text, the options and the lark and Python versions, so
an edited grammar or a new lark builds afresh. Any problem with the cache
(unwritable folder, truncated or foreign file) falls back to building.
"""

from __future__ import annotations

import functools
import hashlib
import os
import sys
import tempfile
from importlib import resources
from pathlib import Path

import lark
from lark import Lark

_REPO_GRAMMARS = Path(__file__).resolve().parents[2] / "grammars"
#: Overrides the folder built parsers are cached in (tests point it at a temporary folder).
CACHE_ENV = "REWRITER_CACHE_DIR"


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
    terminals; the test suite builds every grammar that way once. A strict
    build is never read from the on-disk cache, since its point is the checks.
    """
    if strict:
        return _build(name, True, options)
    path = cache_path(name, options)
    parser = _load(path) if path is not None else None
    if parser is None:
        parser = _build(name, False, options)
        if path is not None:
            _save(parser, path)
    return parser


def cache_dir() -> Path | None:
    """The folder built parsers are cached in, or ``None`` when there is no home for it."""
    override = os.environ.get(CACHE_ENV)
    if override:
        return Path(override)
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg:
        return Path(xdg) / "rewriter"
    try:
        home = Path.home()
    except (RuntimeError, KeyError):  # no HOME and no passwd entry
        return None
    return home / ".cache" / "rewriter" if home.is_dir() else None


def cache_path(name: str, options: dict[str, object]) -> Path | None:
    """The cache file of the parser for ``grammars/<name>`` built with ``options``."""
    folder = cache_dir()
    if folder is None:
        return None
    # Everything the built tables depend on goes into the key; options are sorted
    # so that the same call spelled in another order finds the same file.
    key = "\0".join([grammar_text(name), repr(sorted(options.items())), lark.__version__,
                     ".".join(map(str, sys.version_info[:2]))])
    digest = hashlib.sha256(key.encode("utf-8")).hexdigest()[:24]
    return folder / f"{Path(name).stem}-{digest}.lark-cache"


def _build(name: str, strict: bool, options: dict[str, object]) -> Lark:
    return Lark(grammar_text(name), parser="lalr", strict=strict, **options)  # type: ignore[arg-type]


def _load(path: Path) -> Lark | None:
    """The parser saved at ``path``, or ``None`` when it is missing or unreadable."""
    try:
        with path.open("rb") as handle:
            return Lark.load(handle)
    except Exception:  # noqa: BLE001 - any broken cache file just means "build it"
        return None


def _save(parser: Lark, path: Path) -> None:
    """Write ``parser`` to ``path`` atomically (temp file and ``os.replace``); ignore failures."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
        try:
            with os.fdopen(handle, "wb") as out:
                parser.save(out)
            os.replace(temp, path)
        except BaseException:
            os.unlink(temp)
            raise
    except OSError:
        pass  # a read-only home only costs the build time on every run
