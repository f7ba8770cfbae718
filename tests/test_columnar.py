"""The columnar lane against the whole-file pipeline: same bytes out, or it declines.

The lane (:mod:`rewriter.pipeline.columnar`) is a second implementation of a subset
of the rewrite. Every test here runs both on the same program and requires
byte-identical output whenever the lane takes the program; where the
whole-file path fails, the lane must decline (an error is never swallowed).
Small chunk sizes force the state that crosses chunks (modal state,
positions, last command) to be carried many times per program.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import subprocess
import sys
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rewriter.pipeline.options import ArcMode
from rewriter.pipeline.columnar import Declined, rewrite_file
from rewriter.pipeline.columnar import lane as lane_module
from rewriter.pipeline.columnar.spelling import SCALE_DECIMALS, spell
from rewriter.errors import RewriterError, VerificationError
from rewriter.ir import Dialect
from rewriter.text.numbers import format_like
from rewriter.pipeline.rewrite import RewriteOptions, rewrite_text
from rewriter.robot.signature import load_signature
from rewriter.text.source import SourceText

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus" / "gcode"
PREXYT = load_signature(ROOT / "signatures" / "prexyt-ets.toml")
GANTRY = load_signature(ROOT / "signatures" / "cartesian-example.toml")
WIDE = load_signature(ROOT / "tests" / "data" / "signatures" / "wide-gantry.toml")
NOMINAL = load_signature(ROOT / "signatures" / "prexyt-nominal.toml")


def _generator():
    spec = importlib.util.spec_from_file_location("bench_generate", ROOT / "benchmarks" / "generate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


generate = _generator()


def whole_file(path: Path, signature, tolerance: float | None = 5e-6) -> bytes | None:
    """The whole-file pipeline's output, or None when it fails."""
    source = SourceText.from_bytes(path.read_bytes(), str(path))
    try:
        result = rewrite_text(source, Dialect.GCODE, signature, RewriteOptions(max_deviation=tolerance))
    except RewriterError:
        return None
    return result.text.encode("latin-1")


def lane(path: Path, tmp: Path, signature, tolerance: float | None = 5e-6, chunk: int = 1 << 20) -> bytes | None:
    """The lane's output, or None when it declines."""
    out = tmp / f"lane-{path.name}"
    out.unlink(missing_ok=True)
    try:
        rewrite_file(path, out, signature, tolerance, chunk_bytes=chunk)
    except Declined:
        assert not out.exists()
        return None
    return out.read_bytes()


def agree(path: Path, tmp: Path, signature, tolerance: float | None = 5e-6, chunk: int = 1 << 20) -> bytes:
    """Both paths, which must take the program and give the same bytes."""
    expected = whole_file(path, signature, tolerance)
    assert expected is not None, "the whole-file path should take this program"
    got = lane(path, tmp, signature, tolerance, chunk)
    assert got is not None, "the lane should take this program"
    assert got == expected
    return got


@pytest.mark.parametrize("profile, signature", [("prexyt", PREXYT), ("gantry", GANTRY)])
@pytest.mark.parametrize("chunk", [300, 4096, 1 << 20])
def test_generated_cam_programs_agree_byte_for_byte(tmp_path, profile, signature, chunk):
    path = generate.write_gcode(tmp_path / f"{profile}.ngc", 3000, 11, profile, arcs=False)
    out = agree(path, tmp_path, signature, chunk=chunk)
    assert out != path.read_bytes()  # compensated: the check above is not between two copies


@pytest.mark.parametrize("tolerance", [None, 5e-6])
def test_without_a_tolerance_and_with_it(tmp_path, tolerance):
    path = generate.write_gcode(tmp_path / "p.ngc", 2000, 5, "prexyt", arcs=False)
    agree(path, tmp_path, PREXYT, tolerance, chunk=2048)


SPELLINGS = """\
%
(spellings the lane must write as the planner does)
G21 G90 G17
N10 G0 X201.891 Y212.074 Z1.442 C8.973
N20 G1 X202.2891 Y211.6324 C9.092 F2534
n30 g1 x202.5 y211.5 c9.1
G1X202.75Y211.25C9.15
G1 X+202.8 Y211.3 C9.2
G1 X203. Y211. C9.
X203.1 Y211.1 ; only X and Y: C is carried (added only if it must move)
x203.2 y211.2 (lower case)
X203.3Y211.3
G1 X203.4 Y211.4 C.5 M3 S1000
M30
"""


