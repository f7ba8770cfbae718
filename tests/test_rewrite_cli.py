"""`rewriter rewrite` on the command line: modes, exit codes, and every error path.

Each error path checks the message's file:line:col, the exit code, and that
no output file exists afterwards.
"""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import pytest

from rewriter.cli import EXIT_BAD_SIGNATURE, EXIT_CHECK_FINDINGS, EXIT_FAILED, main

ROOT = Path(__file__).resolve().parents[1]
PREXYT = str(ROOT / "signatures" / "prexyt-ets.toml")
NOMINAL = str(ROOT / "signatures" / "prexyt-nominal.toml")
GANTRY = str(ROOT / "signatures" / "cartesian-example.toml")
PICK = ROOT / "examples" / "prexyt_pick.dmc"


def write(tmp_path: Path, name: str, data: bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


def rewrite_fails(capsys, program: Path, *args: str, signature: str = PREXYT) -> str:
    out = program.with_name("out" + program.suffix)
    code = main(["rewrite", str(program), "-s", signature, "-o", str(out), *args])
    assert code == EXIT_FAILED
    assert not out.exists()
    return capsys.readouterr().err


def test_out_of_travel_is_an_error_naming_the_joint_and_limit(tmp_path, capsys):
    program = write(tmp_path, "park.ngc", b"G21 G90\nG0 X1 Y1 Z30\nG0 X0 Y0\n")
    err = rewrite_fails(capsys, program, signature=GANTRY)
    assert f"{program}:3:1: compensation error" in err
    assert "joint x (axis A)" in err and "outside its travel [0, 600] mm" in err


def test_a_line_pushed_over_80_characters_is_an_error(tmp_path, capsys):
    # On the identified robot, B at 99990 counts becomes a six-digit number: one character more.
    head = b"PA 55118,99990,157480;BG ABC;AM ABC;'"
    line = head + b"x" * (80 - len(head))
    assert len(line) == 80
    program = write(tmp_path, "long.dmc", b"DP 0,0,0\n" + line + b"\n")
    err = rewrite_fails(capsys, program)
    assert f"{program}:2:1: compensation error" in err
    assert "would be 81 characters long, over the controller's limit of 80" in err
    out = tmp_path / "wide.dmc"
    assert main(["rewrite", str(program), "-s", PREXYT, "--line-length", "81", "-o", str(out), "-q"]) == 0
    rewritten = out.read_bytes().split(b"\n")[2]
    assert len(rewritten) == 81 and rewritten.startswith(b"PA 53569,1")


def test_unresolved_targets_fail_by_default_and_are_listed(tmp_path, capsys):
    program = write(tmp_path, "var.dmc", b"DP 0,0,0\nPA 55118,157480,157480;BG ABC\nPA x,157480,157480;BG ABC\n")
    err = rewrite_fails(capsys, program)
    assert f"{program}:3:1: unresolved target: PA" in err and "'x'" in err


def test_unresolved_warn_leaves_the_target_as_written_and_says_so(tmp_path, capsys):
    program = write(tmp_path, "var.dmc", b"DP 0,0,0\nPA 55118,157480,157480;BG ABC\nPA x,157480,157480;BG ABC\n")
    out = tmp_path / "out.dmc"
    assert main(["rewrite", str(program), "-s", PREXYT, "-o", str(out), "--unresolved", "warn"]) == 0
    assert b"\nPA x,157480,157480;BG ABC\n" in out.read_bytes()
    assert b"PA 53569,157552,156427" in out.read_bytes()
    assert f"{program}:3:1: warning: unresolved target, left as written" in capsys.readouterr().err


def test_galil_circular_segments_need_a_deviation_tolerance(tmp_path, capsys):
    # A CR becomes VP chords on the intended arc; with no tolerance there is nothing to choose them by.
    program = write(tmp_path, "arc.dmc", b"DP 0,0,0\nPA 20000,20000,20000\nVM AB\nCR 1000,0,90\nVE\n")
    err = rewrite_fails(capsys, program, "--max-deviation", "none", signature=GANTRY)
    assert f"{program}:4:1: unsupported: CR: a Galil arc is compensated as VP segments" in err


def test_an_identity_signature_changes_nothing_and_is_never_an_error(tmp_path):
    program = write(tmp_path, "arc.ngc", b"G21 G90\nG0 X150 Y100 C0\nG2 X170 Y120 I10 J10\nG1 X#1\n")
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(program), "-s", NOMINAL, "-o", str(out), "-q"]) == 0
    assert out.read_bytes() == program.read_bytes()


