"""Run-time Galil targets on an affine (gantry) signature, checked from the outside.

The program is rewritten by the command line for a gantry only this file
knows; the output is then run by this file's own Galil interpreter (left to
right, 16 fraction bits, ``@RND``) for given variable values, and the
identified gantry (this file's own forward model: squareness, origin, lead
errors) must land within 1 µm of where the nominal gantry would go with the
program as written.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

# The hidden gantry: 0.25 µm counts (5 mm lead, 20000 counts/rev), so a half-count rounding is 0.125 µm.
LEAD_MM, COUNTS_PER_REV = 5.0, 20000
UM_PER_COUNT = LEAD_MM / COUNTS_PER_REV * 1000.0
XY, XZ, YZ = 0.021, -0.008, 0.006  # degrees
ORIGIN = (0.040, -0.025, 0.010)  # mm
LEAD_ERRORS = (150e-6, -90e-6, 60e-6)
TRAVEL = ((0.0, 500.0), (0.0, 400.0), (0.0, 120.0))

SIGNATURE = f"""schema = "rewriter-signature/1"
[robot]
serial = "HIDDEN-GANTRY-RT"
model = "cartesian"
length_unit = "mm"
angle_unit = "deg"
[nominal]
xy = 0.0
xz = 0.0
yz = 0.0
origin = [0.0, 0.0, 0.0]
[identified]
xy = {XY}
xz = {XZ}
yz = {YZ}
origin = [{ORIGIN[0]}, {ORIGIN[1]}, {ORIGIN[2]}]
""" + "".join(f"""
[[actuator]]
joint = "{j}"
axis = "{a}"
lead = {LEAD_MM}
counts_per_rev = {COUNTS_PER_REV}
lead_error = {e}
travel = [{t[0]}, {t[1]}]
""" for j, a, e, t in zip("xyz", "ABC", LEAD_ERRORS, TRAVEL))

PROGRAM = """#MAIN
DM hoff[2]
PA 40000,80000,20000;BG ABC;AM ABC
PRA=hoff[0];BG A;AM A
PAA=xa
PAB=yb
PAC=zc
BG ABC;AM ABC
PR dx,dy;BG AB;AM AB
PA 120000,160000,40000;BG ABC;AM ABC
PAA=n*1000;BG A;AM A
PAB=yb-n
PAA=3000;PAC=5000;BG ABC;AM ABC
PA 1000,2000,3000;BG ABC;AM ABC
PAA=xa;PAC=30000;BG ABC;AM ABC
EN
"""

VARIABLES = [
    {"hoff[0]": 4000, "xa": 1500000, "yb": 1200000, "zc": 400000, "dx": -30001, "dy": 77777, "n": 1700},
    {"hoff[0]": -123457, "xa": 1999999, "yb": 3, "zc": 479000, "dx": 250000, "dy": -1, "n": 17},
    {"hoff[0]": 0, "xa": 7, "yb": 1599999, "zc": 1, "dx": 1, "dy": 300001, "n": 1999},
]


# --- this file's Galil arithmetic ------------------------------------------------

_QUANTUM = Fraction(1, 65536)
_TOKEN = re.compile(r"\s*(@RND\[|\d+\.?\d*|\.\d+|[A-Za-z_][A-Za-z0-9_]*(?:\[\d+\])?|[-+*/()\]])")


def _fixed(value: Fraction) -> Fraction:
    """What the controller holds: 16 fraction bits, truncated (the worse of the two rules for a bound)."""
    return Fraction(math.floor(value / _QUANTUM)) * _QUANTUM


def galil_eval(text: str, variables: dict[str, int]) -> Fraction:
    """Left to right, no precedence, parentheses and @RND[] group; literals held to 2^-16."""
    tokens = _TOKEN.findall(text)
    assert "".join(tokens) == re.sub(r"\s", "", text), text

    def operand(at: int) -> tuple[Fraction, int]:
        sign = 1
        if tokens[at] in "+-":
            sign, at = (-1 if tokens[at] == "-" else 1), at + 1
        token = tokens[at]
        if token in ("(", "@RND["):
            value, at = expression(at + 1)
            assert tokens[at] in ")]"
            if token == "@RND[":
                value = Fraction(math.floor(value + Fraction(1, 2)))
            return sign * value, at + 1
        if token[0].isdigit() or token[0] == ".":
            return sign * Fraction(round(Fraction(token) / _QUANTUM)) * _QUANTUM, at + 1
        return sign * Fraction(variables[token]), at + 1

    def expression(at: int) -> tuple[Fraction, int]:
        value, at = operand(at)
        while at < len(tokens) and tokens[at] in "+-*/":
            op = tokens[at]
            right, at = operand(at + 1)
            value = _fixed({"+": value + right, "-": value - right, "*": value * right,
                            "/": value / right if op == "/" else 0}[op])
        return value, at

    value, at = expression(0)
    assert at == len(tokens), text
    return value


def run_program(text: str, variables: dict[str, int]) -> list[np.ndarray]:
    """The axis positions (counts) at each BG of a straight-line program of PA/PR/BG settings."""
    position = np.zeros(3)
    pending: dict[int, tuple[str, Fraction]] = {}
    reached = []
    for line in text.splitlines():
        if line.startswith(("REM", "#", "DM", "EN")):
            continue
        for statement in line.split(";"):
            statement = statement.strip()
            if match := re.fullmatch(r"(P[AR])([ABC])=(.+)", statement):
                pending["ABC".index(match.group(2))] = (match.group(1), galil_eval(match.group(3), variables))
            elif match := re.fullmatch(r"(P[AR]) (.+)", statement):
                for i, slot in enumerate(_slots(match.group(2))):
                    if slot.strip():
                        pending[i] = (match.group(1), galil_eval(slot, variables))
            elif statement.startswith("BG"):
                for i, (kind, value) in pending.items():
                    position[i] = float(value) + (position[i] if kind == "PR" else 0.0)
                pending = {}
                reached.append(position.copy())
    return reached


def _slots(args: str) -> list[str]:
    """A PA list's slots, split at the commas outside brackets."""
    slots, depth, current = [], 0, ""
    for char in args:
        depth += char in "([" and 1 or (-1 if char in ")]" else 0)
        if char == "," and depth == 0:
            slots.append(current)
            current = ""
        else:
            current += char
    return [*slots, current]


