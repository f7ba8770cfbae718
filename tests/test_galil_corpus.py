"""The Galil parser on the real-program corpus in ../shared/corpus/galil.

Two checks per file: the parse completes and every literal span is exact
(identity splice reproduces the bytes), and an independent regex scan,
written here without the parser, finds no position literal the parser missed.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from rewriter.text.edits import Edit, apply_edits
from rewriter.ir import NumberLiteral, Program
from rewriter.dialects.galil.read import parse_galil
from rewriter.text.source import SourceText

CORPUS = Path(__file__).resolve().parents[1].parent / "shared" / "corpus" / "galil"
FILES = sorted(p for p in CORPUS.rglob("*") if p.is_file() and p.name != "SOURCES.md") if CORPUS.is_dir() else []

pytestmark = pytest.mark.skipif(not FILES, reason=f"the shared Galil corpus is not at {CORPUS}")

_LINE = re.compile(r"[^\r\n]*(?:\r\n|\r|\n|$)")
_HEAD = re.compile(r"\s*(PA|PR|IP|LI|VP|CR|DP)")
_AXIS_FORM = re.compile(r"([A-HXYZWMN]|~[a-h]|\*|\$\{[^}]*\})\s*=(?!=)")
_LITERAL = re.compile(r"(?<![\w.$~^@#{])[-+]?(?:\d+\.?\d*|\.\d+)")


def _statements(line: str) -> list[tuple[int, str]]:
    """(offset, text) of each ``;`` statement, cut at strings-aware comment starts."""
    if re.match(r"\s*(REM\b|##)", line):
        return []
    pieces, start, quoted = [], 0, False
    for i, char in enumerate(line):
        if char == '"':
            quoted = not quoted
        elif quoted:
            continue
        elif char == "'" or line.startswith("//", i) or (
            line.startswith("NO", i) and not line[start:i].strip()
        ):
            pieces.append((start, line[start:i]))
            return pieces
        elif char == ";":
            pieces.append((start, line[start:i]))
            start = i + 1
    pieces.append((start, line[start:]))
    return pieces


def _top_level_slots(args: str) -> list[tuple[int, str]]:
    """Split at commas outside parentheses/brackets; stop at a top-level '<' or '>'."""
    slots, start, depth = [], 0, 0
    for i, char in enumerate(args):
        depth += char in "(["
        depth -= char in ")]"
        if depth == 0 and char == ",":
            slots.append((start, args[start:i]))
            start = i + 1
        elif depth == 0 and char in "<>":
            slots.append((start, args[start:i]))
            return slots
    slots.append((start, args[start:]))
    return slots


def scan_position_literals(text: str) -> list[tuple[int, str, bool]]:
    """(offset, literal, stands_alone) for every number in a PA/PR/IP/LI/VP/CR/DP slot."""
    found = []
    for line_match in _LINE.finditer(text):
        line, line_start = line_match.group().rstrip("\r\n"), line_match.start()
        for offset, stmt in _statements(line):
            head = _HEAD.match(stmt)
            if not head:
                continue
            rest_at = head.end()
            rest = stmt[rest_at:]
            axis = _AXIS_FORM.match(rest)
            if axis:
                slots = [(axis.end(), rest[axis.end() :])]
            elif re.match(r"[A-Za-z0-9_]*\s*[=\[]", rest) and not re.match(r"\s", rest):
                continue  # a variable such as PAUSE= or DPRND=, or DPdeltax[...]
            else:
                slots = _top_level_slots(rest)
            for slot_at, slot in slots:
                base = line_start + offset + rest_at + slot_at
                alone = _LITERAL.fullmatch(slot.strip())
                for lit in _LITERAL.finditer(slot):
                    found.append((base + lit.start(), lit.group(), bool(alone)))
    return found


def _check_exact(program: Program) -> None:
    text = program.source.text
    edits = []
    for target in program.targets:
        for slot in target.slots:
            value = slot.value
            assert text[value.span.start : value.span.end] == value.text
            if isinstance(value, NumberLiteral):
                assert float(value.text) == value.value
                edits.append(Edit(value.span, value.text, value.text))
    assert apply_edits(text, edits) == text


@pytest.mark.parametrize("path", FILES, ids=[str(p.relative_to(CORPUS)) for p in FILES])
def test_corpus_file_parses_with_exact_literal_spans(path: Path) -> None:
    data = path.read_bytes()
    program = parse_galil(SourceText.from_bytes(data, str(path)))
    assert program.source.to_bytes() == data
    _check_exact(program)


def test_independent_scan_finds_no_missed_position_literal() -> None:
    report, missed = [], []
    for path in FILES:
        program = parse_galil(SourceText.from_bytes(path.read_bytes(), str(path)))
        resolved = {s.value.span.start for t in program.targets for s in t.slots if s.resolved}
        unresolved = [s.value.span for t in program.targets for s in t.slots if not s.resolved]
        for offset, literal, alone in scan_position_literals(program.source.text):
            # A lone literal must be a resolved slot starting exactly there, unless
            # the axis made it unresolved (PR~a=2600); any other must lie in a slot.
            if alone:
                found = offset in resolved or any(span.start == offset for span in unresolved)
            else:
                found = any(span.start <= offset < span.end for span in unresolved)
            if not found:
                line, column = program.source.line_col(offset)
                missed.append(f"{path.relative_to(CORPUS)}:{line}:{column}: {literal}")
        report.append(f"{len(resolved):4d} resolved {len(unresolved):4d} unresolved  {path.relative_to(CORPUS)}")
    print("\nGalil corpus position slots per file:\n" + "\n".join(report))
    assert not missed, "position literals the parser missed:\n" + "\n".join(missed)


def test_the_scan_itself_finds_literals() -> None:
    # The cross-check is only worth something if the scan sees through the usual forms.
    text = "PA 1,,-2 'PA 9\nMG \"PA 8\";PRX= 3\nLI 4,5 <6\nPAUSE=7\nPA x*10\n"
    assert scan_position_literals(text) == [
        (3, "1", True), (6, "-2", True), (30, "3", True), (35, "4", True), (37, "5", True),
        (55, "10", False),
    ]


def _identity_gantry(tmp_path: Path) -> Path:
    """The example gantry with identified = nominal, no lead errors and the widest travel a signature takes."""
    text = (Path(__file__).resolve().parents[1] / "signatures" / "cartesian-example.toml").read_text()
    text = re.sub(r"(?ms)^\[identified\].*?(?=^\[\[actuator\]\])", "[identified]\n\n", text)
    text = re.sub(r"(?m)^lead_error = .*$", "lead_error = 0.0", text)
    text = re.sub(r"(?m)^travel = .*$", "travel = [-100000.0, 100000.0]", text)  # 100 m: the plausibility bound
    path = tmp_path / "identity.toml"
    path.write_text(text)
    return path


def test_corpus_round_trips_byte_for_byte_under_an_identity_signature(tmp_path) -> None:
    # The whole pipeline (groups, tracking, planning, verification), not the identity shortcut.
    from rewriter.ir import Dialect
    from rewriter.pipeline.options import RewriteOptions, Unresolved
    from rewriter.pipeline.rewrite import rewrite_text
    from rewriter.robot.signature import load_signature

    signature = load_signature(_identity_gantry(tmp_path))
    assert signature.is_identity
    options = RewriteOptions(unresolved=Unresolved.WARN, identity_shortcut=False, max_deviation=None)
    for path in FILES:
        data = path.read_bytes()
        result = rewrite_text(SourceText.from_bytes(data, str(path)), Dialect.GALIL, signature, options)
        assert result.source.to_bytes() == data and result.text == result.source.text, path
        assert result.edits == (), path