def test_an_already_compensated_program_is_refused_unless_forced(tmp_path, capsys):
    once = tmp_path / "once.dmc"
    assert main(["rewrite", str(PICK), "-s", PREXYT, "-o", str(once), "-q"]) == 0
    err = rewrite_fails(capsys, once)
    assert f"{once}:1:1: already compensated" in err
    assert main(["rewrite", str(once), "-s", PREXYT, "-o", str(tmp_path / "twice.dmc"), "--force", "-q"]) == 0


def test_a_bad_signature_exits_3_and_names_the_key(tmp_path, capsys):
    bad = write(tmp_path, "bad.toml", Path(PREXYT).read_bytes().replace(b"d1 = 116.007", b"d1x = 116.007"))
    assert main(["rewrite", str(PICK), "-s", str(bad)]) == EXIT_BAD_SIGNATURE
    assert "d1x" in capsys.readouterr().err
    assert not PICK.with_name("prexyt_pick.ETS-PREXYT-001.dmc").exists()


def test_an_unreadable_file_and_an_unknown_dialect_fail_the_program(tmp_path, capsys):
    assert main(["rewrite", str(tmp_path / "missing.dmc"), "-s", PREXYT]) == EXIT_FAILED
    assert "missing.dmc: no such file" in capsys.readouterr().err
    notes = write(tmp_path, "notes.txt", b"PA 1,2,3\n")
    assert main(["rewrite", str(notes), "-s", PREXYT]) == EXIT_FAILED
    assert "--dialect" in capsys.readouterr().err


def test_default_output_goes_beside_the_input_and_never_modifies_it(tmp_path):
    program = write(tmp_path, "pick.dmc", PICK.read_bytes())
    assert main(["rewrite", str(program), "-s", PREXYT, "-q"]) == 0
    assert program.read_bytes() == PICK.read_bytes()
    assert (tmp_path / "pick.ETS-PREXYT-001.dmc").read_bytes().startswith(b"REM compensated")


def test_check_writes_nothing_and_exits_1_when_a_program_would_change(tmp_path, capsys):
    program = write(tmp_path, "pick.dmc", PICK.read_bytes())
    assert main(["rewrite", str(program), "-s", PREXYT, "--check"]) == EXIT_CHECK_FINDINGS
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pick.dmc"]
    assert "1 program would be rewritten, 0 unchanged, 0 failed" in capsys.readouterr().err
    assert main(["rewrite", str(program), "-s", NOMINAL, "--check"]) == 0


def test_diff_prints_labelled_unified_diffs_and_writes_nothing(tmp_path, capsysbinary):
    program = write(tmp_path, "pick.dmc", PICK.read_bytes())
    assert main(["rewrite", str(program), "-s", PREXYT, "--diff"]) == 0
    out = capsysbinary.readouterr().out
    assert f"--- {program}:before\n+++ {program}:after\n".encode() in out
    assert b"-PA 55118,157480,157480;BG ABC;AM ABC\n+PA 53569,157552,156427;BG ABC;AM ABC\n" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pick.dmc"]


