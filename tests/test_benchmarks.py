"""The benchmark harness cannot rot silently: its generator and its floor still do what RESULTS.md says.

No timing here: only that a seed gives the same bytes, that the programs have the
promised shape (header, first move, workspace boxes), and that the floor
tokenizer gives back every byte.
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
CORPUS = Path(__file__).resolve().parents[1].parent / "shared" / "corpus" / "gcode"


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"bench_{name}", BENCH / f"{name}.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


generate = _load("generate")
floor = _load("floor")

WORD = re.compile(r"([XYZC])(-?\d+\.\d+)")


def _text(n: int, seed: int, profile: str = "prexyt", arcs: bool = True) -> str:
    return "".join(generate.gcode_lines(n, seed, profile, arcs))


def test_gcode_generator_is_deterministic_per_seed() -> None:
    assert _text(3000, 7) == _text(3000, 7)
    assert _text(3000, 7) != _text(3000, 8)


def test_galil_generator_is_deterministic_per_seed() -> None:
    a = "".join(generate.galil_lines(500, 3))
    assert a == "".join(generate.galil_lines(500, 3))
    assert a != "".join(generate.galil_lines(500, 4))


@pytest.mark.parametrize("profile", ["prexyt", "gantry"])
def test_gcode_shape_and_workspace(profile: str) -> None:
    lines = _text(5000, 11, profile).splitlines()
    assert len(lines) == 5000
    assert lines[1] == "G21 G90 G17" and lines[-1] == "M2"
    first = dict(WORD.findall(lines[2]))
    assert lines[2].startswith("G0 ") and set(first) >= ({"X", "Y", "C"} if profile == "prexyt" else {"X", "Y", "Z"})
    box = generate.PROFILES[profile].box
    for line in lines[2:-1]:
        if line.startswith(("(", ";")):
            continue
        for axis, value in WORD.findall(line):
            low, high = box[axis]
            assert low - 1e-9 <= float(value) <= high + 1e-9, line
    arcs = [line for line in lines if line.startswith(("G2 ", "G3 "))]
    comments = [line for line in lines if line.startswith(("(", ";"))]
    assert 0.01 * len(lines) < len(arcs) < 0.06 * len(lines)
    assert 0.01 * len(lines) < len(comments) < 0.06 * len(lines)
    assert any(" R" in line for line in arcs) and any(" I" in line for line in arcs)


def test_no_arcs_variant_keeps_length_and_end_points() -> None:
    with_arcs = _text(4000, 5).splitlines()
    without = _text(4000, 5, arcs=False).splitlines()
    assert len(without) == len(with_arcs)
    assert not any(line.startswith(("G2 ", "G3 ")) for line in without)
    for a, b in zip(with_arcs, without):
        if a.startswith(("G2 ", "G3 ")):  # the same end point, straight
            assert b.startswith("G1 ") and a.split()[1:4] == b.split()[1:4]
        elif "(synthetic" not in a:
            assert a == b


def test_axis_only_lines_only_continue_a_g1() -> None:
    mode = None
    for line in _text(5000, 2).splitlines()[2:]:
        code = line.split()[0]
        if code in ("G0", "G1", "G2", "G3"):
            mode = code
        elif code[0] in "XYZC":
            assert mode == "G1", line


def test_galil_counts_stay_inside_the_travel() -> None:
    travel = {"A": 267000, "B": 472000, "C": 472000}
    lines = "".join(generate.galil_lines(3000, 9)).splitlines()
    assert lines[2] == "DP 0,0,0"
    position = [0, 0, 0]
    after_label = False
    for line in lines:
        if line.startswith("#"):
            after_label = True
        elif line.startswith("PA "):
            position = [int(v) for v in line[3:].split(";")[0].split(",")]
            after_label = False
        elif line.startswith("LI "):
            assert not after_label, "a relative move right after a label"
            position = [p + int(v) for p, v in zip(position, line[3:].split(","))]
        else:
            continue
        for axis, value in zip("ABC", position):
            assert 0 <= value <= travel[axis], line
        assert len(line) <= 80


@pytest.mark.parametrize("text", [
    "", "G1 X1\n", "G0 X1 Y2\r\nG1 Z-.5 F100 (cut)\r\n", "no final newline X1", "\r\r\n#1=[2*3]\n%\n",
    "o<sub> call [1] [2]\n", "; \xe9\xff latin-1 bytes\n", "G1X+0. 12 34Y 7\t\n", "(unclosed comment\nX1\n",
])
def test_floor_round_trips_edge_cases(text: str) -> None:
    tokens = floor.tokenize(text)
    assert floor.emit(tokens) == text
    assert all(t for _, t in tokens)  # no empty token: every token consumed something


def test_floor_kinds() -> None:
    kinds = [k for k, _ in floor.tokenize("G1 X-1.5 (c) ;end\n#")]
    assert kinds == ["WORD", "BLANK", "WORD", "BLANK", "PAREN", "BLANK", "SEMI", "EOL", "OTHER"]


def test_floor_round_trips_generated_programs(tmp_path: Path) -> None:
    src = generate.write_gcode(tmp_path / "a.ngc", 3000, 4)
    dst = tmp_path / "b.ngc"
    assert floor.round_trip_file(src, dst)["identical"]
    assert dst.read_bytes() == src.read_bytes()
    galil = generate.write_galil(tmp_path / "a.dmc", 1000, 4)
    assert floor.round_trip_file(galil, tmp_path / "b.dmc")["identical"]


def test_floor_round_trips_the_corpus(tmp_path: Path) -> None:
    if not CORPUS.is_dir():
        pytest.skip(f"corpus not found at {CORPUS}")
    files = [p for p in sorted(CORPUS.iterdir()) if p.suffix.lower() in (".ngc", ".nc", ".gcode")]
    assert files
    for path in files:
        data = path.read_bytes()
        assert floor.emit(floor.tokenize(data.decode("latin-1"))).encode("latin-1") == data, path.name


# ---------------------------------------------------------------------------------------------
# the stage profile (stages.py) and its tables (report.py), for both paths

ROOT = BENCH.parent
SIGNATURES = ROOT / "signatures"
report = _load("report")
stages = _load("stages")  # loading it wraps nothing: only its main() does
_path = list(sys.path)
run_mod = _load("run")  # it puts benchmarks/ on sys.path for its own imports; not for the rest of the session
sys.path[:] = _path


def _profile(tmp_path: Path, program: Path, sig: str, *extra: str) -> dict:
    """``stages.py rewrite`` in a child process, as ``run.py`` runs it; its JSON profile."""
    out = tmp_path / "profile.json"
    done = subprocess.run([sys.executable, str(BENCH / "stages.py"), "rewrite", str(program), "-s",
                           str(SIGNATURES / f"{sig}.toml"), "-o", str(tmp_path / "out.ngc"), "-q", *extra],
                          cwd=ROOT, env={**os.environ, "REWRITER_BENCH_STAGES": str(out)}, capture_output=True,
                          text=True, check=False)
    assert done.returncode == 0, done.stderr
    return json.loads(out.read_text())


def _first(table: dict, *keys: str) -> str:
    """The first of ``keys`` in ``table``: the lane's stage names in its current shape or in the older one."""
    found = [k for k in keys if k in table]
    assert found, f"none of {keys} in {sorted(table)}"
    return found[0]