GANTRY_LINES = """\
G21 G90
G0 X100 Y100 Z20
G1 Y120 Z25 F800 (no X: the Y axis leans on X, so an X word is added)
y150
Y180Z22
G1 X300.5 Y200.25 Z20. M8
"""


def test_spellings_agree(tmp_path):
    path = tmp_path / "spellings.ngc"
    path.write_bytes(SPELLINGS.encode())
    out = agree(path, tmp_path, PREXYT, chunk=64).decode().splitlines()
    assert out[1].startswith("(compensated by rewriter")  # after the % line


def test_words_a_line_lacks_are_added_as_the_planner_adds_them(tmp_path):
    path = tmp_path / "gantry.ngc"
    path.write_text(GANTRY_LINES)
    out = agree(path, tmp_path, GANTRY, chunk=40).decode().splitlines()[1:]
    added = [a for a, b in zip(out, GANTRY_LINES.splitlines()) if a.lower().count("x") > b.lower().count("x")]
    assert len(added) == 3  # the added-word path ran, in upper, lower and glued style
    assert " x" in added[1] and " " not in added[2]


def test_crlf_inch_and_a_last_line_without_a_break(tmp_path):
    text = "G20 G90\r\nG0 X7.9 Y5.1 Z0.1\r\nG1 X8.0 Y5.2 F20\r\nX8.1 Y5.3\r\nY5.4"
    path = tmp_path / "inch.nc"
    path.write_bytes(text.encode())
    out = agree(path, tmp_path, GANTRY, chunk=16)
    assert out.count(b"\r\n") == text.count("\r\n") + 1  # the marker line took the file's break


def test_a_barrier_makes_positions_unknown_again(tmp_path):
    """After M99 (in a main program, back to its start) nothing is known: a target giving every robot word is
    fine, a partial one is not."""
    full = "G21 G90\nG0 X10 Y10 Z10\nM99\nG1 X20 Y20 Z20 F100\nX21\n"
    path = tmp_path / "barrier.ngc"
    path.write_text(full)
    agree(path, tmp_path, GANTRY, chunk=12)
    path.write_text(full.replace("G1 X20 Y20 Z20", "G1 X20 Y20"))
    assert whole_file(path, GANTRY) is None
    assert lane(path, tmp_path, GANTRY) is None


def _g91_program(path: Path, seed: int, moves: int, absolute_every: float = 0.05) -> Path:
    """A G91 program on the PreXYT's workspace (Z for a gantry): steps of up to 3 mm and 1 degree, some lines lacking words,
    now and then an absolute line in between."""
    rng = np.random.default_rng(seed)
    lines, position = ["%", "G21 G90 G17", "G0 X150 Y100 Z10 C0", "G1 F600", "G91"], np.array([150.0, 100.0, 0.0])
    for _ in range(moves):
        wanted = np.clip(position + rng.uniform(-3, 3, 3) * [1, 1, 0.3], [125, 65, -9], [275, 215, 9])
        step = np.round(wanted - position, 3)
        position = position + step
        if rng.random() < absolute_every:
            lines += ["G90", "G1 X%.3f Y%.3f C%.3f" % tuple(position), "G91"]
            continue
        words = [f"{letter}{value:.3f}" for letter, value in zip("XYC", step) if rng.random() < 0.8] or [f"X{step[0]:.3f}"]
        lines.append(("G1 " if rng.random() < 0.3 else "") + " ".join(words))
    path.write_text("\n".join([*lines, "G90", "M30", "%"]) + "\n")
    return path


@pytest.mark.parametrize("signature", [PREXYT, GANTRY], ids=["prexyt", "gantry"])
@pytest.mark.parametrize("chunk", [300, 4096, 1 << 20])
def test_g91_programs_agree_byte_for_byte(tmp_path, signature, chunk):
    """Steps written as the planner writes them: from where the target before left the robot."""
    path = _g91_program(tmp_path / "g91.ngc", 3, 1500)
    out = agree(path, tmp_path, signature, chunk=chunk)
    assert out != path.read_bytes()