def test_a_gcode_diff_streams_and_is_the_difference_the_rewrite_makes(tmp_path, capsysbinary, monkeypatch):
    # A plain CAM program: --diff goes through the streaming lane (before, the whole-file pipeline, 14x slower
    # on stellabee1), into a temporary file it removes. The diff applied to the input gives the rewrite's output.
    import tempfile

    import rewriter.cli.rewrite as command

    lines = [f"G1 X{10 + i % 97 * 0.5:.1f} Y{20 + i % 89 * 0.5:.1f} Z{5 + i % 7:.1f} F600\n" for i in range(3000)]
    program = write(tmp_path, "cam.ngc", ("G21 G90\nG0 X10 Y20 Z5\n" + "".join(lines) + "M2\n").encode())
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(program), "-s", GANTRY, "-o", str(out), "-q"]) == 0
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))

    def whole_file(*args, **kwargs):
        raise AssertionError("the whole-file pipeline was asked")

    monkeypatch.setattr(command, "rewrite_text", whole_file)
    assert main(["rewrite", str(program), "-s", GANTRY, "--diff", "-q"]) == 0
    diff = capsysbinary.readouterr().out.decode().splitlines(keepends=True)
    assert diff[:2] == [f"--- {program}:before\n", f"+++ {program}:after\n"]
    assert list(scratch.iterdir()) == []  # the temporary output is gone
    patched = iter(program.read_text().splitlines(keepends=True))
    result, hunks = [], iter(diff[2:])
    for line in hunks:  # apply the unified diff, hunk by hunk (n=3 context, no missing final break)
        if line.startswith("@@"):
            start = int(line.split()[1].split(",")[0][1:])
            while len(result) < start - 1:
                result.append(next(patched))
        elif line.startswith((" ", "-")):
            assert next(patched) == line[1:]
            if line.startswith(" "):
                result.append(line[1:])
        elif line.startswith("+"):
            result.append(line[1:])
    result.extend(patched)
    assert "".join(result) == out.read_text()


def test_in_place_replaces_the_input(tmp_path):
    program = write(tmp_path, "pick.dmc", PICK.read_bytes())
    assert main(["rewrite", str(program), "-s", PREXYT, "--in-place", "-q"]) == 0
    assert program.read_bytes().startswith(b"REM compensated")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pick.dmc"]  # no temporary left behind


def test_output_dir_mirrors_a_tree_and_jobs_run_in_parallel(tmp_path, capsys):
    tree = tmp_path / "in"
    (tree / "cell1").mkdir(parents=True)
    (tree / "cell1" / "pick.dmc").write_bytes(PICK.read_bytes())
    (tree / "square.ngc").write_bytes((ROOT / "examples" / "prexyt_square.ngc").read_bytes())
    (tree / "notes.txt").write_bytes(b"not a program\n")
    out = tmp_path / "out"
    assert main(["rewrite", str(tree), "-s", PREXYT, "-o", str(out), "--jobs", "2"]) == 0
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()) == [
        "cell1/pick.dmc", "square.ngc"]
    assert "2 programs rewritten, 0 unchanged, 0 failed" in capsys.readouterr().err


def test_one_failing_program_does_not_stop_the_batch(tmp_path, capsys):
    good = write(tmp_path, "good.dmc", PICK.read_bytes())
    # A loop of relative moves: where the PR starts is unknown at #A.
    bad = write(tmp_path, "bad.dmc", b"DP 0,0,0\n#A\nPR 1000,0,0;BG ABC\nJP #A,x>0\n")
    out = tmp_path / "out"
    assert main(["rewrite", str(good), str(bad), "-s", PREXYT, "-o", str(out)]) == EXIT_FAILED
    err = capsys.readouterr().err
    assert f"{bad}:3:13: unresolved target: BG" in err and "after label #A at 2:1, where" in err
    assert "1 program rewritten, 0 unchanged, 1 failed" in err
    assert (out / "good.dmc").exists() and not (out / "bad.dmc").exists()