def _lane_keys(calls: dict) -> dict[str, str]:
    """Booked names of the lane's per-chunk stages: pipelined shape first, one-``Lane.rewrite`` shape second."""
    verify = _first(calls, "Checker.check", "Lane._verify")
    return {"read": "Reader.read", "track": "Tracker.positions", "verify": verify,
            "re-read": f"{verify}/Reader.read", "re-track": f"{verify}/Tracker.positions",
            "interiors": _first(calls, "Kinematics._check_interiors", "Lane._compensate/Lane._check_interiors"),
            "spell": _first(calls, "Lane._spell", "Lane._compensate/Lane._spell"),
            "correct": _first(calls, "Kinematics._correct/lane.correct", "Lane._compensate/lane.correct")}


def test_stages_times_every_chunk_of_the_lane(tmp_path: Path) -> None:
    from rewriter.pipeline.columnar.stream import chunks

    program = generate.write_gcode(tmp_path / "p.ngc", 25_000, 3, "prexyt", False)  # ~0.9 MB: no worker
    n_chunks = len(list(chunks(program)))
    assert n_chunks >= 2  # the file is larger than one chunk: state crosses chunks
    prof = _profile(tmp_path, program, "prexyt-ets")
    calls, stages, spans = prof["calls"], prof["stages"], prof["spans"]
    assert prof["path"] == "lane" and prof["lane_outcomes"] == ["returned"] and prof["worker"] is None
    keys = _lane_keys(calls)
    # one call per chunk, at top level for the input and nested in the check for the output
    for what in ("read", "track", "verify", "re-read", "re-track", "interiors", "spell"):
        assert calls[keys[what]] == n_chunks, keys[what]
    assert calls[keys["correct"]] >= n_chunks  # the lane may correct a chunk in blocks of rows
    assert prof["span_calls"].pop("rewrite_file") == 1
    assert prof["span_calls"] and set(prof["span_calls"].values()) == {n_chunks}  # Lane.read... per chunk
    assert "parse_program" not in calls  # the whole-file pipeline did not run
    # spans are off the stack: the stages inside them are top level, and nested in nothing else
    assert not any(k.split("/", 1)[0] in spans for k in stages if "/" in k)
    top = sum(v for k, v in stages.items() if "/" not in k and k != "load_signature_cached")
    assert top <= spans["rewrite_file"] <= prof["run_seconds"]
    verify = keys["verify"]
    assert stages[f"{verify}/Reader.read"] + stages[f"{verify}/Tracker.positions"] <= stages[verify]


