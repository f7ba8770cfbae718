"""Atomic writes: a rename at the end, a file mode as ``open`` would give, nothing left on failure."""

from __future__ import annotations

import os

import pytest

from rewriter.text.files import AtomicFile, write_atomically


def test_a_new_file_gets_the_default_mode_and_an_existing_one_keeps_its_own(tmp_path):
    old = os.umask(0o027)
    try:
        new = tmp_path / "new.ngc"
        write_atomically(new, b"G0 X1\n")
        assert new.stat().st_mode & 0o777 == 0o640  # 0o666 less the umask
        existing = tmp_path / "existing.ngc"
        existing.write_bytes(b"old\n")
        existing.chmod(0o600)
        write_atomically(existing, b"G0 X2\n")
        assert existing.stat().st_mode & 0o777 == 0o600
        assert existing.read_bytes() == b"G0 X2\n"
    finally:
        os.umask(old)


def test_an_error_or_a_discard_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "p.ngc"
    path.write_bytes(b"old\n")
    with pytest.raises(RuntimeError), AtomicFile(path) as out:
        out.write(b"half")
        raise RuntimeError("stop")
    with AtomicFile(path) as out:
        out.write(b"never mind")
        out.discard()
    assert path.read_bytes() == b"old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["p.ngc"]


def test_restart_forgets_what_was_written(tmp_path):
    path = tmp_path / "p.ngc"
    with AtomicFile(path) as out:
        out.write(b"first try\n")
        out.restart()
        out.write(b"second\n")
    assert path.read_bytes() == b"second\n"
