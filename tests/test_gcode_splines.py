"""G5, G5.1 and G5.2/G5.3 splines, from the outside: rewrite with the CLI, read the output back with this
file's own reader, evaluate the curves with this file's own Bézier and NURBS code (LinuxCNC's rules, written
again here from g-code.adoc and interp_convert.cc / nurbs_additional_functions.cc), and land them through the
independent machine models of tests/independent.py.
"""

from __future__ import annotations

import re
import tomllib
from math import comb
from pathlib import Path

import numpy as np
import pytest

from independent import ROOT, SIGNATURES, gantry_landing, prexyt_constants, prexyt_landing_of_poses
from rewriter.cli import main

DATA = Path(__file__).parent / "data" / "splines"
GANTRY = SIGNATURES / "cartesian-example.toml"
PREXYT = SIGNATURES / "prexyt-ets.toml"
BUTTERFLY = ROOT.parent / "shared" / "corpus" / "gcode" / "butterfly-xy.ngc"
MM = 1e-3  # one µm in mm


# --- this file's own reading of a G-code program ------------------------------------------------

_WORD = re.compile(r"([A-Za-z])\s*([-+]?(?:\d+\.?\d*|\.\d+))")


def moves(text: str, axes: str = "XYZ") -> list[dict]:
    """Every move of a program with G0 G1 G5 G5.1 G5.2/G5.3 and G90/G91, as LinuxCNC runs it: its kind,
    its control points (start first, end last; all of ``axes``) and, for a NURBS, weights and order."""
    position = np.zeros(len(axes))
    mode, relative, out, pq, nurbs = "G0", False, [], None, None
    for raw in text.splitlines():
        line = re.sub(r"\([^)]*\)|;.*", "", raw)
        words = [(letter.upper(), float(number)) for letter, number in _WORD.findall(line)]
        codes = [f"G{n:g}" for letter, n in words if letter == "G"]
        values = {letter: n for letter, n in words if letter != "G"}
        relative = False if "G90" in codes else True if "G91" in codes else relative
        motion = [c for c in codes if c in ("G0", "G1", "G5", "G5.1", "G5.2", "G5.3")]
        if "G5.3" in motion:
            out.append({"kind": "nurbs", "points": np.array(nurbs[0]), "weights": nurbs[1], "order": nurbs[2]})
            position, nurbs, mode = nurbs[0][-1].copy(), None, None
            continue
        mode = motion[-1] if motion else mode
        if mode == "G5.2" and nurbs is None:
            nurbs = ([position.copy()], [values.get("P", 1.0) if "X" not in values else 1.0],
                     max(3, int(values.get("L", 3))))
            if "X" not in values:
                continue
        end = position.copy()
        for k, letter in enumerate(axes):
            if letter in values:
                end[k] = position[k] + values[letter] if relative and mode != "G5.2" else values[letter]
        if mode == "G5.2":
            nurbs[0].append(end)
            nurbs[1].append(values["P"])
            continue
        if not any(letter in values for letter in axes):
            continue
        if mode in ("G0", "G1"):
            out.append({"kind": mode, "points": np.array([position, end])})
        elif mode == "G5":
            first = position.copy()
            first[:2] += (values["I"], values["J"]) if "I" in values else -pq
            second = end.copy()
            second[:2] += (values["P"], values["Q"])
            pq = np.array([values["P"], values["Q"]])
            out.append({"kind": "G5", "points": np.array([position, first, second, end])})
        elif mode == "G5.1":
            first = position.copy()
            first[:2] += (values.get("I", 0.0), values.get("J", 0.0))
            out.append({"kind": "G5.1", "points": np.array([position, first, end])})
        position = end
    return out


def curve(move: dict, u: np.ndarray) -> np.ndarray:
    """Points of a move at parameters u in [0, 1]: a line, a Bézier (de Casteljau's polynomial form), or
    LinuxCNC's NURBS (Cox-de Boor on nurbs_G5_knot_vector_creator's clamped integer knots)."""
    points = move["points"]
    if move["kind"] == "nurbs":
        return _nurbs(points, np.array(move["weights"]), move["order"], u)
    degree = len(points) - 1
    return sum(comb(degree, i) * (u[:, None] ** i) * ((1 - u[:, None]) ** (degree - i)) * p
               for i, p in enumerate(points))


