"""A program's head through the whole-file pipeline, the rest through the lane: the same bytes as the
whole-file pipeline alone, or the lane declines.

Real programs start where the machine is not known (a homing, a first move that states only Z); the
lane hands those first lines to the whole-file pipeline and goes on from where they leave the machine
(:mod:`rewriter.pipeline.columnar.parts`). Each test compares with the whole-file pipeline run on the
whole program, which is the definition of the rewrite.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rewriter.cli import main
from rewriter.errors import RewriterError
from rewriter.ir import Dialect
from rewriter.pipeline.columnar import Declined, rewrite_file
from rewriter.pipeline.columnar.parts import LOOKAHEAD_LINES, WORTH
from rewriter.pipeline.options import RewriteOptions, Unresolved
from rewriter.pipeline.rewrite import rewrite_text
from rewriter.robot.signature import load_signature
from rewriter.text.source import SourceText

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus" / "gcode"
WIDE = load_signature(ROOT / "tests" / "data" / "signatures" / "wide-gantry.toml")
#: Enough moves that the head is worth handing off (the file is WORTH times the part read to find it).
MOVES = WORTH * (LOOKAHEAD_LINES + 50)


def _moves(count: int, seed: int = 7) -> list[str]:
    rng = np.random.default_rng(seed)
    points = rng.uniform(5.0, 295.0, size=(count, 2))
    return [f"G1 X{x:.3f} Y{y:.3f}" for x, y in points]


def _program(tmp_path: Path, head: list[str], tail: list[str] | None = None, name: str = "p.ngc") -> Path:
    lines = ["%", "(a program whose start the lane cannot read)", *head, "G1 Z-0.5 F300", *_moves(MOVES),
             *(tail or ["G0 Z5", "M30"]), "%"]
    path = tmp_path / name
    path.write_bytes(("\n".join(lines) + "\n").encode("latin-1"))
    return path


def _whole_file(path: Path, options: RewriteOptions) -> tuple[bytes, tuple[str, ...]]:
    source = SourceText.from_bytes(path.read_bytes(), str(path))
    result = rewrite_text(source, Dialect.GCODE, WIDE, options)
    return result.text.encode("latin-1"), result.warnings


def _streamed(path: Path, tmp_path: Path, options: RewriteOptions):
    out = tmp_path / f"lane-{path.name}"
    streamed = rewrite_file(path, out, WIDE, options.max_deviation, head_options=options)
    return out.read_bytes(), streamed


@pytest.mark.parametrize("preamble", [["G92 X0 Y0 Z0"], ["G53 G0 Z0"], ["G38.2 Z-10 F50"]],
                         ids=["G92", "G53", "G38.2"])
def test_a_preamble_goes_to_the_whole_file_pipeline_and_the_rest_through_the_lane(tmp_path, preamble):
    path = _program(tmp_path, ["G21 G90 G17", *preamble, "G0 X10 Y10 Z5"])
    with pytest.raises(Declined):  # the lane alone cannot read the start
        rewrite_file(path, tmp_path / "alone.ngc", WIDE, 5e-6)
    options = RewriteOptions()
    expected, warnings = _whole_file(path, options)
    text, streamed = _streamed(path, tmp_path, options)
    assert text == expected
    assert streamed.changed and streamed.warnings == warnings
    assert b"G0 X10 Y10 Z5\n" not in text  # the head's move is compensated (the gantry's origin is off)
    assert sum(line not in text for line in path.read_bytes().splitlines()[-MOVES:]) > MOVES // 2  # and the lane's


def test_a_first_move_that_leaves_axes_unstated_warns_as_the_whole_file_pipeline_does(tmp_path):
    path = _program(tmp_path, ["G21 G90", "G0 X20", "G0 X20 Y30 Z5"])
    options = RewriteOptions(unresolved=Unresolved.WARN)
    expected, warnings = _whole_file(path, options)
    text, streamed = _streamed(path, tmp_path, options)
    assert text == expected
    assert warnings and streamed.warnings == warnings  # the leading X move's warning is not lost


def test_the_head_fails_as_the_whole_file_pipeline_fails(tmp_path):
    """A head move beyond the actuators' travel is the whole-file pipeline's error: the lane takes nothing."""
    path = _program(tmp_path, ["G21 G90", "G0 X20", "G0 X200000 Y30 Z5", "G0 X20 Y30 Z5"])
    with pytest.raises(RewriterError):
        _whole_file(path, RewriteOptions())
    with pytest.raises(Declined):
        _streamed(path, tmp_path, RewriteOptions())


def test_a_head_with_parameters_is_never_cut(tmp_path):
    """Parameters and O-words make a program's start depend on what follows: the whole file goes whole."""
    path = _program(tmp_path, ["#1 = 10", "G21 G90", "G0 X#1 Y10 Z5"])
    with pytest.raises(Declined):
        _streamed(path, tmp_path, RewriteOptions())