def test_a_g91_step_after_a_finer_position_is_left_to_the_whole_file_path(tmp_path):
    """The planner carries what a coarser step's spelling drops; the lane does not, so it declines."""
    path = tmp_path / "carry.ngc"
    path.write_text("G21 G90\nG0 X150.123456 Y100 C0\nG91 G1 X1.5 F600\nX1.5\nG90\n")
    assert whole_file(path, PREXYT) is not None
    with pytest.raises(Declined, match="G91 step"):
        rewrite_file(path, tmp_path / "out.ngc", PREXYT, 5e-6)


@pytest.mark.parametrize("line, why", [
    ("G2 I5 J0", "full circle"),
    ("G2 X30 Y20 I5 J0 P2", "turns"),
    ("G92 X0 Y0", "define position"),
    ("G55 G1 X30 Y20", "coordinate system"),
    ("G1 X[10+2] Y20", "computed"),
    ("G1 X700 Y20", "cannot reach"),
])
def test_what_the_lane_does_not_reproduce_it_declines(tmp_path, line, why):
    path = tmp_path / "p.ngc"
    path.write_text(f"G21 G90\nG0 X10 Y10 Z10\nG1 X20 Y20 F100\n{line}\nG1 X25 Y25 Z12\n")
    with pytest.raises(Declined, match=why):
        rewrite_file(path, tmp_path / "out.ngc", GANTRY, 5e-6)
    assert not (tmp_path / "out.ngc").exists()


def test_a_move_right_after_a_change_of_units_is_declined(tmp_path):
    path = tmp_path / "units.ngc"
    path.write_text("G21 G90\nG0 X10 Y10 Z10\nG1 X20 Y20 F100\nG20 G1 X1 Y1 Z1\n")
    assert whole_file(path, GANTRY) is not None
    with pytest.raises(Declined, match="units"):
        rewrite_file(path, tmp_path / "out.ngc", GANTRY, 5e-6)


def test_without_options_a_split_segment_is_left_to_the_whole_file_path(tmp_path):
    """A long rotating PreXYT line bows more than 2 µm: it must be split, which the lane itself does not do;
    without options to rewrite a part with, it declines (with them, see test_columnar_parts.py)."""
    path = tmp_path / "long.ngc"
    path.write_text("G21 G90\nG0 X160 Y100 C-8\nG1 X240 Y180 C8 F500\n")
    assert whole_file(path, PREXYT, 2e-6).count(b"\n") > path.read_bytes().count(b"\n") + 1
    with pytest.raises(Declined, match="split"):
        rewrite_file(path, tmp_path / "out.ngc", PREXYT, 2e-6)


def test_a_marked_program_is_declined_so_the_whole_file_path_refuses_it(tmp_path):
    path = generate.write_gcode(tmp_path / "p.ngc", 200, 3, "prexyt", arcs=False)
    once = tmp_path / "once.ngc"
    rewrite_file(path, once, PREXYT, 5e-6)
    with pytest.raises(Declined, match="marker"):
        rewrite_file(once, tmp_path / "twice.ngc", PREXYT, 5e-6)


def test_identity_signature_returns_the_program_untouched(tmp_path):
    path = generate.write_gcode(tmp_path / "p.ngc", 2000, 8, "prexyt", arcs=True)  # arcs: read, not rewritten
    out = tmp_path / "same.ngc"
    assert rewrite_file(path, out, NOMINAL, 5e-6, chunk_bytes=1000).changed is False
    assert out.read_bytes() == path.read_bytes() == whole_file(path, NOMINAL)


@pytest.mark.parametrize("parallel", [False, True])
def test_a_failure_in_a_late_chunk_leaves_no_output(tmp_path, monkeypatch, parallel):
    path = generate.write_gcode(tmp_path / "p.ngc", 3000, 2, "prexyt", arcs=False)
    out = tmp_path / "out.ngc"
    out.write_bytes(b"an older output that must survive\n")
    original = lane_module.Checker.check

    def fail_late(self, text, commanded, start):  # the worker process inherits this patch (fork)
        if start.line > 1500:
            raise VerificationError(str(path), "injected failure in a late chunk")
        return original(self, text, commanded, start)

    monkeypatch.setattr(lane_module.Checker, "check", fail_late)
    with pytest.raises(VerificationError, match="injected"):
        rewrite_file(path, out, PREXYT, 5e-6, chunk_bytes=8192, parallel=parallel)
    assert out.read_bytes() == b"an older output that must survive\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.ngc", "p.ngc"]  # no temporary left