def test_standard_input_to_standard_output(monkeypatch, capsysbinary):
    data = (ROOT / "examples" / "prexyt_pick.ngc").read_bytes()
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))
    assert main(["rewrite", "-", "-s", PREXYT, "--dialect", "gcode"]) == 0
    out = capsysbinary.readouterr().out
    assert out.startswith(b"%\n(compensated by rewriter") and b"G0 X149.0165 Y99.7754 C-0.1038" in out


@pytest.mark.parametrize("example", ["prexyt_pick.dmc", "prexyt_square.dmc"])
def test_undo_gives_back_the_original_galil_program_byte_for_byte(tmp_path, example):
    source = ROOT / "examples" / example
    done, undone = tmp_path / ("done" + source.suffix), tmp_path / ("undone" + source.suffix)
    assert main(["rewrite", str(source), "-s", PREXYT, "-o", str(done), "-q"]) == 0
    assert main(["rewrite", str(done), "-s", PREXYT, "--undo", "-o", str(undone), "-q"]) == 0
    assert undone.read_bytes() == source.read_bytes()


def test_undo_of_gcode_gives_back_the_values_and_drops_the_marker(tmp_path):
    source = ROOT / "examples" / "prexyt_pick.ngc"
    done, undone = tmp_path / "done.ngc", tmp_path / "undone.ngc"
    assert main(["rewrite", str(source), "-s", PREXYT, "-o", str(done), "-q", "--max-deviation", "none"]) == 0
    assert main(["rewrite", str(done), "-s", PREXYT, "--undo", "-o", str(undone), "-q"]) == 0
    assert undone.read_bytes() == source.read_bytes()


def test_undo_of_a_split_program_keeps_the_added_lines_on_the_intended_path(tmp_path):
    source = write(tmp_path, "long.ngc", b"G21 G90\nG0 X130 Y120 C-10\nG1 X280 Y200 C12 F600\n")
    done, undone = tmp_path / "done.ngc", tmp_path / "undone.ngc"
    assert main(["rewrite", str(source), "-s", PREXYT, "-o", str(done), "-q", "--max-deviation", "0.002"]) == 0
    assert main(["rewrite", str(done), "-s", PREXYT, "--undo", "-o", str(undone), "-q"]) == 0
    lines = undone.read_bytes().split(b"\n")
    assert lines[:3] == [b"G21 G90", b"G0 X130 Y120 C-10", lines[2]] and lines[2].startswith(b"G1 X")
    # Every added point lies on the programmed line from (130, 120, -10) to (280, 200, 12).
    for line in lines[2:-2]:
        x, y, c = (float(w[1:]) for w in line.split() if w[:1] in (b"X", b"Y", b"C"))
        s = (x - 130) / 150
        assert abs(y - (120 + 80 * s)) < 2e-4 and abs(c - (-10 + 22 * s)) < 2e-4
    assert lines[-2] == b"X280 Y200 C12"


def test_undo_keeps_kept_arcs_as_arcs_on_their_nominal_centres(tmp_path):
    """The rewrite keeps the pocket's corner arcs as arcs; undone, each is the original G2/G3 again: the same
    end point and centre (I J, or R), read back from the undone text, to the drive's resolution."""
    from rewriter.dialects import parse_program
    from rewriter.ir import Dialect, MotionKind, Role
    from rewriter.text.source import SourceText

    source = ROOT / "examples" / "gantry_arcs.ngc"
    done, undone = tmp_path / "done.ngc", tmp_path / "undone.ngc"
    assert main(["rewrite", str(source), "-s", GANTRY, "-o", str(done), "-q"]) == 0
    assert main(["rewrite", str(done), "-s", GANTRY, "--undo", "-o", str(undone), "-q"]) == 0

    def arcs(path: Path) -> list[tuple[int, dict[str, float]]]:
        program = parse_program(SourceText.from_bytes(path.read_bytes(), str(path)), Dialect.GCODE)
        return [(t.kind, {s.axis.upper(): s.value.value for s in t.slots if s.role in (Role.POSITION, Role.CENTRE, Role.RADIUS)})
                for t in program.targets if t.kind in (MotionKind.ARC_CW, MotionKind.ARC_CCW)]

    kept = [(kind, words) for kind, words in arcs(done) if "X" in words or "Y" in words]
    original = [(kind, words) for kind, words in arcs(source) if "X" in words or "Y" in words]
    assert len(kept) == len(original) == 4  # the rewrite kept the four corners as arcs
    back = [(kind, words) for kind, words in arcs(undone) if "X" in words or "Y" in words]
    assert [kind for kind, _ in back] == [kind for kind, _ in original]
    for (_, want), (_, got) in zip(original, back):
        assert set(got) >= set(want)
        for word, value in want.items():
            assert abs(got[word] - value) <= 2e-4, (word, want, got)  # a few counts of 5 mm / 2000


