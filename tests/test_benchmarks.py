"""The benchmark harness cannot rot silently: its generator and its floor still do what RESULTS.md says.

No timing here: only that a seed gives the same bytes, that the programs have the
promised shape (header, first move, workspace boxes), and that the floor
tokenizer gives back every byte.
"""

from __future__ import annotations

import importlib.util
import re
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
