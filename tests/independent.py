"""Independent judges for the rewriter's output, shared by the end-to-end tests.

Nothing here uses ``rewriter.robot.kinematics``, ``rewriter.robot.compensate``,
``rewriter.pipeline.track`` or ``rewriter.robot.path``: the machines are written out from
their definitions (the papers' equations, the gantry's stated convention),
and the output files are followed from the parser's word list with the
RS-274/NGC and DMC rules written again here. The signatures are read with
``tomllib``.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rewriter.ir import Dialect, MotionKind, NumberLiteral, Reference
from rewriter.dialects import parse_program
from rewriter.text.source import SourceText

ROOT = Path(__file__).resolve().parents[1]
SIGNATURES = ROOT / "signatures"


def parsed(path: Path, dialect: Dialect):
    return parse_program(SourceText.from_bytes(path.read_bytes(), str(path)), dialect)


# --- PreXYT (Bonev et al. 2011) -------------------------------------------------------------


def prexyt_constants(name: str = "prexyt-ets.toml") -> dict:
    data = tomllib.loads((SIGNATURES / name).read_text())
    return {
        "nominal": data["nominal"], "identified": {**data["nominal"], **data["identified"]},
        "mm_per_count": np.array([a["lead"] / a["counts_per_rev"] for a in data["actuator"]]),
        "lead_error": np.array([a["lead_error"] for a in data["actuator"]]),
    }


def prexyt_forward(p: dict, rho: np.ndarray) -> np.ndarray:
    """§2.1: theta = atan((rho3+d3-rho2)/s), x = rho1+d1, y = rho2+x*tan(theta); theta in degrees."""
    r1, r2, r3 = np.asarray(rho).T
    slope = (r3 + p["d3"] - r2) / p["s"]
    x = r1 + p["d1"]
    return np.stack([x, r2 + x * slope, np.degrees(np.arctan(slope))], axis=-1)


def prexyt_inverse(p: dict, pose: np.ndarray) -> np.ndarray:
    """§2.1 eq. 4-6: rho1 = x-d1, rho2 = y-x tan(theta), rho3 = y+(s-x) tan(theta)-d3."""
    x, y, theta = np.asarray(pose).T
    t = np.tan(np.radians(theta))
    return np.stack([x - p["d1"], y - x * t, y + (p["s"] - x) * t - p["d3"]], axis=-1)


def prexyt_landing_of_poses(c: dict, commanded: np.ndarray) -> np.ndarray:
    """A Cartesian controller: nominal inverse to counts; then the real drive and the identified robot."""
    counts = prexyt_inverse(c["nominal"], commanded) / c["mm_per_count"]
    return prexyt_forward(c["identified"], counts * c["mm_per_count"] * (1 + c["lead_error"]))


def prexyt_pose_errors(commanded: np.ndarray, intended: np.ndarray) -> tuple[float, float, float]:
    """Poses (x, y, θ) commanded to reach ``intended`` on the example PreXYT: the worst xy miss (mm) and θ miss
    (degrees) of where they land, and the smallest xy miss of the intended poses commanded as they are."""
    c = prexyt_constants()
    landed, uncompensated = prexyt_landing_of_poses(c, commanded), prexyt_landing_of_poses(c, intended)
    return (float(np.hypot(*(landed - intended)[:, :2].T).max()), float(np.abs(landed[:, 2] - intended[:, 2]).max()),
            float(np.hypot(*(uncompensated - intended)[:, :2].T).min()))


def prexyt_landing_of_counts(c: dict, counts: np.ndarray) -> np.ndarray:
    return prexyt_forward(c["identified"], counts * c["mm_per_count"] * (1 + c["lead_error"]))


def prexyt_meaning_of_counts(c: dict, counts: np.ndarray) -> np.ndarray:
    return prexyt_forward(c["nominal"], counts * c["mm_per_count"])


def prexyt_fake_poses(c: dict, intended: np.ndarray) -> np.ndarray:
    """The fake target, computed here from the equations: what to command so the robot lands on ``intended``."""
    counts = prexyt_inverse(c["identified"], intended) / (c["mm_per_count"] * (1 + c["lead_error"]))
    return prexyt_forward(c["nominal"], counts * c["mm_per_count"])


# --- The example gantry ---------------------------------------------------------------------


def gantry_axes(xy: float, xz: float, yz: float) -> np.ndarray:
    """Unit axis directions with the angle X-Y = 90° + xy (X-Z, Y-Z likewise); X along x, Y in xy."""
    xy, xz, yz = np.radians([xy, xz, yz])
    ex = np.array([1.0, 0.0, 0.0])
    ey = np.array([-np.sin(xy), np.cos(xy), 0.0])
    a = -np.sin(xz)  # ex . ez = cos(90° + xz)
    b = (-np.sin(yz) - ey[0] * a) / ey[1]  # ey . ez = cos(90° + yz)
    return np.stack([ex, ey, np.array([a, b, np.sqrt(1 - a * a - b * b)])])


def gantry_data(path: Path = SIGNATURES / "cartesian-example.toml") -> dict:
    """A gantry signature file as data, its identified values completed with the nominal ones."""
    data = tomllib.loads(path.read_text())
    return {**data, "identified": {**data["nominal"], **data["identified"]}}


def gantry_landing(data: dict, command_mm: np.ndarray) -> np.ndarray:
    """Where the identified gantry goes for commands in mm (the controller's model is the identity)."""
    ident = data["identified"]
    scale = 1 + np.array([a["lead_error"] for a in data["actuator"]])
    return np.array(ident["origin"]) + (np.asarray(command_mm) * scale) @ gantry_axes(
        ident["xy"], ident["xz"], ident["yz"])


def gantry_correction(data: dict) -> np.ndarray:
    """The identified gantry's correction as a row-vector map: command - target = target @ this (the
    controller's model is the identity, so it is ``M^-1 - I`` of the landing map's linear part ``M``)."""
    ident = data["identified"]
    scale = 1 + np.array([a["lead_error"] for a in data["actuator"]])
    linear = np.diag(scale) @ gantry_axes(ident["xy"], ident["xz"], ident["yz"])  # landing = o + c @ linear
    return np.linalg.inv(linear) - np.eye(3)


# --- Following programs ----------------------------------------------------------------------


def absolute_words(path: Path, letters: str) -> tuple[np.ndarray, int]:
    """Absolute values of the given G-code words after each move, and the most decimals printed."""
    position = np.full(len(letters), np.nan)
    rows, decimals = [], 0
    for target in parsed(path, Dialect.GCODE).targets:
        for slot in target.positions():
            if slot.axis in letters:
                i = letters.index(slot.axis)
                relative = target.reference is Reference.RELATIVE
                position[i] = position[i] + slot.value.value if relative else slot.value.value
                decimals = max(decimals, len(slot.value.text.partition(".")[2]))
        rows.append(position.copy())
    return np.array(rows), decimals


def galil_absolute_counts(path: Path) -> np.ndarray:
    """Absolute A/B/C counts after every PA/PR/LI (DP 0 at the start), followed by hand."""
    position = np.zeros(3)
    rows = []
    for target in parsed(path, Dialect.GALIL).targets:
        if target.command not in ("PA", "PR", "LI"):
            continue
        values = position.copy()
        for slot in target.positions():
            assert isinstance(slot.value, NumberLiteral)
            axis = "ABC".index(slot.axis)
            values[axis] = position[axis] + slot.value.value if target.reference is Reference.RELATIVE \
                else slot.value.value
        position = values
        rows.append(position.copy())
    return np.array(rows)


@dataclass(frozen=True)
class Move:
    """One G-code move as a controller runs it, in program units (mm or inch as written)."""

    line: int
    kind: str  # "rapid", "line", "arc"
    start: np.ndarray  # X Y Z (other letters as asked)
    end: np.ndarray
    centre: np.ndarray | None = None  # absolute, full vector (only the plane's two entries matter)
    plane: tuple[int, int] = (0, 1)
    clockwise: bool = False
    turns: int = 1
    units: str = "mm"


_PLANES = {"XY": ("X", "Y"), "ZX": ("Z", "X"), "YZ": ("Y", "Z")}
_CENTRE_OF = {"X": "I", "Y": "J", "Z": "K"}


def gcode_moves(path: Path, letters: str = "XYZ", start: np.ndarray | None = None) -> list[Move]:
    """The moves of a G-code program, followed with RS-274/NGC rules (G90/G91, G90.1/G91.1, R, P)."""
    position = np.array(start, dtype=float) if start is not None else np.full(len(letters), np.nan)
    moves = []
    for target in parsed(path, Dialect.GCODE).targets:
        words = {s.axis: s.value.value for s in target.slots}
        end = position.copy()
        for i, letter in enumerate(letters):
            if letter in words and target.kind is not MotionKind.OTHER:
                relative = target.reference is Reference.RELATIVE
                end[i] = position[i] + words[letter] if relative else words[letter]
        units = target.modal.units or "mm"
        if target.kind in (MotionKind.ARC_CW, MotionKind.ARC_CCW):
            a, b = _PLANES[target.modal.plane]
            plane = (letters.index(a), letters.index(b))
            centre = position.copy()
            if "R" in words:
                centre[list(plane)] = _centre_from_r(position[list(plane)], end[list(plane)], words["R"],
                                                     target.kind is MotionKind.ARC_CW, units)
            else:
                absolute = target.modal.arc_distance is Reference.ABSOLUTE
                for k, axis in zip(plane, (a, b)):
                    offset = words.get(_CENTRE_OF[axis], 0.0)
                    centre[k] = offset if absolute else position[k] + offset
            moves.append(Move(target.line, "arc", position.copy(), end, centre, plane,
                              target.kind is MotionKind.ARC_CW, int(words.get("P", 1)), units))
        elif target.kind in (MotionKind.LINEAR, MotionKind.RAPID):
            kind = "line" if target.kind is MotionKind.LINEAR else "rapid"
            moves.append(Move(target.line, kind, position.copy(), end, units=units))
        position = end
    return moves


#: LinuxCNC (interp_arc.cc arc_data_r) runs an R short of half the chord by up to this as the half circle on
#: the chord, and refuses a shorter one.
_R_SHORT_OF_HALF_CHORD = {"mm": 0.005, "in": 0.0005}


def _centre_from_r(p0: np.ndarray, p1: np.ndarray, r: float, clockwise: bool, units: str) -> np.ndarray:
    chord = p1 - p0
    d = math.hypot(*chord)
    if d / 2 - abs(r) > _R_SHORT_OF_HALF_CHORD[units]:
        raise ValueError(f"LinuxCNC refuses R {r} for a chord of {d}: radius too small to reach end point")
    h = math.sqrt(max(r * r - d * d / 4, 0.0))
    left = np.array([-chord[1], chord[0]]) / d
    side = 1.0 if (r > 0) != clockwise else -1.0
    return p0 + chord / 2 + side * h * left


def sweep_of(move: Move) -> float:
    i, j = move.plane
    a0 = math.atan2(move.start[j] - move.centre[j], move.start[i] - move.centre[i])
    a1 = math.atan2(move.end[j] - move.centre[j], move.end[i] - move.centre[i])
    delta = (a1 - a0) % (2 * math.pi)
    if move.clockwise:
        delta = (delta - 2 * math.pi) if delta > 1e-12 else -2 * math.pi
        return delta - 2 * math.pi * (move.turns - 1)
    return (delta if delta > 1e-12 else 2 * math.pi) + 2 * math.pi * (move.turns - 1)


def sample(move: Move, count: int) -> np.ndarray:
    """Points along a move as the controller interpolates it, shape (count, n)."""
    u = np.linspace(0.0, 1.0, count)
    points = move.start + np.outer(u, move.end - move.start)
    if move.kind == "arc":
        i, j = move.plane
        r0 = math.hypot(move.start[i] - move.centre[i], move.start[j] - move.centre[j])
        r1 = math.hypot(move.end[i] - move.centre[i], move.end[j] - move.centre[j])
        radius = r0 + (r1 - r0) * u  # a spiral LinuxCNC accepts: the radius changes evenly with the angle
        a0 = math.atan2(move.start[j] - move.centre[j], move.start[i] - move.centre[i])
        angles = a0 + sweep_of(move) * u
        points[:, i] = move.centre[i] + radius * np.cos(angles)
        points[:, j] = move.centre[j] + radius * np.sin(angles)
    return points


def radius_mismatch(move: Move) -> float:
    """|start radius - end radius| of an arc, in program units."""
    i, j = move.plane
    r0 = math.hypot(move.start[i] - move.centre[i], move.start[j] - move.centre[j])
    r1 = math.hypot(move.end[i] - move.centre[i], move.end[j] - move.centre[j])
    return abs(r0 - r1)


def distance_to_polyline(points: np.ndarray, polyline: np.ndarray, chunk: int = 256) -> np.ndarray:
    """Distance of each point (k, d) to a path (m, d), exactly to its straight pieces."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    length2 = np.maximum((ab**2).sum(axis=1), 1e-300)
    out = []
    for first in range(0, len(points), chunk):
        p = points[first : first + chunk, None, :]
        t = np.clip(((p - a) * ab).sum(axis=2) / length2, 0.0, 1.0)
        out.append(np.sqrt(((a + t[..., None] * ab - p) ** 2).sum(axis=2)).min(axis=1))
    return np.concatenate(out)


# --- Galil moves as the controller starts them: at BG -------------------------------------------

_GALIL_ALIAS = {"X": "A", "Y": "B", "Z": "C", "W": "D"}


def _bg_mask(text: str) -> str:
    """The axes a ``BG`` statement starts, written again from the DMC rule: no letters, all of A-H."""
    letters = text.strip()[2:].split("'")[0].replace(",", "").replace(" ", "")
    if not letters:
        return "ABCDEFGH"
    return "".join(_GALIL_ALIAS.get(ch, ch) for ch in letters if ch not in "ST")


def galil_bg_counts(path: Path, axes: str = "ABC", start: tuple[float, ...] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Absolute counts of ``axes`` after every BG that moves one of them.

    Followed from the parser's targets and events only, with the controller's
    rules as the DMC reference states them (section 4): PA/PR set each axis's
    next target and a skipped slot keeps it; BG starts the axes of its mask;
    an axis BG starts without a new setting stays at its PA target or moves
    its last PR distance again; DP defines the position. ``?`` slots are queries.
    """
    position = np.array(start, dtype=float)
    pending: dict[str, tuple[str, float]] = {}  # axis -> ("PA" | "PR", value) since the axis was last started
    last: dict[str, tuple[str, float]] = {}
    rows = []
    for item in parsed(path, Dialect.GALIL).items:
        command = item.command
        if hasattr(item, "slots") and command in ("PA", "PR", "DP"):
            for slot in item.positions():
                if slot.value.text.strip() == "?":
                    continue
                value = slot.value.value if isinstance(slot.value, NumberLiteral) else galil_constant(slot.value.text)
                if command == "DP":
                    if slot.axis in axes:
                        position[axes.index(slot.axis)] = value
                    last[slot.axis] = ("PA", value)
                else:
                    pending[slot.axis] = (command, value)
        elif not hasattr(item, "slots") and command == "BG":
            moved = False  # a new setting, or a PR distance repeated
            for axis in _bg_mask(item.text):
                setting = pending.pop(axis, None)
                kind, value = setting or last.get(axis, ("PR", 0.0))
                last[axis] = (kind, value)
                if axis in axes:
                    i = axes.index(axis)
                    position[i] = value if kind == "PA" else position[i] + value
                    moved = moved or setting is not None or (kind == "PR" and value != 0)
            if moved:
                rows.append(position.copy())
    return np.array(rows)


def galil_constant(text: str) -> float:
    """A constant DMC expression, left to right with no precedence and parentheses grouping.

    Written as a rewrite into Python's own arithmetic: every operation is
    parenthesised in the order the controller applies it (``1000+2*3`` becomes
    ``((1000)+2)*3``), then Python evaluates it with exact fractions.
    """
    import re
    from fractions import Fraction

    tokens = re.findall(r"\d+\.?\d*|\.\d+|[-+*/()]", text)
    assert "".join(tokens) == re.sub(r"\s", "", text), f"not a constant expression: {text!r}"

    def group(at: int) -> tuple[str, int]:
        done, pending_op = None, None
        while at < len(tokens) and tokens[at] != ")":
            token = tokens[at]
            if token in "+-*/" and (done is None and pending_op is None or pending_op is not None):
                sign = token  # a sign in front of an operand
                operand, at = operand_at(at + 1)
                operand = f"({sign}{operand})"
            elif token in "+-*/":
                pending_op, at = token, at + 1
                continue
            else:
                operand, at = operand_at(at)
            done = operand if done is None else f"({done}{pending_op}{operand})"
            pending_op = None
        return done, at

    def operand_at(at: int) -> tuple[str, int]:
        if tokens[at] == "(":
            inner, at = group(at + 1)
            return f"({inner})", at + 1
        return f"Fraction('{tokens[at]}')", at + 1

    python, _ = group(0)
    return float(eval(python, {"Fraction": Fraction}))  # noqa: S307 - built above from digits and operators


def lathe_contour(text: str, sub: str, start: tuple[float, float]) -> list[tuple[float, float]]:
    """X Z after each line of subroutine ``o<sub>`` that states X or Z, walked from ``start``: the contour a
    LinuxCNC lathe cycle reads (absolute words; interp_g7x.cc), by the tests' own reading of the text."""
    body = re.search(rf"(?ims)^\s*o{sub}\s+sub\s*$(.*?)^\s*o{sub}\s+endsub", text).group(1)
    x, z = start
    points = []
    for line in body.splitlines():
        words = dict(re.findall(r"([XZ])([-+]?\d*\.?\d+)", re.sub(r"\(.*?\)|;.*", "", line).upper()))
        if words:
            x, z = float(words.get("X", x)), float(words.get("Z", z))
            points.append((x, z))
    return points
