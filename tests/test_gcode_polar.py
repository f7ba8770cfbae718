"""LinuxCNC polar coordinates (issue 13): ``@`` distance, ``^`` angle, followed and compensated.

The judge here follows the programs with its own polar rules (g-code.adoc "Polar Coordinates": G90 from the
XY origin, a missing word taken from the current point; G91 the distance added along the current angle, then
the angle turned at that distance; a G91 canned cycle adds them again at each of its L holes), reading the
output's text with its own expression of the words, and lands every target on the example gantry's (or the
PreXYT's) independent model.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from independent import ROOT, gantry_data, gantry_landing, prexyt_pose_errors

from rewriter.cli import EXIT_FAILED, main
from rewriter.pipeline.columnar import Declined, rewrite_file
from rewriter.robot.signature import load_signature

GANTRY = ROOT / "signatures" / "cartesian-example.toml"
PREXYT = ROOT / "signatures" / "prexyt-ets.toml"
CORPUS = ROOT.parent / "shared" / "corpus" / "gcode"
INCH = 25.4

_WORD = re.compile(r"([A-Za-z@^])\s*(\[[-+*/.\d\s\[\]]*\]|[-+]?(?:\d+\.?\d*|\.\d+))")
_ARITHMETIC = re.compile(r"[-+*/.\d\s\[\]]+")


def _number(text: str) -> float:
    """A word's value: a literal, or a bracketed arithmetic expression (LinuxCNC brackets are parentheses)."""
    if text.startswith("["):
        assert _ARITHMETIC.fullmatch(text), text
        return float(eval(text.replace("[", "(").replace("]", ")"), {"__builtins__": {}}))  # noqa: S307
    return float(text)


def _polar(x: float, y: float, words: dict, relative: bool) -> tuple[float, float]:
    """Where @ ^ take the tool from (x, y) (the judge's own reading of the manual)."""
    r, a = math.hypot(x, y), math.atan2(y, x)
    if relative:
        r += words.get("@", 0.0)
        x, y = r * math.cos(a), r * math.sin(a)
        a = math.atan2(y, x) + math.radians(words.get("^", 0.0))
        r = math.hypot(x, y)
    else:
        r = words.get("@", r)
        a = math.radians(words["^"]) if "^" in words else a
    return r * math.cos(a), r * math.sin(a)


def follow(text: str, letters: str = "XYZ") -> list[tuple[str, np.ndarray]]:
    """Every G0/G1 end point and every drilled hole (x, y, bottom), in program units, as the program runs.

    Positions are the machine's (program + the G92 offset); polar words measure from the program's origin.
    """
    machine, offset = np.zeros(len(letters)), np.zeros(len(letters))
    relative, mode, retract, sticky, out = False, None, None, {}, []
    for raw in text.splitlines():
        position = machine - offset  # program coordinates
        line = re.sub(r"\([^)]*\)|;.*", "", raw)
        words: dict[str, float] = {}
        codes = []
        for letter, value in _WORD.findall(line):
            letter = letter.upper()
            if letter == "G":
                codes.append(f"G{float(value):g}")
            else:
                words[letter] = _number(value)
        for code in codes:
            relative = {"G90": False, "G91": True}.get(code, relative)
            retract = code if code in ("G98", "G99") else retract
            if code in ("G0", "G1", "G81", "G80"):
                mode = code
        if "G92" in codes:  # the machine stays; its program coordinates become the words
            for i, a in enumerate(letters):
                offset[i] = machine[i] - words[a] if a in words else offset[i]
            continue
        moves = [a for a in (*letters, "@", "^") if a in words]
        if not moves and not (mode == "G81" and "R" in words) or mode in (None, "G80"):
            continue
        polar = "@" in words or "^" in words
        if mode in ("G0", "G1"):
            for i, a in enumerate(letters):
                if a in words:
                    position[i] = position[i] + words[a] if relative else words[a]
            if polar:
                position[:2] = _polar(position[0], position[1], words, relative)
            machine = position + offset
            out.append(("move", machine.copy()))
            continue
        sticky.update({k: words[k] for k in "RZ" if k in words})  # G81: R and Z are sticky
        level = position[2]
        if relative:
            r_level = level + sticky["R"]
            bottom = r_level + sticky["Z"]
            for _ in range(int(words.get("L", 1))):
                if polar:
                    position[:2] = _polar(position[0], position[1], words, True)
                position[0] += words.get("X", 0.0)
                position[1] += words.get("Y", 0.0)
                out.append(("hole", np.array([position[0], position[1], bottom]) + offset))
        else:
            r_level, bottom = sticky["R"], sticky["Z"]
            position[0], position[1] = words.get("X", position[0]), words.get("Y", position[1])
            if polar:
                position[:2] = _polar(position[0], position[1], words, False)
            out.append(("hole", np.array([position[0], position[1], bottom]) + offset))
        position[2] = r_level if retract == "G99" or level <= r_level else level
        machine = position + offset
    return out


