"""Issue 14, item 0: no silent wrong output.

Numbers with blanks inside them are read one way by both pipelines; text
from a signature cannot become a command of a program; outputs never land
on an input, a symbolic link is written through, and a write that fails is
an ordinary failure (123) that leaves everything as it was.
"""

from __future__ import annotations

import dataclasses
import errno
import os
from pathlib import Path

import numpy as np
import pytest

from rewriter.cli import EXIT_BAD_SIGNATURE, EXIT_FAILED, EXIT_USAGE, main
from rewriter.pipeline.columnar.lane import Checker, Plan, ReadState
from rewriter.pipeline.columnar.spelling import SCALE_DECIMALS
from rewriter.errors import VerificationError
from rewriter.ir import Dialect, ModalState
from rewriter.pipeline.marker import find_marker
from rewriter.dialects import parse_program
from rewriter.pipeline.rewrite import RewriteOptions, rewrite_text
from rewriter.pipeline.binding import binding_for
from rewriter.robot.signature import load_signature
from rewriter.text.source import SourceText

ROOT = Path(__file__).resolve().parents[1]
PREXYT = str(ROOT / "signatures" / "prexyt-ets.toml")
BAD = ROOT / "tests" / "data" / "signatures" / "bad"


def whole_file(text: str, signature: str = PREXYT, dialect: Dialect = Dialect.GCODE) -> str:
    """The whole-file pipeline's rewrite of ``text`` (the grammar of record reads it)."""
    return rewrite_text(SourceText(text, "p"), dialect, load_signature(signature), RewriteOptions()).text


def values(text: str) -> list[list[float]]:
    """Every target's position words as the whole-file parser reads them."""
    program = parse_program(SourceText(text, "p"), Dialect.GCODE)
    return [[s.value.value for s in t.positions()] for t in program.targets]


# --- numbers with blanks inside ---------------------------------------------------------------

@pytest.mark.parametrize("line", [
    "G1 X210 Y120 C1 0",     # the issue's case: C10 to RS274NGC
    "G1 X210 Y12 0",         # Y120
    "G1 X210 Y120 C1 .5",    # C1.5
    "G1 X210 Y120 C1. 5",    # C1.5
    "N1 0 G1 X210 Y120",     # N10
    "G1 X2 1 0 Y120",        # X210
])
def test_a_number_with_blanks_inside_is_read_as_rs274ngc_reads_it(tmp_path, capsysbinary, line):
    program = tmp_path / "p.ngc"
    program.write_text(f"G0 X200 Y100 C0\n{line}\n")
    out = tmp_path / "out.ngc"
    assert main(["rewrite", str(program), "-s", PREXYT, "-o", str(out), "-q"]) == 0
    written = out.read_text()
    assert written == whole_file(program.read_text())  # the default (streaming) path = the whole-file one
    assert main(["rewrite", str(program), "-s", PREXYT, "--diff"]) == 0
    after = [row[1:] for row in capsysbinary.readouterr().out.decode().splitlines()
             if row.startswith("+") and not row.startswith("+++")]
    assert after == written.splitlines()  # what a reviewer sees is what the machine gets
    # and the output reads back with every number whole: no dangling " 0"
    assert len(values(written)) == 2 and all(len(row) == 3 for row in values(written))


def test_the_lane_read_back_refuses_a_number_it_would_split(tmp_path):
    """The issue's wrong output, fed to the lane's check: it must not pass as the planned C0.8951."""
    signature = load_signature(PREXYT)
    checker = Checker(binding_for(signature, Dialect.GCODE), "p.ngc")
    commanded = np.array([[209.0579, 119.6536, 0.8951]]) * 10**SCALE_DECIMALS
    plan = Plan(np.rint(commanded).astype(np.int64), np.zeros(0, dtype=np.int64), np.zeros(0))
    start = ReadState(ModalState(), 2, (True, True, True), (199.051, 99.6848, -0.1038), True, True, None, None)
    with pytest.raises(VerificationError, match="blanks inside"):
        checker.check("G1 X209.0579 Y119.6536 C0.8951 0\n", plan, start)
    assert checker.check("G1 X209.0579 Y119.6536 C0.8951\n", plan, start).line == 3  # the right one passes