def test_a_line_the_lane_declines_later_sends_the_whole_file_to_the_whole_file_pipeline(tmp_path):
    path = _program(tmp_path, ["G21 G90", "G28", "G0 X10 Y10 Z5"], tail=["G53 G0 Z0", "M30"])
    with pytest.raises(Declined):
        _streamed(path, tmp_path, RewriteOptions())


def test_the_command_line_rewrites_such_a_program_as_the_whole_file_pipeline_does(tmp_path, capsys):
    path = _program(tmp_path, ["G21 G90", "G0 X20", "G0 X20 Y30 Z5"])
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(path), "-s", str(ROOT / "tests" / "data" / "signatures" / "wide-gantry.toml"),
                 "-o", str(out), "--unresolved", "warn"]) == 0
    expected, warnings = _whole_file(path, RewriteOptions(unresolved=Unresolved.WARN))
    assert out.read_bytes() == expected
    err = capsys.readouterr().err
    assert all(w in err for w in warnings) and "1 target left as written" in err


@pytest.mark.skipif(not (CORPUS / "stellabee1.ngc").is_file(),
                    reason="../shared/corpus is absent: the real CAM program is not available")
def test_a_real_cam_program_with_a_leading_z_move_streams_to_the_same_bytes(tmp_path):
    """stellabee1.ngc (169,220 lines) starts with one Z move before X and Y are known."""
    path = CORPUS / "stellabee1.ngc"
    options = RewriteOptions(unresolved=Unresolved.WARN)
    text, streamed = _streamed(path, tmp_path, options)
    expected, warnings = _whole_file(path, options)
    assert text == expected and streamed.warnings == warnings


@pytest.mark.parametrize(("head", "tail", "noted"), [
    (["G21 G90 G17", "T1 M6 G43 H1", "G0 X10 Y10 Z5"], None, False),  # before the first target: the frame's
    (["G21 G90 G17", "G0 X20 Y20 Z5", "T2 M6 G43 H2", "G0 X10 Y10 Z5"], None, True),
    (["G21 G90 G17", "G0 X10 Y10 Z5"], ["T2 M6 G43 H2", "G1 X10 Y10", "G43.1 Z12", "G0 Z5", "M30"], True),
], ids=["before-the-first-target", "after-a-move", "far-into-the-file"])
def test_a_tool_length_offset_streams_and_is_noted_as_the_whole_file_pipeline_notes_it(tmp_path, head, tail,
                                                                                      noted):
    path = _program(tmp_path, head, tail)
    expected, warnings = _whole_file(path, RewriteOptions())
    text, streamed = _streamed(path, tmp_path, RewriteOptions())
    assert text == expected and streamed.warnings == warnings
    notes = [w for w in warnings if "sets a tool length offset after the first robot target" in w]
    assert len(notes) == noted  # one, at the first such line
    if noted:
        line = next(i for i, text in enumerate(path.read_text().splitlines(), 1) if "G43 H2" in text)
        assert notes[0].startswith(f"{path}:{line}:7: note: G43 sets a tool length offset")


# --- later parts: what the lane declines in the middle of a program ------------------------------------------

PREXYT = load_signature(ROOT / "signatures" / "prexyt-ets.toml")
_SCALE = np.array([1e4, 1e4, 1e3])  # the words' decimals: X Y to 0.1 µm, C to a thousandth of a degree


def _rotating(tmp_path: Path, relative: bool, count: int = 6000, every: int = 700, seed: int = 3) -> Path:
    """A PreXYT CAM-like program of short moves with a long rotating move every ``every`` lines: those bow
    more than the default tolerance and must be split (in G91 too, when ``relative``)."""
    rng = np.random.default_rng(seed)
    here = np.array([200.0, 140.0, 0.0])
    lines = ["G21 G90 G17", f"G0 X{here[0]:.4f} Y{here[1]:.4f} Z5 C{here[2]:.3f}", "G1 Z1 F800"]
    lines += ["G91"] if relative else []
    for i in range(count):
        if i % every == every // 2:
            target = np.array([120.0 if here[0] > 200 else 280.0, 60.0 if here[1] > 140 else 220.0,
                               -9.0 if here[2] > 0 else 9.0])
        else:
            target = np.clip(here + rng.uniform(-1, 1, 3) * [0.8, 0.8, 0.02], [120, 60, -10], [280, 220, 10])
        step = np.round((target - here) * _SCALE) / _SCALE
        words = step if relative else np.round((here + step) * _SCALE) / _SCALE
        here = here + step
        lines.append(("G1 " if i % 3 == 0 else "") + f"X{words[0]:.4f} Y{words[1]:.4f} C{words[2]:.3f}")
    lines += ["G90", "M2"]
    path = tmp_path / ("g91.ngc" if relative else "g90.ngc")
    path.write_text("\n".join(lines) + "\n")
    return path


