"""`rewriter parse` lists what the rewriter sees, on our fixtures and on every corpus program."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rewriter.cli import main
from rewriter.dialects import DIALECT_EXTENSIONS

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus"


def corpus_programs() -> list[Path]:
    if not CORPUS.is_dir():
        return []
    return sorted(p for p in CORPUS.rglob("*") if p.is_file() and p.suffix.lower() in DIALECT_EXTENSIONS)


def test_parse_lists_targets_with_line_col_and_unresolved_reasons(tmp_path, capsys):
    program = tmp_path / "p.dmc"
    program.write_bytes(b"#A\nPA 1000,,-50\nPR x,5\n")
    assert main(["parse", str(program)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "2:1\tPA\tindependent, absolute\tA=1000 C=-50"
    assert out[1] == "3:1\tPR\tindependent, relative\tA=<variable: x> B=5"
    assert f"{program}:3:1: unresolved PR A: variable 'x'" in out
    assert out[-1] == "2 targets, 3 resolved and 1 unresolved position slots"


def test_parse_json_carries_spans_for_machines(tmp_path, capsys):
    program = tmp_path / "p.ngc"
    program.write_bytes(b"G21 G91\nG1 X-1.5 Y#1\n")
    assert main(["parse", str(program), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    (target,) = data["targets"]
    x, y = target["slots"]
    assert (target["command"], target["reference"], target["units"]) == ("G1", "relative", "mm")
    assert (x["text"], x["span"], x["value"]) == ("-1.5", [12, 16], -1.5)
    assert (y["text"], y["unresolved"]) == ("#1", "parameter")
    assert data["position_slots"] == {"resolved": 1, "unresolved": 1}


@pytest.mark.skipif(not CORPUS.is_dir(), reason="../shared/corpus is not beside the checkout")
def test_parse_runs_on_every_corpus_program_and_counts_its_slots(capsys):
    programs = corpus_programs()
    assert len(programs) > 100
    for path in programs:
        assert main(["parse", str(path)]) == 0, path
        summary = capsys.readouterr().out.splitlines()[-1]
        assert summary.endswith("unresolved position slots"), path
