"""Finding programs, naming outputs and writing them atomically.

A program is read as bytes and written as bytes. Every write goes to a
temporary file in the destination's folder and is renamed over the target
(``os.replace`` is atomic on POSIX and Windows), so a reader never sees a
half-written program, and a failed rewrite leaves no output and leaves an
existing one as it was.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from rewriter.errors import InputError
from rewriter.parse import DIALECT_EXTENSIONS


def read_program(path: Path) -> bytes:
    """The bytes of a program file, or an :class:`InputError` that says why not."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory") from None
    except OSError as error:
        raise InputError(f"{path}: cannot read: {error.strerror or error}") from None


def write_atomically(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    folder = path.parent if str(path.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    mode = path.stat().st_mode & 0o7777 if path.exists() else None
    handle, temporary = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as out:
            out.write(data)
            out.flush()
            os.fsync(out.fileno())
        if mode is not None:
            os.chmod(temporary, mode)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def discover(paths: list[Path]) -> Iterator[tuple[Path, Path]]:
    """Each program named or found (recursively, by extension) with the root it was found under."""
    for path in paths:
        if path.is_dir():
            for found in sorted(path.rglob("*")):
                if found.is_file() and found.suffix.lower() in DIALECT_EXTENSIONS:
                    yield found, path
        else:
            yield path, path.parent


def default_output(path: Path, serial: str) -> Path:
    """``NAME.SERIAL.EXT`` beside the input: the input is never modified."""
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in serial)
    return path.with_name(f"{path.stem}.{safe}{path.suffix}")