# --- text from a signature ----------------------------------------------------------------------

@pytest.mark.parametrize("name, key", [
    ("serial-carriage-return", "robot.serial"), ("serial-line-feed", "robot.serial"),
    ("serial-semicolon", "robot.serial"), ("serial-not-latin-1", "robot.serial"),
    ("description-line-break", "robot.description"),
])
def test_signature_check_refuses_text_that_could_reach_a_program(capsys, name, key):
    assert main(["signature", "check", str(BAD / f"{name}.toml")]) == EXIT_BAD_SIGNATURE
    assert f"{name}.toml: {key}:" in capsys.readouterr().err


@pytest.mark.parametrize("dialect, program", [
    (Dialect.GALIL, "DP 0,0,0\nPA 55118,157480,157480;BG ABC;AM ABC\n"),
    (Dialect.GCODE, "G0 X200 Y100 C0\nG1 X210 Y120 C1\n"),
])
@pytest.mark.parametrize("serial", ["X\rMO ABC;'", "X\nG0 X0 Y0", "A)(B", "T€ST`", "X\u2028Y\x85Z"])
def test_the_marker_holds_any_serial_on_one_comment_line(dialect, program, serial):
    """Even a serial that skipped validation cannot add a statement or a line to the program."""
    signature = dataclasses.replace(load_signature(PREXYT), serial=serial)
    result = rewrite_text(SourceText(program, "p"), dialect, signature, RewriteOptions())
    assert result.text.count("\n") == program.count("\n") + 1 and "\r" not in result.text
    result.text.encode("latin-1")
    marker = result.text.splitlines()[0]
    assert ";" not in marker and "`" not in marker
    if dialect is Dialect.GCODE:
        assert marker.startswith("(") and marker.count("(") == 1 and marker.count(")") == 1
    again = parse_program(SourceText(result.text, "p"), dialect)
    assert len(again.targets) == len(parse_program(SourceText(program, "p"), dialect).targets)
    assert find_marker(SourceText(result.text, "p")) is not None


# --- where outputs go ---------------------------------------------------------------------------

def test_in_place_on_a_symbolic_link_rewrites_the_file_it_points_to(tmp_path):
    target = tmp_path / "real" / "p.ngc"
    target.parent.mkdir()
    target.write_text("G0 X200 Y100 C0\nG1 X210 Y120 C1\n")
    link = tmp_path / "link.ngc"
    link.symlink_to(target)
    expected = whole_file(target.read_text())
    assert main(["rewrite", str(link), "-s", PREXYT, "--in-place", "-q"]) == 0
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text() == expected
    assert sorted(p.name for p in target.parent.iterdir()) == ["p.ngc"]


@pytest.mark.parametrize("how", ["folder", "file", "link"])
def test_an_output_that_names_an_input_is_refused(tmp_path, capsys, how):
    folder = tmp_path / "dir"
    folder.mkdir()
    program = folder / "p.ngc"
    program.write_text("G0 X200 Y100 C0\n")
    (tmp_path / "alias.ngc").symlink_to(program)
    output = {"folder": folder, "file": program, "link": tmp_path / "alias.ngc"}[how]
    assert main(["rewrite", str(program), "-s", PREXYT, "-o", str(output)]) == EXIT_USAGE
    assert "is the input" in capsys.readouterr().err
    assert program.read_text() == "G0 X200 Y100 C0\n"
    assert sorted(p.name for p in folder.iterdir()) == ["p.ngc"]


def test_an_output_under_a_file_fails_the_program_with_123(tmp_path, capsys):
    program = tmp_path / "p.ngc"
    program.write_text("G0 X200 Y100 C0\n")
    (tmp_path / "plain").write_text("not a folder")
    assert main(["rewrite", str(program), "-s", PREXYT, "-o", str(tmp_path / "plain" / "out.ngc")]) == EXIT_FAILED
    err = capsys.readouterr().err
    assert "plain/out.ngc: cannot write the output" in err and "0 programs rewritten, 0 unchanged, 1 failed" in err