@pytest.mark.parametrize("profile, signature", [("prexyt", PREXYT), ("gantry", GANTRY)])
def test_the_worker_process_gives_the_same_bytes(tmp_path, profile, signature):
    path = generate.write_gcode(tmp_path / "p.ngc", 4000, 21, profile, arcs=False)
    expected = whole_file(path, signature)
    out = tmp_path / "out.ngc"
    assert rewrite_file(path, out, signature, 5e-6, chunk_bytes=4096, parallel=True).changed
    assert out.read_bytes() == expected


def test_the_worker_process_declines_like_the_lane(tmp_path):
    path = generate.write_gcode(tmp_path / "p.ngc", 4000, 22, "gantry", arcs=False)
    text = path.read_text()
    assert text.endswith("M2\n")
    path.write_text(text[: -len("M2\n")] + "G1 X700 Y20 Z20\nM2\n")  # out of the gantry's travel, in the last chunk
    with pytest.raises(Declined, match="cannot reach"):
        rewrite_file(path, tmp_path / "out.ngc", GANTRY, 5e-6, chunk_bytes=4096, parallel=True)
    assert not (tmp_path / "out.ngc").exists()


def test_the_cli_takes_the_lane_and_gives_the_whole_file_output(tmp_path):
    path = generate.write_gcode(tmp_path / "p.ngc", 1500, 6, "gantry", arcs=False)
    out = tmp_path / "cli.ngc"
    done = subprocess.run([sys.executable, "-m", "rewriter", "rewrite", str(path), "-s",
                           str(ROOT / "signatures" / "cartesian-example.toml"), "-o", str(out)],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert out.read_bytes() == whole_file(path, GANTRY)


def test_corpus_programs_agree_or_are_declined(tmp_path):
    if not CORPUS.is_dir():
        pytest.skip(f"corpus not found at {CORPUS}")
    taken = 0
    for path in sorted(CORPUS.iterdir()):
        if path.suffix == ".md" or path.stat().st_size > 500_000:
            continue  # the big ones take the whole-file path minutes
        got = lane(path, tmp_path, WIDE, chunk=4096)
        if got is None:
            continue
        assert got == whole_file(path, WIDE), path.name
        taken += 1
    assert taken >= 2  # b-index and fractional line numbers: plain absolute programs


_LITERALS = st.from_regex(r"\A[-+]?([0-9]{1,4}(\.[0-9]{0,5})?|\.[0-9]{1,5})\Z")


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(_LITERALS, st.floats(-9999, 9999, allow_nan=False), st.integers(0, 6)),
                min_size=1, max_size=40))
def test_spelling_many_numbers_matches_format_like_one_by_one(cases):
    texts = [t for t, _, _ in cases]
    values = np.array([v for _, v, _ in cases])
    minimum = np.array([m for _, _, m in cases])
    changed, spelled, scaled = spell(values, texts, minimum)
    out = list(texts)
    for i, text in zip(changed.tolist(), spelled):
        out[i] = text
    for text, value, places, got, q in zip(texts, values, minimum, out, scaled):
        assert got == format_like(float(value), text, min_decimals=int(places))
        assert q == int(Decimal(got) * 10**SCALE_DECIMALS)  # the scaled value is what the text says


def test_chunk_checks_must_chain(tmp_path, monkeypatch):
    """A read-back that ends somewhere other than where the next chunk's starts fails the program."""
    path = generate.write_gcode(tmp_path / "p.ngc", 3000, 4, "gantry", arcs=False)
    original = lane_module.Checker.check

    def lose_a_line(self, text, commanded, start):
        end = original(self, text, commanded, start)
        return dataclasses.replace(end, line=end.line + 1) if start.line > 1000 else end

    monkeypatch.setattr(lane_module.Checker, "check", lose_a_line)
    with pytest.raises(VerificationError, match="does not end where"):
        rewrite_file(path, tmp_path / "out.ngc", GANTRY, 5e-6, chunk_bytes=8192)
    assert not (tmp_path / "out.ngc").exists()


PRINT = """\
; a slicer's habits: extruder words, G92 E0 resets, M codes, ; comments
M82 ; absolute extrusion
M104 S200
G21
G90
G92 E0
G1 X100 Y100 Z0.3 F3000
G1 X120 Y100 E1.2345 F1500
G1 X120 Y120 E2.4690
G92 E0 ; reset: E is not a robot axis, so nothing is unknown
G1 X100 Y120 E1.2345
G1 Z0.6 F600 ; a layer change moves only Z
G1 X100 Y100 E2.5
M107
"""


