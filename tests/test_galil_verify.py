"""The read-back of a rewritten Galil program: it still catches a wrong number, and reads what a full parse reads.

The read-back leaves out the whole-program warnings (settings no BG starts,
jumps to missing labels); these tests hold it to the items and per-line
diagnostics of a full parse, and plant wrong numbers in the output, which
must fail the rewrite with a VerificationError.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from rewriter.dialects.galil.read import parse_galil
from rewriter.errors import VerificationError
from rewriter.ir import Dialect
from rewriter.pipeline import rewrite as pipeline
from rewriter.pipeline.rewrite import RewriteOptions, rewrite_text
from rewriter.robot.signature import load_signature
from rewriter.text.source import SourceText

ROOT = Path(__file__).resolve().parents[1]
PREXYT = ROOT / "signatures" / "prexyt-ets.toml"
EXAMPLES = sorted((ROOT / "examples").glob("*.dmc"))
PROGRAM_WARNINGS = {"never-started", "missing-label", "unbalanced-if"}

# Relative and absolute settings, a label and a subroutine, a setting no BG starts, a jump to no label.
MIXED = ("#MAIN\nDP 0,0,0\nPA 55118,157480,157480;BG ABC;AM ABC\nPR 5000,,-2500\nBG AC;AM AC\nJS #SUB\n"
         "PA 4000,4000,4000\nEN\n#SUB\nPA 135433,216535,216535;BG ABC;AM ABC\nJP #NOWHERE,x>0\nEN\nENDIF\n")


@pytest.mark.parametrize("text", [MIXED, *(p.read_text(encoding="latin-1") for p in EXAMPLES)],
                         ids=["mixed", *(p.name for p in EXAMPLES)])
def test_the_read_back_reads_the_items_and_line_warnings_of_a_full_parse(text: str):
    source = SourceText(text, "p.dmc")
    full, lean = parse_galil(source), parse_galil(source, program_warnings=False)
    assert lean.items == full.items
    assert lean.diagnostics == tuple(d for d in full.diagnostics if d.code not in PROGRAM_WARNINGS)


def test_the_mixed_program_earns_the_warnings_the_read_back_leaves_out():
    codes = {d.code for d in parse_galil(SourceText(MIXED, "p.dmc")).diagnostics}
    assert PROGRAM_WARNINGS <= codes


def rewrite_with_output_changed(monkeypatch, text: str, change) -> None:
    """Rewrite ``text`` with ``change`` applied to the output before it is read back."""
    real = pipeline.apply_edits
    monkeypatch.setattr(pipeline, "apply_edits", lambda source, edits: change(real(source, edits)))
    rewrite_text(SourceText(text, "p.dmc"), Dialect.GALIL, load_signature(PREXYT), RewriteOptions())


def one_more_count(text: str, head: str, slot: int) -> str:
    """``text`` with the ``slot``-th number of the first line starting ``head`` one count larger."""
    lines = text.split("\n")
    at = next(i for i, line in enumerate(lines) if line.startswith(head))
    number = list(re.finditer(r"-?\d+", lines[at]))[slot]
    lines[at] = lines[at][:number.start()] + str(int(number.group()) + 1) + lines[at][number.end():]
    return "\n".join(lines)


def test_the_output_unchanged_passes(monkeypatch):
    rewrite_with_output_changed(monkeypatch, MIXED, lambda out: out)


@pytest.mark.parametrize("head, slot", [("PA 5", 1), ("PR", 1), ("PA 13", 0)], ids=["PA", "PR", "PA-in-subroutine"])
def test_a_count_off_by_one_in_the_output_fails_verification(monkeypatch, head: str, slot: int):
    with pytest.raises(VerificationError, match="read back .* planned"):
        rewrite_with_output_changed(monkeypatch, MIXED, lambda out: one_more_count(out, head, slot))


def test_a_dropped_bg_in_the_output_fails_verification(monkeypatch):
    with pytest.raises(VerificationError, match="planned"):
        rewrite_with_output_changed(monkeypatch, MIXED, lambda out: out.replace("BG AC;AM AC", "AM AC", 1))
