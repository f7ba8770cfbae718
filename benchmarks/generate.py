"""Seeded synthetic inputs for the benchmarks: CAM-style G-code and a long Galil program.

Every generator is a pure function of its arguments (a ``numpy.random.Generator``
seeded by the caller), so the same seed gives the same bytes on every machine
with the same numpy (PCG64 streams are stable across numpy versions).

G-code profiles (the workspaces the shipped signatures reach, cartesian, mm):

- ``prexyt``: X in [120, 280], Y in [60, 220], C (the table angle theta) in
  [-10, 10] degrees; Z is written too and passes through a planar table.
- ``gantry``: X in [10, 590], Y in [10, 390], Z in [1, 149].

The program starts ``G21 G90 G17`` and its first move gives every robot word,
so every later target is resolved. The line mix is CAM-like: mostly ``G1 X Y Z F``
and axis-only lines that continue the modal G1, some ``G0``, a few percent
``( )`` and ``;`` comments, a few percent arcs (``G2``/``G3`` with I J, helical
with Z, and with R). With ``arcs=False`` each arc becomes a ``G1`` to the same
end point, so the "no arcs" variant of a seed has the same length and nearly the
same bytes. ``long_every`` puts a long rotating ``G1`` across the PreXYT box every so
many lines (one that bows off its path and must be split, issue 11's G-throughput
class); ``relative`` writes the same moves in ``G91`` after the first one.

The Galil program is joint space (encoder counts, 8000 counts/rev on a 5.080 mm
lead, the shipped PreXYT signature): ``DP 0,0,0`` first, then ``PA a,b,c;BG ABC;AM ABC``
moves, ``LM ABC`` / ``LI`` / ``LE`` / ``BGS;AM S`` blocks of relative segments,
``'`` and ``REM`` comments, and labels, each followed by an absolute ``PA`` (after a
label the position is unknown to a static reader, README "What the program does
not say"). Counts stay inside the actuators' travel (A 0..267000, B and C 0..472000)
with a margin for the compensation, and ``|B - C|`` stays small so the table angle
stays within about ±8 degrees (theta follows from the difference of rho2 and rho3
over the leg spacing s, Bonev et al. 2011, section 3).

Run as a script to write one file::

    .venv/bin/python benchmarks/generate.py gcode OUT.ngc --lines 1000000 --seed 1 --profile prexyt [--no-arcs]
        [--long-every 7000] [--relative]
    .venv/bin/python benchmarks/generate.py galil OUT.dmc --lines 4000 --seed 1
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: How a line of the body is chosen (cumulative thresholds on one uniform draw).
P_COMMENT = 0.03
P_ARC = 0.03
P_RAPID = 0.02
P_AXIS_ONLY = 0.46  # the rest are explicit ``G1`` lines

#: Lines drawn per numpy batch: large enough to amortise the calls, small enough to stream.
_BATCH = 65536


@dataclass(frozen=True)
class Profile:
    """A G-code workspace: the box each axis stays in (mm or degrees) and the rotary word, if any."""

    name: str
    box: dict[str, tuple[float, float]]
    rotary: str | None = None


PROFILES: dict[str, Profile] = {
    "prexyt": Profile("prexyt", {"X": (120.0, 280.0), "Y": (60.0, 220.0), "Z": (0.0, 10.0),
                                 "C": (-10.0, 10.0)}, rotary="C"),
    "gantry": Profile("gantry", {"X": (10.0, 590.0), "Y": (10.0, 390.0), "Z": (1.0, 149.0)}),
}

_COMMENTS = ("(pass {n} depth {z:.3f})", "; layer {n}", "(T1 D6 flat end mill)", ";finish pass",
             "(contour {n})", "; z={z:.4f}")


class _Walk:
    """A bounded random walk of the tool: small steps, reflected at the box (mm)."""

    def __init__(self, profile: Profile, rng: np.random.Generator) -> None:
        self.profile = profile
        self.rng = rng
        lo = np.array([b[0] for b in profile.box.values()])
        hi = np.array([b[1] for b in profile.box.values()])
        self.lo, self.hi = lo, hi
        self.pos = lo + (hi - lo) * rng.random(lo.size)

    def step(self, scale: np.ndarray) -> np.ndarray:
        """Move by a normal step of ``scale`` per axis; reflect into the box."""
        new = self.pos + scale * self.rng.standard_normal(self.pos.size)
        new = np.where(new < self.lo, 2 * self.lo - new, new)
        new = np.where(new > self.hi, 2 * self.hi - new, new)
        self.pos = np.clip(new, self.lo, self.hi)
        return self.pos


def _fmt(value: float, decimals: int) -> str:
    return f"{value:.{decimals}f}"


def gcode_lines(n: int, seed: int, profile: str = "prexyt", arcs: bool = True, long_every: int = 0,
                relative: bool = False) -> Iterator[str]:
    """Yield ``n`` lines (each ending in ``\\n``) of a seeded CAM-style G-code program.

    Parameters
    ----------
    n : int
        Number of lines, header and ``M2`` included (at least 5; each long move adds one).
    seed : int
        Seed of the ``numpy.random.default_rng`` stream.
    profile : str
        ``"prexyt"`` or ``"gantry"`` (see the module docstring for the boxes, mm / degrees).
    arcs : bool
        False: every arc is written as a ``G1`` to the same end point.
    long_every : int
        A long rotating ``G1`` across the box every this many lines (0: none; the profile needs a rotary axis).
    relative : bool
        Every move after the first written as ``G91`` steps (arc centres stay relative, as G91.1 has them).
    """
    if n < 5:
        raise ValueError("a program needs at least 5 lines")
    prof = PROFILES[profile]
    rng = np.random.default_rng(seed)
    walk = _Walk(prof, rng)
    names = list(prof.box)
    if long_every and prof.rotary is None:
        raise ValueError("long rotating moves need a profile with a rotary axis")
    extra = f", long moves every {long_every}" if long_every else ""
    yield f"(synthetic CAM program: profile {profile}, seed {seed}, {n} lines, arcs {arcs}{extra})\n"
    yield "G21 G90 G17\n"
    yield "G0 " + " ".join(f"{a}{_fmt(v, 3)}" for a, v in zip(names, walk.pos)) + "\n"
    body = _body(n - 4, prof, walk, rng, arcs, long_every)  # the same moves either way (one more line in G91)
    if relative:
        yield "G91\n"
        body = _relative(body, {a: v for a, v in zip(names, walk.pos.round(3))})
    yield from body
    yield "M2\n"


def _body(n: int, prof: Profile, walk: _Walk, rng: np.random.Generator, arcs: bool,
          long_every: int = 0) -> Iterator[str]:
    names = list(prof.box)
    span = walk.hi - walk.lo
    small = span * 0.004  # a CAM step: a few tenths of a mm on these boxes
    modal_g1 = False  # an axis-only line may continue only a modal G1
    count = 0
    while count < n:
        draws = rng.random((min(_BATCH, n - count), 3))
        for kind, sub, feed in draws:
            count += 1
            if long_every and count % long_every == long_every // 2:
                # to a corner, then across to the opposite one: at least the second bows off its path
                yield f"G1 {_words(names, _far(walk, prof), prof, every=True)} F{int(300 + 2700 * feed)}\n"
                yield f"{_words(names, _far(walk, prof), prof, every=True)}\n"
                count += 1
                modal_g1 = True
                continue
            if kind < P_COMMENT:
                yield _COMMENTS[int(sub * len(_COMMENTS))].format(n=count, z=walk.pos[names.index("Z")]) + "\n"
                continue
            kind -= P_COMMENT
            if kind < P_ARC:
                yield _arc(walk, names, sub, arcs) + "\n"
                modal_g1 = False
                continue
            kind -= P_ARC
            if kind < P_RAPID:
                pos = walk.step(span * 0.05)
                yield "G0 " + _words(names, pos, prof, every=True) + "\n"
                modal_g1 = False
                continue
            kind -= P_RAPID
            pos = walk.step(small)
            words = _words(names, pos, prof, every=sub < 0.5)
            if kind < P_AXIS_ONLY and modal_g1:
                yield words + "\n"
            else:
                yield f"G1 {words} F{int(300 + 2700 * feed)}\n"
                modal_g1 = True


def _far(walk: _Walk, prof: Profile) -> np.ndarray:
    """Jump to the box's corner on the far side, the table turned most of its range the other way."""
    middle = (walk.lo + walk.hi) / 2
    far = np.where(walk.pos < middle, walk.hi, walk.lo)
    rotary = list(prof.box).index(prof.rotary)
    far[rotary] = walk.hi[rotary] * (-0.95 if walk.pos[rotary] > middle[rotary] else 0.95)
    walk.pos = far
    return far