def wide_gantry(tmp_path):
    text = re.sub(r"(?m)^travel = \[.*\]", "travel = [-100000.0, 100000.0]", GANTRY.read_text())
    path = tmp_path / "wide.toml"
    path.write_text(text)
    return path


def rewrite(tmp_path, text: str, signature, capsys, *extra: str) -> str:
    source, out = tmp_path / "in.ngc", tmp_path / "out.ngc"
    source.write_text(text)
    assert main(["rewrite", str(source), "-s", str(signature), "-o", str(out), "-q", *extra]) == 0, \
        capsys.readouterr().err
    return out.read_text()


def assert_lands(text: str, output: str, scale: float, tolerance: float = 1e-3) -> float:
    """Every target of ``output`` lands (gantry, mm) within ``tolerance`` of ``text``'s; the worst miss unwritten."""
    intended, commanded = follow(text), follow(output)
    assert [k for k, _ in intended] == [k for k, _ in commanded]
    data = gantry_data()
    wanted = np.array([p for _, p in intended]) * scale
    landed = gantry_landing(data, np.array([p for _, p in commanded]) * scale)
    assert np.abs(landed - wanted).max() < tolerance
    return float(np.abs(gantry_landing(data, wanted) - wanted).max())


MOVES = """G21 G90 G17
G0 X0 Y0 Z5
G0 X50 Y0
G1 @80 ^30 F100
G1 ^75
G1 @60
G1 ^350 Z4
G91 G1 @10
G1 ^90
G1 ^90
G1 ^90
G1 ^90
G1 @-5 ^-45 Z1
G90 G0 Z10
"""


def test_g90_and_g91_polar_moves_land_and_stay_polar(tmp_path, capsys):
    output = rewrite(tmp_path, MOVES, wide_gantry(tmp_path), capsys)
    missed = assert_lands(MOVES, output, 1.0)
    assert missed > 0.02  # as written, the targets miss by tens of micrometres
    lines = output.splitlines()
    # Still polar, in the lines' own words; a line with ^ alone gains an @ where the correction needs one.
    assert all("X" not in line.upper() for line in lines[4:13]), lines
    assert re.fullmatch(r"G1 \^75\.\d+( @\d+\.\d+)?", lines[5]), lines[5]
    assert re.match(r"G1 \^35\d\.\d{5} Z", lines[7]), lines[7]  # keeps its turn: not ^-10
    assert re.match(r"G91 G1 @\d+\.\d+", lines[8]), lines[8]  # G91: the steps of distance (and angle)


def test_polar_words_measure_from_a_g92_origin_that_the_rewrite_keeps(tmp_path, capsys):
    # After polar moves the machine is off the written grid: the G92 that follows is written exactly.
    text = "G21 G90\nG0 X5 Y5 Z5\nG0 @10 ^30\nG92 X0 Y0\nG1 @5 ^45 F100\nG91 ^90\nG90 G1 @7\n"
    output = rewrite(tmp_path, text, wide_gantry(tmp_path), capsys)
    moves = [p for _, p in follow(text)]
    assert np.allclose(moves[2][:2], moves[1][:2] + [5 / math.sqrt(2)] * 2)
    assert_lands(text, output, 1.0)


def test_the_manual_square_returns_to_its_corner(tmp_path, capsys):
    # g-code.adoc "Polar Coordinates": G91 ^90 four times walks the corners of a square back to the start.
    text = "G21 G90\nG0 X0 Y0 Z0\nG0 @.5 ^45\nG91 ^90\n^90\n^90\n^90\n"
    output = rewrite(tmp_path, text, wide_gantry(tmp_path), capsys)
    moves = [p for _, p in follow(text)]
    assert np.allclose(moves[-1], moves[1], atol=1e-12)
    assert np.allclose(moves[2][:2], [-0.5 / math.sqrt(2), 0.5 / math.sqrt(2)])
    assert_lands(text, output, 1.0)


CYCLE = """G21 G90 G17
G0 X0 Y0 Z5
G0 X40 Y0
G99 G91 G81 ^30 R-2 Z-5 L12 F100
G90 G0 X10 Y10 Z5
G91 G81 @8 R-2 Z-4 L3
G90 G80 G0 Z10
"""


def test_a_g91_polar_cycle_with_l_lands_every_hole(tmp_path, capsys):
    output = rewrite(tmp_path, CYCLE, wide_gantry(tmp_path), capsys)
    holes = [p for kind, p in follow(CYCLE) if kind == "hole"]
    assert len(holes) == 15
    # The judge's bolt circle: 12 holes 30 degrees apart on a 40 mm radius, the last back at the start.
    assert np.allclose(holes[11][:2], [40, 0], atol=1e-9) and np.allclose(holes[2][:2], [0, 40], atol=1e-9)
    assert assert_lands(CYCLE, output, 1.0) > 0.02
    # Holes needing different corrections: the block drills one (L1), the others follow as blocks.
    assert "L1" in output and len(output.splitlines()) == len(CYCLE.splitlines()) + 1 + 11 + 2


