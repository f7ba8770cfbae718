"""The dialect-neutral program model: motion targets with their literal spans.

A :class:`Program` is what the parsers give the rest of the pipeline; no
code downstream of ``rewriter.dialects`` looks at a lark tree. It is a flat
sequence, in file order (in execution order for a G-code program whose
O-words the evaluator follows, see :mod:`rewriter.dialects.gcode.flow`), of :class:`Target` (a statement that carries
positions) and :class:`Event` (a statement that changes what later
positions mean or where control goes: labels, jumps, homing, unit and frame
changes, unparsed lines). Numbers are literals first and values second
(LibCST's ``Integer.value: str``): each rewritable number keeps the exact
source text and byte span it came from, so an edit replaces exactly those
bytes and nothing else.

The same classes hold Galil DMC, G-code and QGC WPL mission items; the
dialect only decides the axis names (Galil ``A``..``H``; G-code ``X`` ``Y``
``Z`` ``A`` ``B`` ``C`` ``U`` ``V`` ``W`` ``E``; missions ``lat`` ``lon``
``alt``) and which :class:`MotionKind` and :class:`Reference` a command has.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Union

from rewriter.text.source import SourceText, Span


class Dialect(str, Enum):
    """The program languages the rewriter reads."""

    GALIL = "galil"
    GCODE = "gcode"
    MAVLINK = "mavlink"


@dataclass(frozen=True, slots=True)
class NumberLiteral:
    """A plain numeric literal: the exact source text, its span and its value.

    ``text`` includes a leading sign written directly before the digits (``-50``,
    ``+.5``), so a sign change is a change of this one span. For a G-code word
    with spaces inside the number (``X 1 0.5``) the text is as written and the
    value is what the controller reads.
    """

    text: str
    span: Span
    value: float


@dataclass(frozen=True, slots=True)
class Computed:
    """A G-code value the offline evaluator computed: the expression as written and its value.

    ``text`` is the word's value as written (``[2019*#3+#5]``, ``#1004``,
    ``-#<depth>``) and ``span`` its bytes. A rewrite keeps the expression
    and adds the correction to it (:mod:`rewriter.pipeline.plan`), so the program
    stays parametric. ``appendable`` is true when the text is one bracketed
    expression whose top level binds as tightly as ``+`` or tighter, so
    ``+d`` can go before its closing bracket; otherwise it is wrapped.
    """

    text: str
    span: Span
    value: float
    appendable: bool = False


class Unresolvable(str, Enum):
    """Why a slot's value cannot be known without running the program."""

    EXPRESSION = "expression"  # 1000+x, [#1+2], (strtX-accD)
    VARIABLE = "variable"  # Galil user variable or array element
    OPERAND = "operand"  # Galil _TPA, _RPA, TIME
    PARAMETER = "parameter"  # G-code #1, #<name>
    AXIS_VARIABLE = "axis variable"  # Galil ~a: the axis is a run-time choice
    STACK_VARIABLE = "stack variable"  # Galil ^a: a JS argument
    QUERY = "query"  # Galil ?: asks, does not command
    TEMPLATE = "template"  # ${AXIS}, {{A}}, \\ax\\: not DMC until expanded
    HEX = "hex literal"  # Galil $7fff: a literal, but not in counts-as-decimal form
    POLAR = "polar coordinate"  # LinuxCNC @radius ^angle
    OTHER = "other"


@dataclass(frozen=True, slots=True)
class UnresolvedValue:
    """A slot whose value is not a plain literal, with the reason."""

    text: str
    span: Span
    reason: Unresolvable
    detail: str = ""


Value = Union[NumberLiteral, Computed, UnresolvedValue]