@pytest.mark.parametrize("lines", [2, 40_000])  # the whole-file path, and the streaming lane
def test_a_full_disk_fails_the_program_with_123_and_keeps_the_old_output(tmp_path, capsys, monkeypatch, lines):
    program = tmp_path / "p.ngc"
    program.write_text("G21 G90\n" + "".join(f"G1 X{200 + i % 50} Y{100 + i % 30} C{i % 7}\n" for i in range(lines)))
    out = tmp_path / "out.ngc"
    out.write_text("the previous output\n")

    def full(descriptor: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    assert main(["rewrite", str(program), "-s", PREXYT, "-o", str(out)]) == EXIT_FAILED
    assert "No space left on device" in capsys.readouterr().err
    assert out.read_text() == "the previous output\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.ngc", "p.ngc"]


# --- a batch never stops for one program (item 2) ----------------------------------------------

PICK = ROOT / "examples" / "prexyt_pick.dmc"


def _batch(tmp_path: Path, good: int = 6) -> tuple[Path, list[Path]]:
    folder = tmp_path / "in"
    folder.mkdir()
    programs = [folder / f"p{i:02d}.dmc" for i in range(good)]
    for program in programs:
        program.write_bytes(PICK.read_bytes())
    (folder / "p03-bad.dmc").write_bytes(PICK.read_bytes())  # sorted among the good ones
    return folder, programs


@pytest.mark.parametrize("jobs", ["1", "3"])
def test_an_internal_error_fails_its_program_only_and_the_batch_exits_125(tmp_path, capsys, monkeypatch, jobs):
    from rewriter.cli import rewrite as command

    real = command.rewrite_text

    def buggy(source, *args, **kwargs):
        if "bad" in source.path:
            raise ZeroDivisionError("a bug the tests plant")
        return real(source, *args, **kwargs)

    monkeypatch.setattr(command, "rewrite_text", buggy)  # the workers are forked: they inherit it
    folder, programs = _batch(tmp_path)
    out = tmp_path / "out"
    assert main(["rewrite", str(folder), "-s", PREXYT, "-o", str(out), "--jobs", jobs]) == 125
    err = capsys.readouterr().err
    assert f"{folder / 'p03-bad.dmc'}: internal error: ZeroDivisionError: a bug the tests plant" in err
    assert err.rstrip().endswith("6 programs rewritten, 0 unchanged, 1 failed (1 internal error)")
    assert sorted(p.name for p in out.iterdir()) == [p.name for p in programs]


def test_an_ordinary_failure_and_a_verification_failure_give_123_and_125(tmp_path, capsys, monkeypatch):
    folder, programs = _batch(tmp_path)
    # A loop of relative moves: unresolved, the user's to fix.
    (folder / "p03-bad.dmc").write_bytes(b"DP 0,0,0\n#L\nPR 1000,0,0\nBG ABC\nJP #L\n")
    out = tmp_path / "out"
    assert main(["rewrite", str(folder), "-s", PREXYT, "-o", str(out)]) == EXIT_FAILED
    assert capsys.readouterr().err.rstrip().endswith("6 programs rewritten, 0 unchanged, 1 failed")
    from rewriter.pipeline import rewrite as pipeline

    def wrong(source, *args, **kwargs):
        raise VerificationError(source.path, "planted")

    monkeypatch.setattr(pipeline, "_verify", wrong)
    assert main(["rewrite", str(programs[0]), "-s", PREXYT, "-o", str(tmp_path / "v.dmc")]) == 125
    assert "internal error: the rewritten program failed verification: planted" in capsys.readouterr().err
    assert not (tmp_path / "v.dmc").exists()


def test_a_worker_that_dies_fails_its_program_and_the_batch_goes_on(tmp_path, capsys, monkeypatch):
    import signal

    from rewriter.cli import rewrite as command

    real = command.rewrite_text

    def dies(source, *args, **kwargs):
        if "bad" in source.path:
            os.kill(os.getpid(), signal.SIGKILL)  # as the out-of-memory killer would
        return real(source, *args, **kwargs)

    monkeypatch.setattr(command, "rewrite_text", dies)
    folder, programs = _batch(tmp_path)
    out = tmp_path / "out"
    assert main(["rewrite", str(folder), "-s", PREXYT, "-o", str(out), "--jobs", "2"]) == 125
    err = capsys.readouterr().err
    assert f"{folder / 'p03-bad.dmc'}: internal error: the worker process rewriting it died" in err
    assert err.count("died") == 1
    assert err.rstrip().endswith("6 programs rewritten, 0 unchanged, 1 failed (1 internal error)")
    assert sorted(p.name for p in out.iterdir()) == [p.name for p in programs]