def _nurbs(points: np.ndarray, weights: np.ndarray, k: int, u: np.ndarray) -> np.ndarray:
    n = len(points) - 1
    knots = np.array([0 if i < k else i - k + 1 if i <= n else n - k + 2 for i in range(n + k + 1)], float)
    t = np.minimum(u * (n - k + 2), (n - k + 2) * (1 - 1e-12))  # the last span is closed at its end

    def basis(i: int, order: int) -> np.ndarray:
        if order == 1:
            return ((knots[i] <= t) & (t < knots[i + 1])).astype(float)
        left = knots[i + order - 1] - knots[i]
        right = knots[i + order] - knots[i + 1]
        a = (t - knots[i]) / left * basis(i, order - 1) if left else 0.0
        b = (knots[i + order] - t) / right * basis(i + 1, order - 1) if right else 0.0
        return a + b

    n_w = np.array([basis(i, k) * weights[i] for i in range(n + 1)])  # (n+1, samples)
    return (n_w.T @ points) / n_w.sum(axis=0)[:, None]


def rewrite(tmp_path: Path, source: Path, signature: Path, *options: str) -> tuple[int, Path]:
    out = tmp_path / ("out-" + source.name)
    return main(["rewrite", str(source), "-s", str(signature), "-o", str(out), "-q", *options]), out


def wide_gantry(tmp_path: Path) -> Path:
    text = re.sub(r"(?m)^travel = \[.*\]", "travel = [-100000.0, 100000.0]", GANTRY.read_text())
    path = tmp_path / "wide.toml"
    path.write_text(text)
    return path


def gantry_deviation(original: list[dict], rewritten: list[dict], data: dict) -> float:
    """Largest distance (mm) between where the identified gantry goes along each rewritten curve and the
    intended (nominal, identity) point at the same parameter (G0/G1 moves are left to other tests)."""
    u = np.linspace(0.0, 1.0, 101)
    worst = 0.0
    curves = ("G5", "G5.1", "nurbs")
    for a, b in zip([m for m in original if m["kind"] in curves], [m for m in rewritten if m["kind"] in curves],
                    strict=True):
        assert a["kind"] == b["kind"]
        landed = gantry_landing(data, curve(b, u))
        worst = max(worst, float(np.abs(landed - curve(a, u)).max()))
    return worst


# --- an affine signature: exact ---------------------------------------------------------------------


def test_gantry_splines_land_on_the_intended_curves(tmp_path):
    code, out = rewrite(tmp_path, DATA / "gantry.ngc", GANTRY)
    assert code == 0
    written = out.read_text()
    assert "rewriter linearized" not in written  # an affine correction keeps every curve a curve
    data = tomllib.loads(GANTRY.read_text())
    original, rewritten = moves((DATA / "gantry.ngc").read_text()), moves(written)
    kinds = [m["kind"] for m in rewritten]
    assert kinds.count("G5") == 3 and kinds.count("G5.1") == 1 and kinds.count("nurbs") == 1
    # As written, the gantry is tens of µm off; rewritten, every sampled point is within 1 µm.
    assert gantry_deviation(original, original, data) > 20 * MM
    assert gantry_deviation(original, rewritten, data) < 1 * MM


def test_gantry_mirrored_g5_still_omits_i_and_j(tmp_path):
    code, out = rewrite(tmp_path, DATA / "gantry.ngc", GANTRY)
    assert code == 0
    mirrored = [line for line in out.read_text().splitlines() if line.startswith("G5 P")]
    assert len(mirrored) == 1 and "I" not in mirrored[0]


# --- a non-affine signature: kept within --max-deviation, or chords ----------------------------------


def prexyt_geometric_deviation(original: list[dict], rewritten: list[dict]) -> float:
    """Largest distance (mm) from the PreXYT's real path along the rewritten moves to the intended path
    (the original moves, densely sampled as a polyline), over the moves that are curves or their chords."""
    c = prexyt_constants()
    u = np.linspace(0.0, 1.0, 2001)
    intended = np.concatenate([curve(m, u) for m in original if m["kind"] in ("G5", "G5.1")])[:, :2]
    a, b = intended[:-1], intended[1:]
    real = np.linalg.norm(b - a, axis=1) > 0  # where one curve ends and the next starts, no segment
    a, b = a[real], b[real]
    worst = 0.0
    for move in rewritten:
        landed = prexyt_landing_of_poses(c, curve(move, np.linspace(0.0, 1.0, 41)))[:, :2]
        # Distance to each polyline segment (the foot of the perpendicular, clipped to the segment).
        t = np.einsum("pkd,kd->pk", landed[:, None, :] - a[None], b - a) / np.einsum("kd,kd->k", b - a, b - a)
        foot = a[None] + np.clip(t, 0.0, 1.0)[..., None] * (b - a)[None]
        worst = max(worst, float(np.linalg.norm(landed[:, None, :] - foot, axis=2).min(axis=1).max()))
    assert np.isfinite(worst)
    return worst