_AXIS_WORD = re.compile(r"([XYZC])(-?\d+)\.(\d+)")


def _relative(lines: Iterator[str], start: dict[str, float]) -> Iterator[str]:
    """The same lines with every axis word a step from the last written value (exact: in the words' decimals).
    Comments and arc centres are left alone (I J K are relative to the arc's start in G91.1)."""
    last = {axis: round(value * 1000) * 10 for axis, value in start.items()}  # in 1e-4

    def step(match: re.Match) -> str:
        axis, whole, fraction = match.groups()
        places = len(fraction)
        value = int(whole + fraction) * 10 ** (4 - places)  # "-0.5000" is int("-05000"): the sign carries
        delta, last[axis] = value - last[axis], value
        sign = "-" if delta < 0 else ""
        digits = f"{abs(delta) // 10 ** (4 - places):0{places + 1}d}"
        return f"{axis}{sign}{digits[:-places]}.{digits[-places:]}"

    for line in lines:
        code, cut, comment = line.partition("(") if "(" in line else line.partition(";")
        yield _AXIS_WORD.sub(step, code) + cut + comment


def _words(names: list[str], pos: np.ndarray, prof: Profile, every: bool) -> str:
    """``X.. Y.. Z.. [C..]``: with ``every`` False the rotary word (if any) is left out, as CAM does."""
    out = []
    for name, value in zip(names, pos):
        if name == prof.rotary and not every:
            continue
        out.append(f"{name}{_fmt(value, 4 if name != prof.rotary else 3)}")
    return " ".join(out)


