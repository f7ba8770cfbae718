"""Following a program in file order to know every target's absolute position.

Compensation works on absolute positions (STYLE lesson 13): a relative move
is compensated where it ends, and its new increment is the difference of
compensated, quantised absolute positions, so rounding never accumulates.
This module walks the IR once and turns every robot target into a
:class:`Point` (the absolute nominal value of every robot coordinate, and
which earlier points its relative numbers are measured from), or into an
:class:`Issue` when that cannot be known statically.

What makes a position unknown, conservatively: the start of the program;
a label, jump, subroutine call, conditional block or end of program (code
after it may be entered from elsewhere); an unresolved or unparsed motion;
homing with FE; and in G-code, G28/G30 without a home position, a
work-offset change or G53.

A G-code coordinate the program has not stated yet (at the start, or after
homing to a position the signature does not give) is *unstated*: nothing
could know it, so a move that needs it is not an error. An absolute G0/G1
there becomes a point whose unstated coordinates are *free*; the rewrite
compensates it when the correction of every other coordinate does not depend
on them, and otherwise leaves it as written with a warning
(:class:`IssueKind.START`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from decimal import Decimal
from enum import Enum

import numpy as np

from rewriter.pipeline.polar import AT_ORIGIN_G90, AT_ORIGIN_G91, RADIUS, ANGLE, PolarWords, polar_end, polar_words
from rewriter.pipeline.binding import GALIL_ALIASES, PROGRAM_LENGTH_SCALE, Binding, Space
from rewriter.pipeline.lathe import Cycle, contour_refusal, cycle_refusal
from rewriter.dialects.gcode.modal import (
    FOREIGN_FRAME_CODES,
    FOREIGN_FRAME_ENDS,
    KLIPPER_FRAME_COMMANDS,
    HOME_CODES,
    TOOL_LENGTH_CODES,
)
from rewriter.dialects.gcode.work_offsets import SYSTEMS as WORK_SYSTEMS
from rewriter.dialects.gcode.work_offsets import WorkOffsets, system_of
from rewriter.ir import (
    Computed,
    Diagnostic,
    Dialect,
    Event,
    EventKind,
    ModalState,
    MotionKind,
    NumberLiteral,
    Program,
    Reference,
    Role,
    Slot,
    Target,
    Unresolvable,
    UnresolvedValue,
)

# Motions the rewriter compensates; the others are refused when they touch the robot.
_COMPENSATED = {
    MotionKind.INDEPENDENT,
    MotionKind.SEGMENT,
    MotionKind.VECTOR,
    MotionKind.RAPID,
    MotionKind.LINEAR,
    MotionKind.ARC_CW,
    MotionKind.ARC_CCW,
    MotionKind.CIRCLE,
    MotionKind.CANNED,
    MotionKind.SPLINE,
}
#: Motions whose interior the controller interpolates (a line in its own space);
#: rapids and Galil's independent PA/PR moves have no defined path between end points.
LINE_KINDS = {MotionKind.LINEAR, MotionKind.SEGMENT, MotionKind.VECTOR}
ARC_KINDS = {MotionKind.ARC_CW, MotionKind.ARC_CCW, MotionKind.CIRCLE}
#: The axes of each G17/G18/G19 plane, in order, and the axis each centre word belongs to.
PLANE_AXES = {"XY": ("X", "Y"), "ZX": ("Z", "X"), "YZ": ("Y", "Z")}
CENTRE_AXIS = {"I": "X", "J": "Y", "K": "Z"}
_UNSUPPORTED = {
    MotionKind.CONTOUR: "contour mode (CD) increments are not compensated yet",
    MotionKind.PVT: "PVT segments (PV) carry speeds that would have to be recomputed; not supported yet",
    MotionKind.LATHE_CYCLE: "a lathe cycle cuts a path the controller works out from its contour; the rewriter "
    "compensates the contour where Q names a subroutine defined before the cycle whose lines are motions only, "
    "which this one's is not (lines P to Q, a subroutine defined after the cycle or not at all, or one with O-words, "
    "parameter settings or codes other than G0 G1 G2 G3); write the passes out as G0/G1/G2/G3 moves",
    MotionKind.HOME_VIA: "G28/G30 with robot axes pass through a point and then go to a stored "
    "machine position; move to the point with G0 first",
}
#: Why a probing move (G38.x) or RepRapFirmware's endstop move (G1 H1) is left as written.
_PROBE_WHY = {
    "G38": "a probing move ends where the probe trips, which nothing before the run can know",
    "H": "RepRapFirmware's H1, H3 and H4 end the move where the endstop trips, which nothing before the run "
         "can know, and H2 moves the motors, not the axes",
}
# Events after which the program may arrive from anywhere.
_BARRIERS = {EventKind.LABEL, EventKind.JUMP, EventKind.BRANCH, EventKind.RETURN, EventKind.UNPARSED}
_NOT_SET_YET = "the program has not set it yet"
#: Numbers that are positions, not increments: G90 targets, and G53's machine coordinates.
_ABSOLUTE = (Reference.ABSOLUTE, Reference.MACHINE)
#: G-code HOME events that home (to the signature's [gcode.home] / [gcode.g30] position); any other moves on its own.
HOMING = HOME_CODES | {"$H"}
_HOME_ZERO = {"HM", "FI"}  # both leave the position at 0 once the move is done (DMC ref. HM, FI)


#: LinuxCNC's check of a centre-format arc (interp_arc.cc ``arc_data_ijk``, interp_internal.hh): start and end
#: radii that differ by more than 100 times this, or by more than this and 0.1% of the radius, are refused.
#: Within it the arc is a spiral, its radius changing evenly with the angle (posemath's ``pmCirclePoint``).
#: A Galil CR (counts) states only its radius, so its end agrees with it by construction: a count is ample,
#: and there are no spirals.
ARC_RADIUS_TOLERANCE = {"mm": 2 * 0.01 * math.sqrt(2), "in": 2 * 0.001 * math.sqrt(2), None: 2 * 0.01 * math.sqrt(2),
                        "counts": 1.0}
SPIRAL_RELATIVE_TOLERANCE = 0.001
#: How far apart the radii of an arc the rewriter writes may be beyond those of the program's own arc: a
#: circle stays a circle to the printed digits (so a centre left unrewritten is caught, not run as a spiral).
WRITTEN_ARC_TOLERANCE = {"mm": 0.002, "in": 0.0002, None: 0.002, "counts": 1.0}
#: How far an R word may fall short of half its chord: LinuxCNC makes such an arc the half circle on the
#: chord and refuses a shorter R (interp_arc.cc ``arc_data_r``; TOLERANCE_MM, TOLERANCE_INCH).
RADIUS_SHORTFALL = {"mm": 0.005, "in": 0.0005, None: 0.005}


def arc_radii_refused(start: np.ndarray, end: np.ndarray, centre: np.ndarray, units: list) -> np.ndarray:
    """Which of k arcs (plane points (k, 2), program ``units`` each) a controller refuses for their radii."""
    from rewriter.robot.path import radius_mismatches

    mismatch = radius_mismatches(start, end, centre)
    tolerance = np.array([ARC_RADIUS_TOLERANCE[u] for u in units], dtype=float).reshape(mismatch.shape)
    radius = np.maximum(np.hypot(*(start - centre).T), np.hypot(*(end - centre).T))
    spiral = np.array([u != "counts" for u in units], dtype=bool).reshape(mismatch.shape)
    relative = spiral & (mismatch <= SPIRAL_RELATIVE_TOLERANCE * radius)
    return (mismatch > 100 * tolerance) | ((mismatch > tolerance) & ~relative)


def written_arcs_refused(start: np.ndarray, end: np.ndarray, centre: np.ndarray, units: list,
                         intended: np.ndarray | float = 0.0) -> np.ndarray:
    """:func:`arc_radii_refused`, and arcs whose radii differ by more than the ``intended`` arcs' did
    (their radius mismatches) plus :data:`WRITTEN_ARC_TOLERANCE`: what the read-back checks."""
    from rewriter.robot.path import radius_mismatches

    slack = np.array([WRITTEN_ARC_TOLERANCE[u] for u in units], dtype=float)
    return arc_radii_refused(start, end, centre, units) | (radius_mismatches(start, end, centre) > intended + slack)


def unparsed_motions(program: Program) -> dict[int, Diagnostic]:
    """The lines with a motion the reader could not read, and what it said of each."""
    return {d.line: d for d in program.diagnostics if d.code == "unparsed-motion"}


class IssueKind(str, Enum):
    UNRESOLVED = "unresolved"
    UNSUPPORTED = "unsupported"
    START = "start"  # needs a coordinate the program has not stated yet: left as written, a warning
    NOTE = "note"  # compensated as far as it can be, with something the user should know


@dataclass(frozen=True)
class Continuation:
    """Where a G-code program's rewrite leaves the machine after its last line, for a reader that goes on.

    Given only when every robot coordinate is known after a compensated G0/G1 (G90 or G91) at the end, with no
    offset in force: then the next line's move starts at ``nominal`` (program values), commanded as
    ``commanded`` (what the rewritten text says), and its path is measured from ``corrected``.
    """

    nominal: tuple[float, ...]
    corrected: tuple[float, ...]  # unquantised, as the path checks use it
    commanded: tuple[Decimal, ...]
    units: str | None
    modal: ModalState | None = None  # in force after the last line, as the whole-file reader reads it


@dataclass(frozen=True)
class Resume:
    """Where a part of a G-code program starts: the state a reader of the lines before it reached.

    The streaming lane hands the whole-file pipeline a part of a program it
    declines (a segment to split, an arc to linearize) from where it stands: the
    modal state before the part's first line and, as ``end``, the machine's
    position, what the text before commands there, and the units it is in.
    """

    modal: ModalState
    end: Continuation
    system: str | None = None  # the work coordinate system of the program's first target: the robot's frame


@dataclass(frozen=True, slots=True)
class TrackOptions:
    """What the program does not say but the user or the signature does, in SI per model coordinate.

    ``start`` is where the machine is when the program begins (``--start``,
    in program words and units, applied at the first target in that
    target's units); ``home`` and ``g30`` where G28 and G30 leave the robot
    (the signature's ``[gcode.home]`` and ``[gcode.g30]`` tables).
    """

    start: tuple[tuple[str, float], ...] = ()
    home: dict[int, float] = field(default_factory=dict)
    g30: dict[int, float] = field(default_factory=dict)
    #: Work coordinate systems' origins in machine coordinates (``[gcode.work_offsets]``).
    work_offsets: dict[str, dict[int, float]] = field(default_factory=dict)
    #: Galil: the signature's correction is affine in counts, so a BG group set at run time is recorded
    #: (``Track.runtime``) for the controller to correct, rather than refused (rewriter.dialects.galil.runtime).
    runtime_affine: bool = False
    #: G-code lines (statement spans) that run with different values no one edit serves, refused with the
    #: reason: their targets are unresolved and the machine's place after them forgotten (--unresolved warn).
    refused_runs: dict[tuple[int, int], str] = field(default_factory=dict)
    #: A part of a program read from where the streaming lane stands: the tracker starts there.
    resume: Resume | None = None


@dataclass(frozen=True, slots=True)
class Issue:
    """A target the rewriter cannot compensate, with where and why."""

    kind: IssueKind
    line: int
    column: int
    command: str
    message: str


@dataclass(frozen=True, slots=True)
class ArcWords:
    """An arc target's geometry as the program gives it, absolute, in program units.

    ``plane`` are the model coordinates of the arc plane (oriented, see
    :class:`rewriter.robot.path.Arc`); ``centre`` is absolute in that plane;
    ``centre_slots`` maps a plane coordinate (0 or 1) to its I/J/K slot;
    ``radius`` is the R slot of an R-form arc.
    """

    plane: tuple[int, int]
    letters: tuple[str, str]
    centre: np.ndarray
    clockwise: bool
    turns: int
    centre_slots: dict[int, Slot]
    radius: Slot | None
    absolute_centre: bool  # G90.1
    sweep: float | None = None  # Galil CR gives its sweep (radians) instead of an end point


@dataclass(frozen=True, slots=True)
class SplineWords:
    """A G5/G5.1/G5.2 target's curve as the program gives it, absolute, in program units (robot frame).

    ``controls`` are the control points between the start and the end, in
    the XY plane (``plane`` are their model coordinates): G5 two, G5.1 one;
    a G5.2 line is itself one control point of its NURBS block, so it has
    none. ``slots`` maps a word letter (I J P Q) to its slot; ``implicit``
    is a G5 without I J, whose first control point mirrors the previous
    G5's P Q (g-code.adoc G5; interp_convert.cc keeps them as ``cycle_i``/``cycle_j``).
    """

    code: str  # "G5", "G5.1" or "G5.2"
    plane: tuple[int, int]
    controls: tuple[np.ndarray, ...]
    slots: dict[str, Slot]
    implicit: bool = False
    weight: float = 1.0  # G5.2: this control point's P


@dataclass(slots=True)
class Point:
    """A robot position the program reaches or defines, in program units.

    ``nominal`` is the absolute value of every robot coordinate. For a
    target, ``given`` maps coordinate index to the slot carrying it and
    ``base`` gives, per coordinate, the index of the point whose compensated
    value this target's numbers are relative to (and which a coordinate the
    target does not carry must keep). A defined point (program start is
    never one; DP and HM are) has ``target = None`` and ``defines`` the
    coordinates it sets: their compensated value is their nominal value.
    """

    nominal: np.ndarray
    base: tuple[int, ...]
    target: Target | None = None
    given: dict[int, Slot] = field(default_factory=dict)
    defines: frozenset[int] = frozenset()
    relative: bool = False
    units: str | None = None
    arc: ArcWords | None = None
    start: np.ndarray | None = None  # the position before the move, if every coordinate is known
    origin: tuple[int, ...] | None = None  # Galil: the points the VM sequence's VP values are measured from
    before: tuple[int, ...] | None = None  # per coordinate, the point that set where the robot is before the move
    #: Coordinates the program has not stated yet (held at 0 in ``nominal``): the move leaves them as they are.
    free: frozenset[int] = frozenset()
    free_why: str = ""  # why the first free coordinate is unknown
    #: G-code: robot - program for this statement's numbers (work offsets), program units; None is 0.
    frame: np.ndarray | None = None
    #: G92 / G10 L20: not a move; its numbers name where the machine is, so they follow its correction.
    rebase: bool = False
    #: A canned cycle's R level: the depth coordinate, the only one that is the statement's (its R word).
    retract: int | None = None
    #: A defined point whose commanded value is its base's times ``rescale`` plus ``shift`` (per coordinate):
    #: a G20/G21 switch (the machine stays, its numbers change), a relative move left as written.
    rescale: np.ndarray | None = None
    shift: np.ndarray | None = None
    group: object | None = None  # Galil: the BG group this target is (rewriter.dialects.galil.track.GroupPlan)
    #: A G91 canned cycle: (k, L) for its k-th hole of L (the hole and its R level point both carry it).
    repeat: tuple[int, int] | None = None
    spline: SplineWords | None = None  # a G5/G5.1/G5.2 target's curve (rewriter.pipeline.splines)
    #: A LinuxCNC polar target: its @ ^ words, which ``given`` holds as the X and Y they make (rewriter.pipeline.polar).
    polar: PolarWords | None = None
    #: G-code: coordinates the line leaves out whose last word was an expression, that expression's value
    #: on this run (not checked against where the machine is: rewriter.pipeline.repeated does).
    carried: dict[int, Computed] = field(default_factory=dict)
    #: A defined point whose commanded value is given, not its nominal one: where the text before a part of a
    #: program (:class:`Resume`) leaves the machine.
    commanded: tuple[Decimal, ...] | None = None
    #: The lathe cycle whose line or contour line this is ("the G71 at 28:1"): it moves X and Z alone.
    contour: str = ""


@dataclass
class Track:
    """The points and issues of one program."""

    points: list[Point]
    issues: list[Issue]
    #: After the last item every robot coordinate is known, in the frame of the first target (no offset
    #: or rotation in force, no canned cycle level carried): a reader could go on from the last point.
    settled: bool = False
    #: Galil BG groups set at run time, to be corrected in the controller's arithmetic (``runtime_affine``).
    runtime: list[object] = field(default_factory=list)
    #: G-code tool length statements after the first robot target: (line, column, command, points before it).
    tool_changes: list[tuple[int, int, str, int]] = field(default_factory=list)


class Tracker:
    """Walks a program's items and builds its :class:`Track`."""

    def __init__(self, program: Program, binding: Binding, options: TrackOptions | None = None) -> None:
        self.program = program
        self.binding = binding
        self.options = options or TrackOptions()
        n = len(binding.letters)
        # Coordinates without a program word are held at 0 (e.g. theta on a program that never turns).
        self.nominal: list[float | None] = [0.0 if letter is None else None for letter in binding.letters]
        self.unknown_why: list[str] = [_NOT_SET_YET] * n
        # G-code: unknown only because the program has not stated it (start, homing without a home position).
        self.unstated: list[bool] = [program.dialect is Dialect.GCODE and letter is not None
                                     for letter in binding.letters]
        self.start_pending = bool(self.options.start)
        self.source: list[int] = [-1] * n  # point whose compensated value is the current one
        self.origin: tuple[list[float | None], list[int]] | None = None  # Galil VM sequence start
        self.offsets = WorkOffsets(n, self.options.work_offsets)  # G-code: the frame of every number
        # Canned cycles: the sticky bottom and R levels (robot frame, and the point whose commanded value they are).
        self.cycle: dict[str, tuple[float, int]] = {}
        # G5: the P Q (program units) of the G5 just before, which a G5 without I J mirrors.
        self.spline_pq: np.ndarray | None = None
        self._previous_pq: np.ndarray | None = None  # spline_pq as it was before the target being tracked
        self.units = "mm"  # G-code: the units the carried positions are in (a program without G20/G21: mm)
        self.points: list[Point] = []
        self.issues: list[Issue] = []
        self.tool_changes: list[tuple[int, int, str, int]] = []  # G43/G49 after the first robot target
        self.foreign: tuple[str, int, int] | None = None  # another controller's frame code in force, and where
        self.contour: Cycle | None = None  # the lathe cycle whose contour lines are being read (rewriter.pipeline.lathe)
        # A defined point at index 0 holds the held-at-zero coordinates.
        self._add_defined({i for i, letter in enumerate(binding.letters) if letter is None})
        if self.options.resume is not None:
            self._resume(self.options.resume)

    def _resume(self, resume: Resume) -> None:
        """Start where the lines before this part left the machine: every coordinate known, as they command it,
        in the frame of their first target (the lane hands over only where no offset is in force)."""
        end = resume.end
        self.units = end.units or "mm"
        self.start_pending = False
        self.points.append(Point(np.array(end.nominal, dtype=float), tuple(self.source),
                                 defines=frozenset(range(len(end.nominal))), commanded=end.commanded))
        self._set(range(len(end.nominal)), list(end.nominal), len(self.points) - 1)
        self.offsets.current = resume.system or "G54"
        self.offsets.fix_reference()
        self.offsets.current = resume.modal.coordinate_system or "G54"  # a line before may have changed it

    def run(self) -> Track:
        unparsed_motion = unparsed_motions(self.program)
        for item in self.program.items:
            if isinstance(item, Target):
                self.on_target(item)
            elif item.kind is EventKind.UNPARSED and item.line in unparsed_motion:
                self.on_unparsed_motion(item, unparsed_motion[item.line])
            else:
                self.on_event(item)
        return Track(self.points, self.issues, self._settled(), tool_changes=self.tool_changes)

    def _settled(self) -> bool:
        if any(n is None for n in self.nominal) or self.cycle or self.offsets.rotated:
            return False
        return all(level.known and level.constant == 0.0 for level in self.offsets.frame())

    def on_unparsed_motion(self, item: Event, why: Diagnostic) -> None:
        """A motion line the parser could not read (``why``, at its place): an issue, and the robot may be
        anywhere after it."""
        self._issue(IssueKind.UNRESOLVED, item.line, why.column, item.command or "a line not read",
                    f"{why.message.removesuffix('; the line is kept unchanged')}; the machine may be anywhere "
                    "after it")
        self._forget(f"the unparsed motion line {item.line}:{item.column}")

    # --- targets -----------------------------------------------------------

    def on_target(self, target: Target) -> None:
        if self.foreign is not None:
            code, line, column = self.foreign
            what, end = FOREIGN_FRAME_CODES[code]
            self._issue(IssueKind.UNSUPPORTED, target.line, target.column, target.command,
                        f"{code} at {line}:{column} ({what} on Fanuc and Haas controllers) is in force until {end}, "
                        "and the rewriter does not follow it: what this line's words mean is not known")
            return
        if self.program.dialect is Dialect.GCODE:
            self._follow_units(target.modal.units or "mm")
            self.offsets.current = target.modal.coordinate_system or "G54"
            if self.start_pending:
                self._apply_start(target)
        robot_slots = self._robot_slots(target)
        polar = self._polar_words(target)
        if polar is not None:
            robot_slots = self._polar_placeholders(target, robot_slots)
            if robot_slots is None:
                return
        if not robot_slots and not moves_robot_implicitly(target, self.binding):
            return
        if self.contour is not None:
            target = self._in_contour(target, robot_slots)
            if target is None:
                return
        if target.kind is MotionKind.HOME_VIA and self.program.dialect is Dialect.GCODE:
            self._home_via(target, robot_slots)
            return
        diameter = _diameter_refusal(target) if target.modal.diameter and self.binding.index("X") is not None else ""
        if diameter:
            self._issue(IssueKind.UNSUPPORTED, target.line, target.column, target.command, diameter)
            self._forget(f"the {target.command} at {target.line}:{target.column}", robot_slots or None)
            return
        if target.kind is not MotionKind.CANNED:
            self.cycle = {}  # Z and R are sticky only from one cycle block to the next
        previous_pq, self.spline_pq = self.spline_pq, None  # only a G5 right after a G5 may omit I J
        if target.kind in (MotionKind.DEFINE, MotionKind.OFFSET):
            self._on_define(target, robot_slots)
            return
        if target.reference is Reference.MACHINE and self.program.dialect is Dialect.GCODE \
                and self._frame_reason(target):
            self._machine_move(target, robot_slots, "G53 moves in machine coordinates, and nothing gives "
                               "their offset from the program's frame")
            return
        if target.kind is MotionKind.PROBE:
            self._machine_move(target, robot_slots, _PROBE_WHY["H" if " H" in target.command else "G38"])
            return
        refusal = self._refusal(target)
        if not refusal and self.options.refused_runs:
            refusal = self.options.refused_runs.get((target.span.start, target.span.end))
            if refusal:
                self._issue(IssueKind.UNRESOLVED, target.line, target.column, target.command, refusal)
                self._forget(f"the {target.command} at {target.line}:{target.column}", robot_slots)
                return
        if refusal:
            self._issue(IssueKind.UNSUPPORTED, target.line, target.column, target.command, refusal)
            self._forget(f"the {target.command} at {target.line}:{target.column}", robot_slots)
            return
        if self.program.dialect is Dialect.GCODE:
            self.offsets.fix_reference()  # the robot's frame: the program frame of the first robot target
        if polar is not None:
            robot_slots = self._polar_positions(target, robot_slots, polar)
            if robot_slots is None:
                return
        if target.kind is MotionKind.CANNED:
            self._canned(target, robot_slots)
            return
        self._previous_pq = previous_pq
        why = self._why_unresolved(target, robot_slots)
        free = self._start_window(target, robot_slots) if why else None
        if free is not None and target.kind in (MotionKind.RAPID, MotionKind.LINEAR) \
                and target.reference in _ABSOLUTE:
            self._add_target(target, robot_slots, free)
            return
        if why:
            kind = IssueKind.START if free is not None else IssueKind.UNRESOLVED
            if free is not None and self.unknown_why[min(free)] == _NOT_SET_YET:
                why += "; give --start " + ",".join(f"{self.binding.letters[i]}=..." for i in sorted(free))
            self._issue(kind, target.line, target.column, target.command, why)
            unstated = list(self.unstated)
            self._left_as_written(target, robot_slots)
            if free is not None:  # still unknown for the same reason: nothing stated them
                self.unstated = [u and v is None for u, v in zip(unstated, self.nominal)]
            return
        self._add_target(target, robot_slots)

    # --- polar coordinates (rewriter.pipeline.polar) -------------------------

    def _polar_words(self, target: Target) -> PolarWords | None:
        if self.program.dialect is not Dialect.GCODE:
            return None
        return polar_words(target, target.reference is Reference.RELATIVE)

    def _polar_placeholders(self, target: Target, slots: dict[int, Slot]) -> dict[int, Slot] | None:
        """X and Y stand for the polar words until their values are worked out; what LinuxCNC refuses is refused.

        interp_find.cc ``find_ends``: no X or Y beside polar words, no polar words with G53. A canned cycle
        reads them in G17 only (``convert_cycle_xy``), and the spline blocks' own checks apply as they are.
        """
        plane = [self.binding.index(a) for a in ("X", "Y")]
        letters = {s.axis.upper() for s in target.positions()}
        refusal = ""
        if letters & {"X", "Y"}:
            refusal = "LinuxCNC refuses X or Y words beside polar words (\"Cannot specify X or Y words with polar " \
                      "coordinate\")"
        elif target.reference is Reference.MACHINE:
            refusal = "LinuxCNC refuses polar words with G53 (\"Cannot use polar coordinates with G53\")"
        elif target.kind is MotionKind.CANNED and target.modal.plane != "XY":
            refusal = (f"LinuxCNC's canned cycles read polar words in the XY plane (G17) only; in "
                       f"{target.modal.plane} it would ignore them")
        elif None in plane:
            refusal = "polar words move X and Y, which are not both axes of the robot's signature"
        if refusal:
            self._issue(IssueKind.UNSUPPORTED, target.line, target.column, target.command, refusal)
            self._forget(f"the {target.command} at {target.line}:{target.column}")
            return None
        word = next(s for s in target.positions() if s.axis in (RADIUS, ANGLE))
        return {**slots, plane[0]: word, plane[1]: word}

    def _polar_positions(self, target: Target, slots: dict[int, Slot], polar: PolarWords) -> dict[int, Slot] | None:
        """The X and Y the polar words give, as slots whose values are positions (G90) or steps (G91).

        Their spans are the first polar word's; the planner writes the polar words, not these
        (Point.polar). A value that cannot be known (a word not evaluated, the current point unknown where
        the words need it, a point LinuxCNC refuses) is an unresolved value saying why.
        """
        ix, iy = self.binding.index("X"), self.binding.index("Y")
        word = next(s for s in (polar.radius, polar.angle) if s is not None)
        canned_steps = target.kind is MotionKind.CANNED and polar.relative
        try:
            if canned_steps:  # worked out per hole by _canned_steps; here only whether they can be
                self._polar_step(target, polar)
                ends = {ix: 0.0, iy: 0.0}
            else:
                ends = self._polar_step(target, polar)
        except ValueError as error:
            bad = next((s for s in (polar.radius, polar.angle) if s is not None and not s.resolved), None)
            if bad is not None:
                return {**slots, ix: bad, iy: bad}
            if str(error) in (AT_ORIGIN_G90, AT_ORIGIN_G91):  # not unknown: LinuxCNC stops on this line
                self._issue(IssueKind.UNSUPPORTED, target.line, target.column, target.command, str(error))
                self._forget(f"the {target.command} at {target.line}:{target.column}")
                return None
            value = UnresolvedValue(word.value.text, word.value.span, Unresolvable.POLAR, str(error))
            synthetic = Slot("X", word.role, value, None, word.word)
            return {**slots, ix: synthetic, iy: replace(synthetic, axis="Y")}
        frame = self._frame(target)
        out = dict(slots)
        for index, letter in ((ix, "X"), (iy, "Y")):
            value = ends[index]
            if not canned_steps:
                # G90: the program-frame position; G91: the step from the current point (both what X/Y say).
                value = value - frame[index] if not polar.relative else value - self.nominal[index]
            # The polar word's text and span: a Computed, so that a word added for the coordinate follows the
            # default style (plan._template), and the planner spells the polar words instead (Point.polar).
            out[index] = Slot(letter, word.role, Computed(word.value.text, word.value.span, float(value)), None,
                              word.word)
        return out

    def _polar_step(self, target: Target, polar: PolarWords) -> dict[int, float]:
        """Robot-frame X and Y where the polar words take the tool from the current point; ValueError if unknown."""
        ix, iy = self.binding.index("X"), self.binding.index("Y")
        values = []
        for slot in (polar.radius, polar.angle):
            if slot is not None and not slot.resolved:
                raise ValueError(f"{slot.word or slot.axis} is {slot.value.reason.value} {slot.value.text!r}")
            values.append(None if slot is None else float(slot.value.value))
        needs_current = polar.relative or values[0] is None or values[1] is None
        frame = self._frame(target)
        if isinstance(frame, str):
            raise ValueError(frame)
        x, y = 0.0, 0.0
        if needs_current:
            for index in (ix, iy):
                if self.nominal[index] is None:
                    what = ("G91 polar words step" if polar.relative else
                            "its distance comes" if values[0] is None else "its angle comes")
                    raise ValueError(f"{what} from the current point, where axis {self.binding.letters[index]} is "
                                     f"unknown ({self.unknown_why[index]})")
            x, y = self.nominal[ix] - frame[ix], self.nominal[iy] - frame[iy]
        ex, ey = polar_end(x, y, values[0], values[1], polar.relative)
        return {ix: ex + frame[ix], iy: ey + frame[iy]}

    def _frame_or_none(self, target: Target) -> np.ndarray | None:
        frame = self._frame(target)
        return None if isinstance(frame, str) or not np.any(frame) else frame

    def _canned(self, target: Target, slots: dict[int, Slot]) -> None:
        """G73, G81-G89 in G90: the hole (its plane position at the bottom) and the R level, as two points.

        What must land is the hole: the plane position at the bottom level,
        which is the point compensated. The controller then moves along the
        depth axis only, so the R level gets the depth axis's correction at
        the hole (the second point, whose only number is R). After the cycle
        the tool is at the hole, at R (G99) or back at the level it had
        before the block (G98, when that is above R). Bottom and R are sticky
        from block to block (LinuxCNC's canned-cycle rules).
        """
        where = f"the {target.command} at {target.line}:{target.column}"
        depth_letter = {"XY": "Z", "ZX": "Y", "YZ": "X"}[target.modal.plane]
        depth = self.binding.index(depth_letter)
        retract = next((s for s in target.slots if s.role is Role.RETRACT), None)
        refusal = self._canned_refusal(target, depth, retract)
        if refusal:
            self._issue(IssueKind.UNSUPPORTED, target.line, target.column, target.command, refusal)
            self._forget(where)
            self.cycle = {}
            return
        if target.modal.distance is not Reference.ABSOLUTE:
            self._canned_steps(target, slots, depth, retract)
            return
        before = self.nominal[depth] if depth is not None else None
        before_source = self.source[depth] if depth is not None else -1
        hole = dict(slots)
        sticky_base = None
        if depth is not None and depth not in slots:
            bottom, sticky_base = self.cycle["bottom"]
            self.nominal[depth], self.source[depth] = bottom, sticky_base
        why = self._why_unresolved(target, hole)
        if why:
            self._issue(IssueKind.UNRESOLVED, target.line, target.column, target.command, why)
            self._forget(where)
            self.cycle = {}
            return
        self._add_target(target, hole)
        hole_index = len(self.points) - 1
        if depth is None:
            return
        self.cycle["bottom"] = (self.nominal[depth], hole_index)
        r_level = self._r_level(target, retract, depth)
        r_base = self.cycle["r"][1] if retract is None else hole_index
        base = list(self.source)
        base[depth] = r_base
        nominal = np.array(self.nominal, dtype=float)
        nominal[depth] = r_level
        given = {depth: retract} if retract is not None else {}
        self.points.append(Point(nominal, tuple(base), target, given, units=target.modal.units,
                                 before=tuple(self.source), retract=depth, frame=self.points[hole_index].frame))
        self.cycle["r"] = (r_level, len(self.points) - 1)
        self._after_cycle(target, depth, (before, before_source), r_level, len(self.points) - 1)

    def _canned_steps(self, target: Target, slots: dict[int, Slot], depth: int, retract: Slot | None) -> None:
        """G73, G81-G89 in G91: L holes, each a step of the plane words from the one before.

        LinuxCNC's rules (canned cycles, G91): the R level is R above the
        level the tool has before the block, the bottom Z below R; both are
        worked out once and serve all L holes. Each hole is a pair of points,
        as in G90, marked with its repeat so that the planner can write the
        steps again, or write the holes out one block each where they need
        different corrections.
        """
        where = f"the {target.command} at {target.line}:{target.column}"
        plane = {i for i in slots if i != depth}
        why = self._why_unresolved(target, slots)
        if not why and self.nominal[depth] is None:
            why = f"the level before the cycle is unknown ({self.unknown_why[depth]}): its R is a step from it"
        if why:
            self._issue(IssueKind.UNRESOLVED, target.line, target.column, target.command, why)
            self._forget(where)
            self.cycle = {}
            return
        level, level_source = self.nominal[depth], self.source[depth]
        r_step = retract.value.value if retract is not None else self.cycle["r_step"]
        z_step = slots[depth].value.value if depth in slots else self.cycle["z_step"]
        repeats = _word_number(self.program, target, "L")
        if repeats is None and _has_word(self.program, target, "L"):
            self._issue(IssueKind.UNRESOLVED, target.line, target.column, target.command,
                        "its L (how many holes) is not a plain number, so where the holes are is not known")
            self._forget(where)
            self.cycle = {}
            return
        clear, repeats = level + r_step, max(int(repeats or 1), 1)
        given = {i: s for i, s in slots.items() if i in plane}
        polar = self._polar_words(target)
        for k in range(repeats):
            nominal = list(self.nominal)
            if polar is not None:  # each hole adds the @ and ^ again, from the hole before (convert_cycle_xy)
                try:
                    for index, value in self._polar_step(target, polar).items():
                        nominal[index] = value
                except ValueError as error:  # a hole that steps onto the origin: LinuxCNC stops there
                    self._issue(IssueKind.UNSUPPORTED, target.line, target.column, target.command,
                                f"hole {k + 1} of {repeats}: {error}")
                    self._forget(where)
                    self.cycle = {}
                    return
            else:
                for index, slot in given.items():
                    nominal[index] += slot.value.value
            nominal[depth] = clear + z_step
            self.points.append(Point(np.array(nominal, dtype=float), tuple(self.source), target,
                                     {**given, **({depth: slots[depth]} if depth in slots else {})},
                                     relative=True, units=target.modal.units, start=np.array(self.nominal, float),
                                     before=tuple(self.source), repeat=(k, repeats), polar=polar,
                                     frame=self._frame_or_none(target) if polar is not None else None))
            hole = len(self.points) - 1
            self._set(range(len(nominal)), nominal, hole)
            nominal[depth] = clear
            self.points.append(Point(np.array(nominal, dtype=float), tuple(self.source), target,
                                     {depth: retract} if retract is not None else {}, relative=True,
                                     units=target.modal.units, before=tuple(self.source), retract=depth,
                                     repeat=(k, repeats)))
            self._after_cycle(target, depth, (level, level_source), clear, len(self.points) - 1)
        self.cycle = {"r_step": r_step, "z_step": z_step}  # sticky as numbers: steps in the next G91 block

    def _canned_refusal(self, target: Target, depth: int | None, retract: Slot | None) -> str:
        if target.command.upper() == "G76":
            return "G76 threading cycles are not compensated yet; expand them into G33/G1 moves"
        relative = target.modal.distance is not Reference.ABSOLUTE
        if relative and depth is None:
            return "a canned cycle in G91 whose depth axis is not the robot's is not compensated; write it in G90"
        if depth is None:
            return ""
        # Sticky R and bottom: levels from a G90 block, steps from a G91 one (each mode reads its own).
        r_key, z_key, r_name, z_name, before = (("r_step", "z_step", "an R step", "a Z step", "a G91 block before")
                                                if relative else
                                                ("r", "bottom", "an R level", "a bottom level", "the block before"))
        qualifier = " in G91" if relative else ""
        if retract is None and r_key not in self.cycle:
            return f"a canned cycle{qualifier} without {r_name} (and none from {before})"
        if depth not in self._robot_slots(target) and z_key not in self.cycle:
            return f"a canned cycle{qualifier} without {z_name} (and none from {before})"
        if retract is not None and not retract.resolved:
            return f"R is {retract.value.reason.value} {retract.value.text!r}"
        return ""

    def _r_level(self, target: Target, retract: Slot | None, depth: int) -> float:
        """The R level in the robot's frame (sticky from the block before when the block has none)."""
        if retract is None:
            return self.cycle["r"][0]
        frame = self._frame(target)
        return retract.value.value + (0.0 if isinstance(frame, str) else frame[depth])

    def _after_cycle(self, target: Target, depth: int, before: tuple[float | None, int], r_level: float,
                     retract: int) -> None:
        """Where the tool is after the cycle along the depth axis: R (G99), or back where it was (G98).

        From at or below R both are R, G98/G99 set or not: LinuxCNC first raises the tool to R and takes
        that as the level to go back to (interp_cycles.cc ``convert_cycle_xy``: ``if (old_cc < r) old_cc = r``).
        """
        mode = target.modal.retract
        level, source = before
        if mode == "G99" or (level is not None and level <= r_level):
            self._set([depth], [r_level if i == depth else None for i in range(len(self.nominal))], retract)
        elif mode == "G98" and level is not None:
            self.nominal[depth], self.source[depth] = level, source  # the level before the block
        else:
            self._unstate(f"the {target.command} at {target.line}:{target.column}, whose retract level depends "
                          "on G98/G99, which the program has not set", [depth])

    def _start_window(self, target: Target, slots: dict[int, Slot]) -> frozenset[int] | None:
        """The unstated coordinates, when they alone make the target's position unknown; else None."""
        unstated = frozenset(i for i, v in enumerate(self.nominal) if v is None and self.unstated[i])
        if not unstated or self._why_unresolved(target, slots, assume=unstated):
            return None
        return unstated

    def _apply_start(self, target: Target) -> None:
        """``--start``: the machine's position before the first target, in that target's words and units."""
        self.start_pending = False
        values = {}
        for letter, value in self.options.start:
            index = self.binding.index(letter)
            if index is not None:
                values[index] = value
        self._add_defined(set(values), values)

    def _follow_units(self, units: str) -> None:
        """G20/G21 leave the machine where it is: carried lengths are re-expressed in the new units.

        Without this, a word a later line lacks would be taken at its old
        number in the new units (Z0.45 in inches read as 0.45 mm), and the
        rewrite would add that word at the wrong height.
        """
        if units == self.units:
            return
        factor = PROGRAM_LENGTH_SCALE[self.units] / PROGRAM_LENGTH_SCALE[units]
        for carried in [self.nominal] + ([self.origin[0]] if self.origin is not None else []):
            for i, angle in enumerate(self.binding.revolute):
                if not angle and carried[i] is not None:
                    carried[i] *= factor
        self.cycle = {}  # a canned cycle's sticky levels are not carried across a units switch
        self.units = units
        # The commanded (compensated) position is re-expressed too: a point that scales its base.
        lengths = [i for i, (angle, v) in enumerate(zip(self.binding.revolute, self.nominal))
                   if not angle and v is not None]
        if lengths:
            scale = np.ones(len(self.nominal))
            scale[lengths] = factor
            held = np.array([0.0 if v is None else v for v in self.nominal], dtype=float)
            self.points.append(Point(held, tuple(self.source), rescale=scale))
            for i in lengths:
                self.source[i] = len(self.points) - 1

    def _in_contour(self, target: Target, slots: dict[int, Slot]) -> Target | None:
        """A lathe cycle's line (a rapid to its start point) or a line of its contour (a straight or circular
        segment the tool finishes on), as the target to compensate; None when refused (rewriter.pipeline.lathe)."""
        contour = self.contour
        assert contour is not None
        if target.kind is MotionKind.LATHE_CYCLE and target.line == contour.line:  # the cycle's own line
            contour.refused = cycle_refusal(target, self.binding)
            if contour.refused:
                self._issue(IssueKind.UNSUPPORTED, target.line, target.column, target.command, contour.refused)
                self._forget(contour.where, self._lathe_axes())
                return None
            return replace(target, kind=MotionKind.RAPID) if slots else None
        why = contour_refusal(target, self.binding, contour)
        if why:
            self._issue(IssueKind.UNSUPPORTED, target.line, target.column, target.command, why)
            self._forget(f"the {target.command} at {target.line}:{target.column}", slots or self._lathe_axes())
            return None
        # The cycle cuts a G0 of its contour as it cuts a G1: a segment whose path counts.
        return replace(target, kind=MotionKind.LINEAR) if target.kind is MotionKind.RAPID else target

    def _lathe_axes(self) -> dict[int, None]:
        return {i: None for i in (self.binding.index("X"), self.binding.index("Z")) if i is not None}

    def _on_profile(self, event: Event) -> None:
        """A lathe cycle's contour starts, or has been read: the cycle ends where its passes do."""
        if event.text == "start":
            self.contour = Cycle(event.command, event.line, event.column)
            return
        contour, self.contour = self.contour, None
        assert contour is not None
        self._forget(f"{contour.where}, whose passes end where the controller's geometry puts them",
                     self._lathe_axes())

    def _refusal(self, target: Target) -> str:
        """Why the rewriter will not compensate this kind of motion, or ''."""
        if target.kind in _UNSUPPORTED:
            return _UNSUPPORTED[target.kind]
        if target.kind not in _COMPENSATED:
            return f"{target.kind.value} motions are not compensated"
        if target.kind in ARC_KINDS and not self._arc_in_robot_plane(target):
            return (f"the arc's plane {target.modal.plane} is not the robot's: an arc whose plane has an "
                    "axis outside the signature cannot be compensated")
        if target.kind is MotionKind.SPLINE:
            return self._spline_refusal(target)
        return ""

    def _spline_refusal(self, target: Target) -> str:
        """What LinuxCNC itself refuses in a spline block, or what the rewriter cannot follow ('' if neither).

        From interp_convert.cc (convert_spline, convert_nurbs) and g-code.adoc G5, G5.1, G5.2: splines are
        in the XY plane (G17) and move X and Y only; G5 needs P and Q, and I J both or neither; G5.1 needs
        I or J; every G5.2 control point needs a positive weight P.
        """
        code = target.command.upper()
        words = {s.axis.upper(): s for s in target.slots}
        if target.modal.plane != "XY":
            return f"{code} needs the XY plane (G17); LinuxCNC refuses it in the {target.modal.plane} plane"
        others = [s.word or s.axis for s in target.positions() if s.axis.upper() not in ("X", "Y")]
        if others:
            return f"{code} moves X and Y only; LinuxCNC refuses the {others[0]} word on it"
        if any(self.binding.index(a) is None for a in ("X", "Y")):
            return f"{code} moves X and Y, which are not both axes of the robot's signature"
        if code == "G5":
            if "P" not in words or "Q" not in words:
                return "G5 needs both P and Q (the second control point, from the end)"
            if ("I" in words) != ("J" in words):
                return "G5 needs both I and J, or neither (then it mirrors the previous G5's P Q)"
        if code == "G5.1" and "I" not in words and "J" not in words:
            return "G5.1 needs I or J (its control point, from the start)"
        if code == "G5.2":
            weight = words.get("P")
            if weight is None or (weight.resolved and weight.value.value <= 0):
                return ("every control point of a G5.2 NURBS block needs a positive weight P "
                        "(LinuxCNC: 'Must specify positive weight P for every Control Point')")
            if target.reference is not Reference.ABSOLUTE:
                return ("a G5.2 NURBS block in G91: LinuxCNC measures every control point from where the "
                        "block starts, not from the one before; write the block in G90")
        return ""

    def _left_as_written(self, target: Target, slots: dict[int, Slot]) -> None:
        """An unresolved target runs as written: its absolute literals still define their axes."""
        frame = self._frame(target)
        absolute = target.reference in _ABSOLUTE and not isinstance(frame, str)
        defined = {i: s.value.value + frame[i] for i, s in slots.items()
                   if absolute and i >= 0 and isinstance(s.value, (NumberLiteral, Computed))}
        unknown = {i: s for i, s in slots.items() if i not in defined}
        moved = self._moved_as_written(target, unknown)
        unknown = {i: s for i, s in unknown.items() if i not in moved}
        if unknown:
            self._forget(f"the unresolved {target.command} at {target.line}:{target.column}", unknown)
        if defined:
            self._add_defined(set(defined), defined)
        if moved:
            self._shift(moved)

    def _moved_as_written(self, target: Target, slots: dict[int, Slot]) -> dict[int, float]:
        """G-code G91 words of a move left as written: it moves by them, from where the machine was."""
        if self.program.dialect is not Dialect.GCODE or target.reference is not Reference.RELATIVE:
            return {}
        return {i: s.value.value for i, s in slots.items()
                if i >= 0 and self.nominal[i] is not None and isinstance(s.value, (NumberLiteral, Computed))}

    def _shift(self, moved: dict[int, float]) -> None:
        """The machine moved by ``moved`` as written: nominal and commanded both move by it."""
        shift = np.zeros(len(self.nominal))
        for i, delta in moved.items():
            shift[i] = delta
            self.nominal[i] += delta
        held = np.array([0.0 if v is None else v for v in self.nominal], dtype=float)
        self.points.append(Point(held, tuple(self.source), shift=shift))
        for i in moved:
            self.source[i] = len(self.points) - 1

    def _robot_slots(self, target: Target) -> dict[int, Slot]:
        """Position slots on robot axes, by model coordinate; queries are not targets."""
        slots: dict[int, Slot] = {}
        for slot in target.positions():
            if isinstance(slot.value, UnresolvedValue) and slot.value.reason is Unresolvable.QUERY:
                continue
            index = self.binding.index(slot.axis)
            if index is not None:
                slots[index] = slot
            elif isinstance(slot.value, UnresolvedValue) and slot.value.reason in (
                Unresolvable.AXIS_VARIABLE,
                Unresolvable.TEMPLATE,
            ):
                slots[-1 - len(slots)] = slot  # could be any axis, the robot's included
        return slots

    def _why_unresolved(self, target: Target, slots: dict[int, Slot], assume: frozenset[int] = frozenset()) -> str:
        """Why a compensable target's absolute position is unknown, or ''.

        Coordinates in ``assume`` count as known (to ask whether they alone
        make it unknown).
        """
        geometry = [t for t in target.slots if t.role in (Role.CENTRE, Role.RADIUS, Role.TURNS, Role.START_CONTROL,
                                                          Role.END_CONTROL, Role.WEIGHT)]
        for slot in [*slots.values(), *geometry]:
            if isinstance(slot.value, UnresolvedValue):
                detail = f" ({slot.value.detail})" if slot.value.detail else ""
                return f"{slot.word or slot.axis} is {slot.value.reason.value} {slot.value.text!r}{detail}"
        frame = self._frame_reason(target)
        if frame:
            return frame
        if target.kind in ARC_KINDS or target.kind is MotionKind.SPLINE:
            unknown = [i for i, v in enumerate(self.nominal) if v is None and i not in assume]
            if unknown:
                what = "arc" if target.kind in ARC_KINDS else "spline"
                needs = "its centre is unknown" if target.kind in ARC_KINDS else "its control points are unknown"
                return (f"the {what} starts where axis {self.binding.letters[unknown[0]]} is unknown "
                        f"({self.unknown_why[unknown[0]]}), so {needs}")
        if target.kind is MotionKind.CIRCLE and self.origin is None:
            return "CR without a VM before it: the start of the vector sequence is unknown"
        if target.reference is Reference.SEQUENCE and self.origin is None:
            return "VP without a VM before it: the start of the vector sequence is unknown"
        base_nominal = self.origin[0] if target.reference is Reference.SEQUENCE else self.nominal
        for index, letter in enumerate(self.binding.letters):
            relative = target.reference not in _ABSOLUTE
            needed = (index in slots and relative) or index not in slots
            value = base_nominal[index] if index in slots else self.nominal[index]
            if needed and value is None and index not in assume:
                return f"the position of axis {letter} is unknown ({self.unknown_why[index]})"
        return ""

    def _frame(self, target: Target) -> np.ndarray | str:
        """robot - program for the target's numbers, in program units, or why it is unknown."""
        if self.program.dialect is not Dialect.GCODE:
            return np.zeros(len(self.nominal))
        machine = target.reference is Reference.MACHINE
        levels = self.offsets.machine_frame() if machine else self.offsets.frame()
        robot = [i for i, letter in enumerate(self.binding.letters) if letter is not None]
        unknown = [i for i in robot if not levels[i].known]
        if unknown:
            registers = sorted({name for i in unknown for name, _ in levels[i].unknown})
            rotated = [self.offsets.rotated[r.removesuffix(" rotated")] for r in registers
                       if r.removesuffix(" rotated") in self.offsets.rotated]
            g92 = ", G92" if "G92" in registers else ""  # the G92 offset is part of the frame: named when unknown
            what = "machine coordinates (G53)" if machine else f"this frame ({self.offsets.current}{g92})"
            why = rotated[0] if rotated else "; ".join(_register_text(r) for r in registers)
            return (f"the offset between {what} and the robot's frame (the program's at its first robot "
                    f"target) is unknown ({why}); set it in the program with G10 L2, or give the origins "
                    "in the signature's [gcode.work_offsets] table")
        scale = self.binding.si_scale(self.units)
        return np.array([level.constant for level in levels]) / scale

    def _frame_reason(self, target: Target) -> str:
        frame = self._frame(target)
        return frame if isinstance(frame, str) else ""

    def _add_target(self, target: Target, slots: dict[int, Slot], free: frozenset[int] = frozenset()) -> None:
        free = free - set(slots)
        sequence = target.reference is Reference.SEQUENCE
        relative = target.reference not in _ABSOLUTE
        base_nominal, base_source = (self.origin if sequence else (self.nominal, self.source))
        frame = self._frame(target)  # known: checked by _why_unresolved
        nominal = list(self.nominal)
        base = list(self.source)
        for index, slot in slots.items():
            value = slot.value.value  # resolved: checked by _why_unresolved
            nominal[index] = base_nominal[index] + value if relative else value + frame[index]
            base[index] = base_source[index]
        arc = None
        if target.kind is MotionKind.CIRCLE:
            arc, nominal = self._circle(target, np.array(self.nominal, dtype=float))
        elif target.kind in ARC_KINDS:  # _why_unresolved made sure the start is known
            arc = self._arc_words(target, np.array(self.nominal, dtype=float), np.array(nominal, dtype=float),
                                  frame)
            if arc is None:
                return
        spline = None
        if target.kind is MotionKind.SPLINE:  # _why_unresolved made sure the start is known
            spline = self._spline_words(target, np.array(self.nominal, dtype=float), np.array(nominal, dtype=float))
            if spline is None:
                return
        start = None if any(v is None for v in self.nominal) else np.array(self.nominal, dtype=float)
        origin = tuple(self.origin[1]) if self.origin is not None and target.kind is MotionKind.CIRCLE else None
        held = np.array([0.0 if v is None else v for v in nominal], dtype=float)  # free coordinates: 0
        self.points.append(Point(held, tuple(base), target, dict(slots),
                                 relative=relative, units=target.modal.units, arc=arc, start=start,
                                 origin=origin, before=tuple(self.source), free=free,
                                 free_why=self.unknown_why[min(free)] if free else "",
                                 frame=frame if np.any(frame) else None, spline=spline,
                                 polar=self._polar_words(target), carried=self._carried(target),
                                 contour=self.contour.where if self.contour is not None else ""))
        # A free coordinate stays unstated, and where it was set (if ever) stays its base.
        self._set([i for i in range(len(nominal)) if i not in free], nominal, len(self.points) - 1)

    def _carried(self, target: Target) -> dict[int, Computed]:
        return {index: value for letter, value in target.carried
                if (index := self.binding.index(letter)) is not None} if target.carried else {}

    def _spline_words(self, target: Target, start: np.ndarray, end: np.ndarray) -> SplineWords | None:
        """The spline's control points, absolute (interp_convert.cc convert_spline: I J from the start,
        P Q from the end, a missing I J the negated P Q of the G5 before), or None after an issue."""
        code = target.command.upper()
        plane = (self.binding.index("X"), self.binding.index("Y"))
        words = {s.axis.upper(): s for s in target.slots if s.role is not Role.POSITION}
        p0, p1 = start[list(plane)], end[list(plane)]

        def offset(first: str, second: str) -> np.ndarray:
            return np.array([words[w].value.value if w in words else 0.0 for w in (first, second)])

        if code == "G5.2":
            return SplineWords(code, plane, (), words, weight=float(words["P"].value.value))
        implicit = code == "G5" and "I" not in words
        if implicit and self._previous_pq is None:
            self._issue(IssueKind.UNSUPPORTED, target.line, target.column, target.command,
                        "G5 without I and J takes its first control point from the P Q of the G5 before it, "
                        "and the move before this one is not a G5; give I and J")
            self._forget(f"the {target.command} at {target.line}:{target.column}")
            return None
        first = p0 - self._previous_pq if implicit else p0 + offset("I", "J")
        if code == "G5.1":
            return SplineWords(code, plane, (first,), words)
        pq = offset("P", "Q")
        self.spline_pq = pq
        return SplineWords(code, plane, (first, p1 + pq), words, implicit)

    def _arc_in_robot_plane(self, target: Target) -> bool:
        if target.kind is MotionKind.CIRCLE:
            axes = target.modal.motion_axes[:2]
            return len(axes) == 2 and all(self.binding.index(a) is not None for a in axes)
        letters = PLANE_AXES.get(target.modal.plane)
        return letters is not None and all(self.binding.index(a) is not None for a in letters)

    def _circle(self, target: Target, start: np.ndarray) -> tuple[ArcWords, list[float]]:
        """A Galil ``CR r,θ0,Δθ`` in the VM plane: its centre and end point in counts.

        θ0 is the start's angle seen from the centre, from the plane's first
        axis, counterclockwise positive; Δθ the signed sweep, in degrees
        (DMC-4103 command reference, CR).
        """
        roles = {s.role: s.value.value for s in target.slots}
        radius, theta0 = roles[Role.RADIUS], np.radians(roles[Role.START_ANGLE])
        sweep = np.radians(roles[Role.SWEEP])
        axes = target.modal.motion_axes[:2]
        plane = (self.binding.index(axes[0]), self.binding.index(axes[1]))
        centre = start[list(plane)] - radius * np.array([np.cos(theta0), np.sin(theta0)])
        end = list(start)
        for k, index in enumerate(plane):
            end[index] = centre[k] + radius * (np.cos, np.sin)[k](theta0 + sweep)
        words = ArcWords(plane, (axes[0], axes[1]), centre, sweep < 0, 1, {}, None, False, float(sweep))
        return words, end

    def _arc_words(self, target: Target, start: np.ndarray, end: np.ndarray, frame: np.ndarray) -> ArcWords | None:
        """The arc's absolute geometry (G90.1/G91.1 centres, R form, P turns), or None after an issue."""
        from rewriter.robot.path import centre_from_radius, radius_mismatches

        letters = PLANE_AXES[target.modal.plane]
        plane = (self.binding.index(letters[0]), self.binding.index(letters[1]))
        absolute = target.modal.arc_distance is Reference.ABSOLUTE
        words = {s.axis.upper(): s for s in target.slots}
        centre_slots = {k: words[w] for w, a in CENTRE_AXIS.items() if w in words
                        for k, letter in enumerate(letters) if letter == a}
        turns = int(words["P"].value.value) if "P" in words else 1
        clockwise = target.kind is MotionKind.ARC_CW
        radius = words.get("R")
        p0, p1 = start[list(plane)], end[list(plane)]
        try:
            if radius is None and not centre_slots:
                raise ValueError(f"an arc in the {target.modal.plane} plane needs its centre words or R; "
                                 "a controller refuses it without")
            if radius is not None:
                centre = centre_from_radius(p0, p1, radius.value.value, clockwise,
                                            RADIUS_SHORTFALL.get(target.modal.units, 0.0))
            else:
                offsets = np.array([centre_slots[k].value.value if k in centre_slots else 0.0 for k in (0, 1)])
                centre = offsets + frame[list(plane)] if absolute else p0 + offsets
            if arc_radii_refused(p0[None], p1[None], centre[None], [target.modal.units])[0]:
                mismatch = float(radius_mismatches(p0[None], p1[None], centre[None])[0])
                raise ValueError(f"the arc's start and end radii differ by {mismatch:.6g}, more than LinuxCNC "
                                 "accepts (0.1% of the radius, and at most 2.83 mm or 0.283 in): check its centre "
                                 "words")
        except ValueError as error:
            self._issue(IssueKind.UNSUPPORTED, target.line, target.column, target.command, str(error))
            self._forget(f"the {target.command} at {target.line}:{target.column}")
            return None
        return ArcWords(plane, letters, centre, clockwise, max(turns, 1), centre_slots, radius, absolute)

    def _machine_move(self, target: Target, slots: dict[int, Slot], why: str) -> None:
        """G53 and G38.x: moves to where the machine finds its own place, not to a program target.

        Like homing, it is the machine going to a place of its own (a tool
        change height, a park position, a probed surface): left as written,
        and its axes are unstated until the program states them again.
        """
        where = f"the {target.command} at {target.line}:{target.column}"
        self._issue(IssueKind.START, target.line, target.column, target.command,
                    f"{why}; its axes are unknown until the program states them again")
        self._unstate(where, [i for i in slots if i >= 0])
        if any(i < 0 for i in slots):
            self._forget(where)

    def _set_offsets(self, target: Target, slots: dict[int, Slot]) -> None:
        """G92, G52, G10 L2, G10 L20: the registers change; positions (robot frame) do not.

        G92 and G10 L20 name where the machine *is*: after a rewrite it is at
        the compensated point, so their numbers must follow the same
        correction (a :class:`Point` with ``rebase``), or every later target
        would shift by it.
        """
        command = target.command.upper()
        where = f"{target.command} at {target.line}:{target.column}"
        scale = self.binding.si_scale(self.units)
        frame = self._frame(target)
        values = {i: s.value.value for i, s in slots.items()
                  if i >= 0 and isinstance(s.value, (NumberLiteral, Computed))}
        system = system_of(_word_number(self.program, target, "P"), self.offsets.current)
        if system is None or len(values) < len(slots):  # a computed word, an axis variable, a P beyond P9
            for index in (range(len(self.nominal)) if any(i < 0 for i in slots) else slots):
                if command in ("G92", "G52"):
                    self.offsets.set_axis_offset(index, None, 0.0, where)
                else:
                    self.offsets.forget_system(system or self.offsets.current, index, where)
        here: dict[int, float | None] = {}  # the program position of each given axis, SI
        for index, value in values.items():
            robot = self.nominal[index]
            known = robot is not None and not isinstance(frame, str)
            here[index] = (robot - frame[index]) * scale[index] if known else None
            if command == "G92":
                self.offsets.set_axis_offset(index, here[index], value * scale[index], where)
            elif command == "G52":
                self.offsets.set_local_offset(index, value * scale[index])
            elif command == "G10 L2" and system is not None:
                self.offsets.set_system(system, index, value * scale[index])
            elif command == "G10 L20" and system is not None:
                self.offsets.set_system_here(system, index, here[index], value * scale[index], where)
        rotation = _word_number(self.program, target, "R")
        if command == "G10 L2" and system is not None and rotation:
            self.offsets.rotate(system, f"{where} rotates {system} by {rotation:g}°, which is not followed yet")
        moves_frame = command in ("G92", "G52") or (command.startswith("G10") and system == self.offsets.current)
        if self.offsets.reference is None:
            self._before_the_first_target(command, values, moves_frame, where)
        elif command in ("G92", "G10 L20"):
            self._rebase(target, {i: slots[i] for i in values if here[i] is not None})

    def _before_the_first_target(self, command: str, values: dict[int, float], moves_frame: bool,
                                 where: str) -> None:
        """Offsets set before the first robot target only choose the robot's frame (the first target's).

        G92 (and G10 L20 on the system in force) give the current point its
        coordinates; a change of the frame in force otherwise changes what
        the current point's coordinates are, so a coordinate the program had
        stated is unstated again.
        """
        if command in ("G92", "G10 L20") and moves_frame:
            self._add_defined(set(values), values)
        elif moves_frame:
            self._unstate(f"{where}")

    def _rebase(self, target: Target, given: dict[int, Slot]) -> None:
        """A G92 / G10 L20 after robot moves: a point whose numbers follow the machine's correction."""
        if not given:
            return
        nominal = np.array([0.0 if v is None else v for v in self.nominal], dtype=float)
        unknown = frozenset(i for i, v in enumerate(self.nominal) if v is None)
        self.points.append(Point(nominal, tuple(self.source), target, dict(given), units=target.modal.units,
                                 before=tuple(self.source), rebase=True, free=unknown))

    def _unstate(self, why: str, indices: Iterable[int] | None = None) -> None:
        """Nothing could know where these robot coordinates are now, as at the start.

        By default the robot coordinates that were known: one still unstated keeps its reason.
        """
        known = (i for i, letter in enumerate(self.binding.letters) if letter is not None and self.nominal[i] is not None)
        for index in known if indices is None else indices:
            self.nominal[index] = None
            self.unknown_why[index] = f"after {why}"
            self.unstated[index] = True

    def _on_define(self, target: Target, slots: dict[int, Slot]) -> None:
        """Galil DP sets the counter; G-code G92/G52/G10 move the program's frame."""
        if self.program.dialect is Dialect.GCODE:
            self._set_offsets(target, slots)
            return
        if target.command.upper() == "DE":
            return  # DE defines the auxiliary encoder; the commanded position is unchanged
        defined = {}
        for index, slot in slots.items():
            if isinstance(slot.value, NumberLiteral) and index >= 0:
                defined[index] = slot.value.value
            else:
                self._forget(f"the DP at {target.line}:{target.column}", {index: slot})
        self._add_defined(set(defined), defined)

    def _add_defined(self, indices: set[int], values: dict[int, float] | None = None) -> None:
        values = values or {}
        nominal = [values.get(i, 0.0) if i in indices else v for i, v in enumerate(self.nominal)]
        known = [0.0 if v is None else v for v in nominal]
        self.points.append(Point(np.array(known, dtype=float), tuple(self.source), defines=frozenset(indices)))
        self._set(indices, nominal, len(self.points) - 1)

    def _set(self, indices: object, nominal: list[float | None], point: int) -> None:
        for index in indices:
            self.nominal[index] = nominal[index]
            self.source[index] = point
            self.unstated[index] = self.unstated[index] and nominal[index] is None

    # --- events ------------------------------------------------------------

    def on_event(self, event: Event) -> None:
        command = event.command.upper()
        if event.kind is EventKind.PROFILE:
            self._on_profile(event)
        elif event.kind is EventKind.UNPARSED:
            self._forget(f"the line at {event.line}:{event.column}, which the rewriter could not read")
        elif event.kind in _BARRIERS:
            self._forget(f"{event.kind.value} {event.command} at {event.line}:{event.column}")
        elif event.kind is EventKind.HOME and self.program.dialect is Dialect.GCODE and command not in HOMING:
            # Marlin's G29 and the like, Prusa's mesh levelling, a Klipper macro (the reader says which): the
            # machine goes where the program does not say.
            self._unstate(f"{command} at {event.line}:{event.column}, with which the machine may move on its own")
        elif event.kind is EventKind.FRAME and command in KLIPPER_FRAME_COMMANDS:
            self._forget(f"{command} at {event.line}:{event.column}, which the rewriter does not follow")
        elif event.kind is EventKind.HOME and self.program.dialect is Dialect.GCODE:
            robot = {i for i, letter in enumerate(self.binding.letters) if letter is not None}
            # Marlin's G28 X Y homes those axes; flags that name none of the robot's (Prusa's G28 W, "without
            # mesh levelling"; Marlin's O, R, L) home them all, as G28 alone does.
            robot = {i for i in robot if self.binding.letters[i].upper() in event.text} or robot
            self._home(command, robot, event.line, event.column)
        elif event.kind is EventKind.FRAME and (command in FOREIGN_FRAME_CODES or command in FOREIGN_FRAME_ENDS):
            self._foreign_frame(event)
        elif event.kind is EventKind.HOME:
            axes = self._mask(event)
            if command in _HOME_ZERO:
                self._add_defined(axes)
            else:
                self._forget(f"{command} at {event.line}:{event.column}", {i: None for i in axes})
        elif event.kind is EventKind.MODE and command == "VM":
            self.origin = (list(self.nominal), list(self.source))
        elif event.kind is EventKind.FRAME and command in TOOL_LENGTH_CODES:
            if self.offsets.reference is not None:  # the robot's frame is fixed: a tool length set now shifts Z
                self.tool_changes.append((event.line, event.column, event.command, len(self.points)))
        elif event.kind is EventKind.FRAME and command in ("G92.1", "G92.2", "G92.3"):
            self.offsets.clear_axis_offsets(command)
            if self.offsets.reference is None:
                self._unstate(f"{command} at {event.line}:{event.column}")

    def _foreign_frame(self, event: Event) -> None:
        """Another controller's G68, G16, G51 (or the code that ends it): the words under it are not followed."""
        command = event.command.upper()
        if command in FOREIGN_FRAME_CODES:
            self.foreign = (command, event.line, event.column)
        elif self.foreign is not None and command == FOREIGN_FRAME_CODES[self.foreign[0]][1]:
            code, line, column = self.foreign
            self.foreign = None
            self._forget(f"the {code} at {line}:{column}, which the rewriter does not follow")

    def _home_via(self, target: Target, slots: dict[int, Slot]) -> None:
        """G28/G30 with axis words: those axes pass a point on their way home, then are where home is.

        LinuxCNC goes through the point and then to the stored position;
        Marlin homes the named axes and ignores the values. Either way the
        words are not a landing to compensate, and the axes end at home.
        """
        axes = {i for i in slots if i >= 0}
        if len(axes) < len(slots):  # an axis variable: any axis may be homed
            axes = {i for i, letter in enumerate(self.binding.letters) if letter is not None}
        if not axes:
            return
        self._issue(IssueKind.NOTE, target.line, target.column, target.command,
                    "its axis words are a point on the way home, not a target: left as written")
        self._home(target.command.upper(), axes, target.line, target.column)

    def _home(self, command: str, axes: set[int], line: int, column: int) -> None:
        """G28/G30/$H: the axes are at the signature's home position, or unstated without one."""
        table_name = "g30" if command == "G30" else "home"
        table = self.options.g30 if command == "G30" else self.options.home
        scale = self.binding.si_scale(self.units)
        known = {i: table[i] / scale[i] for i in axes if i in table}
        if known:
            self._add_defined(set(known), known)
        self._unstate(f"{command} at {line}:{column}; the signature's [gcode.{table_name}] table does not give "
                      "where it leaves this axis", axes - set(known))

    def _mask(self, event: Event) -> set[int]:
        """Robot coordinates named by a Galil axis mask (none named: all axes)."""
        text = event.text.strip()
        mask = re.sub(r"^[A-Za-z]{2}\s*", "", text).split(";")[0].strip().upper()
        robot = [i for i, letter in enumerate(self.binding.letters) if letter is not None]
        if not mask:
            return set(robot)
        letters = {GALIL_ALIASES.get(ch, ch) for ch in mask}
        return {i for i in robot if self.binding.letters[i] in letters}

    def _forget(self, why: str, slots: dict[int, object] | None = None) -> None:
        """Mark the coordinates of ``slots`` (all robot coordinates by default) as unknown.

        A slot with a negative key is an axis variable or template: it may
        have moved any axis, so everything is forgotten.
        """
        if slots is None or any(index < 0 for index in slots):
            indices: object = range(len(self.nominal))
        else:
            indices = slots
        for index in indices:
            if self.binding.letters[index] is not None:
                self.nominal[index] = None
                self.unknown_why[index] = f"after {why}"
                self.unstated[index] = False

    def _issue(self, kind: IssueKind, line: int, column: int, command: str, message: str) -> None:
        self.issues.append(Issue(kind, line, column, command, message))


def _diameter_refusal(target: Target) -> str:
    """What of a G-code target under G7 (lathe diameter mode) is not followed, or ''.

    The reader gives an X word's value as the radius LinuxCNC takes and the
    planner writes X back doubled (rewriter.pipeline.plan); I K and R stay
    radii, as in LinuxCNC. Canned cycles (whose R and Q LinuxCNC treats apart),
    polar words, splines, offsets set by G92/G10/G52 and computed X words are
    not followed in diameter mode yet.
    """
    if target.kind is MotionKind.CANNED:
        what = "a canned cycle"
    elif target.kind is MotionKind.SPLINE or any(s.axis in ("@", "^") for s in target.slots):
        what = "a spline or polar move"
    elif target.kind in (MotionKind.DEFINE, MotionKind.OFFSET):
        what = f"an offset set by {target.command}"
    elif any(s.axis == "X" and s.role is Role.POSITION and not isinstance(s.value, NumberLiteral)
             for s in target.slots):
        what = "a computed X word"
    else:
        return ""
    return (f"{what} in lathe diameter mode (G7), in which X words are diameters, is not followed yet; program it "
            "in radius mode (G8)")


def _register_text(register: str) -> str:
    """What an unknown offset register is, for a message."""
    if register == "G92":
        return ("the G92 offset in force when the program starts (LinuxCNC keeps it between runs: "
                "clear it with G92.1 before the first move, or give it in the signature, "
                "[gcode.work_offsets.G92], zero on a machine that clears it at start-up)")
    if register in WORK_SYSTEMS:
        return f"the origin of {register}, which the program does not set"
    return f"{register}, set where the machine's position was unknown"


def _word_number(program: Program, target: Target, letter: str) -> float | None:
    """The plain number of a word that is not a slot (G10's P and R), read from the block outside comments."""
    text = program.source.text[target.span.start:target.span.end]
    text = re.sub(r"\([^)]*\)|;.*", "", text)
    match = re.search(rf"(?<![A-Za-z]){letter}\s*([-+]?(?:\d+\.?\d*|\.\d+))", text, re.IGNORECASE)
    return float(match.group(1)) if match else None


def _has_word(program: Program, target: Target, letter: str) -> bool:
    """Whether the block has a ``letter`` word, outside comments, whatever its value."""
    text = re.sub(r"\([^)]*\)|;.*", "", program.source.text[target.span.start:target.span.end])
    return re.search(rf"(?<![A-Za-z]){letter}", text, re.IGNORECASE) is not None


def moves_robot_implicitly(target: Target, binding: Binding) -> bool:
    """Arcs, lathe cycles, G28/G30 through a point and Galil CR move robot axes their words may not name: the
    plane's axes, or all of them (the streaming lane declines such lines where it does not follow them)."""
    if target.kind is MotionKind.CIRCLE:
        return any(binding.index(a) is not None for a in target.modal.motion_axes)
    if target.kind in (MotionKind.ARC_CW, MotionKind.ARC_CCW, MotionKind.LATHE_CYCLE):
        return any(binding.index(a) is not None for a in PLANE_AXES.get(target.modal.plane, ()))
    return target.kind is MotionKind.HOME_VIA


def track_program(program: Program, binding: Binding, options: TrackOptions | None = None) -> Track:
    """The :class:`Track` of a program under a binding."""
    if binding.space is not Space.COUNTS and program.dialect is Dialect.GALIL:
        raise ValueError("a Galil program is always bound in counts")
    if program.dialect is Dialect.GALIL:
        from rewriter.dialects.galil.track import GalilTracker  # Galil motion starts at BG

        return GalilTracker(program, binding, options).run()
    return Tracker(program, binding, options).run()