class Role(str, Enum):
    """What a number in a motion statement is for."""

    POSITION = "position"  # an axis target, increment or defined position
    CENTRE = "centre"  # arc centre word (G-code I/J/K)
    RADIUS = "radius"  # G-code R on an arc, Galil CR radius (counts)
    START_ANGLE = "start angle"  # Galil CR theta0, degrees
    SWEEP = "sweep"  # Galil CR delta-theta, degrees
    TURNS = "turns"  # G-code P on G2/G3
    RETRACT = "retract"  # canned-cycle R level (follows the depth axis)
    # G5/G5.1 control points as offsets (g-code.adoc G5, G5.1): I J from the curve's start, P Q from its end.
    START_CONTROL = "control point from the start"
    END_CONTROL = "control point from the end"
    WEIGHT = "weight"  # G5.2 P: the control point's NURBS weight


@dataclass(frozen=True, slots=True)
class Slot:
    """One number of a motion statement.

    ``axis`` is the canonical axis (Galil ``X`` is stored as ``A``; G-code
    letters upper-cased); for a non-position role it is the word letter
    (``I``, ``R``) or the role's own name for Galil ``CR``. ``index`` is the
    slot's position in a Galil argument list (``PA ,,500`` puts ``C`` at 2), or
    ``None`` for G-code words and per-axis forms (``PAX=``). ``word`` is the
    word as written (``x``, ``PAX``, ``I``) for messages.
    """

    axis: str
    role: Role
    value: Value
    index: int | None = None
    word: str = ""

    @property
    def resolved(self) -> bool:
        """True when the value is known and the rewriter may edit it (a literal or a computed value)."""
        return isinstance(self.value, (NumberLiteral, Computed))


class MotionKind(str, Enum):
    """How the controller moves (or does not move) for a statement."""

    RAPID = "rapid"  # G0
    LINEAR = "linear"  # G1, and G-code jogs
    ARC_CW = "arc cw"  # G2
    ARC_CCW = "arc ccw"  # G3
    INDEPENDENT = "independent"  # Galil PA/PR/IP: each axis on its own profile
    SEGMENT = "segment"  # Galil LI (LM mode)
    VECTOR = "vector"  # Galil VP (VM mode)
    CIRCLE = "circle"  # Galil CR (VM mode)
    CONTOUR = "contour"  # Galil CD
    PVT = "pvt"  # Galil PV
    CANNED = "canned cycle"  # G73, G81-G89
    PROBE = "probe"  # G38.x
    DEFINE = "define position"  # Galil DP/DE, G-code G92: no motion, sets the frame
    OFFSET = "set offset"  # G10 L2/L20, G52: no motion, sets an offset table
    HOME_VIA = "home via"  # G28/G30 intermediate point
    SPLINE = "spline"  # G5, G5.1, G5.2/G5.3 control points
    LATHE_CYCLE = "lathe cycle"  # G70-G72: a path the controller derives from a contour subroutine
    WAYPOINT = "waypoint"  # MAVLink mission item with a location
    OTHER = "other"


class Reference(str, Enum):
    """What a position number is measured from."""

    ABSOLUTE = "absolute"  # Galil PA, DP; G-code G90 targets
    RELATIVE = "relative"  # Galil PR/IP/LI/CD/PV; G-code G91 targets
    SEQUENCE = "sequence"  # Galil VP: from the start of the vector sequence
    MACHINE = "machine"  # G-code G53: machine coordinates for one block


@dataclass(frozen=True, slots=True)
class ModalState:
    """The modal settings in force at a statement.

    G-code fills what LinuxCNC tracks; Galil fills ``units`` (``counts``) and
    ``motion_axes`` (the ``LM``/``VM``/``CM`` axes that ``LI``/``VP``/``CR``/
    ``CD`` refer to). A mission item sets ``frame`` (its MAV_FRAME number).
    ``None`` means the program has not set it and the default is unknown.
    """

    units: str | None = None  # "mm", "in", "counts"
    distance: Reference = Reference.ABSOLUTE  # G90 / G91
    arc_distance: Reference = Reference.RELATIVE  # G90.1 / G91.1 (IJK)
    plane: str = "XY"  # G17 XY, G18 ZX, G19 YZ
    coordinate_system: str | None = None  # "G54" ... "G59.3"
    motion_mode: str | None = None  # the modal motion code: "G1", "G81", ...
    motion_axes: tuple[str, ...] = ()  # Galil LM/VM/CM axes in order
    retract: str | None = None  # G-code canned cycles: "G98" (back to the level before) or "G99" (to R)
    cutter: str | None = None  # G-code cutter compensation in force: "G41", "G42", "G41.1", "G42.1"; None: G40
    diameter: bool = False  # G-code lathe diameter mode (G7: X words are diameters); G8, the default, ends it
    frame: str | None = None  # MAVLink MAV_FRAME


