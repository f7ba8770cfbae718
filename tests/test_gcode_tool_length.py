"""Tool length offsets (G43, G43.1, G43.2, G49) set after the first robot target: what the rewrite says.

The targets are corrected at their programmed points in the frame of the first target; a tool length set
later moves the machine's Z by a change the rewriter does not follow, so the correction is evaluated that
much off in Z. The bound is the correction's gradient along Z per unit of length change; the tests compute
it from the gantry equations written out in ``tests/independent.py`` (the controller's model is the
identity, so the correction is ``M^-1 - I`` of the landing map's linear part ``M``).
"""

from __future__ import annotations

import json
import re
import tomllib

import numpy as np
from independent import ROOT, gantry_correction

from rewriter.cli import main

GANTRY = ROOT / "signatures" / "cartesian-example.toml"
PROGRAM = "G21 G90 G17\nG0 X10 Y10 Z5\nG43.1 Z30\nG1 X20 Y20 F100\nG1 X40 Y20 Z2\nG49\nG0 X10 Y10 Z5\n"


def gantry_z_gradient() -> float:
    """The norm of d(correction)/dz, from the tests' own gantry model."""
    correction = gantry_correction(tomllib.loads(GANTRY.read_text()))
    return float(np.linalg.norm(correction[2, :]))  # the row d/dz: its effect on x y z


def _rewrite(tmp_path, text: str) -> tuple[str, dict]:
    source, out, report = tmp_path / "p.ngc", tmp_path / "out.ngc", tmp_path / "r.json"
    source.write_text(text)
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out), "--report", str(report)]) == 0
    return out.read_text(), json.loads(report.read_text())["programs"][0]


def test_a_tool_length_set_after_the_first_target_is_noted_with_its_bound_per_mm(tmp_path, capsys):
    _, report = _rewrite(tmp_path, PROGRAM)
    err = capsys.readouterr().err
    expected = gantry_z_gradient()
    assert expected > 1e-4  # the example's scale and squareness make it worth saying
    note = re.search(r"p\.ngc:3:1: note: G43\.1 sets a tool length offset after the first robot target: .* does "
                     r"not follow; there the correction differs by up to ([\d.]+) µm per mm", err)
    assert note is not None, err
    assert abs(float(note.group(1)) - expected * 1e3) <= 0.005 * expected * 1e3 + 1e-3
    assert abs(report["tool_length_gradient"] - expected) < 1e-9


def test_a_tool_table_length_says_that_only_the_machine_knows_it(tmp_path, capsys):
    _rewrite(tmp_path, PROGRAM.replace("G43.1 Z30", "T2 M6 G43 H2"))
    err = capsys.readouterr().err
    assert "p.ngc:3:7: note: G43 sets a tool length offset" in err
    assert "a tool table's lengths exist only on the machine" in err


def test_a_tool_length_set_before_the_first_target_needs_no_note(tmp_path, capsys):
    # The robot's frame is the program's at the first target: a length in force from there on is part of it.
    text = PROGRAM.replace("G43.1 Z30\n", "").replace("G49\n", "").replace("G0 X10 Y10 Z5\n", "G43 H1\nG0 X10 Y10 Z5\n", 1)
    _, report = _rewrite(tmp_path, text)
    assert "tool length" not in capsys.readouterr().err
    assert report["tool_length_gradient"] is None
