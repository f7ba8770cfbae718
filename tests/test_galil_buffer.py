"""The 511-segment LI/VP buffer: a rewrite that overflows a sequence is an error, unless the program streams."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

FEMTO = "signatures/xytheta-femto.toml"
# One long LI on the micro stage splits into many pieces at a tight tolerance (tests/test_path_fidelity.py).
BACK_AND_FORTH = "LI 40000,20000,1000000\nLI -40000,-20000,-1000000\n"
SEQUENCE = "DP 0,0,0\nLM ABC\n" + BACK_AND_FORTH * 20 + "LE\nBGS;AM S\nEN\n"


def _rewrite(tmp_path: Path, text: str, *extra: str) -> subprocess.CompletedProcess:
    (tmp_path / "seq.dmc").write_text(text)
    return subprocess.run([sys.executable, "-m", "rewriter", "rewrite", str(tmp_path / "seq.dmc"), "-s", FEMTO,
                           "-o", str(tmp_path / "out.dmc"), *extra], capture_output=True, text=True)


def _pieces(tmp_path: Path, tolerance: str) -> int:
    """How many LI statements the rewrite of one such segment makes, counted in its output."""
    done = _rewrite(tmp_path, "DP 0,0,0\nLM ABC\nLI 40000,20000,1000000\nLE\nBGS;AM S\nEN\n",
                    "--max-deviation", tolerance)
    assert done.returncode == 0, done.stderr
    return sum(line.startswith("LI ") for line in (tmp_path / "out.dmc").read_text().splitlines())


def test_a_split_that_overflows_the_buffer_names_the_sequence_the_count_and_the_limit(tmp_path: Path) -> None:
    per_segment = _pieces(tmp_path, "0.5")
    assert 40 * per_segment > 511  # the program below needs more than the buffer holds
    done = _rewrite(tmp_path, SEQUENCE, "--max-deviation", "0.5")
    assert done.returncode == 123
    assert "seq.dmc:2:1:" in done.stderr
    assert f"LM sequence at 2:1 would hold {40 * per_segment} segments" in done.stderr
    assert "(40 as written)" in done.stderr and "buffer of 511" in done.stderr


def test_a_split_that_fits_the_buffer_is_written(tmp_path: Path) -> None:
    per_segment = _pieces(tmp_path, "0.5")
    count = 511 // per_segment
    done = _rewrite(tmp_path, SEQUENCE.replace(BACK_AND_FORTH * 20, BACK_AND_FORTH * (count // 2)),
                    "--max-deviation", "0.5")
    assert done.returncode == 0, done.stderr


def test_a_program_that_polls_the_buffer_streams_and_is_not_counted(tmp_path: Path) -> None:
    streaming = SEQUENCE.replace("LE\n", "#WAIT;JP #WAIT,_LMS<10\nLE\n")
    done = _rewrite(tmp_path, streaming, "--max-deviation", "0.5")
    assert done.returncode == 0, done.stderr


def test_a_poll_inside_a_comment_is_not_streaming(tmp_path: Path) -> None:
    commented = SEQUENCE.replace("LE\n", "'JP #WAIT,_LMS<10\nLE\n")
    done = _rewrite(tmp_path, commented, "--max-deviation", "0.5")
    assert done.returncode == 123 and "buffer of 511" in done.stderr
