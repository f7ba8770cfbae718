"""The real G-code corpus under the default policy, as a new user would run it.

Each of the corpus's programs is rewritten with the example gantry's
signature, its travels widened so that only the programs' semantics count
(issue 13's measure). A program is either rewritten (the tool's read-back
has verified its output) or refused for a reason nothing offline could
know, or a construct that is refused by name; the reasons are pinned here,
so a program that starts failing for another reason fails this test.
The corpus lives outside the repository (``../shared/corpus/gcode``); the
tests skip with a reason when it is absent.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from independent import gantry_data, gantry_landing, gcode_moves, lathe_contour, sample

from rewriter.cli import main

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus" / "gcode"
PROGRAMS = sorted(p for p in CORPUS.glob("*") if p.suffix.lower() in {".nc", ".ngc", ".gcode"}) \
    if CORPUS.is_dir() else []
pytestmark = pytest.mark.skipif(not PROGRAMS, reason=f"the shared G-code corpus is not at {CORPUS}")

#: The programs refused under the default policy, and what their first error says.
REFUSED = {
    # Nothing offline can know these: origins and offsets in force before the program starts.
    "g53.ngc": "the G92 offset in force when the program starts",
    "g76.ngc": "the G92 offset in force when the program starts",
    "metric_pipe.ngc": "set where the machine's position was unknown",
    "mmount.ngc": "the origin of G55, which the program does not set",
    "rgh.ngc": "the origin of G54, which the program does not set",
    # Y is never stated before the first call; `--start Y=0` rewrites it.
    "cone.ngc": "give it with --start",
}


@pytest.fixture(scope="module")
def wide_gantry(tmp_path_factory) -> Path:
    text = (ROOT / "signatures" / "cartesian-example.toml").read_text()
    wide, count = re.subn(r"(?m)^travel = \[.*\]$", "travel = [-100000.0, 100000.0]", text)
    assert count == 3  # one per axis
    path = tmp_path_factory.mktemp("signature") / "wide.toml"
    path.write_text(wide)
    return path


@dataclass(frozen=True)
class Run:
    """One corpus program rewritten from the command line: exit code, standard error, and its report."""

    code: int
    err: str
    written: bool
    targets: int  # the report's rows: every run of a line that carries robot positions
    compensated: int  # of them, those that land within 1 µm of their intended point


@pytest.fixture(scope="module")
def runs(wide_gantry, tmp_path_factory) -> dict[str, Run]:
    """Each program once, as a new user would run it, with a report (shared by the tests below)."""
    folder = tmp_path_factory.mktemp("corpus")
    result = {}
    for program in PROGRAMS:
        out, report, err = folder / program.name, folder / f"{program.name}.json", io.StringIO()
        with contextlib.redirect_stderr(err):
            code = main(["rewrite", str(program), "-s", str(wide_gantry), "-o", str(out), "--report", str(report)])
        rows = [(t, p["error_unit"]) for p in json.loads(report.read_text())["programs"] for t in p["targets"]] \
            if code == 0 else []
        landed = sum(t["error_after"] <= (1e-3 if unit == "mm" else 1e-3 / 25.4) for t, unit in rows)
        result[program.name] = Run(code, err.getvalue(), out.exists(), len(rows), landed)
    return result


@pytest.mark.parametrize("program", PROGRAMS, ids=lambda p: p.name)
def test_each_program_is_rewritten_or_refused_for_its_known_reason(program, runs):
    run = runs[program.name]
    assert "Traceback" not in run.err
    if program.name in REFUSED:
        assert run.code == 123 and not run.written
        first = next(line for line in run.err.splitlines() if ": error: " in line or line.startswith("error: "))
        assert REFUSED[program.name] in first
    else:
        assert run.code == 0, run.err
        assert run.written


def test_at_least_four_in_five_programs_are_rewritten():
    rewritten = [p for p in PROGRAMS if p.name not in REFUSED]
    assert set(REFUSED) <= {p.name for p in PROGRAMS}  # every pinned refusal is still in the corpus
    assert len(rewritten) >= 0.8 * len(PROGRAMS)  # 28 of 34 today: issue 13's bar


def test_at_least_97_percent_of_the_rewritten_programs_targets_are_compensated(runs):
    # Issue 13's second bar, over every target (each run of a line) of the programs rewritten: the share that
    # lands within 1 µm of its intended point, by the report's evaluation of the identified model (the files'
    # landings are judged independently above and below). Left as written today: the lathe demo's 42 (it never
    # states Y) and about one a program (a first move before X and Y are stated), of about 328,000.
    rewritten = [run for name, run in runs.items() if name not in REFUSED]
    targets, compensated = sum(run.targets for run in rewritten), sum(run.compensated for run in rewritten)
    assert targets > 300_000
    assert compensated / targets >= 0.97


def test_useful_subroutines_lands_on_every_run_and_its_half_circles_stay_half_circles(wide_gantry, tmp_path):
    # Two subroutines called with other arguments each time; the slot cutter's ends are R-form half circles
    # (R = half the chord), whose R is written short of the corrected half chord so that the controller
    # makes the half circle on it. Judged from the output file (inch), through the tests' gantry equations;
    # the tests' evaluator refuses an R LinuxCNC would refuse.
    program, out = CORPUS / "useful-subroutines.ngc", tmp_path / "useful-subroutines.ngc"
    assert main(["rewrite", str(program), "-s", str(wide_gantry), "-o", str(out), "-q"]) == 0
    data = gantry_data(wide_gantry)
    intended, commanded = gcode_moves(program), gcode_moves(out)
    assert len(intended) == len(commanded) > 40 and {m.units for m in intended} == {"in"}
    wanted, ends = np.array([m.end for m in intended]) * 25.4, np.array([m.end for m in commanded]) * 25.4
    known = ~np.isnan(wanted).any(axis=1)
    assert np.abs(gantry_landing(data, ends[known]) - wanted[known]).max() < 1e-3  # mm
    assert np.abs(gantry_landing(data, wanted[known]) - wanted[known]).max() > 0.05  # what it corrects
    halves = [(a, b) for a, b in zip(intended, commanded) if a.kind == "arc" and b"r#10" in
              program.read_bytes().splitlines()[a.line - 1]]
    assert len(halves) == 16 and all(b.kind == "arc" for _, b in halves)
    for a, b in halves:
        assert np.linalg.norm(gantry_landing(data, sample(b, 200) * 25.4) - sample(a, 200) * 25.4,
                              axis=1).max() < 5e-3


def test_cam_whose_loops_become_expressions_lands_on_every_run(wide_gantry, tmp_path):
    # cam.ngc's passes run one subroutine-like loop per Z level and radius: its arcs leave Z out, which the
    # rewrite carries as the expression that set it. Judged from the output file, evaluated run by run,
    # through the tests' own gantry equations.
    program, out = CORPUS / "cam.ngc", tmp_path / "cam.ngc"
    assert main(["rewrite", str(program), "-s", str(wide_gantry), "-o", str(out), "-q"]) == 0
    data = gantry_data(wide_gantry)
    intended, commanded = gcode_moves(program), gcode_moves(out)
    assert len(intended) == len(commanded) > 300
    wanted, ends = np.array([m.end for m in intended]), np.array([m.end for m in commanded])
    known = ~np.isnan(wanted).any(axis=1)
    assert np.abs(gantry_landing(data, ends[known]) - wanted[known]).max() < 1e-3  # mm
    assert np.abs(gantry_landing(data, wanted[known]) - wanted[known]).max() > 0.05  # what it corrects
    arcs = [(a, b) for a, b in zip(intended, commanded) if a.kind == "arc" and not np.isnan(a.start).any()]
    assert len(arcs) > 100 and all(b.kind == "arc" for _, b in arcs)
    for a, b in arcs:
        assert np.linalg.norm(gantry_landing(data, sample(b, 200)) - sample(a, 200), axis=1).max() < 5e-3


def test_the_lathe_demo_lands_its_contour_on_a_lathe_once_y_is_given(wide_gantry, tmp_path, capsys):
    # Its three cycles read subroutine o100 as their contour. It never states Y, so by default every target is
    # left as written and said; on a signature without errors that couple Y with X and Z (a lathe's), and
    # with --start Y=0, the contour and the cycles' start points land where the program says.
    program, out = CORPUS / "lathe_g70_71_demo.ngc", tmp_path / "demo.ngc"
    assert main(["rewrite", str(program), "-s", str(wide_gantry), "-o", str(out)]) == 0
    assert "give --start Y=... (on 3 runs of the line)" in capsys.readouterr().err
    text, count = re.subn(r"(?ms)^(\[identified\]\n)xy = [^\n]*\n(xz = [^\n]*\n)yz = [^\n]*\norigin = [^\n]*\n",
                          r"\1xy = 0.0\n\2yz = 0.0\norigin = [0.050, 0.0, 0.0]\n", wide_gantry.read_text())
    assert count == 1
    lathe = tmp_path / "lathe.toml"
    lathe.write_text(text)
    assert main(["rewrite", str(program), "-s", str(lathe), "-o", str(out), "--start", "Y=0"]) == 0
    original, written = program.read_text(), out.read_text()
    starts = [[(float(x), float(z)) for x, z in re.findall(r"G7[01][.\d]* Q100 X(\S+) Z(\S+)", t)]
              for t in (original, written)]
    assert len(starts[0]) == 3
    wanted, got = lathe_contour(original, "100", starts[0][0]), lathe_contour(written, "100", starts[1][0])
    assert len(got) == len(wanted) == 19
    data = gantry_data(lathe)
    landed = gantry_landing(data, np.array([[x, 0.0, z] for x, z in got + starts[1]]))[:, [0, 2]]
    assert np.abs(landed - np.array(wanted + starts[0])).max() < 1.5e-4
    assert np.abs(np.array(got) - np.array(wanted)).max() > 0.04  # corrected: the origin is 50 µm off in X
