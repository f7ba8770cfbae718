"""Marlin line checksums (issue 13, item 8): an edited line gets the checksum of its new text.

A host that streams with line numbers sends ``N<n> <words>*<cs>``, where ``cs`` is the XOR of every
byte before the ``*``; the printer refuses a line whose checksum does not match. The test computes
the checksums itself.
"""

from __future__ import annotations

from functools import reduce
from pathlib import Path

from independent import ROOT

from rewriter.cli import main

GANTRY = ROOT / "signatures" / "cartesian-example.toml"


def with_checksum(body: str) -> str:
    return f"{body}*{reduce(lambda a, b: a ^ b, body.encode('latin-1'), 0)}"


def checksum_holds(line: str) -> bool:
    body, _, rest = line.partition("*")
    return int(rest.split()[0]) == reduce(lambda a, b: a ^ b, body.encode("latin-1"), 0)


def test_edited_lines_get_their_new_checksum_and_the_others_keep_theirs(tmp_path: Path, capsys):
    lines = [with_checksum(b) for b in ("N1 G21 G90", "N2 G0 X10 Y10 Z10", "N3 G1 X20 Y20 F1200", "N4 M105")]
    lines[2] += " ; a comment after the checksum"
    source = tmp_path / "print.gcode"
    source.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out.gcode"
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out), "-q"]) == 0, capsys.readouterr().err
    written = out.read_text().splitlines()[1:]  # after the marker
    assert written[1] != lines[1] and written[2] != lines[2]  # compensated
    assert all(checksum_holds(line) for line in written)
    assert written[0] == lines[0] and written[3] == lines[3]
    assert written[2].endswith(" ; a comment after the checksum")