# --- this file's gantry -----------------------------------------------------------

def gantry_pose(counts: np.ndarray, real: bool) -> np.ndarray:
    """Tool point (mm) for axis counts: nominal square gantry, or the identified one (ISO 230-1 squareness)."""
    mm = counts * LEAD_MM / COUNTS_PER_REV
    if not real:
        return mm
    q = mm * (1.0 + np.array(LEAD_ERRORS))
    xy, xz, yz = np.radians([XY, XZ, YZ])
    ex = np.array([1.0, 0.0, 0.0])
    ey = np.array([-math.sin(xy), math.cos(xy), 0.0])
    ez_x = -math.sin(xz)
    ez_y = (-math.sin(yz) - ez_x * ey[0]) / ey[1]
    ez = np.array([ez_x, ez_y, math.sqrt(1.0 - ez_x**2 - ez_y**2)])
    return np.array(ORIGIN) + q[0] * ex + q[1] * ey + q[2] * ez


@pytest.fixture(scope="module")
def rewritten(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, dict]:
    folder = tmp_path_factory.mktemp("runtime")
    (folder / "hidden.toml").write_text(SIGNATURE)
    (folder / "moves.dmc").write_text(PROGRAM)
    out = folder / "out.dmc"
    done = subprocess.run([sys.executable, "-m", "rewriter", "rewrite", str(folder / "moves.dmc"), "-s",
                           str(folder / "hidden.toml"), "-o", str(out), "--report", str(folder / "r.json")],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return out.read_text(), json.loads((folder / "r.json").read_text())["programs"][0]


def test_every_run_time_target_lands_within_a_micrometre(rewritten: tuple[str, dict]) -> None:
    text, _ = rewritten
    for variables in VARIABLES:
        intended = [gantry_pose(c, real=False) for c in run_program(PROGRAM, variables)]
        landed = [gantry_pose(c, real=True) for c in run_program(text, variables)]
        assert len(intended) == len(landed) == 9
        errors = np.linalg.norm(np.array(landed) - np.array(intended), axis=1) * 1000.0
        assert errors.max() < 1.0, (variables, errors)


def test_the_report_states_a_rounding_that_bounds_the_one_measured(rewritten: tuple[str, dict]) -> None:
    text, report = rewritten
    assert report["runtime_targets"] == 6
    stated = report["runtime_rounding_counts"]
    assert 0.5 <= stated < 0.6
    # Each rewritten run-time value against the exact counts computed here from the model: a PA's
    # position, a PR's increment (a relative move's rounding adds to where it starts).
    relative = {1, 3}  # the BGs of PRA=hoff[0] and PR dx,dy
    run_time = {1, 2, 3, 4, 5, 6, 8}
    for variables in VARIABLES:
        nominal = run_program(PROGRAM, variables)
        landed = run_program(text, variables)
        exact = [_counts_for(gantry_pose(c, real=False)) for c in nominal]
        for k in run_time:
            if k in relative:
                error = (landed[k] - landed[k - 1]) - (exact[k] - exact[k - 1])
            else:
                error = landed[k] - exact[k]
            assert np.abs(error).max() <= stated + 1e-9, (k, variables)


def _counts_for(pose: np.ndarray) -> np.ndarray:
    """The exact (fractional) counts that put the identified gantry at ``pose``, by this file's model."""
    basis = np.array([gantry_pose(np.eye(3)[i] * COUNTS_PER_REV / LEAD_MM, real=True) - gantry_pose(np.zeros(3), True)
                      for i in range(3)]).T  # mm per mm of axis, columns
    mm = np.linalg.solve(basis, pose - gantry_pose(np.zeros(3), real=True))
    return mm * COUNTS_PER_REV / LEAD_MM


def test_the_output_keeps_every_line_but_the_settings(rewritten: tuple[str, dict]) -> None:
    text, _ = rewritten
    before, after = PROGRAM.splitlines(), text.splitlines()[1:]  # the marker first
    assert len(before) == len(after)
    for old, new in zip(before, after):
        if not re.search(r"P[AR]", old):
            assert old == new
    assert "PRA=@RND[hoff[0]-(hoff[0]/" in text  # the user's expression is kept, inside the correction
    # Y is not set by the last move, but squareness couples it to the new Z: it gets a setting of its own.
    assert re.search(r"PAC=\d+;PAB=\d+;BG ABC", text)
    assert all(len(line) <= 80 for line in after)


def _rewrite(tmp_path: Path, program: str, signature: str) -> subprocess.CompletedProcess:
    (tmp_path / "p.dmc").write_text(program)
    return subprocess.run([sys.executable, "-m", "rewriter", "rewrite", str(tmp_path / "p.dmc"), "-s", signature,
                           "-o", str(tmp_path / "out.dmc")], capture_output=True, text=True)


def test_a_prexyt_refuses_run_time_targets_saying_its_correction_is_not_affine(tmp_path: Path) -> None:
    done = _rewrite(tmp_path, "PA 1000,2000,3000;BG ABC;AM ABC\nPRA=hoff[0];BG A\n", "signatures/prexyt-ets.toml")
    assert done.returncode == 123
    assert "p.dmc:2:1:" in done.stderr and "not" in done.stderr and "affine" in done.stderr


def test_a_cross_term_is_refused_where_the_program_does_more_between_the_settings(tmp_path: Path) -> None:
    (tmp_path / "g.toml").write_text(SIGNATURE)
    done = _rewrite(tmp_path, "PA 1000,2000,3000;BG ABC;AM ABC\nPAA=xa\nyb=yb+1\nPAB=yb\nBG AB\n",
                    str(tmp_path / "g.toml"))
    assert done.returncode == 123
    assert "depends on 'yb'" in done.stderr and "BG at 5:1" in done.stderr


def test_an_expression_reading_the_controller_state_is_refused(tmp_path: Path) -> None:
    (tmp_path / "g.toml").write_text(SIGNATURE)
    done = _rewrite(tmp_path, "PA 1000,2000,3000;BG ABC;AM ABC\nPAA=_TPA+100;BG A\n", str(tmp_path / "g.toml"))
    assert done.returncode == 123
    assert "reads the controller's state" in done.stderr


def test_a_relative_move_from_an_unknown_place_moves_the_tool_by_the_intended_distance(tmp_path: Path) -> None:
    (tmp_path / "g.toml").write_text(SIGNATURE)
    # BG ABC after a PR repeats every distance not set again (DMC-4103 PA): hence the explicit zeros.
    program = "PR 100000,50000,20000;BG ABC;AM ABC\nPRB=-300000;PRA=0;PRC=0;BG ABC;AM ABC\nEN\n"
    done = _rewrite(tmp_path, program, str(tmp_path / "g.toml"))
    assert done.returncode == 0, done.stderr
    text = (tmp_path / "out.dmc").read_text()
    assert "PRA=0;" not in text  # squareness: moving Y alone would shift the tool in X
    for start in (np.zeros(3), np.array([400000.0, 1200000.0, 100000.0])):
        nominal = [start + c for c in run_program(program, {})]
        landed = [start + c for c in run_program(text, {})]
        wanted = np.diff([gantry_pose(c, real=False) for c in [start, *nominal]], axis=0)
        moved = np.diff([gantry_pose(c, real=True) for c in [start, *landed]], axis=0)
        assert np.abs(moved - wanted).max() * 1000.0 < 1.0