def test_a_worker_process_reports_its_own_stages(tmp_path: Path) -> None:
    import os as _os

    from rewriter.pipeline.columnar.stream import CHUNK_BYTES, chunks

    if (_os.cpu_count() or 1) < 2:
        pytest.skip("the lane uses a worker process only with two cores or more")
    program = generate.write_gcode(tmp_path / "p.ngc", 60_000, 3, "prexyt", False)  # ~2.1 MB
    if program.stat().st_size <= 2 * CHUNK_BYTES:
        pytest.skip("the lane's worker threshold moved above this file's size")
    n_chunks = len(list(chunks(program)))
    prof = _profile(tmp_path, program, "prexyt-ets")
    worker = prof["worker"]
    if worker is None:
        pytest.skip("this lane ran its kinematics in process (no worker)")
    assert prof["path"] == "lane" and worker["processes"] == 1
    assert not list(tmp_path.glob("profile.json.worker-*"))  # merged into the profile, then removed
    # the kinematics and the read-back checks ran in the worker once per chunk; the fork's copies of the
    # main process's totals were dropped (the worker never read or spelled a chunk)
    assert worker["calls"]["Kinematics._check_interiors"] == n_chunks
    assert worker["calls"]["Checker.check"] == worker["calls"]["Checker.check/Reader.read"] == n_chunks
    assert "Checker.check" not in prof["calls"]
    assert "Kinematics._check_interiors" not in prof["calls"]
    assert "scan" not in worker["calls"] and "Lane._spell" not in worker["calls"]
    assert prof["calls"]["Reader.read"] == prof["calls"]["Lane._spell"] == n_chunks
    rows = "\n".join(report._lane_rows(prof))
    assert "forked worker process" in rows and "| worker stage |" in rows


def test_without_a_tolerance_the_interior_check_does_not_run(tmp_path: Path) -> None:
    program = generate.write_gcode(tmp_path / "p.ngc", 2000, 3, "prexyt", False)
    prof = _profile(tmp_path, program, "prexyt-ets", "--max-deviation", "none")
    assert prof["path"] == "lane"
    assert not [k for k in prof["calls"] if k.endswith("_check_interiors")]
    assert prof["calls"][_first(prof["calls"], "Lane._spell", "Lane._compensate/Lane._spell")] == 1


def test_a_declined_program_is_booked_to_the_whole_file_path(tmp_path: Path) -> None:
    program = tmp_path / "computed.ngc"  # the lane does not evaluate expressions; the whole-file pipeline does
    program.write_text("G21 G90 G17\nG0 X150 Y100 Z5 C0\nG1 X160 Y100 F500\nG1 X[150+20]\nG1 X180\nM2\n")
    prof = _profile(tmp_path, program, "prexyt-ets")
    assert prof["path"] == "whole-file"
    assert len(prof["lane_outcomes"]) == 1 and prof["lane_outcomes"][0].startswith("raised Declined: line 4")
    assert prof["calls"]["parse_program"] == 1 and prof["calls"]["_verify/parse_program"] == 1
    rows = dict(_table(report._whole_file_rows(prof)))
    attempt = next(k for k in rows if k.startswith("columnar lane attempt"))
    assert "line 4" in attempt and rows[attempt][0] == pytest.approx(prof["spans"]["rewrite_file"], abs=0.005)


