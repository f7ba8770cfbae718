"""Galil ``CR`` kept as an arc where the correction along it is a similarity within the tolerance.

The output is read here, not by the rewriter: the ``CR``'s three numbers
are turned into the arc the controller runs (DMC-4103 CR: radius in counts,
start angle and sweep in degrees), which the identified gantry of
``tests/independent.py`` then follows; it must stay within the tolerance
of the intended arc and end where the intended arc ends.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np

from independent import distance_to_polyline, gantry_landing

from rewriter.cli import main

ROOT = Path(__file__).resolve().parents[1]
GANTRY = ROOT / "signatures" / "cartesian-example.toml"
MM_PER_COUNT = 5.0 / 2000
PROGRAM = "DP 0,0,0\nPA 20000,20000,20000;BG ABC;AM ABC\nVM AB\nCR 10000,-90,180\nVP 20000,16000\nVE\nBGS;AM S\n"


def _rewrite(tmp_path: Path, *extra: str) -> str:
    (tmp_path / "cr.dmc").write_text(PROGRAM)
    done = subprocess.run([sys.executable, "-m", "rewriter", "rewrite", str(tmp_path / "cr.dmc"), "-s", str(GANTRY),
                           "-o", str(tmp_path / "out.dmc"), *extra], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return (tmp_path / "out.dmc").read_text()


def _intended_arc() -> np.ndarray:
    # CR 10000,-90,180 from (20000, 20000): centre (20000, 30000), half a turn counterclockwise.
    angles = np.radians(-90 + 180 * np.linspace(0, 1, 4000))
    return (np.array([20000, 30000]) + 10000 * np.column_stack([np.cos(angles), np.sin(angles)])) * MM_PER_COUNT


def test_an_arc_the_correction_keeps_round_stays_a_cr_on_path(tmp_path: Path) -> None:
    text = _rewrite(tmp_path, "--max-deviation", "0.01")
    lines = text.splitlines()
    cr = [line for line in lines if line.startswith("CR ")]
    assert len(cr) == 1 and sum(line.startswith("VP ") for line in lines) == 1  # nothing split
    r, theta0, sweep = (float(v) for v in re.fullmatch(r"CR (\S+),(\S+),(\S+)", cr[0]).groups())
    assert r == int(r) and cr[0] != "CR 10000,-90,180"
    pa = [int(v) for v in lines[2].split(";")[0][3:].split(",")]
    start = np.array(pa[:2], dtype=float)
    centre = start - r * np.array([np.cos(np.radians(theta0)), np.sin(np.radians(theta0))])
    angles = np.radians(theta0 + sweep * np.linspace(0, 1, 400))
    path = centre + r * np.column_stack([np.cos(angles), np.sin(angles)])
    data = tomllib.loads(GANTRY.read_text())
    z = pa[2] * MM_PER_COUNT
    real = gantry_landing(data, np.column_stack([path * MM_PER_COUNT, np.full(len(path), z)]))
    worst = distance_to_polyline(real[:, :2], _intended_arc()).max()
    assert worst <= 0.01 + MM_PER_COUNT / 2
    # It ends where the intended arc ends (20000, 40000), within the rounding of its whole-count radius.
    assert np.abs(real[-1, :2] - np.array([20000, 40000]) * MM_PER_COUNT).max() <= 1.5 * MM_PER_COUNT


def _commands(text: str) -> str:
    """The program without its REM lines (which gclib strips before a download)."""
    return "\n".join(line for line in text.splitlines() if not line.startswith("REM"))


def test_an_arc_the_correction_bends_beyond_the_tolerance_becomes_vp_segments(tmp_path: Path) -> None:
    text = _commands(_rewrite(tmp_path, "--max-deviation", "0.002"))
    assert "CR" not in text and text.count("VP ") > 10


def test_arcs_linearize_makes_vp_segments_at_any_tolerance(tmp_path: Path) -> None:
    text = _commands(_rewrite(tmp_path, "--max-deviation", "0.01", "--arcs", "linearize"))
    assert "CR" not in text and text.count("VP ") > 2


def test_a_linearized_cr_is_named_and_undo_refuses_it_unless_forced(tmp_path, capsys):
    """A CR made VP segments gets a REM note naming it (gclib strips REM lines before a download); --undo
    cannot tell the segments from the program's own, so it refuses, or with --force undoes the segments."""
    source = ROOT / "examples" / "gantry_slot.dmc"
    done, undone = tmp_path / "done.dmc", tmp_path / "undone.dmc"
    assert main(["rewrite", str(source), "-s", str(GANTRY), "-o", str(done), "-q"]) == 0
    lines = done.read_text().splitlines()
    notes = [n for n, line in enumerate(lines) if line.startswith("REM rewriter linearized CR ")]
    arcs = [line.split(";")[0] for line in source.read_text().splitlines() if line.startswith("CR ")]
    assert [lines[n].split(" into ")[0][len("REM rewriter linearized "):] for n in notes] == arcs
    assert all(lines[n + 1].startswith("VP ") for n in notes)
    assert main(["rewrite", str(done), "-s", str(GANTRY), "--undo", "-o", str(undone)]) == 123
    err = capsys.readouterr().err
    assert f"{done}:{notes[0] + 1}:1: undo error: the rewrite turned {arcs[0]} into " in err and not undone.exists()
    assert main(["rewrite", str(done), "-s", str(GANTRY), "--undo", "--force", "-o", str(undone), "-q"]) == 0
    back = undone.read_text()
    assert "rewriter" not in back and "CR " not in _commands(back) and back.count("VP ") > 100