@dataclass(frozen=True, slots=True)
class Target:
    """A statement that carries positions.

    ``line``/``column`` are 1-based and point at the command (the Galil
    mnemonic, the G-code motion word, or the first axis word of a modal
    line); ``span`` covers the statement. ``slots`` are in source order.
    """

    line: int
    column: int
    span: Span
    command: str
    kind: MotionKind
    reference: Reference
    slots: tuple[Slot, ...]
    modal: ModalState = field(default_factory=ModalState)
    #: G-code: axes the line leaves out whose last word was an expression, with that expression's value
    #: on this line (the text is the earlier word's); a repeated line's correction may use it.
    carried: tuple[tuple[str, Computed], ...] = ()

    def positions(self) -> tuple[Slot, ...]:
        """The slots that are axis positions, in source order."""
        return tuple(s for s in self.slots if s.role is Role.POSITION)

    def unresolved(self) -> tuple[Slot, ...]:
        """The slots whose values are not known (neither a literal nor a computed value)."""
        return tuple(s for s in self.slots if not s.resolved)


class EventKind(str, Enum):
    """Statements without positions that still matter to a rewrite."""

    LABEL = "label"  # a jump target: position is unknown when entered by a jump
    JUMP = "jump"  # JP, JS, XQ, G-code O-word call/goto/loop
    BRANCH = "branch"  # IF/ELSE/ENDIF, O-word if/else: what follows may not run
    RETURN = "return"  # EN, RE, RI, G-code M2/M30/endsub
    HOME = "home"  # Galil HM/FI/FE (+BG): position becomes the home or index
    FRAME = "frame"  # G92.1/92.2/92.3, G54..G59.3 select, G20/G21: what numbers mean changes
    MODE = "mode"  # LM/VM/CM/LE/VE/BG S: coordinated-motion bookkeeping
    UNPARSED = "unparsed"  # a line kept as opaque text (a warning was raised)
    MARKER = "marker"  # a comment that is a rewriter provenance marker
    PROFILE = "profile"  # G-code lathe cycle: the contour lines it reads start ("start") or have ended ("end")


@dataclass(frozen=True, slots=True)
class Event:
    """A statement that does not carry positions but affects their meaning."""

    line: int
    column: int
    span: Span
    kind: EventKind
    command: str
    text: str = ""


Item = Union[Target, Event]


class Severity(str, Enum):
    WARNING = "warning"
    NOTE = "note"


@dataclass(frozen=True, slots=True)
class Diagnostic:
    """Something the parser saw and the user should hear about.

    ``code`` is a short stable key (``unparsed-line``, ``unparsed-motion``,
    ``comment-may-execute``) that tests and ``--json`` match on.
    """

    line: int
    column: int
    severity: Severity
    code: str
    message: str


@dataclass(frozen=True, slots=True)
class Program:
    """A parsed program: its source, its items in file order, and diagnostics."""

    source: SourceText
    dialect: Dialect
    items: tuple[Item, ...]
    diagnostics: tuple[Diagnostic, ...] = ()

    @property
    def targets(self) -> tuple[Target, ...]:
        """The motion targets in file order."""
        return tuple(i for i in self.items if isinstance(i, Target))

    @property
    def events(self) -> tuple[Event, ...]:
        """The non-motion events in file order."""
        return tuple(i for i in self.items if isinstance(i, Event))
