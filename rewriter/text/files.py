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
from collections.abc import Callable, Iterator
from pathlib import Path

from rewriter.errors import InputError, OutputError


#: The ending of the temporary file a write goes through (``.NAME.rewriter-PID-XXXXXXXX.tmp`` beside the output).
TEMPORARY_SUFFIX = ".tmp"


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
    with AtomicFile(path) as out:
        out.write(data)


class AtomicFile:
    """A temporary file beside ``path``, renamed over it when the ``with`` block ends without error.

    On an error, or after :meth:`discard`, the temporary file is removed and
    ``path`` is left as it was. The new file keeps an existing file's mode,
    or gets the default one (``0o666`` less the umask), as ``open`` would.
    """

    def __init__(self, path: Path) -> None:
        self.shown = path  # the name the user gave, for messages
        # A symbolic link is written through, as ``sed -i --follow-symlinks`` does: the file it
        # points to gets the new program and the link stays a link.
        self.path = Path(os.path.realpath(path)) if path.is_symlink() else path
        folder = self.path.parent if str(self.path.parent) else Path(".")
        try:
            folder.mkdir(parents=True, exist_ok=True)
            remove_stale_temporaries(self.path)
            handle, self.temporary = tempfile.mkstemp(dir=folder, prefix=_temporary_prefix(self.path, os.getpid()),
                                                      suffix=TEMPORARY_SUFFIX)
        except OSError as error:
            raise _cannot_write(path, error) from None
        self.handle = os.fdopen(handle, "wb")
        self.keep = True

    def write(self, data: bytes) -> None:
        try:
            self.handle.write(data)
        except OSError as error:
            raise _cannot_write(self.shown, error) from None

    def restart(self) -> None:
        """Forget what was written so far."""
        self.handle.seek(0)
        self.handle.truncate()

    def discard(self) -> None:
        """Write nothing after all."""
        self.keep = False

    def __enter__(self) -> AtomicFile:  # noqa: PYI034 - not subclassed
        return self

    def __exit__(self, kind: object, error: object, trace: object) -> None:
        try:
            if error is None and self.keep:
                self.handle.flush()
                os.fsync(self.handle.fileno())
            self.handle.close()
            if error is None and self.keep:
                os.chmod(self.temporary, _mode_for(self.path))
                os.replace(self.temporary, self.path)
                return
        except OSError as failure:
            _remove(self.temporary)
            raise _cannot_write(self.shown, failure) from None
        except BaseException:
            _remove(self.temporary)
            raise
        _remove(self.temporary)


def _temporary_prefix(path: Path, pid: int) -> str:
    """``.NAME.rewriter-PID-``: hidden, beside its output, and naming the process that writes it."""
    return f".{path.name}.rewriter-{pid}-"


def remove_stale_temporaries(path: Path) -> list[Path]:
    """Remove the temporary files a killed run left beside ``path``; returns what was removed.

    A temporary file names its writer's process id, so one whose process is
    gone can only be the remains of a run that was killed (a clean failure
    removes its own). Files of processes still running are left alone.
    """
    folder = path.parent if str(path.parent) else Path(".")
    head = f".{path.name}.rewriter-"
    removed = []
    try:
        names = [n for n in os.listdir(folder) if n.startswith(head) and n.endswith(TEMPORARY_SUFFIX)]
    except OSError:
        return removed
    for name in names:
        pid = name[len(head):].split("-", 1)[0]
        if pid.isdigit() and not _running(int(pid)):
            stale = folder / name
            _remove(str(stale))
            removed.append(stale)
    return removed


def _running(pid: int) -> bool:
    """Whether a process with this id exists (one of another user's counts as running)."""
    if pid == os.getpid() or os.name == "nt":  # Windows' os.kill would end the process: never guess there
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # PermissionError: it exists; anything else: do not guess
    return True


def _remove(temporary: str) -> None:
    try:
        Path(temporary).unlink(missing_ok=True)
    except OSError:
        pass  # the folder went away or became read-only: nothing more can be done here


def _cannot_write(path: Path, error: OSError) -> OutputError:
    return OutputError(f"{path}: cannot write the output: {error.strerror or error} "
                       "(nothing was written; the input and any existing output are as they were)")


def _mode_for(path: Path) -> int:
    """An existing file's permissions, else the default for a new file (0o666 less the umask)."""
    if path.exists():
        return path.stat().st_mode & 0o7777
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def discover(paths: list[Path], is_program: Callable[[Path], bool]) -> Iterator[tuple[Path, Path]]:
    """Each program named, or found under a folder (recursively, where ``is_program`` says), with its root."""
    for path in paths:
        if path.is_dir():
            for found in sorted(path.rglob("*")):
                if found.is_file() and is_program(found):
                    yield found, path
        else:
            yield path, path.parent


def default_output(path: Path, serial: str) -> Path:
    """``NAME.SERIAL.EXT`` beside the input: the input is never modified."""
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in serial)
    return path.with_name(f"{path.stem}.{safe}{path.suffix}")
