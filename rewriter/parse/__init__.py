"""From program text to the :mod:`rewriter.ir` model, per dialect."""

from __future__ import annotations

from pathlib import PurePath

from rewriter.errors import InputError
from rewriter.ir import Dialect, Program
from rewriter.source import SourceText

__all__ = ["DIALECT_EXTENSIONS", "dialect_for_path", "parse_program", "sniffed_dialect"]

#: File extensions and the dialect each one means (lower-cased, with the dot).
DIALECT_EXTENSIONS: dict[str, Dialect] = {
    ".dmc": Dialect.GALIL,
    ".gal": Dialect.GALIL,
    ".gmc": Dialect.GALIL,
    ".nc": Dialect.GCODE,
    ".ngc": Dialect.GCODE,
    ".gcode": Dialect.GCODE,
    ".tap": Dialect.GCODE,
    ".cnc": Dialect.GCODE,
    ".waypoints": Dialect.MAVLINK,
    ".mission": Dialect.MAVLINK,
    ".plan": Dialect.MAVLINK,
}
#: Extensions that are a dialect only when the file's header says so (``.txt``: a QGC WPL mission).
SNIFFED_EXTENSIONS = (".txt",)


def sniffed_dialect(path: str) -> Dialect | None:
    """The dialect a ``.txt`` file's first bytes name (``QGC WPL``: a mission), or None."""
    from rewriter.dialects.mavlink import looks_like_wpl

    if PurePath(path).suffix.lower() not in SNIFFED_EXTENSIONS:
        return None
    try:
        with open(path, "rb") as handle:
            head = handle.read(64)
    except OSError:
        return None
    return Dialect.MAVLINK if looks_like_wpl(head) else None


def dialect_for_path(path: str) -> Dialect:
    """The dialect a file's extension names, or an :class:`InputError`."""
    suffix = PurePath(path).suffix.lower()
    sniffed = sniffed_dialect(path)
    if sniffed is not None:
        return sniffed
    try:
        return DIALECT_EXTENSIONS[suffix]
    except KeyError:
        known = " ".join(sorted(DIALECT_EXTENSIONS))
        raise InputError(
            f"{path}: cannot tell the dialect from the extension {suffix or '(none)'!r}; "
            f"use --dialect galil|gcode|mavlink (known extensions: {known})"
        ) from None


def parse_program(source: SourceText, dialect: Dialect) -> Program:
    """Parse a program in the given dialect into a :class:`~rewriter.ir.Program`.

    Never raises for text the controller might accept: lines the grammar
    cannot read are kept as ``UNPARSED`` events with a warning diagnostic.
    A line beyond :mod:`rewriter.limits` (which no controller accepts) is a
    :class:`~rewriter.errors.ProgramSyntaxError`.
    """
    from rewriter.limits import check_limits  # lines too long or too deep: a located error, not a hang

    check_limits(source, dialect)
    if dialect is Dialect.GALIL:
        from rewriter.parse.galil import parse_galil

        return parse_galil(source)
    if dialect is Dialect.GCODE:
        from rewriter.parse.gcode import parse_gcode

        return parse_gcode(source)
    if dialect is Dialect.MAVLINK:
        from rewriter.dialects.mavlink import parse_mission

        return parse_mission(source)
    raise InputError(f"{source.path}: the {dialect.value} dialect is not supported yet")
