"""The package's public names: each resolves, and the documented use rewrites a program."""

from __future__ import annotations

from pathlib import Path

import rewriter

ROOT = Path(__file__).resolve().parents[1]


def test_every_public_name_resolves() -> None:
    for name in rewriter.__all__:
        assert getattr(rewriter, name) is not None, name


def test_the_documented_use_rewrites_a_program() -> None:
    from rewriter import Dialect, SourceText, load_signature, rewrite_text

    source = ROOT / "examples" / "prexyt_pick.ngc"
    result = rewrite_text(SourceText.from_bytes(source.read_bytes(), str(source)), Dialect.GCODE,
                          load_signature(ROOT / "signatures" / "prexyt-ets.toml"))
    assert result.changed and result.text.startswith("%\n(compensated by rewriter")
    assert b"G0 X149.0165 Y99.7754 C-0.1038" in result.text.encode("latin-1")  # as the CLI's stdin test writes
