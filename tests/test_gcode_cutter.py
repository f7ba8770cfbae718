"""Cutter radius compensation (issue 13 item 7): the contour is corrected, and the rewrite says what that costs.

The bound is the correction's gradient in the plane times the tool radius. The tests compute the gradient
from the gantry equations written out in ``tests/independent.py``: the controller's model is the identity,
so the correction is ``M^-1 - I`` of the landing map's linear part ``M``.
"""

from __future__ import annotations

import json
import re
import tomllib

import numpy as np
from independent import ROOT, gantry_correction, gantry_landing

from rewriter.cli import main

GANTRY = ROOT / "signatures" / "cartesian-example.toml"
PROGRAM = "G21 G90 G17\nG0 X10 Y10 Z5\nG41 G1 X20 Y20 F100\nG1 X40 Y20\nG40 G0 X10 Y10\n"


def gantry_gradient() -> float:
    """The spectral norm of d(correction)/d(x, y), from the tests' own gantry model."""
    correction = gantry_correction(tomllib.loads(GANTRY.read_text()))
    return float(np.linalg.norm(correction[:2, :], ord=2))  # rows: d/dx, d/dy; columns: x y z


def test_the_contour_is_corrected_and_the_note_gives_the_bound_per_mm_of_tool_radius(tmp_path, capsys):
    source, out, report = tmp_path / "p.ngc", tmp_path / "out.ngc", tmp_path / "r.json"
    source.write_text(PROGRAM)
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out), "--report", str(report)]) == 0
    err = capsys.readouterr().err
    expected = gantry_gradient()
    assert expected > 1e-4  # the example's squareness makes it worth saying
    note = re.search(r"p\.ngc:3:1: note: cutter compensation \(G41\) is in force for 2 target\(s\).* by up to "
                     r"([\d.]+) µm per mm of tool radius", err)
    assert note is not None, err
    assert abs(float(note.group(1)) - expected * 1e3) <= 0.005 * expected * 1e3 + 1e-3
    gradient = json.loads(report.read_text())["programs"][0]["cutter_gradient"]
    assert abs(gradient - expected) < 1e-9
    # The programmed points themselves land: the contour is what is corrected.
    data = tomllib.loads(GANTRY.read_text())
    for line, wanted in zip(out.read_text().splitlines()[3:5], ([20, 20, 5], [40, 20, 5])):
        words = {m.group(1): float(m.group(2)) for m in re.finditer(r"([XYZ])([-+]?\d*\.?\d+)", line)}
        command = [words["X"], words["Y"], words.get("Z", 5 + 0.0)]
        assert np.abs(gantry_landing(data, command)[:2] - wanted[:2]).max() < 1e-3


def test_without_cutter_compensation_there_is_no_note_and_no_gradient(tmp_path, capsys):
    source, out, report = tmp_path / "p.ngc", tmp_path / "out.ngc", tmp_path / "r.json"
    source.write_text(PROGRAM.replace("G41 ", "").replace("G40 ", ""))
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(out), "--report", str(report)]) == 0
    assert "cutter compensation" not in capsys.readouterr().err
    assert json.loads(report.read_text())["programs"][0]["cutter_gradient"] is None
