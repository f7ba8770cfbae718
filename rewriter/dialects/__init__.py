"""The program languages, one package each, behind one small protocol.

A dialect package (``rewriter.dialects.<name>``) exposes:

* ``EXTENSIONS``: the file extensions that name it (lower-cased, with the dot);
* optionally ``SNIFFED_EXTENSIONS`` and ``sniff(head: bytes) -> bool``: extensions that name it only when the
  file's first bytes say so (a ``.txt`` that starts ``QGC WPL`` is a mission);
* ``parse(source) -> Program``: the program text to the :mod:`rewriter.ir` model. It never raises for text the
  controller might accept: lines the grammar cannot read are kept as ``UNPARSED`` events with a warning.

The pipeline asks this registry for a dialect's package and imports it only then, so a G-code run never loads
the Galil grammar. Dialect rules the pipeline's tracker and planner defer to (Galil's ``BG`` groups) are
subclasses and hooks in the dialect's package (``galil/track.py``, ``galil/plan.py``).
"""

from __future__ import annotations

import importlib
from pathlib import PurePath
from types import ModuleType

from rewriter.errors import InputError
from rewriter.ir import Dialect, ModalState, Program
from rewriter.text.source import SourceText

__all__ = ["DIALECT_EXTENSIONS", "dialect_for_path", "dialect_package", "names_a_program", "parse_program",
           "sniffed_dialect"]

_PACKAGES: dict[Dialect, str] = {
    Dialect.GALIL: "rewriter.dialects.galil",
    Dialect.GCODE: "rewriter.dialects.gcode",
    Dialect.MAVLINK: "rewriter.dialects.mavlink",
}


def dialect_package(dialect: Dialect) -> ModuleType:
    """The package that implements ``dialect`` (an :class:`InputError` for one not supported yet)."""
    try:
        return importlib.import_module(_PACKAGES[dialect])
    except KeyError:
        raise InputError(f"the {dialect.value} dialect is not supported yet") from None


#: File extensions and the dialect each one means (lower-cased, with the dot).
DIALECT_EXTENSIONS: dict[str, Dialect] = {
    extension: dialect for dialect in _PACKAGES for extension in dialect_package(dialect).EXTENSIONS
}


#: Extensions that are a dialect only when the file's first bytes say so, and which dialects may claim them.
SNIFFED_EXTENSIONS: dict[str, tuple[Dialect, ...]] = {}
for _dialect in _PACKAGES:
    for _extension in getattr(dialect_package(_dialect), "SNIFFED_EXTENSIONS", ()):
        SNIFFED_EXTENSIONS[_extension] = (*SNIFFED_EXTENSIONS.get(_extension, ()), _dialect)


def sniffed_dialect(path: str) -> Dialect | None:
    """The dialect a file's first bytes name, for an extension that does not say it alone (else None)."""
    candidates = SNIFFED_EXTENSIONS.get(PurePath(path).suffix.lower(), ())
    if not candidates:
        return None
    try:
        with open(path, "rb") as handle:
            head = handle.read(64)
    except OSError:
        return None  # reading the program reports it, located
    return next((d for d in candidates if dialect_package(d).sniff(head)), None)


def names_a_program(path: PurePath) -> bool:
    """Whether a file found in a folder is a program: by its extension, or its header for a ``.txt``."""
    return path.suffix.lower() in DIALECT_EXTENSIONS or sniffed_dialect(str(path)) is not None


def dialect_for_path(path: str) -> Dialect:
    """The dialect a file's extension (or, for a ``.txt``, its header) names, or an :class:`InputError`."""
    suffix = PurePath(path).suffix.lower()
    sniffed = sniffed_dialect(path)
    if sniffed is not None:
        return sniffed
    try:
        return DIALECT_EXTENSIONS[suffix]
    except KeyError:
        known = " ".join(sorted(DIALECT_EXTENSIONS))
        names = "|".join(d.value for d in _PACKAGES)
        raise InputError(
            f"{path}: cannot tell the dialect from the extension {suffix or '(none)'!r}; "
            f"use --dialect {names} (known extensions: {known})"
        ) from None


def parse_program(source: SourceText, dialect: Dialect, modal: ModalState | None = None) -> Program:
    """Parse a program in the given dialect into a :class:`~rewriter.ir.Program`.

    A line beyond :mod:`rewriter.text.limits` (which no controller accepts) is a
    :class:`~rewriter.errors.ProgramSyntaxError`. ``modal`` (G-code only) is the
    state in force before the text's first line, for a part of a program read
    from where the streaming lane stands; None is the controller's start.
    """
    from rewriter.text.limits import check_limits  # lines too long or too deep: a located error, not a hang

    package = dialect_package(dialect)  # first: an unsupported dialect is named before any limit
    check_limits(source, dialect)
    if modal is not None:
        if dialect is not Dialect.GCODE:
            raise ValueError("only a G-code program is read from a given modal state")
        return package.parse(source, modal)
    return package.parse(source)