def test_internal_errors_of_parse_and_simulate_name_the_file(tmp_path, capsys, monkeypatch):
    from rewriter.cli import parse as parse_command

    def broken(*args, **kwargs):
        raise RecursionError("planted")

    monkeypatch.setattr(parse_command, "parse_program", broken)
    assert main(["parse", str(PICK)]) == 125
    assert f"{PICK}: internal error: RecursionError: planted" in capsys.readouterr().err


# --- no exception escapes for any input (items 1 and 4) -----------------------------------------

def _rewrite_code(tmp_path: Path, name: str, text: str, signature: str = PREXYT) -> tuple[int, Path]:
    program = tmp_path / name
    program.write_text(text)
    out = tmp_path / f"out-{name}"
    return main(["rewrite", str(program), "-s", signature, "-o", str(out), "-q"]), out


@pytest.mark.parametrize("name, text", [
    ("many-decimals.ngc", "G0 X200 Y100 C0\nG1 X200.00000000000000000000000001 Y100\n"),
    ("many-decimals.dmc", "DP 0,0,0\nPA 55118.123456789012345678901234567,157480,157480\n"),
])
def test_numbers_with_any_number_of_digits_are_rewritten_exactly(tmp_path, name, text):
    dialect = Dialect.GALIL if name.endswith(".dmc") else Dialect.GCODE
    code, out = _rewrite_code(tmp_path, name, text)
    assert code == 0
    assert out.read_text() == whole_file(text, dialect=dialect)
    literal = out.read_text().splitlines()[-1].split()[1].split(",")[0]
    assert len(literal.split(".")[1]) == len(text.splitlines()[-1].split()[1].split(",")[0].split(".")[1])


@pytest.mark.parametrize("name, text, where", [
    ("huge.dmc", "DP 0,0,0\nPA 99999999999999999999999999999,0,0\n", ":2:4: value out of range: PA A"),
    ("huge.ngc", "G0 X200 Y100 C0\nG1 X200 Y100 C1" + "0" * 308 + "\n", ":2:15: value out of range: G1 C"),
    ("infinite.ngc", "G0 X200 Y100 C0\nG1 X" + "9" * 400 + " Y100\n", ":2:5: value out of range: G1 X"),
])
def test_absurd_magnitudes_are_a_located_error(tmp_path, capsys, name, text, where):
    code, out = _rewrite_code(tmp_path, name, text)
    assert code == EXIT_FAILED and not out.exists()
    err = capsys.readouterr().err
    assert f"{name}{where}" in err and "beyond +-1e+10" in err
    nominal = str(ROOT / "signatures" / "prexyt-nominal.toml")
    assert _rewrite_code(tmp_path, name, text, nominal)[0] == 0  # an identity signature is never an error


@pytest.mark.parametrize("name, line, column", [
    ("deep.dmc", "PA " + "(" * 3000 + "1" + ")" * 3000 + ",0,0", 68),
    ("deep.ngc", "G1 X" + "[" * 3000 + "1" + "]" * 3000 + " Y100", 69),
])
def test_nesting_beyond_the_limit_is_a_located_error(tmp_path, capsys, name, line, column):
    head = "DP 0,0,0\n" if name.endswith(".dmc") else "G0 X200 Y100 C0\n"
    code, out = _rewrite_code(tmp_path, name, head + line + "\n")
    assert code == EXIT_FAILED and not out.exists()
    assert f"{name}:2:{column}: syntax error: brackets nest more than 64 levels" in capsys.readouterr().err
    assert main(["parse", str(tmp_path / name)]) == EXIT_FAILED


def test_nesting_within_the_limit_and_brackets_in_comments_are_read(tmp_path):
    program = tmp_path / "ok.ngc"
    program.write_text("G0 X200 Y100 C0\n(" + "[" * 200 + ")\nG1 X" + "[" * 64 + "200" + "]" * 64 + " Y100\n")
    assert main(["parse", str(program)]) == 0