def _table(lines: list[str]) -> list[tuple[str, tuple[float, float]]]:
    """Markdown table rows ``| label | seconds | share% |`` as (label, (seconds, share))."""
    out = []
    for line in lines:
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 3 and cells[2].endswith("%"):
            out.append((cells[0], (float(cells[1]), float(cells[2][:-1]))))
    return out


def _lane_profile() -> dict:
    """A lane profile with round numbers (seconds), so every row can be worked out by hand."""
    return {"path": "lane", "run_seconds": 10.0, "wrapped": ["scan", "Reader.read", "Tracker.positions",
            "Lane._compensate", "lane.correct", "Lane._check_limits", "Lane._check_interiors", "Lane._spell",
            "Lane._verify", "rewrite_file", "Lane.rewrite"],
            "stages": {"load_signature_cached": 0.1, "scan": 0.5, "Reader.read": 2.0, "Tracker.positions": 1.0,
                       "Lane._compensate": 4.0, "Lane._compensate/lane.correct": 0.5,
                       "Lane._compensate/Lane._check_limits": 0.25, "Lane._compensate/Lane._check_interiors": 2.0,
                       "Lane._compensate/Lane._spell": 1.0, "Lane._verify": 1.5, "Lane._verify/Reader.read": 1.0,
                       "Lane._verify/Tracker.positions": 0.25},
            "spans": {"rewrite_file": 9.5, "Lane.rewrite": 8.6}}


def test_lane_table_splits_compensate_and_adds_up() -> None:
    rows = _table(report._lane_rows(_lane_profile()))
    by_label = dict(rows)
    expected = {  # by hand from _lane_profile
        "read (scan, Reader.read: tokenize + shapes)": 2.5,
        "track (Tracker.positions)": 1.0,
        "compensate (correct + limit checks)": 4.0 - 2.0 - 1.0,
        "path fidelity (_check_interiors)": 2.0,
        "quantise + spell (Lane._spell)": 1.0,
        "verify (Lane._verify / Checker.check: re-read + re-track + compare)": 1.5,
        "write / other (not in a lane stage)": 10.0 - 9.0,
    }
    for label, seconds in expected.items():
        assert by_label[label] == (pytest.approx(seconds), pytest.approx(10 * seconds)), label
    top = [v for k, v in rows if not k.startswith("&nbsp;")]
    assert len(top) == len(expected)
    assert sum(s for _, s in top) == pytest.approx(100.0)
    nested = [k for k, _ in rows if k.startswith("&nbsp;")]
    # compensate keeps correct and limits; verify its re-read and re-track; other splits at rewrite_file
    assert sum("lane.correct" in k or "Lane._check_limits" in k for k in nested) == 2
    assert sum(k.endswith(("of which Reader.read", "of which Tracker.positions")) for k in nested) == 2
    inside = next(v for k, v in rows if "in rewrite_file" in k)
    outside = next(v for k, v in rows if "outside rewrite_file" in k)
    assert inside[0] == pytest.approx(9.5 - 9.0) and outside[0] == pytest.approx(10.0 - 9.5)


