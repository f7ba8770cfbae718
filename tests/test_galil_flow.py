"""Positions across labels, jumps, subroutines and IF blocks: known only where every path agrees.

Landing is judged from the output file with the independent follower and
the PreXYT equations of ``independent.py``; where the program's flow is not
straight (a subroutine after the main program), the moves are followed by
hand from the output's numbers.
"""

from __future__ import annotations

import re

import numpy as np
from independent import galil_bg_counts, prexyt_constants, prexyt_forward, prexyt_inverse
from test_galil_bg import APPROACH, EXIT_FAILED, PART, assert_lands, rewrite, same_outside_numbers, write

from rewriter.ir import Dialect
from rewriter.dialects import parse_program
from rewriter.text.source import SourceText

START = f"DP 0,0,0\nPA {APPROACH};BG ABC;AM ABC\n"
STEP = "PR 2000,-1500,3000;BG ABC;AM ABC\n"


def test_if_blocks_that_do_not_move_keep_the_position(tmp_path):
    program = write(tmp_path, START + "IF (x=1);SB 1;ELSE;CB 1;ENDIF\nIF (y>2)\n  WT 100\nENDIF\n" + STEP)
    code, out = rewrite(program)
    assert code == 0
    assert_lands(program, out, 2)
    same_outside_numbers(program, out)


def test_an_if_block_that_moves_makes_the_position_unknown_after_endif(tmp_path, capsys):
    program = write(tmp_path, START + f"IF (x=1)\nPA {','.join(map(str, PART))};BG ABC;AM ABC\nENDIF\n" + STEP)
    code, _ = rewrite(program)
    assert code == EXIT_FAILED
    err = capsys.readouterr().err
    assert "p.dmc:6:20: unresolved target: BG: the position of axis A is unknown (after branch ENDIF at 5:1, " \
           "where paths that leave it at different positions meet)" in err


def test_labels_reached_by_falling_through_and_wait_loops_keep_the_position(tmp_path):
    program = write(tmp_path, START + "#STEP\n" + STEP + "#WAIT;JP#WAIT,@IN[1]=0\n#NEXT;WT 10\n" + STEP
                    + f"JP #LAST\nPA {','.join(map(str, PART))};BG ABC\n#LAST\n" + STEP)
    code, out = rewrite(program)
    assert code == 0
    rows = galil_bg_counts(out)  # in file order: the approach, two steps, the PA the JP skips, a step
    c = prexyt_constants()
    step = c["mm_per_count"]
    real = step * (1 + c["lead_error"])
    counts = np.array([int(v) for v in APPROACH.split(",")], dtype=float)
    intended = np.array([counts + k * np.array([2000, -1500, 3000]) for k in range(4)])
    # The last PR runs from where the JP left the robot (after the second step), not from the skipped PA.
    landed = np.vstack([rows[:3], rows[2] + (rows[4] - rows[3])])
    exact = prexyt_inverse(c["identified"], prexyt_forward(c["nominal"], intended * step)) / real
    assert np.abs(landed - exact).max() <= 0.5 + 1e-6


def test_a_loop_of_relative_moves_is_unresolved_and_names_the_label(tmp_path, capsys):
    program = write(tmp_path, START + "n=0\n#LOOP\n" + STEP + "n=n+1\nJP #LOOP,n<5\n")
    code, _ = rewrite(program)
    assert code == EXIT_FAILED
    assert "p.dmc:5:20: unresolved target: BG: the position of axis A is unknown (after label #LOOP at 4:1, " \
        in capsys.readouterr().err


def test_a_jump_from_another_position_makes_the_label_unknown(tmp_path, capsys):
    program = write(tmp_path, START + "JP #MID,x=1\n" + STEP + "#MID\n" + STEP)
    code, _ = rewrite(program, "--unresolved", "warn")
    assert code == 0
    err = capsys.readouterr().err
    assert "p.dmc:6:20: warning: unresolved target, left as written: BG: the position of axis A is unknown " \
           "(after label #MID at 5:1, where paths that leave it at different positions meet)" in err