def _pipeline(path: Path, signature=PREXYT, options: RewriteOptions = RewriteOptions()) -> bytes:
    source = SourceText.from_bytes(path.read_bytes(), str(path))
    return rewrite_text(source, Dialect.GCODE, signature, options).text.encode("latin-1")


@pytest.mark.parametrize("relative", [False, True], ids=["G90", "G91"])
@pytest.mark.parametrize("chunk", [1 << 20, 4096, 700], ids=["one-chunk", "small-chunks", "tiny-chunks"])
def test_moves_that_must_be_split_are_handed_over_and_the_rest_streams(tmp_path, relative, chunk):
    """Each long move goes to the whole-file pipeline with where the lane stands, and comes back split; the
    bytes are the whole-file pipeline's (tiny chunks put split moves first and last in a chunk, and parts
    that reach past a chunk's end, which the lane reads again and hands over)."""
    path = _rotating(tmp_path, relative)
    expected = _pipeline(path)
    assert expected.count(b"\n") > path.read_bytes().count(b"\n") + 8  # split: lines were added
    out = tmp_path / "out.ngc"
    streamed = rewrite_file(path, out, PREXYT, RewriteOptions().max_deviation, chunk_bytes=chunk,
                            head_options=RewriteOptions())
    assert out.read_bytes() == expected and streamed.changed and streamed.warnings == ()


@pytest.mark.parametrize("relative", [False, True], ids=["G90", "G91"])
@pytest.mark.parametrize("chunk", [1 << 20, 8192, 1000])
def test_split_moves_among_kept_arcs(tmp_path, relative, chunk):
    """The benchmark generator's CAM program with arcs and long rotating moves: a split spliced into a chunk
    moves the arcs after it down in the plan its read-back checks."""
    from test_columnar import generate  # the benchmark's generator, loaded once

    path = generate.write_gcode(tmp_path / "p.ngc", 6000, 9, "prexyt", arcs=True, long_every=400,
                                relative=relative)
    expected = _pipeline(path)
    assert expected.count(b"\n") > path.read_bytes().count(b"\n") + 8
    assert sum(line.startswith((b"G2", b"G3")) for line in expected.splitlines()) > 100
    out = tmp_path / "out.ngc"
    rewrite_file(path, out, PREXYT, RewriteOptions().max_deviation, chunk_bytes=chunk, head_options=RewriteOptions())
    assert out.read_bytes() == expected


def test_split_moves_land_on_their_targets_by_the_independent_model(tmp_path):
    """From the outside: every target of the input is reached, in the output file, by the identified PreXYT
    of the paper's equations (the split pieces between them are extra statements)."""
    from independent import absolute_words, prexyt_constants, prexyt_landing_of_poses

    path = _rotating(tmp_path, relative=False, count=3000, every=500)
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(path), "-s", str(ROOT / "signatures" / "prexyt-ets.toml"), "-o", str(out)]) == 0
    intended, _ = absolute_words(path, "XYC")
    commanded, _ = absolute_words(out, "XYC")
    assert len(commanded) > len(intended)
    # The pieces of a split move are extra rows: keep, for each intended row, the output row that ends it.
    ends = []
    j = 0
    for row in intended:
        while not np.allclose(prexyt_landing_of_poses(prexyt_constants(), commanded[j][None])[0], row, atol=5e-5):
            j += 1
        ends.append(j)
        j += 1
    landed = prexyt_landing_of_poses(prexyt_constants(), commanded[ends])
    assert np.abs(landed[:, :2] - intended[:, :2]).max() < 1e-4  # mm: the written resolution's rounding
    assert np.abs(landed[:, 2] - intended[:, 2]).max() < 1e-4  # degrees
    added = out.read_bytes().count(b"\n") - path.read_bytes().count(b"\n") - 1  # less the marker line
    assert len(commanded) - len(ends) == added > 0  # the long moves' pieces, each a line


def test_a_units_switch_in_the_middle_is_handed_over_from_where_the_lane_stands(tmp_path):
    """G20 between targets re-expresses the carried position: the whole-file pipeline's rule, from the lane's
    state; the lane reads on in inches."""
    lines = ["G21 G90 G17", "G0 X10 Y10 Z5", *_moves(2000), "G20", "G1 X2 Y2",
             *[f"G1 X{x / 25.4:.5f} Y{y / 25.4:.5f}" for x, y in np.random.default_rng(2).uniform(5, 295, (500, 2))],
             "M30"]
    path = tmp_path / "units.ngc"
    path.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out.ngc"
    rewrite_file(path, out, WIDE, RewriteOptions().max_deviation, chunk_bytes=8192, head_options=RewriteOptions())
    assert out.read_bytes() == _pipeline(path, WIDE)


