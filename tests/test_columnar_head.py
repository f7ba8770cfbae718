"""A program's head through the whole-file pipeline, the rest through the lane: the same bytes as the
whole-file pipeline alone, or the lane declines.

Real programs start where the machine is not known (a homing, a first move that states only Z); the
lane hands those first lines to the whole-file pipeline and goes on from where they leave the machine
(:mod:`rewriter.pipeline.columnar.head`). Each test compares with the whole-file pipeline run on the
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
from rewriter.pipeline.columnar.head import LOOKAHEAD_LINES, WORTH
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