def test_a_subroutine_that_ends_at_a_known_absolute_position(tmp_path):
    # The main program calls #PARK (after its EN in the file) and then moves relative to where #PARK left
    # the robot: the PR is compensated from #PARK's compensated PA.
    program = write(tmp_path, (
        "DP 0,0,0\nJS #PARK\n" + STEP + "EN\n"
        f"#PARK\nPA {','.join(map(str, PART))}\nBG ABC;AM ABC\nEN\n"))
    code, out = rewrite(program)
    assert code == 0
    text = out.read_bytes().decode()
    park = np.array([int(v) for v in re.search(r"\nPA (-?\d+),(-?\d+),(-?\d+)\n", text).groups()], dtype=float)
    delta = np.array([int(v) for v in re.search(r"\nPR (-?\d+),(-?\d+),(-?\d+);", text).groups()], dtype=float)
    c = prexyt_constants()
    step, real = c["mm_per_count"], c["mm_per_count"] * (1 + c["lead_error"])
    intended = np.array([PART, np.array(PART) + [2000, -1500, 3000]], dtype=float)
    exact = prexyt_inverse(c["identified"], prexyt_forward(c["nominal"], intended * step)) / real
    assert np.abs(np.array([park, park + delta]) - exact).max() <= 0.5 + 1e-6


def test_a_relative_subroutine_called_from_two_positions_is_unresolved(tmp_path, capsys):
    program = write(tmp_path, (START + "JS #NUDGE\n" + f"PA {','.join(map(str, PART))};BG ABC;AM ABC\n"
                               "JS #NUDGE\nEN\n#NUDGE\n" + STEP + "EN\n"))
    code, _ = rewrite(program, "--unresolved", "warn")
    assert code == 0
    err = capsys.readouterr().err
    assert "p.dmc:8:20: warning: unresolved target, left as written: BG: the position of axis A is unknown " \
           "(it depends on where #NUDGE is called from (after label #NUDGE at 7:1, where paths" in err


def test_automatic_subroutines_are_entered_from_anywhere(tmp_path, capsys):
    program = write(tmp_path, START + "EN\n#POSERR\n" + STEP + "RE\n")
    code, _ = rewrite(program, "--unresolved", "warn")
    assert code == 0
    assert "which the controller enters by itself" in capsys.readouterr().err


def test_unbalanced_ifs_and_missing_labels_are_located_and_never_crash(tmp_path, capsys):
    text = START + "ENDIF\n" + STEP + "JP #NOWHERE,x=1\n" + STEP + "IF (x=1)\n" + STEP
    program = parse_program(SourceText(text, "p.dmc"), Dialect.GALIL)
    got = [(d.line, d.column, d.code) for d in program.diagnostics]
    assert got == [(3, 1, "unbalanced-if"), (5, 1, "missing-label"), (7, 1, "unbalanced-if")]
    assert "ENDIF without an IF before it" in program.diagnostics[0].message
    assert "the program has no label #NOWHERE" in program.diagnostics[1].message
    code, _ = rewrite(write(tmp_path, text), "--unresolved", "warn")
    assert code == 0
    err = capsys.readouterr().err
    assert "p.dmc:4:20: warning: unresolved target" in err and "branch ENDIF at 3:1, which has no IF" in err
    assert "p.dmc:6:20: warning: unresolved target" in err and "jump JP at 5:1" in err


def test_a_subroutine_that_does_not_move_keeps_each_callers_position(tmp_path):
    # #GRIP only switches an output and waits: after each call the robot is where that caller left it.
    program = write(tmp_path, (
        START + "JS #GRIP\n" + STEP + "JS #GRIP\n" + STEP + "EN\n"
        "#GRIP\nSB 1;WT 250\n#WAIT;JP#WAIT,@IN[1]=0\nCB 1\nEN\n"))
    code, out = rewrite(program)
    assert code == 0
    assert_lands(program, out, 3)


def test_the_pam_example_with_labels_and_subroutines_lands(tmp_path):
    # Every group of the example is absolute except the lift, whose file-order predecessor is also the
    # move it runs after (#GRIP does not move), so the file-order follower judges each move right.
    from independent import ROOT

    example = ROOT / "examples" / "prexyt_pam.dmc"
    code, out = rewrite(write(tmp_path, example.read_text()))
    assert code == 0
    assert_lands(example, out, 5)
    same_outside_numbers(example, out)


def test_a_jump_out_of_a_subroutine_leaves_its_return_unknown(tmp_path, capsys):
    # #S jumps to #OUT, past #T's label: the EN there may return from #S; the rewriter does not pretend to know.
    program = write(tmp_path, (START + "JS #S\n" + STEP + "JS #T\nEN\n#S\nJP #OUT\n#T\nWT 1\n#OUT\nEN\n"))
    code, _ = rewrite(program, "--unresolved", "warn")
    assert code == 0
    assert "which EN returns from subroutine #S is unclear (the JP at 8:1 crosses into or out of it)" \
        in capsys.readouterr().err