def test_the_corpus_polar_program_is_rewritten_and_lands(tmp_path, capsys):
    program = CORPUS / "polar.ngc"
    if not program.exists():
        pytest.skip("the shared corpus (../shared/corpus/gcode/polar.ngc) is not beside the checkout")
    text = program.read_text()
    output = rewrite(tmp_path, text, wide_gantry(tmp_path), capsys)
    holes = [p for kind, p in follow(text) if kind == "hole"]
    assert len(holes) == 1 + 2 + 1 + 5 + 17
    assert np.allclose(holes[1][:2], [2.5 * math.cos(math.radians(120)), 2.5 * math.sin(math.radians(120))])
    assert assert_lands(text, output, INCH) > 0.02
    assert "^[360/17" in output  # the expression is kept, the correction added to it


def test_the_streaming_lane_declines_polar_words(tmp_path):
    path = tmp_path / "p.ngc"
    path.write_text("G21 G90\nG0 X10 Y10 Z10\nG1 X20 Y20 F100\nG1 @30 ^40\nG1 X25 Y25 Z12\n")
    with pytest.raises(Declined, match="polar"):
        rewrite_file(path, tmp_path / "out.ngc", load_signature(GANTRY), 5e-6)


@pytest.mark.parametrize("line, message", [
    ("G1 X10 @20", "Cannot specify X or Y words with polar coordinate"),
    ("G1 Y10 ^20", "Cannot specify X or Y words with polar coordinate"),
    ("G53 G0 @20 ^10", "Cannot use polar coordinates with G53"),
    ("G1 @#5061 ^10", "#5061"),
    ("G18 G81 @20 R2 Z-1", "XY plane"),
])
def test_bad_polar_words_are_located_errors(tmp_path, capsys, line, message):
    source = tmp_path / "bad.ngc"
    source.write_text(f"G21 G90\nG0 X10 Y10 Z5\n{line}\nG0 X0\n")
    assert main(["rewrite", str(source), "-s", str(wide_gantry(tmp_path)), "-o", str(tmp_path / "o.ngc")]) \
        == EXIT_FAILED
    err = capsys.readouterr().err
    assert "bad.ngc:3:" in err and message in err, err
    assert "Traceback" not in err and not (tmp_path / "o.ngc").exists()


@pytest.mark.parametrize("text, why", [
    ("G21 G90\nG0 Z5\nG1 ^30 F100\n", "X is unknown"),  # ^ alone takes the distance from an unknown point
    ("G21 G90\nG0 X0 Y0 Z5\nG91 G1 @5 F100\n", "at the origin"),  # LinuxCNC: indeterminate at the origin
    ("G21 G90\nG0 X0 Y0 Z5\nG1 @5 F100\n", "at the origin"),
])
def test_polar_words_that_need_an_unknown_or_undefined_point_are_located_errors(tmp_path, capsys, text, why):
    source = tmp_path / "bad.ngc"
    source.write_text(text)
    assert main(["rewrite", str(source), "-s", str(wide_gantry(tmp_path)), "-o", str(tmp_path / "o.ngc")]) \
        == EXIT_FAILED
    err = capsys.readouterr().err
    assert "bad.ngc:3:" in err and why in err, err


PREXYT_MOVES = """G21 G90
G0 X180 Y100 C0
G1 @210 ^30 C0.5 F100
G1 ^25
G1 @200
G91 G1 @5 C0.2
G1 ^-3
"""


def test_a_non_affine_signature_lands_polar_moves(tmp_path, capsys):
    output = rewrite(tmp_path, PREXYT_MOVES, PREXYT, capsys, "--max-deviation", "none")
    intended = np.array([p for _, p in follow(PREXYT_MOVES, "XYC")])
    commanded = np.array([p for _, p in follow(output, "XYC")])
    xy, theta, as_written = prexyt_pose_errors(commanded, intended)
    assert xy < 1e-3 and theta < 1e-4  # mm, degrees
    assert as_written > 0.5
    assert "@" in output.splitlines()[3] and "X" not in output.splitlines()[3]


def test_a_polar_line_run_with_different_values_is_refused_with_its_place(tmp_path, capsys):
    # Its X Y are no affine function of @ ^, so no one expression serves every call (rewriter.pipeline.repeated).
    source = tmp_path / "sub.ngc"
    source.write_text("G21 G90\nG0 X10 Y10 Z5\no100 sub\nG1 @#1 ^#2 F100\no100 endsub\n"
                      "o100 call [30] [20]\no100 call [40] [30]\nG0 X0 Y0\nM2\n")
    assert main(["rewrite", str(source), "-s", str(wide_gantry(tmp_path)), "-o", str(tmp_path / "o.ngc")]) \
        == EXIT_FAILED
    err = capsys.readouterr().err
    assert "sub.ngc:4:1:" in err and "executed 2 times with different values" in err, err