def test_a_slicer_program_with_extruder_resets_agrees(tmp_path):
    path = tmp_path / "print.gcode"
    path.write_text(PRINT)
    out = agree(path, tmp_path, GANTRY, chunk=80).decode()
    lines = out.splitlines()
    assert sum(line.startswith("G92 E0") for line in lines) == 2 and "E1.2345" in out  # passed through


@pytest.mark.parametrize("profile, signature", [("prexyt", PREXYT), ("gantry", GANTRY)])
@pytest.mark.parametrize("chunk", [300, 1 << 20])
@pytest.mark.parametrize("relative", [False, True], ids=["G90", "G91"])
def test_programs_with_arcs_agree_byte_for_byte(tmp_path, profile, signature, chunk, relative):
    """The generator's arcs: I/J, helical (with Z), and R form, kept as arcs by both paths (in G91 too)."""
    path = generate.write_gcode(tmp_path / f"{profile}.ngc", 3000, 12, profile, arcs=True, relative=relative)
    assert sum(line.startswith(("G2", "G3")) for line in path.read_text().splitlines()) > 30
    agree(path, tmp_path, signature, chunk=chunk)


def test_arcs_through_the_worker_process(tmp_path):
    path = generate.write_gcode(tmp_path / "p.ngc", 4000, 13, "prexyt", arcs=True)
    out = tmp_path / "out.ngc"
    assert rewrite_file(path, out, PREXYT, 5e-6, chunk_bytes=4096, parallel=True).changed
    assert out.read_bytes() == whole_file(path, PREXYT)


ARCS = """\
G21 G90 G17
G0 X100 Y100 Z10
G1 X110 Y100 F500
G2 X120 Y110 I0 J10 (centre relative to the start)
G3 X110 Y120 R10 (radius form)
G90.1
G2 X100 Y110 I110 J110 (absolute centre)
G91.1
G3 X110 Y100 R-10 Z12 (negative R: the long way round, helical)
G1 X120 Y100
"""


ARCS_INCH = """\
G20 G90 G17
G0 X4 Y4 Z0.4
G1 X4.4 Y4 F20
G2 X4.8 Y4.4 I0 J0.4
G3 X4.4 Y4.8 R0.4
G3 X4 Y4.4 I-0.4 J0 Z0.45
"""


ARCS_PLANES = """\
G21 G90
G0 X100 Y100 Z10
G18 G1 X110 Z10 F500
G2 X120 Z20 I0 K10 (ZX plane)
G19 G3 Y110 Z30 J0 K10 (YZ plane)
G17 G2 X130 Y120 I10 J0
G1 X120 Y100
"""


ARCS_G91 = """\
G21 G90 G17
G0 X100 Y100 Z10
G91 G1 X10 F500
G2 X10 Y10 I0 J10 (IJ from the start, as in G90)
G3 X-10 Y10 R10
X-10 Y-10 R-10 Z2 (modal G3, the long way round, helical)
G90.1
G2 X10 Y-10 I100 J100 (G90.1: an absolute centre, G91 end words)
G91.1
G1 X5 Y5
G90
G1 X120 Y100
"""


@pytest.mark.parametrize("text", [ARCS, ARCS_INCH, ARCS_PLANES, ARCS_G91], ids=["mm", "inch", "planes", "g91"])
def test_arc_forms_agree(tmp_path, text):
    path = tmp_path / "arcs.ngc"
    path.write_text(text)
    agree(path, tmp_path, GANTRY, chunk=64)


def test_an_arc_whose_new_centre_needs_a_word_the_line_lacks_is_declined(tmp_path):
    """The compensated centre has a J offset; the lane does not add centre words (the whole-file path does)."""
    path = tmp_path / "arcs.ngc"
    path.write_text(ARCS_PLANES.replace("I10 J0", "I10"))
    with pytest.raises(Declined, match="line 6: an arc whose centre needs a word it lacks"):
        rewrite_file(path, tmp_path / "out.ngc", GANTRY, 5e-6)
    assert not (tmp_path / "out.ngc").exists()
    assert whole_file(path, GANTRY) is not None