def _arc(walk: _Walk, names: list[str], sub: float, arcs: bool) -> str:
    """A G17 arc from the current point: IJ centre form (some helical with Z) or R form.

    The end point is the start rotated about the centre by a quarter turn at most,
    kept inside the box; with ``arcs`` False the same end point as a ``G1``.
    """
    ix, iy, iz = names.index("X"), names.index("Y"), names.index("Z")
    start = walk.pos.copy()
    radius = float(1.0 + 4.0 * walk.rng.random())
    phase = float(2 * math.pi * walk.rng.random())
    sweep = float((0.2 + 1.3 * walk.rng.random()) * (1 if sub < 0.5 else -1))
    centre = start[[ix, iy]] - radius * np.array([math.cos(phase), math.sin(phase)])
    end_xy = centre + radius * np.array([math.cos(phase + sweep), math.sin(phase + sweep)])
    end = start.copy()
    end[[ix, iy]] = end_xy
    helical = sub < 0.25 or 0.5 <= sub < 0.75
    if helical:
        end[iz] += 0.2 * walk.rng.standard_normal()
    if np.any(end < walk.lo) or np.any(end > walk.hi):  # fall back to a straight move inside the box
        end = np.clip(end, walk.lo, walk.hi)
        arcs = False
    walk.pos = end
    target = " ".join(f"{a}{_fmt(end[i], 4)}" for i, a in enumerate(names) if a in "XYZ")
    if not arcs:
        return f"G1 {target}"
    code = "G3" if sweep > 0 else "G2"  # counter-clockwise for a positive sweep (G17, viewed from +Z)
    if sub < 0.8:
        offset = centre - start[[ix, iy]]
        return f"{code} {target} I{offset[0]:.4f} J{offset[1]:.4f}"
    # R form: the same arc; a negative R means more than half a turn (never here: |sweep| < pi)
    return f"{code} {target} R{radius:.4f}"


