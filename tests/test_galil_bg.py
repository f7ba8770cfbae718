"""Galil moves start at BG: the group of PA/PR settings a BG starts is one target.

Landing is judged from the rewritten *output file*: its moves are followed
by ``independent.galil_bg_counts`` (the DMC rules written again, from the
parser's word list only) and the PreXYT is evaluated with the paper's §2
equations in ``independent.py``. Programs are hand-written for each rule,
the manual's own examples among them (reference section 4: ``PA ,,500``,
``PA 700;BG``, ``PA ?,?``; the PT example of the DMC-4103 reference).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from independent import ROOT, galil_bg_counts, prexyt_constants, prexyt_forward, prexyt_inverse

from rewriter.cli import main
from rewriter.ir import Dialect
from rewriter.dialects import parse_program
from rewriter.text.source import SourceText

PREXYT = str(ROOT / "signatures" / "prexyt-ets.toml")
EXIT_FAILED = 123
# Poses of the pick example (x, y, theta) in counts of the nominal PreXYT.
APPROACH = "55118,157480,157480"
PART = (135433, 216535, 216535)
PLACE = (212598, 245541, 354947)


def write(tmp_path: Path, text: str, name: str = "p.dmc") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode())
    return path


def rewrite(program: Path, *args: str) -> tuple[int, Path]:
    out = program.with_name("out.dmc")
    code = main(["rewrite", str(program), "-s", PREXYT, "-o", str(out), "--max-deviation", "none", *args])
    return code, out


def assert_lands(original: Path, rewritten: Path, moves: int) -> None:
    """Every move of the output lands within one count and 1 µm of the one the program means."""
    c = prexyt_constants()
    step = c["mm_per_count"]
    real_step = step * (1 + c["lead_error"])
    before, after = galil_bg_counts(original), galil_bg_counts(rewritten)
    assert len(before) == len(after) == moves
    intended = prexyt_forward(c["nominal"], before * step)
    exact = prexyt_inverse(c["identified"], intended) / real_step
    assert np.abs(after - exact).max() <= 0.5 + 1e-6
    landed = prexyt_forward(c["identified"], after * real_step)
    assert np.hypot(*(landed - intended)[:, :2].T).max() < 1e-3
    # As written, the identified robot misses by about a millimetre.
    missed = prexyt_forward(c["identified"], before * real_step)
    assert np.hypot(*(missed - intended)[:, :2].T).min() > 0.5


def same_outside_numbers(original: Path, rewritten: Path) -> None:
    """The output is the input with the marker line and other digits; nothing else differs."""
    before = original.read_bytes().split(b"\n")
    after = rewritten.read_bytes().split(b"\n")
    assert after[0].startswith(b"REM compensated by rewriter") and len(after) == len(before) + 1
    for old, new in zip(before, after[1:]):
        assert re.sub(rb"-?\d+", b"#", old) == re.sub(rb"-?\d+", b"#", new)


def test_the_issue_idiom_axis_by_axis_then_bg_lands(tmp_path):
    program = write(tmp_path, (
        "DP 0,0,0\n"
        f"PAA=64252;PAB=270483;PAC=148750\n"
        "BG ABC;AM ABC\n"
        f"PA {APPROACH};BG ABC;AM ABC\n"
        f"PAA={PART[0]}\nPAB={PART[1]}\nPAC={PART[2]}\n"
        "BG ABC\nAM ABC\n"
        "EN\n"))
    code, out = rewrite(program)
    assert code == 0
    assert_lands(program, out, 3)
    same_outside_numbers(program, out)


def test_skipped_slots_relative_moves_and_bg_on_its_own_line(tmp_path):
    # Targets set axis by axis across statements and lines, skipped slots keep their axis's setting,
    # a PR group, a mixed PA/PR group, BG written BGABC and with X/Y/Z aliases.
    program = write(tmp_path, (
        "DP 0,0,0\n"
        f"PA {APPROACH}\nBG ABC\nAM ABC\n"
        f"PA {PART[0]}\n"
        f"PA ,{PART[1]}\n"
        f"PA ,,{PART[2]} ;'each slot on its own line\n"
        "BGABC;AM ABC\n"
        "PR 2000,-1500,3000\n"
        "BG XYZ;AM XYZ\n"
        f"PAA={PLACE[0]};PRB=-1000\n"
        f"PAZ={PLACE[2]}\n"
        "BG A,B,C;AM ABC\n"))
    code, out = rewrite(program)
    assert code == 0
    assert_lands(program, out, 4)
    same_outside_numbers(program, out)


def test_a_later_setting_of_the_same_axis_wins_and_the_earlier_one_is_left_alone(tmp_path):
    program = write(tmp_path, f"DP 0,0,0\nPA 1,2,3\nPA {APPROACH}\nBG ABC\n")
    code, out = rewrite(program)
    assert code == 0
    assert out.read_bytes().split(b"\n")[2] == b"PA 1,2,3"
    assert_lands(program, out, 1)


def test_a_started_axis_no_setting_names_gets_a_pa_statement_after_the_last_setting(tmp_path):
    # C is held at its earlier PA target; on the identified robot it must move for the new pose.
    program = write(tmp_path, f"DP 0,0,0\nPA {APPROACH};BG ABC;AM ABC\nPAA=60000;PAB=160000\nBG ABC;AM ABC\n")
    code, out = rewrite(program)
    assert code == 0
    line = out.read_bytes().split(b"\n")[3]
    assert re.fullmatch(rb"PAA=\d+;PAB=\d+;PAC=\d+", line), line
    assert_lands(program, out, 2)


def test_bare_bg_starts_every_axis_and_repeats_a_pr_distance(tmp_path):
    # The DMC reference's "PA 700;BG": A goes to its target, and axes whose last move was a PR
    # repeat that distance; the rewriter writes their targets explicitly so they can be compensated.
    program = write(tmp_path, (
        f"DP 0,0,0\nPA {APPROACH};BG;AM\n"
        "PR 1000,2000,3000;BG;AM\n"
        "PAA=60000\nBG\nAM\n"))
    code, out = rewrite(program)
    assert code == 0
    lines = out.read_bytes().split(b"\n")
    assert re.fullmatch(rb"PAA=\d+;PAB=\d+;PAC=\d+", lines[4]), lines[4]
    assert_lands(program, out, 3)


def test_an_axis_bg_does_not_start_is_an_error_at_the_bg(tmp_path, capsys):
    program = write(tmp_path, f"DP 0,0,0\nPA {APPROACH};BG ABC;AM ABC\nPAA=60000;PAB=160000\nBG AB;AM AB\n")
    code, out = rewrite(program)
    assert code == EXIT_FAILED and not out.exists()
    err = capsys.readouterr().err
    assert f"{program}:4:1: compensation error: BG starts only some of the robot's axes" in err
    assert "axes C must move" in err


def test_a_bg_with_no_settings_is_no_target(tmp_path):
    program = write(tmp_path, f"DP 0,0,0\nPA {APPROACH};BG ABC;AM ABC\nBG ABC;AM ABC\nBG\n")
    code, out = rewrite(program)
    assert code == 0
    assert_lands(program, out, 1)


def test_a_bg_that_only_repeats_a_pr_is_unresolved_and_names_the_pr(tmp_path, capsys):
    program = write(tmp_path, f"DP 0,0,0\nPA {APPROACH};BG ABC;AM ABC\nPR 1000,0,0;BG ABC;AM ABC\nBG A\n")
    code, _ = rewrite(program)
    assert code == EXIT_FAILED
    err = capsys.readouterr().err
    assert f"{program}:4:1: unresolved target: BG: BG at 4:1 starts axis A without a new setting" in err
    assert "repeats the PR at 3:1" in err


def test_settings_no_bg_starts_are_a_warning_and_queries_are_not_targets(tmp_path, capsys):
    text = f"DP 0,0,0\nPA ?,?\nPA {APPROACH};BG ABC;AM ABC\nPA 1000,2000;'never started\nEN\n"
    program = parse_program(SourceText(text, "p.dmc"), Dialect.GALIL)
    assert [(d.line, d.column, d.code) for d in program.diagnostics] == [(4, 1, "never-started")]
    assert "sets axis A, B but no BG starts it before the EN at 5:1" in program.diagnostics[0].message
    code, out = rewrite(write(tmp_path, text))
    assert code == 0
    assert_lands(tmp_path / "p.dmc", out, 1)
    assert "p.dmc:4:1: warning: PA sets axis A, B" in capsys.readouterr().err


def test_position_tracking_mode_is_refused_where_the_pa_moves(tmp_path, capsys):
    # The DMC-4103 PT example: "PT 1,1,1,1" and then every PA moves at once, without BG.
    program = write(tmp_path, f"DP 0,0,0\nPT 1,1,1,1\nPA {APPROACH}\nWT10\nPT 0,0,0,0\nPA {APPROACH};BG ABC\n")
    code, _ = rewrite(program)
    assert code == EXIT_FAILED
    err = capsys.readouterr().err
    assert f"{program}:3:1: unsupported: PA: axis A is in position tracking mode (PT at 2:1)" in err
    code, out = rewrite(program, "--unresolved", "warn")
    assert code == 0
    assert out.read_bytes().split(b"\n")[3] == f"PA {APPROACH}".encode()  # left as written
    assert len(galil_bg_counts(out)) == 1


def test_a_run_time_mask_or_a_jog_makes_the_position_unknown(tmp_path, capsys):
    program = write(tmp_path, (
        f"DP 0,0,0\nPA {APPROACH};BG ~a;AM\n"
        "JG 5000;BG A;WT 100;ST A;AM A\n"
        "PR 100,0,0;BG ABC\n"))
    code, _ = rewrite(program, "--unresolved", "warn")
    assert code == 0
    err = capsys.readouterr().err
    assert f"{program}:2:24: warning: unresolved target, left as written: BG: the axes of 'BG ~a'" in err
    assert f"{program}:4:12: warning" in err and "after it was stopped by the ST at 3:21" in err


def test_an_unresolved_setting_is_located_where_it_is_written(tmp_path, capsys):
    program = write(tmp_path, f"DP 0,0,0\nPA {APPROACH}\nPAB=y\nBG ABC\n")
    code, _ = rewrite(program)
    assert code == EXIT_FAILED
    assert f"{program}:3:1: unresolved target: PA: PAB is variable 'y' (user variable), started by the BG at 4:1" \
        in capsys.readouterr().err


def test_vector_and_linear_sequences_still_start_with_bgs(tmp_path):
    # LI segments are buffered and BGS starts the sequence: they stay targets of their own.
    program = write(tmp_path, f"DP 0,0,0\nPA {APPROACH};BG ABC;AM ABC\nLM ABC\nLI 1000,2000,3000\nLE\nBGS;AM S\n")
    code, out = rewrite(program)
    assert code == 0
    text = out.read_bytes().decode()
    assert "\nLM ABC\n" in text and "\nLE\nBGS;AM S\n" in text and "LI 1000,2000,3000" not in text


def test_parse_shows_which_lines_set_which_axis_of_which_bg(tmp_path, capsys):
    program = write(tmp_path, "DP 0,0,0\nPAA=100;PAB=200\nPA ,,300\nBG ABC\nPR 5,,6;BG AC\nBG ABC\n")
    assert main(["parse", str(program)]) == 0
    out = capsys.readouterr().out
    assert "4:1\tBG starts ABC:\tA=100 (PA at 2:1); B=200 (PA at 2:9); C=300 (PA at 3:1)\n" in out
    assert "5:9\tBG starts AC:\tA=5 (PR at 5:1); C=6 (PR at 5:1)\n" in out
    assert "6:1\tBG starts ABC:\tA repeats the PR at 5:1; B holds; C repeats the PR at 5:1\n" in out
    assert main(["parse", str(program), "--json"]) == 0
    import json

    groups = json.loads(capsys.readouterr().out)["groups"]
    assert [g["line"] for g in groups] == [4, 5, 6]
    assert groups[0]["settings"][2] == {"axis": "C", "line": 3, "column": 1, "command": "PA", "text": "300",
                                        "reference": "absolute"}


# --- constant expressions ----------------------------------------------------------------------


def test_constant_expressions_are_compensated_and_keep_their_text(tmp_path):
    # Left to right with no precedence: 1000+2*3 is 3006 and (100+2)*3 is 306 (reference 1.5);
    # the independent follower evaluates the output's expressions with its own rule.
    program = write(tmp_path, (
        f"DP 0,0,0\nPA {APPROACH};BG ABC;AM ABC\n"
        "PRA=-25*125;PRB=1000+2*3;PRC=(100+2)*3\nBG ABC;AM ABC\n"
        "PA 135000+433,216535 , 2*100000+16535;BG ABC;AM ABC\n"))
    code, out = rewrite(program)
    assert code == 0
    lines = out.read_bytes().decode().split("\n")
    assert re.fullmatch(r"PRA=-25\*125[+-]\d+;PRB=1000\+2\*3[+-]\d+;PRC=\(100\+2\)\*3[+-]\d+", lines[3]), lines[3]
    assert re.fullmatch(r"PA 135000\+433[+-]\d+,\d+ , 2\*100000\+16535[+-]\d+;BG ABC;AM ABC", lines[5]), lines[5]
    assert_lands(program, out, 3)


def test_expressions_the_rewriter_cannot_evaluate_exactly_are_unresolved_with_the_reason(tmp_path, capsys):
    program = write(tmp_path, f"DP 0,0,0\nPA {APPROACH};BG ABC;AM ABC\nPA 1000/3,5,6;BG ABC\nPRA=x+1;BG A\n")
    code, _ = rewrite(program, "--unresolved", "warn")
    assert code == 0
    err = capsys.readouterr().err
    assert "p.dmc:3:1: warning: unresolved target, left as written: PA: PA A is expression '1000/3', which the " \
        "rewriter cannot evaluate: 333.3333333 needs more than the controller's 16 fraction bits" in err
    assert "p.dmc:4:1: warning: unresolved target, left as written: PR: PRA is expression 'x+1'" in err


def test_a_position_that_is_not_a_whole_count_is_unresolved_and_left_as_written(tmp_path, capsys):
    """A count with a fraction (PA 297.68) moves the axis as the controller rounds it, which the rewriter
    cannot know; as for a constant expression, it is refused, or left exactly as written."""
    program = write(tmp_path, f"DP 0,0,0\nPA {APPROACH};BG ABC;AM ABC\nPA 135433,216535.5,216535;BG ABC;AM ABC\n")
    code, _ = rewrite(program)
    assert code == EXIT_FAILED
    assert "p.dmc:3:1: unresolved target: PA: PA B is the position '216535.5', which is not a whole count" \
        in capsys.readouterr().err
    code, out = rewrite(program, "--unresolved", "warn")
    assert code == 0
    assert b"PA 135433,216535.5,216535;BG ABC;AM ABC" in out.read_bytes().split(b"\n")  # the line as it was