def test_a_change_of_units_keeps_the_machine_where_it_is(tmp_path):
    """G21 after G20: the Z the next line lacks is still 0.45 in = 11.43 mm. The whole-file path re-expresses
    carried positions in the new units; the lane leaves such programs to it (found in review: both wrote
    Z0.45, 11 mm too low, on the line after G21)."""
    path = tmp_path / "units.ngc"
    path.write_text("G20 G90 G17\nG0 X4 Y4 Z0.45\nG21\nG0 X110 Y110\nG1 X110 Y110 Z11.43\n")
    with pytest.raises(Declined, match="line 4: the units change between targets"):
        rewrite_file(path, tmp_path / "out.ngc", GANTRY, 5e-6)
    out = whole_file(path, GANTRY).decode()
    line = out.splitlines()[4]  # the marker is line 1
    assert line.startswith("G0 X") and " Z" in line
    assert abs(float(line.split(" Z")[1]) - 11.43) < 0.01


def test_keeping_no_arcs_keeps_none():
    from rewriter.pipeline.binding import binding_for
    from rewriter.pipeline.interior import ArcBatch, PathMaps, keep_arcs

    none = ArcBatch(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 2), dtype=np.int64), np.zeros((0, 2)),
                    np.zeros(0, dtype=bool), np.zeros(0))
    kept = keep_arcs(none, "mm", PathMaps(binding_for(GANTRY, Dialect.GCODE), GANTRY), 5e-6)
    assert kept.keep.shape == (0,) and kept.centres.shape == (0, 2) and kept.turns.shape == (0,)


def test_an_arc_both_paths_linearize_is_declined(tmp_path):
    """--arcs linearize turns every arc into chords: the whole-file path's job."""
    path = generate.write_gcode(tmp_path / "p.ngc", 500, 14, "gantry", arcs=True)
    with pytest.raises(Declined, match="linearize"):
        rewrite_file(path, tmp_path / "out.ngc", GANTRY, 5e-6, arcs=ArcMode.LINEARIZE)


def test_the_read_back_catches_an_arc_whose_centre_was_not_rewritten(tmp_path, monkeypatch):
    """Without its new centre words a compensated arc fails a controller's radius check: the check must see it."""
    path = tmp_path / "arcs.ngc"
    path.write_text(ARCS)
    monkeypatch.setattr(lane_module.Lane, "_arc_words", lambda self, *args: None)
    with pytest.raises(VerificationError, match="radii differ"):
        rewrite_file(path, tmp_path / "out.ngc", GANTRY, 5e-6)
    assert not (tmp_path / "out.ngc").exists()


def test_a_g91_step_with_more_decimals_than_the_lane_compares_is_declined_not_an_internal_error(tmp_path):
    """Found by benchmarks/fuzz.py: a 26-decimal G91 word made the lane raise ValueError (a negative power of
    ten) instead of leaving the program to the whole-file path, which rewrites it."""
    path = tmp_path / "steps.ngc"
    path.write_text("G21\nG90 G0 X160 Y90 C0\nG91\nG1 X80 C5.00000000000000000000000001 F1500\nY80 C5\nG90\nM2\n")
    with pytest.raises(Declined, match="more digits than the lane compares"):
        rewrite_file(path, tmp_path / "out.ngc", PREXYT, 5e-6)
    assert not (tmp_path / "out.ngc").exists()
    source = SourceText.from_bytes(path.read_bytes(), str(path))
    assert rewrite_text(source, Dialect.GCODE, PREXYT, RewriteOptions()).changed


@pytest.mark.parametrize("chunk", [64, 1 << 20])
def test_a_program_ending_in_m30_streams_and_a_move_after_its_end_is_declined(tmp_path, chunk):
    # Nothing after M2 or M30 runs: the whole-file path leaves such a move as written, with a note; the lane
    # takes the program whose end only a % follows, and declines the one with a move after it.
    body = "".join(f"G1 X{100 + i} Y{50 + i % 9} Z{5 + i % 3} F300\n" for i in range(40))
    ended = tmp_path / "ended.ngc"
    ended.write_text(f"G21 G90\n{body}M30\n%\n")
    agree(ended, tmp_path, GANTRY, chunk=chunk)
    after = tmp_path / "after.ngc"
    after.write_text(f"G21 G90\n{body}M30\nG0 X300 Y300 Z10\n")
    assert lane(after, tmp_path, GANTRY, chunk=chunk) is None
    expected = whole_file(after, GANTRY)
    assert expected is not None and expected.decode().splitlines()[-1] == "G0 X300 Y300 Z10"