def write_gcode(path: Path, n: int, seed: int, profile: str = "prexyt", arcs: bool = True, long_every: int = 0,
                relative: bool = False) -> Path:
    """Write :func:`gcode_lines` to ``path`` (latin-1 bytes, LF) and return ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", encoding="latin-1", newline="") as out:
        buffer: list[str] = []
        for line in gcode_lines(n, seed, profile, arcs, long_every, relative):
            buffer.append(line)
            if len(buffer) >= _BATCH:
                out.write("".join(buffer))
                buffer.clear()
        out.write("".join(buffer))
    return path


# Galil, PreXYT joint space (counts). Travel 0..170 mm on A and 0..300 mm on B and C
# at 8000 counts / 5.080 mm = 1574.8 counts/mm; keep 10 mm clear of each end.
COUNTS_PER_MM = 8000 / 5.080
GALIL_BOX_MM = {"A": (10.0, 160.0), "B": (10.0, 290.0), "C": (10.0, 290.0)}
#: Largest |rho3 - rho2| (mm): atan(60 / 394) is about 8.7 degrees of table angle.
GALIL_MAX_SKEW_MM = 60.0


def galil_lines(n: int, seed: int) -> Iterator[str]:
    """Yield about ``n`` lines (each ending in ``\\n``) of a seeded PreXYT Galil program.

    Parameters
    ----------
    n : int
        Number of lines wanted (the last ``LI`` block is completed, so a few more may come).
    seed : int
        Seed of the ``numpy.random.default_rng`` stream.
    """
    rng = np.random.default_rng(seed)
    yield f"REM synthetic PreXYT program: seed {seed}, about {n} lines, counts (8000/rev, 5.080 mm lead)\n"
    yield "#MAIN\n"
    yield "DP 0,0,0\n"
    yield "SP 60000,60000,60000;AC 400000,400000,400000;DC 400000,400000,400000\n"
    mm = _galil_pose(rng)
    yield f"PA {_counts(mm)};BG ABC;AM ABC\n"
    count, label = 5, 0
    while count < n - 1:
        kind = rng.random()
        if kind < 0.05:
            yield f"'move {count}: pick at station {int(rng.integers(1, 40))}\n"
            count += 1
        elif kind < 0.07:
            yield "REM next station\n"
            count += 1
        elif kind < 0.09:
            label += 1
            mm = _galil_pose(rng)
            yield f"#ST{label}\n"
            yield f"PA {_counts(mm)};BG ABC;AM ABC\n"  # a label hides the position: re-establish it
            count += 2
        elif kind < 0.15:
            lines, mm = _li_block(mm, rng)
            yield from lines
            count += len(lines)
        elif kind < 0.2:
            yield "SB 1;WT 50;CB 1\n"
            count += 1
        else:
            mm = _galil_pose(rng)
            yield f"PA {_counts(mm)};BG ABC;AM ABC\n"
            count += 1
    yield "EN\n"


def _galil_pose(rng: np.random.Generator) -> np.ndarray:
    """Joint positions (mm) inside the box, with rho3 close to rho2."""
    a = rng.uniform(*GALIL_BOX_MM["A"])
    b = rng.uniform(GALIL_BOX_MM["B"][0] + GALIL_MAX_SKEW_MM / 2, GALIL_BOX_MM["B"][1] - GALIL_MAX_SKEW_MM / 2)
    c = b + rng.uniform(-GALIL_MAX_SKEW_MM / 2, GALIL_MAX_SKEW_MM / 2)
    return np.array([a, b, c])


def _counts(mm: np.ndarray) -> str:
    return ",".join(str(round(v * COUNTS_PER_MM)) for v in mm)


def _li_block(start_mm: np.ndarray, rng: np.random.Generator) -> tuple[list[str], np.ndarray]:
    """An ``LM ABC`` block of 3-8 relative segments that ends inside the box; returns its lines and end (mm)."""
    lines = ["LM ABC\n", "VS 20000;VA 200000;VD 200000\n"]
    counts = np.round(start_mm * COUNTS_PER_MM).astype(np.int64)
    for _ in range(int(rng.integers(3, 9))):
        target = np.round(_galil_pose(rng) * COUNTS_PER_MM).astype(np.int64)
        delta = target - counts
        lines.append(f"LI {delta[0]},{delta[1]},{delta[2]}\n")
        counts = target
    lines += ["LE\n", "BGS;AM S\n"]
    return lines, counts / COUNTS_PER_MM


def write_galil(path: Path, n: int, seed: int) -> Path:
    """Write :func:`galil_lines` to ``path`` (latin-1 bytes, LF) and return ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes("".join(galil_lines(n, seed)).encode("latin-1"))
    return path


def main(argv: list[str] | None = None) -> int:
    """Command line: write one generated file."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("kind", choices=["gcode", "galil"])
    parser.add_argument("out", type=Path)
    parser.add_argument("--lines", type=int, default=1_000_000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--profile", choices=sorted(PROFILES), default="prexyt")
    parser.add_argument("--no-arcs", action="store_true")
    parser.add_argument("--long-every", type=int, default=0, help="a long rotating G1 every N lines")
    parser.add_argument("--relative", action="store_true", help="the moves after the first in G91")
    args = parser.parse_args(argv)
    if args.kind == "gcode":
        write_gcode(args.out, args.lines, args.seed, args.profile, arcs=not args.no_arcs,
                    long_every=args.long_every, relative=args.relative)
    else:
        write_galil(args.out, args.lines, args.seed)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