@pytest.mark.parametrize("name", ["long.dmc", "long.ngc"])
def test_a_line_of_a_megabyte_is_refused_quickly_and_located(tmp_path, capsys, name):
    import time

    if name.endswith(".dmc"):
        text = "DP 0,0,0\nPA 1000,2000,3000;" + ";".join(['MG "x"'] * 150_000) + "\n"
    else:
        text = "G0 X200 Y100 C0\nG1 " + " ".join(["X200 Y100"] * 100_000) + "\n"
    began = time.perf_counter()
    code, out = _rewrite_code(tmp_path, name, text)
    assert time.perf_counter() - began < 2.0  # the issue measured 54 s for half of this
    assert code == EXIT_FAILED and not out.exists()
    err = capsys.readouterr().err
    assert f"{name}:2:16385: syntax error: the line is {len(text.splitlines()[1])} characters long" in err
    assert max(map(len, err.splitlines())) < 400  # the caret shows the place, not the megabyte


def test_a_line_just_within_the_limit_is_linear(tmp_path):
    import time

    from rewriter.dialects.galil.text import split_statements

    def seconds(size: int) -> float:  # the best of three: this machine is shared
        line = "PA " + ",".join(["1"] * (size // 2))  # one long statement: its blank prefix was re-stripped
        best = float("inf")
        for _ in range(3):
            began = time.perf_counter()
            assert len(split_statements(line)) == 1
            best = min(best, time.perf_counter() - began)
        return best

    # The statement splitter alone: 16 times the line, about 16 times the time (it was 256 times).
    assert seconds(256_000) < 48 * seconds(16_000)
    program = "DP 0,0,0\nPA 55118,157480,157480;" + ";".join(["WT 1"] * 3200) + "\n"
    assert len(program.splitlines()[1]) < 16384
    began = time.perf_counter()
    code, _ = _rewrite_code(tmp_path, "within.dmc", program)
    assert code in (0, EXIT_FAILED) and time.perf_counter() - began < 3.0


# --- physical plausibility of signatures (item 3) -----------------------------------------------

@pytest.mark.parametrize("name, key", [
    ("lead-denormal", "actuator[0].lead"), ("lead-tiny", "actuator[0].lead"),
    ("counts-per-rev-tiny", "actuator[0].counts_per_rev"), ("lead-error-one", "actuator[0].lead_error"),
    ("empty-travel", "actuator[0].travel"), ("travel-huge", "actuator[0].travel[1]"),
    ("identified-s-far", "identified.s"), ("identified-d3-huge", "nominal.d3"),
    ("drive-table-huge", "actuator[1].error_table.error"), ("gcode-missing-theta", "gcode.theta"),
])
@pytest.mark.parametrize("command", ["check", "rewrite", "simulate"])
def test_an_absurd_signature_is_refused_by_every_command_naming_the_key(tmp_path, capsys, name, key, command):
    signature = str(BAD / f"{name}.toml")
    program = ROOT / "examples" / "prexyt_pick.ngc"
    argv = {"check": ["signature", "check", signature],
            "rewrite": ["rewrite", str(program), "-s", signature, "-o", str(tmp_path / "out.ngc")],
            "simulate": ["simulate", str(program), "-s", signature]}[command]
    assert main(argv) == EXIT_BAD_SIGNATURE
    assert f"{name}.toml: {key}:" in capsys.readouterr().err
    assert not (tmp_path / "out.ngc").exists()


def test_the_bounds_leave_every_shipped_and_test_signature_valid():
    for path in [*(ROOT / "signatures").glob("*.toml"), *(ROOT / "tests" / "data" / "signatures").glob("*.toml")]:
        load_signature(path)


# --- faults (item 5) ------------------------------------------------------------------------------

def _children(pid: int) -> list[int]:
    """Process ids whose parent is ``pid`` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return False
    return fields[0] != "Z"  # a zombie has ended; it only waits for its new parent to reap it


@pytest.mark.skipif(not Path("/proc/self/stat").exists() or os.cpu_count() == 1,
                    reason="needs /proc and two cores (the lane's worker process)")
def test_the_lane_worker_dies_with_its_parent_and_the_next_run_removes_the_temporary(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    program = tmp_path / "big.ngc"
    rows = "".join(f"G1 X{200 + (i % 500) * 0.1:.1f} Y{100 + (i % 300) * 0.1:.1f} C{(i % 20) * 0.1:.1f}\n"
                   for i in range(120_000))
    program.write_text("G21 G90\nG0 X200 Y100 C0\n" + rows)
    out = tmp_path / "out.ngc"
    out.write_text("the previous output\n")
    command = [sys.executable, "-m", "rewriter", "rewrite", str(program), "-s", PREXYT, "-o", str(out),
               "--max-deviation", "none"]
    parent = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 30
    workers: list[int] = []
    while not workers and parent.poll() is None and time.monotonic() < deadline:
        workers = _children(parent.pid)
        time.sleep(0.02)
    if not workers:
        parent.wait()
        pytest.skip("the run ended before its worker could be seen")
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 5
    while any(_alive(w) for w in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(w) for w in workers), "the worker outlived its parent"
    assert out.read_text() == "the previous output\n"  # a killed run leaves the old output whole
    assert subprocess.run(command, capture_output=True, check=False).returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.ngc", "out.ngc"]  # the stale one is gone


def test_two_programs_that_would_share_an_output_are_refused(tmp_path, capsys):
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "p.ngc").write_text("G0 X200 Y100 C0\n")
    out = tmp_path / "out"
    code = main(["rewrite", str(tmp_path / "a" / "p.ngc"), str(tmp_path / "b" / "p.ngc"), "-s", PREXYT, "-o", str(out)])
    assert code == EXIT_USAGE and "would both be written to" in capsys.readouterr().err
    assert not out.exists()


def test_a_failed_run_never_touches_an_existing_output(tmp_path):
    program = tmp_path / "p.ngc"
    out = tmp_path / "out.ngc"
    out.write_bytes(b"the previous output\n")
    for text in ["G0 X200 Y100 C0\nG1 X700 Y100\n",  # out of travel: a failure in the lane's last chunk
                 "G0 X200 Y100 C0\nG1 X[1+" + "[" * 100 + "\n",
                 "G0 X200 Y100 C0\nG1 X1" + "0" * 40 + "\n"]:
        program.write_text(text)
        assert main(["rewrite", str(program), "-s", PREXYT, "-o", str(out), "-q"]) == EXIT_FAILED
        assert out.read_bytes() == b"the previous output\n"
        assert sorted(p.name for p in tmp_path.iterdir()) == ["out.ngc", "p.ngc"]


def test_an_internal_error_on_standard_input_names_it_and_exits_125(monkeypatch, capsys):
    import io
    import sys

    from rewriter.cli import rewrite as command

    def broken(*args, **kwargs):
        raise IndexError("planted")

    monkeypatch.setattr(command, "rewrite_text", broken)
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"G0 X200 Y100 C0\n")))
    assert main(["rewrite", "-", "--dialect", "gcode", "-s", PREXYT]) == 125
    assert "<stdin>: internal error: IndexError: planted" in capsys.readouterr().err


@pytest.mark.parametrize("jobs", ["1", "4"])
def test_the_issue_batch_one_bad_number_among_good_programs(tmp_path, capsys, jobs):
    """Issue 14's batch: good programs and one with a 29-digit number; every good one is written."""
    folder = tmp_path / "in"
    folder.mkdir()
    for i in range(20):
        (folder / f"p{i:02d}.dmc").write_bytes(PICK.read_bytes())
    (folder / "p10-digits.dmc").write_text("DP 0,0,0\nPA 99999999999999999999999999999,0,0\n")
    out = tmp_path / "out"
    assert main(["rewrite", str(folder), "-s", PREXYT, "-o", str(out), "--jobs", jobs, "-q"]) == EXIT_FAILED
    err = capsys.readouterr().err
    assert f"{folder / 'p10-digits.dmc'}:2:4: value out of range" in err
    assert err.rstrip().endswith("20 programs rewritten, 0 unchanged, 1 failed")
    assert len(list(out.iterdir())) == 20