def test_lane_table_with_a_worker_books_each_process_apart() -> None:
    prof = {"path": "lane", "run_seconds": 8.0, "wrapped": ["scan", "Reader.read", "Lane._spell", "rewrite_file"],
            "stages": {"scan": 0.5, "Reader.read": 1.5, "Tracker.positions": 0.5, "Lane._spell": 2.0},
            "spans": {"rewrite_file": 7.5, "Lane.read": 2.0, "Lane.spell": 2.5},
            "worker": {"processes": 1, "stages": {
                "Kinematics._correct": 1.0, "Kinematics._correct/lane.correct": 0.75, "Kinematics._check_limits": 0.25,
                "Kinematics._check_interiors": 3.0, "Checker.check": 2.0, "Checker.check/Reader.read": 1.5}}}
    text = report._lane_rows(prof)
    split = text.index("| worker stage | time [s] | share of `cli.main` |")
    main, worker = dict(_table(text[:split])), dict(_table(text[split:]))
    # main process: read 2.0, track 0.5, spell 2.0; the rest (3.5 s) is other, waiting for the worker included
    assert main["read (scan, Reader.read: tokenize + shapes)"][0] == pytest.approx(2.0)
    assert main["compensate (correct + limit checks)"][0] == 0.0 and main["path fidelity (_check_interiors)"][0] == 0.0
    other = next(v for k, v in main.items() if k.startswith("write / other"))
    assert other == (pytest.approx(3.5), pytest.approx(100 * 3.5 / 8.0, abs=0.05))
    # worker: compensate 1.0 + 0.25, path 3.0, verify 2.0 = 6.25 s busy, 78% of cli.main
    assert worker["compensate (correct + limit checks)"][0] == pytest.approx(1.25)
    assert worker["path fidelity (_check_interiors)"][0] == pytest.approx(3.0)
    assert worker["verify (Lane._verify / Checker.check: re-read + re-track + compare)"][0] == pytest.approx(2.0)
    assert "read (scan, Reader.read: tokenize + shapes)" not in worker  # nothing read at top level there
    assert any("busy 6.25 s in these stages, 78%" in line for line in text)


def test_stage_table_picks_the_table_by_path() -> None:
    lane = {"tool": "rewriter rewrite -s prexyt-ets", "seconds": 10.5, "stages": _lane_profile()}
    whole = {"tool": "rewriter rewrite -s prexyt-ets", "seconds": 3.0,
             "stages": {"run_seconds": 2.5, "wrapped": ["parse_program"], "stages": {"parse_program": 1.0}}}
    identity = {"tool": "rewriter rewrite -s prexyt-nominal", "seconds": 1.0, "stages": _lane_profile()}
    text = "\n".join(report.stage_table({"file": "f.ngc", "rows": [lane, whole, identity]}))
    assert text.count("(columnar lane)") == 1 and text.count("(whole-file pipeline)") == 1
    assert "prexyt-nominal" not in text  # identity rows only read: no table
    assert "path fidelity (_check_interiors)" in text and "parse (parse_program)" in text
    assert [report.path_of(r) for r in (lane, whole, {"tool": "x"})] == ["lane", "whole-file", "not recorded"]


def _mem_row(lines: int, mib: float, ok: bool = True) -> dict:
    return {"lines": lines, "maxrss_mib": mib, "lines_per_s": 1.0 if ok else None, "status": "ok" if ok else "timeout",
            "message": "", "seconds": 1.0, "path": "lane"}


def test_memory_summary_against_the_flat_memory_target() -> None:
    flat = {"rows": [_mem_row(10, 50), _mem_row(100, 200), _mem_row(1000, 230)]}
    grows = {"rows": [_mem_row(10, 50), _mem_row(100, 200), _mem_row(1000, 250)]}
    stuck = {"rows": [_mem_row(10, 50), _mem_row(100, 200), _mem_row(1000, 900, ok=False)]}
    assert "(1.15x; target ≤ 1.2x: met)" in report._memory_summary(flat)[0]
    assert "(1.25x; target ≤ 1.2x: **not met**)" in report._memory_summary(grows)[0]
    line = report._memory_summary(stuck)[0]
    assert "**not met**" in line and "did not complete (timeout" in line and "100 lines at 200 MiB" in line


def test_the_real_cam_section_gives_each_row_against_the_floor() -> None:
    rows = [{"tool": "rewriter", "status": "ok", "seconds": 3.0, "lines": 1000, "lines_per_s": 1000 / 3.0,
             "maxrss_mib": 90.0},
            {"tool": "floor", "status": "ok", "seconds": 1.5, "lines": 1000, "lines_per_s": 1000 / 1.5,
             "maxrss_mib": 100.0}]
    data = {"sizes": {"repeats": 3}, "real_cam": {"file": "real.ngc", "rows": rows}}
    section = "\n".join(report._real_cam_section(data))
    assert "| rewriter | ok | 3.00 |" in section and section.rstrip().endswith("| 100 | 1.00 |")
    assert "| 90 | 2.00 |" in section  # 3.0 s against the floor's 1.5 s
    assert report._real_cam_section({"sizes": {"repeats": 3}}) == []  # results from before the row existed
    skipped = report._real_cam_section({"real_cam": {"skipped": "not found"}})
    assert skipped[-2] == "Skipped: not found."