@pytest.mark.parametrize("tail", [["M2", "G1 X5 Y5"], ["T2 M6 G43 H2", "G1 X5 Y5 Z2", "M30"]],
                         ids=["after-the-end", "tool-length"])
def test_a_later_line_whose_meaning_reads_along_the_whole_program_is_not_handed_over(tmp_path, tail):
    """A move after M2 (left as written, with a warning) and a tool length set later (a note from the targets
    after it): only the whole program says, so the whole file is the whole-file pipeline's."""
    path = tmp_path / "p.ngc"
    path.write_text("\n".join(["G21 G90 G17", "G0 X10 Y10 Z5", *_moves(3000), *tail]) + "\n")
    if tail[0] == "M2":
        with pytest.raises(Declined):
            rewrite_file(path, tmp_path / "out.ngc", WIDE, 5e-6, head_options=RewriteOptions())
        assert not (tmp_path / "out.ngc").exists()
    else:  # the lane notes a tool length itself
        out = tmp_path / "out.ngc"
        streamed = rewrite_file(path, out, WIDE, 5e-6, head_options=RewriteOptions())
        assert out.read_bytes() == _pipeline(path, WIDE) and len(streamed.warnings) == 1


def test_a_part_of_a_program_rewritten_from_where_the_lines_before_it_leave_the_machine():
    """rewrite_text with a Resume: the part's lines come out as they do within the whole program, named by the
    file's line numbers."""
    from rewriter.pipeline.columnar.lane import modal_after
    from rewriter.pipeline.track import Resume

    lines = ["G21 G90 G17", "G1 X150 Y100 Z1 C0 F100", "G1 X120 Y60 C-10", "G91", "G1 X160 Y160 C19", "X-80 C-5"]
    whole = rewrite_text(SourceText("\n".join(lines) + "\n", "p.ngc"), Dialect.GCODE, PREXYT,
                         RewriteOptions(mark=False))
    head_text = "\n".join(lines[:3]) + "\n"
    head = rewrite_text(SourceText(head_text, "p.ngc"), Dialect.GCODE, PREXYT, RewriteOptions(mark=False))
    resume = Resume(modal_after(PREXYT, head_text), head.continuation)
    part = rewrite_text(SourceText("\n".join(lines[3:]) + "\n", "p.ngc", 4), Dialect.GCODE, PREXYT,
                        RewriteOptions(mark=False), resume)
    assert head.text + part.text == whole.text and whole.text.count("\n") > len(lines)  # split, in G91
    broken = rewrite_text  # a part's error names the file's line
    with pytest.raises(RewriterError, match=r"p\.ngc:5:"):
        broken(SourceText("G91\nG2 X1 Y1\n", "p.ngc", 4), Dialect.GCODE, PREXYT, RewriteOptions(mark=False), resume)


def test_a_program_of_many_parts_is_the_whole_file_pipelines(tmp_path):
    """Past one part per few KB of the file, a part costs more than reading the file whole: the lane declines,
    and the command line's whole-file rewrite gives the same bytes."""
    from rewriter.pipeline.columnar.stream import PARTS_MIN

    path = _rotating(tmp_path, relative=False, count=4 * PARTS_MIN, every=2)
    with pytest.raises(Declined):
        rewrite_file(path, tmp_path / "lane.ngc", PREXYT, RewriteOptions().max_deviation,
                     head_options=RewriteOptions())
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(path), "-s", str(ROOT / "signatures" / "prexyt-ets.toml"), "-o", str(out)]) == 0
    assert out.read_bytes() == _pipeline(path)


def test_a_word_with_more_decimals_than_the_lane_spells_is_handed_over_at_its_own_line(tmp_path, monkeypatch):
    """The lane declines such a number where it is (not at its chunk's first line, which would hand over line
    after line), and the part ends on the next plain move, whose command the lane can go on from."""
    from rewriter.pipeline.columnar import stream

    moves = _moves(2000)
    path = tmp_path / "p.ngc"
    path.write_text("\n".join(["G21 G90 G17", "G0 X10 Y10 Z5", *moves[:1000], "G1 X12.123456789012 Y20.5",
                               *moves[1000:], "M30"]) + "\n")
    handed, original = [], stream._Stream._hand_over

    def hand_over(self, line, *args):
        handed.append(line)
        return original(self, line, *args)

    monkeypatch.setattr(stream._Stream, "_hand_over", hand_over)
    out = tmp_path / "out.ngc"
    rewrite_file(path, out, WIDE, RewriteOptions().max_deviation, head_options=RewriteOptions())
    assert handed == [1003] and out.read_bytes() == _pipeline(path, WIDE)