def test_prexyt_curves_the_correction_lifts_out_of_the_plane_become_chords(tmp_path):
    """On the PreXYT the correction turns C as X and Y move, which a G5 cannot command: chords."""
    code, out = rewrite(tmp_path, DATA / "prexyt.ngc", PREXYT)
    assert code == 0
    written = out.read_text()
    assert "G5" not in re.sub(r";.*|\([^)]*\)", "", written)
    assert written.count("rewriter linearized") == 3
    original = moves((DATA / "prexyt.ngc").read_text(), "XYC")
    chords = [m for m in moves(written, "XYC")[2:-1]]  # after the G0 and the G1, before the last G1
    assert prexyt_geometric_deviation(original, chords) <= 5 * MM


def test_prexyt_small_curves_are_kept_with_mapped_control_words(tmp_path):
    source = tmp_path / "small.ngc"
    source.write_text("G21 G90 G17\nG0 X150 Y150 C0\nG5.1 X151 Y150 I0.5 J0.3\n"
                      "G5 I0.2 J0.2 P-0.2 Q0.2 X152 Y151\nM2\n")
    code, out = rewrite(tmp_path, source, PREXYT)
    assert code == 0
    written = out.read_text()
    assert "G5.1 X" in written and "G5 I" in written and "linearized" not in written
    original, rewritten = moves(source.read_text(), "XYC")[1:], moves(written, "XYC")[1:]
    assert [m["kind"] for m in rewritten] == ["G5.1", "G5"]
    assert prexyt_geometric_deviation(original, rewritten) <= 5 * MM
    # Written as it was, the PreXYT is about a millimetre off: the words did change.
    assert prexyt_geometric_deviation(original, original) > 0.5


def test_gantry_undo_gives_the_spline_words_back(tmp_path):
    code, out = rewrite(tmp_path, DATA / "gantry.ngc", GANTRY)
    assert code == 0
    back = tmp_path / "back.ngc"
    assert main(["rewrite", str(out), "-s", str(GANTRY), "--undo", "-o", str(back), "-q"]) == 0
    original = (DATA / "gantry.ngc").read_text().splitlines()
    restored = back.read_text().splitlines()
    curves = [i for i, line in enumerate(original) if re.match(r"\s*(G5|X\d+ +Y\d+ +P)", line)]
    assert len(curves) == 10
    for i in curves:  # undone numbers are written with the decimals they had: the same text
        assert restored[i] == original[i]


def test_prexyt_linearized_spline_is_restored_by_undo(tmp_path):
    code, out = rewrite(tmp_path, DATA / "prexyt.ngc", PREXYT)
    assert code == 0
    back = tmp_path / "back.ngc"
    assert main(["rewrite", str(out), "-s", str(PREXYT), "--undo", "-o", str(back), "-q"]) == 0
    restored = back.read_text()
    for line in ("G5 I10 J20 P-10 Q20 X200 Y160", "G5 P0 Q-20 X240 Y140", "G5.1 X260 Y180 I20 J0"):
        assert line in restored


def test_max_deviation_none_keeps_what_need_not_be_chords_and_refuses_the_rest(tmp_path, capsys):
    code, _ = rewrite(tmp_path, DATA / "prexyt.ngc", PREXYT, "--max-deviation", "none")
    assert code != 0
    err = capsys.readouterr().err
    assert re.search(r"prexyt\.ngc:5:1: .*G5: the correction moves the axes outside the XY plane", err)
    assert "--max-deviation a length" in err
    code, out = rewrite(tmp_path, DATA / "gantry.ngc", GANTRY, "--max-deviation", "none")
    assert code == 0 and "linearized" not in out.read_text()


def test_arcs_linearize_linearizes_splines_too(tmp_path):
    code, out = rewrite(tmp_path, DATA / "gantry.ngc", GANTRY, "--arcs", "linearize")
    assert code == 0
    written = out.read_text()
    assert written.count("rewriter linearized") == 4  # three G5, one G5.1; the NURBS block stays exact
    # The G5 that omitted I J follows a G5 that became chords: the controller would refuse it without them.
    data = tomllib.loads(GANTRY.read_text())
    original = moves((DATA / "gantry.ngc").read_text())
    assert gantry_deviation([m for m in original if m["kind"] == "nurbs"],
                            [m for m in moves(written) if m["kind"] == "nurbs"], data) < 1 * MM


# --- the real program ---------------------------------------------------------------------------


@pytest.mark.skipif(not BUTTERFLY.exists(), reason="the shared corpus (../shared/corpus/gcode) is absent")
def test_butterfly_nurbs_program_is_rewritten_and_lands(tmp_path):
    code, out = rewrite(tmp_path, BUTTERFLY, wide_gantry(tmp_path))
    assert code == 0
    data = tomllib.loads(GANTRY.read_text())
    original, rewritten = moves(BUTTERFLY.read_text()), moves(out.read_text())
    nurbs = [i for i, m in enumerate(original) if m["kind"] == "nurbs"]
    assert len(nurbs) == 6
    assert gantry_deviation([original[i] for i in nurbs], [rewritten[i] for i in nurbs], data) < 1 * MM