def test_path_check_cost_compares_each_row_with_its_twin() -> None:
    block = {"file": "f.ngc", "rows": [
        {"tool": "rewriter rewrite -s prexyt-ets", "seconds": 8.0, "lines_per_s": 1.0},
        {"tool": "rewriter rewrite -s prexyt-ets --max-deviation none", "seconds": 6.0, "lines_per_s": 1.0},
        {"tool": "rewriter rewrite -s prexyt-nominal", "seconds": 1.0, "lines_per_s": 1.0}]}
    lines = report._path_check_costs({"throughput": {"f": block}})
    assert len(lines) == 1
    assert "8.00 s vs 6.00 s, +2.00 s (25% of the default run; paths not recorded" in lines[0]
    block["rows"][0]["stages"] = _lane_profile()  # path fidelity 2.0 s, booked nested in Lane._compensate
    block["rows"][0]["stages"]["worker"] = {"processes": 1, "stages": {"Kinematics._check_interiors": 0.5}}
    lines = report._path_check_costs({"throughput": {"f": block}})
    assert "the check's own stage time in the profile: 2.50 s; paths lane / not recorded" in lines[0]


def test_equivalence_compares_the_cli_output_with_the_whole_file_pipeline(tmp_path: Path,
                                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(run_mod, "WORK", tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    files = {"mid_prexyt_noarcs": generate.write_gcode(tmp_path / "a.ngc", 1500, 4, "prexyt", False),
             "mid_gantry_noarcs": generate.write_gcode(tmp_path / "b.ngc", 1500, 5, "gantry", False)}
    tp = {}
    for name, sig, extra in (("mid_prexyt_noarcs", "prexyt-ets", ()), ("mid_gantry_noarcs", "cartesian-example", ()),
                             ("mid_prexyt_noarcs", "prexyt-ets", run_mod.NO_PATH_CHECK)):
        target = out / f"{name}.{sig}{run_mod._suffix(extra)}.ngc"
        done = subprocess.run([sys.executable, "-m", "rewriter", "rewrite", str(files[name]), "-s",
                               str(SIGNATURES / f"{sig}.toml"), "-o", str(target), "-q", *extra], cwd=ROOT,
                              capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stderr
        assert target.read_bytes() != files[name].read_bytes()  # compensated: a real comparison
        tool = " ".join(["rewriter rewrite -s", sig, *extra])
        tp.setdefault(name, {"rows": []})["rows"].append({"tool": tool, "status": "ok", "seconds": 1.0})
    # one wrong byte (M2 becomes 32 on the last line): the whole-file output must not match it
    tampered = out / "mid_gantry_noarcs.cartesian-example.ngc"
    data = tampered.read_bytes()
    tampered.write_bytes(data[:-3] + (b"3" if data[-3:-2] != b"3" else b"4") + data[-2:])
    rows = run_mod.equivalence(files, run_mod.QUICK, tp)
    assert [r["status"] for r in rows] == ["identical", "differs", "identical"]
    assert "differ" in rows[1]["message"]


@pytest.mark.parametrize(("calls", "outcomes", "path"), [
    ({"Reader.read": 3, "Lane._compensate": 3}, ["returned"], "lane"),
    ({"Reader.read": 1}, ["returned"], "lane"),  # identity: the lane only reads
    ({"Reader.read": 2, "parse_program": 1}, ["raised Declined: line 9: a G2 (arc cw) target"], "whole-file"),
    ({"Lane._verify/Reader.read": 1, "parse_program": 1}, [], "whole-file"),  # the CLI never tried the lane
    ({"scan": 1}, ["raised TypeError: boom"], "lane (failed)"),
])
def test_path_taken(monkeypatch: pytest.MonkeyPatch, calls: dict[str, int], outcomes: list[str], path: str) -> None:
    monkeypatch.setattr(stages, "_calls", calls)
    monkeypatch.setattr(stages, "_outcomes", outcomes)
    assert stages.path_taken() == path