def test_a_linearized_arc_says_which_line_it_was_and_undo_gives_that_line_back(tmp_path):
    """Linearized, each arc's first chord line ends with a comment holding the arc's line and how many lines
    its chords take; undone, the arc's line is back, byte for byte, not chords on the nominal arc."""
    source = ROOT / "examples" / "gantry_arcs.ngc"
    done, undone = tmp_path / "done.ngc", tmp_path / "undone.ngc"
    assert main(["rewrite", str(source), "-s", GANTRY, "--arcs", "linearize", "-o", str(done), "-q"]) == 0
    original = source.read_text().splitlines()
    arc_lines = [line for line in original if line.startswith(("G2 ", "G3 "))]
    written = done.read_text().splitlines()
    tagged = [line for line in written if " ; rewriter linearized " in line]
    assert [line.split(" lines: ", 1)[1] for line in tagged] == arc_lines
    for line in tagged:  # the count is the chord lines: this one and the plain axis-word lines after it
        count, at = int(line.split(" ; rewriter linearized ")[1].split()[0]), written.index(line)
        assert all(w.startswith("X") or w.startswith("Y") for w in written[at + 1 : at + count])
        assert not written[at + count].startswith(("X", "Y"))
    assert main(["rewrite", str(done), "-s", GANTRY, "--undo", "-o", str(undone), "-q"]) == 0
    back = undone.read_text().splitlines()
    assert len(back) == len(original) and [line for line in back if line.startswith(("G2 ", "G3 "))] == arc_lines


def test_undo_of_an_arc_tag_whose_chords_were_cut_off_is_a_located_error(tmp_path, capsys):
    source = ROOT / "examples" / "gantry_arcs.ngc"
    done = tmp_path / "done.ngc"
    assert main(["rewrite", str(source), "-s", GANTRY, "--arcs", "linearize", "-o", str(done), "-q"]) == 0
    lines = done.read_text().splitlines()
    last = max(i for i, line in enumerate(lines) if " ; rewriter linearized " in line)
    done.write_text("\n".join(lines[: last + 3]) + "\n")  # the file cut short inside the last arc's chords
    err = rewrite_fails(capsys, done, "--undo", signature=GANTRY)
    assert f"{done}:{last + 1}:" in err and "undo error: the arc's tag says its chords take" in err


def test_undo_refuses_a_program_compensated_for_another_robot(tmp_path, capsys):
    done = tmp_path / "done.ngc"
    assert main(["rewrite", str(ROOT / "examples" / "gantry_pocket.ngc"), "-s", GANTRY, "-o", str(done)]) == 0
    capsys.readouterr()
    err = rewrite_fails(capsys, done, "--undo")
    assert "compensated for EXAMPLE-GANTRY-3AX" in err