# --- bad input ------------------------------------------------------------------------------------

BAD = [
    ("G21 G90 G18\nG0 X10 Y10 Z10\nG5 I1 J1 P1 Q1 X20 Y20\n", "3:1", "needs the XY plane (G17)"),
    ("G21 G90 G17\nG0 X10 Y10 Z10\nG5 P1 Q1 X20 Y20\n", "3:1", "the move before this one is not a G5"),
    ("G21 G90 G17\nG0 X10 Y10 Z10\nG5 I1 P1 Q1 X20 Y20\n", "3:1", "needs both I and J, or neither"),
    ("G21 G90 G17\nG0 X10 Y10 Z10\nG5 I1 J1 X20 Y20\n", "3:1", "needs both P and Q"),
    ("G21 G90 G17\nG0 X10 Y10 Z10\nG5.1 X20 Y20\n", "3:1", "G5.1 needs I or J"),
    ("G21 G90 G17\nG0 X10 Y10 Z10\nG5 I1 J1 P1 Q1 X20 Y20 Z5\n", "3:1", "refuses the Z word"),
    ("G21 G90 G17\nG0 X10 Y10 Z10\nG5.2 X12 Y14 P1\n   X14 Y10\nG5.3\n", "4:4", "positive weight P"),
    ("G21 G90 G17\nG0 X10 Y10 Z10\nG91\nG5.2 X2 Y4 P1\nX4 Y0 P1\nG5.3\n", "4:1", "NURBS block in G91"),
]


@pytest.mark.parametrize("text, where, message", BAD)
def test_bad_spline_input_is_a_located_error(tmp_path, capsys, text, where, message):
    source = tmp_path / "bad.ngc"
    source.write_text(text)
    code, out = rewrite(tmp_path, source, GANTRY)
    assert code not in (0, 125)  # refused, not an internal error
    err = capsys.readouterr().err
    assert f"bad.ngc:{where}:" in err and message in err and "Traceback" not in err
    assert not out.exists()


def test_nurbs_on_a_non_affine_signature_is_refused_with_its_reason(tmp_path, capsys):
    source = tmp_path / "nurbs.ngc"
    source.write_text("G21 G90 G17\nG0 X130 Y120 C0\nG5.2 X140 Y130 P1\nX150 Y120 P1\nX160 Y130 P1\nG5.3\n")
    code, out = rewrite(tmp_path, source, PREXYT)
    assert code not in (0, 125)
    err = capsys.readouterr().err
    assert "nurbs.ngc:3:1: " in err and "exact only for an affine correction" in err
    assert err.count("G5.2:") == 1  # one error for the block, not one per control point
    code, out = rewrite(tmp_path, source, PREXYT, "--unresolved", "warn")
    assert code == 0
    assert "G5.2 X140 Y130 P1\nX150 Y120 P1" in out.read_text()  # left as written


def test_a_g5_that_mirrored_a_linearized_g5_writes_its_own_i_and_j(tmp_path):
    """The XYΘ stage: the first G5 is off its path by more than 5 µm kept, so it becomes chords; the second
    omitted I J (mirroring the first's P Q), and after chords a controller refuses that, so it gains them."""
    source = tmp_path / "mirror.ngc"
    source.write_text("G21 G90 G17\nG0 X0 Y0 C0\nG5 I1 J2 P-0.01 Q0.01 X3 Y3\nG5 P-0.01 Q0.01 X3.02 Y3.02\nM2\n")
    code, out = rewrite(tmp_path, source, SIGNATURES / "xytheta-femto.toml")
    assert code == 0
    lines = out.read_text().splitlines()
    assert "rewriter linearized" in lines[3] and lines[3].startswith("G1 ")
    kept = [line for line in lines if line.startswith("G5 ")]
    assert len(kept) == 1 and re.search(r"\bI-?[\d.]+ J-?[\d.]+", kept[0])
    rewritten = moves(out.read_text(), "XYC")  # this reader, like LinuxCNC, needs a G5 before a G5 without I J
    assert [m["kind"] for m in rewritten][-1] == "G5"


def test_the_streaming_lane_declines_splines(tmp_path):
    from rewriter.pipeline.columnar import Declined, rewrite_file
    from rewriter.robot.signature import load_signature

    path = tmp_path / "p.ngc"
    path.write_text("G21 G90\nG0 X10 Y10 Z10\nG1 X20 Y20 F100\nG5 I1 J1 P-1 Q1 X30 Y30\nG1 X25 Y25 Z12\n")
    with pytest.raises(Declined, match="spline"):
        rewrite_file(path, tmp_path / "out.ngc", load_signature(GANTRY), 5e-6)
    assert not (tmp_path / "out.ngc").exists()