def test_robot_serial_is_looked_up_in_signature_folders(tmp_path, monkeypatch):
    folder = tmp_path / "sigs"
    folder.mkdir()
    (folder / "mine.toml").write_bytes(Path(PREXYT).read_bytes().replace(b"ETS-PREXYT-001", b"CELL-7"))
    monkeypatch.setenv("REWRITER_SIGNATURES", str(folder))
    out = tmp_path / "out.dmc"
    assert main(["rewrite", str(PICK), "--robot", "CELL-7", "-o", str(out), "-q"]) == 0
    assert b"for CELL-7" in out.read_bytes()


def test_report_json_has_per_target_errors_before_and_after(tmp_path):
    report = tmp_path / "report.json"
    assert main(["rewrite", str(PICK), "-s", PREXYT, "--check", "--report", str(report)]) == 1
    data = json.loads(report.read_text())
    program = data["programs"][0]
    assert len(program["targets"]) == 6
    first = program["targets"][0]
    # A move is located at the BG that starts it (the PA on the same line set its targets).
    assert (first["line"], first["column"], first["command"]) == (11, 24, "BG")
    assert first["intended_pose"]["x"] == pytest.approx(150.0, abs=1e-3)
    assert first["emitted"] == [53569, 157552, 156427]
    assert 0.9 < program["error_before"]["max"] < 1.3 and program["error_after"]["max"] < 1e-3


def test_a_usage_error_exits_2_without_a_traceback(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["rewrite", str(PICK)])  # no signature
    assert stop.value.code == 2
    assert "one of the arguments -s/--signature --robot is required" in capsys.readouterr().err


def test_python_dash_m_rewriter_runs_the_command_line():
    import subprocess

    done = subprocess.run([sys.executable, "-m", "rewriter", "--version"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stdout.strip() == "rewriter 0.1.0"


def test_a_failed_program_shows_its_warnings_with_its_errors(tmp_path, capsys):
    # The error says only that X is a parameter; the warning before it says why nothing knows it.
    program = write(tmp_path, "sub.ngc", b"G21 G90\n#1 = 5\no200 sub\nG0 X#1 Y0 Z0\no200 endsub\no200 callsub\n")
    err = rewrite_fails(capsys, program, signature=GANTRY)
    warning = err.index("sub.ngc:6:1: warning: the program's flow depends on what the O-word line 6 does")
    assert warning < err.index("sub.ngc:4:1: unresolved target: G0: X is parameter '#1'")
    assert main(["rewrite", str(program), "-s", GANTRY, "-o", str(tmp_path / "out.ngc"), "-q"]) == EXIT_FAILED
    assert "warning" not in capsys.readouterr().err  # -q: the errors alone


def test_warnings_come_in_file_order_and_a_line_run_in_a_loop_says_its_once(tmp_path, capsys):
    # The G38.2's warning comes from tracking, the first move's (X unstated: on the PreXYT the correction of Y
    # and C depends on it) from correcting, which runs after: they are printed by line all the same.
    program = write(tmp_path, "probe.ngc", b"G21 G90\nG0 Y100\n#1 = 0\no1 while [#1 LT 3]\nG38.2 Y90 F50\n"
                                           b"#1 = [#1 + 1]\no1 endwhile\nG0 X150 Y100 C0\n")
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(program), "-s", PREXYT, "-o", str(out)]) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if ": warning: " in line]
    assert [w.split(":")[1] for w in warnings] == ["2", "5"]
    assert warnings[1].startswith(f"{program}:5:1: warning: left as written: G38.2")
    assert warnings[1].endswith("(on 3 runs of the line)")


def test_standard_input_shows_a_failed_programs_warnings_too(tmp_path, capsys, monkeypatch):
    text = b"G21 G90\n#1 = 5\no200 sub\nG0 X#1 Y0 Z0\no200 endsub\no200 callsub\n"
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(text)))
    assert main(["rewrite", "-", "-s", GANTRY, "--dialect", "gcode"]) == EXIT_FAILED
    err = capsys.readouterr().err
    assert err.index("<stdin>:6:1: warning: the program's flow depends on") < err.index("<stdin>:4:1: unresolved")
