"""Line shapes: what a G-code line means, read once per shape with the grammar of record.

A CAM program has millions of lines but a few hundred *shapes*: the line
with every number after a word letter (other than G and M, whose numbers
are codes) and every comment replaced by a placeholder. A line's meaning
depends only on its shape and the modal state before it; the numbers only
fill its slots (issue 6's idea). The first line of each shape met in each
modal state is parsed with ``grammars/gcode.lark`` and interpreted by the
same extractor the whole-file parser uses (:mod:`rewriter.dialects.gcode.read`); the
result, a :class:`Transition`, is reused for every later line of that shape
in that state.

A transition says *declined* (with a reason) whenever the line does
something the columnar lane does not reproduce (arcs it would linearize, G91 arcs,
frame changes, diagnostics...): the program then goes through the
whole-file pipeline, which handles everything.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from rewriter.pipeline.binding import Binding
from rewriter.ir import (
    Event,
    EventKind,
    ModalState,
    MotionKind,
    NumberLiteral,
    Reference,
    Role,
    Target,
)
from rewriter.dialects.gcode.block import Block, BlockKind, LineSyntaxError, lark_block
from rewriter.dialects.gcode.modal import TOOL_LENGTH_CODES, ends_program
from rewriter.dialects.gcode.read import _Extractor
from rewriter.text.limits import MAX_LINE_LENGTH
from rewriter.text.source import Span
from rewriter.pipeline.track import CENTRE_AXIS, PLANE_AXES, moves_robot_implicitly

#: A number after a word letter other than G or M, a ( ) comment, or a ; comment.
#: Everything else of a line stays in its skeleton, so G and M codes are part of the shape.
TOKEN = re.compile(r"((?<=[A-FH-LN-Za-fh-ln-z])[-+]?(?:\d+\.?\d*|\.\d+)|\([^()\r\n]*\)|;[^\r\n]*)")
PLACEHOLDER = "\x00"
#: A number token that blanks then a digit or a point follow: RS274NGC drops blanks inside a
#: number, so ``C1 0`` is C10 and ``X1 .5`` is X1.5 (the grammar's NUMBER), but the token is ``1``.
#: The follower is part of the skeleton, so the rule holds for every line of the shape.
_NUMBER_GOES_ON = re.compile(r"(?<=[A-FH-LN-Za-fh-ln-z])(?>[-+]?(?:\d+\.?\d*|\.\d+))[ \t]*[\d.]")
#: Events after which the program may arrive from anywhere (as in rewriter.pipeline.track).
_BARRIERS = {EventKind.LABEL, EventKind.JUMP, EventKind.BRANCH, EventKind.RETURN, EventKind.HOME}
_MAX_SHAPES = 200_000  # past this the lane's cache would grow with the file: decline
#: Slot roles the lane reads: positions, and an arc's centre and radius.
_TAKEN_ROLES = {Role.POSITION, Role.CENTRE, Role.RADIUS, Role.TURNS}  # TURNS: refused in _arc_shape


class Declined(Exception):
    """The columnar lane does not reproduce this program; the whole-file pipeline must run."""

    def __init__(self, reason: str, line: int = 0) -> None:
        super().__init__(reason if not line else f"line {line}: {reason}")
        self.reason = reason
        self.line = line

    def __reduce__(self) -> tuple[type, tuple[str, int]]:
        return Declined, (self.reason, self.line)  # raised in the lane's worker process too


@dataclass(slots=True)
class Transition:
    """What one line shape does in one modal state.

    ``robot`` gives, per model coordinate, the index of the line's token
    (among its numbers and comments, in order) that carries it, or -1.
    ``last`` is the token after which added words go (the block's last slot
    number), ``glued``/``lower`` the spelling of added words.
    """

    id: int
    modal_after: int  # id of the modal state after the line (ShapeBook.modals)
    declined: str = ""
    noted: bool = False  # the whole-file parser reports something about this line
    point: bool = False  # a robot target: compensated
    line: bool = False  # a G1 whose interior the controller interpolates
    barrier: bool = False  # the position is unknown after this line
    relative: bool = False  # a G91 G0/G1: its numbers are steps from where the last target left the robot
    units: str | None = None
    coordinate_system: str | None = None
    robot: tuple[int, ...] = ()
    last: int = -1
    glued: bool = False
    lower: bool = False
    arc: ArcShape | None = None  # a G2/G3 in the robot's plane
    tool_length: bool = False  # sets a tool length offset (G43, G43.1, G43.2, G49): noted after a target
    ends: bool = False  # an M2 or M30: nothing after the line runs (rewriter.dialects.gcode.modal.ends_program)


@dataclass(frozen=True, slots=True)
class ArcShape:
    """The geometry words of an arc line: token indices of its centre (per plane axis) or radius."""

    plane: tuple[int, int]  # model coordinates of the arc plane's axes
    letters: tuple[str, str]
    centre: tuple[int, int]  # token of I/J/K per plane axis, -1 when absent
    radius: int  # token of R, -1 when absent
    clockwise: bool
    absolute_centre: bool  # G90.1


@dataclass(slots=True)
class Shape:
    """A line skeleton and its transitions per modal state."""

    line: str  # the first line seen with this skeleton (without its line break)
    tokens: int
    transitions: dict[int, Transition] = field(default_factory=dict)  # by modal state id


class ShapeBook:
    """Every shape met so far, and their transitions, for one binding."""

    def __init__(self, binding: Binding) -> None:
        self.binding = binding
        self.ids: dict[str, int] = {}
        self.shapes: list[Shape] = []
        self._token_counts: list[int] = []
        self._counts_array = np.zeros(0, dtype=np.int64)
        self.transitions: list[Transition] = []
        # Modal states by id: the per-line step keys on a small int, not on a dataclass's hash.
        self.modals: list[ModalState] = []
        self._modal_ids: dict[ModalState, int] = {}
        self._rows: list[list[Transition | None]] = []  # per modal id: transitions by shape id

    def modal_id(self, modal: ModalState) -> int:
        found = self._modal_ids.get(modal)
        if found is None:
            found = self._modal_ids[modal] = len(self.modals)
            self.modals.append(modal)
        return found

    def shape_ids(self, skeletons: list[str], text: str) -> list[int]:
        """The shape id of each skeleton of ``text``'s lines; new skeletons are registered with their line."""
        ids = list(map(self.ids.get, skeletons))
        if None in ids:
            lines = text.split("\n")
            for i, found in enumerate(ids):
                if found is None:
                    ids[i] = self._register(skeletons[i], lines[i])
        return ids

    def _register(self, skeleton: str, line: str) -> int:
        known = self.ids.get(skeleton)
        if known is not None:
            return known
        if len(self.shapes) >= _MAX_SHAPES:
            raise Declined(f"more than {_MAX_SHAPES} distinct line shapes")
        self.ids[skeleton] = len(self.shapes)
        self.shapes.append(Shape(line.rstrip("\r"), skeleton.count(PLACEHOLDER)))
        self._token_counts.append(self.shapes[-1].tokens)
        return self.ids[skeleton]

    def token_counts(self) -> np.ndarray:
        """Tokens per line of each shape, by shape id."""
        if len(self._counts_array) != len(self._token_counts):
            self._counts_array = np.array(self._token_counts, dtype=np.int64)
        return self._counts_array

    def row(self, modal: int) -> list[Transition | None]:
        """Transitions known in modal state ``modal``, indexed by shape id (None: not read yet)."""
        while len(self._rows) <= modal:
            self._rows.append([])
        row = self._rows[modal]
        if len(row) < len(self.shapes):
            row.extend([None] * (len(self.shapes) - len(row)))
        return row

    def transition(self, shape_id: int, modal: int) -> Transition:
        """What the shape does in modal state ``modal`` (an id), interpreted on first use."""
        shape = self.shapes[shape_id]
        found = shape.transitions.get(modal)
        if found is None:
            found = shape.transitions[modal] = self._interpret(shape, self.modals[modal])
            self.row(modal)[shape_id] = found
        return found

    # --- reading one line with the whole-file parser's extractor ---------------

    def _interpret(self, shape: Shape, modal: ModalState) -> Transition:
        line = shape.line
        extractor = _Extractor(line, use_plans=False)
        extractor.modal = modal
        if len(line) > MAX_LINE_LENGTH:
            return self._new(modal, "a line longer than the rewriter's limit", noted=True)
        try:
            block = lark_block(line, Span(0, len(line)))
        except LineSyntaxError as error:
            return self._new(modal, f"a line the grammar cannot read ({error.message})", noted=True)
        except RecursionError:  # nesting beyond rewriter.text.limits: the whole-file path reports it, located
            return self._new(modal, "brackets nested too deep", noted=True)
        split = _split_number(line, block)
        if split:
            # Declined before anything else, in every modal state: the line's tokens are not the
            # grammar's numbers, so neither the input nor a read-back of the output could trust them.
            return self._new(modal, split)
        try:
            extractor.block(1, block)
        except RecursionError:
            return self._new(modal, "brackets nested too deep", noted=True)
        after = extractor.modal
        if extractor.diagnostics:
            return self._new(after, extractor.diagnostics[0].message, noted=True)
        if block.kind not in (BlockKind.WORDS, BlockKind.PERCENT, BlockKind.KLIPPER):
            return self._new(after, f"a {block.kind.value} line")
        if block.assigns:  # the whole-file pipeline evaluates parameters (and runs O-words)
            return self._new(after, "a parameter setting")
        targets = [item for item in extractor.items if isinstance(item, Target)]
        events = [item for item in extractor.items if isinstance(item, Event)]
        reason = self._event_reason(events) or (len(targets) > 1 and "two targets on one line") or ""
        if reason:
            return self._new(after, reason)
        barrier = any(e.kind in _BARRIERS for e in events)
        transition = self._target(targets[0], line, after, barrier) if targets else self._new(after, barrier=barrier)
        transition.tool_length = any(e.kind is EventKind.FRAME and e.command.upper() in TOOL_LENGTH_CODES
                                     for e in events)
        transition.ends = ends_program(block)
        return transition

    def _event_reason(self, events: list[Event]) -> str:
        for event in events:
            if event.kind is EventKind.FRAME and event.command.upper().startswith("G92."):
                return f"{event.command} changes the work offset"
            if event.kind in (EventKind.UNPARSED, EventKind.MODE, EventKind.MARKER):
                return f"a {event.kind.value} event"
            if event.kind is EventKind.HOME and event.text:  # what a G80 after it is, the reader says from context
                return f"{event.command} with Marlin's flags"
        return ""

    def _target(self, target: Target, line: str, after: ModalState, barrier: bool) -> Transition:
        binding = self.binding
        if target.modal.cutter is not None:  # the whole-file pipeline says what correcting the contour implies
            return self._new(after, f"cutter compensation ({target.modal.cutter})")
        if target.modal.diameter:  # the tracker's rule for G7 (what its X words mean)
            return self._new(after, "lathe diameter mode (G7)")
        # Polar words (@ ^) are declined: their X Y depend on the point before (rewriter.pipeline.polar).
        if any(not isinstance(s.value, NumberLiteral) or s.axis in ("@", "^") for s in target.slots):
            return self._new(after, f"a {target.command} with a computed or polar word")
        arc = target.kind in (MotionKind.ARC_CW, MotionKind.ARC_CCW) and target.command in ("G2", "G3")
        if moves_robot_implicitly(target, binding) and not arc:  # the tracker's rule: the whole-file path's
            return self._new(after, f"a {target.command} ({target.kind.value}) target")
        robot_slots = {binding.index(s.axis): s for s in target.positions()}
        robot_slots.pop(None, None)
        if not robot_slots and arc:
            return self._new(after, "a full circle (an arc without end point words)")
        if not robot_slots:  # moves no robot axis (G92 E0, Z on a planar table): the tracker skips it
            return self._new(after, barrier=barrier)
        if not arc and (target.kind not in (MotionKind.RAPID, MotionKind.LINEAR)
                        or target.command not in ("G0", "G1")):
            return self._new(after, f"a {target.command} ({target.kind.value}) target")
        relative = target.reference is Reference.RELATIVE
        if target.reference is not Reference.ABSOLUTE and not relative:
            return self._new(after, f"a {target.reference.value} target")
        starts = [m.start() for m in TOKEN.finditer(line)]
        where = {start: i for i, start in enumerate(starts)}
        for slot in target.slots:
            if slot.value.span.start not in where or slot.role not in _TAKEN_ROLES:
                return self._new(after, f"the {slot.word or slot.axis} word is not a plain number")
        shape = self._arc_shape(target, where) if arc else None
        if isinstance(shape, str):
            return self._new(after, shape)
        robot = tuple(where[robot_slots[i].value.span.start] if i in robot_slots else -1
                      for i in range(len(binding.letters)))
        last = max(target.slots, key=lambda s: s.value.span.end)
        glued, lower = _word_style(line, last.value.span.start)
        return self._new(after, point=True, line=target.kind is MotionKind.LINEAR, barrier=barrier, relative=relative,
                         units=target.modal.units, coordinate_system=target.modal.coordinate_system,
                         robot=robot, last=where[last.value.span.start], glued=glued, lower=lower, arc=shape)

    def _arc_shape(self, target: Target, where: dict[int, int]) -> ArcShape | str:
        """The arc's words as tokens, or why the lane leaves this arc to the whole-file path."""
        letters = PLANE_AXES.get(target.modal.plane)
        plane = tuple(self.binding.index(a) for a in letters) if letters else (None, None)
        if letters is None or None in plane or any(self.binding.revolute[i] for i in plane):  # type: ignore[index]
            return f"an arc in the {target.modal.plane} plane, not the robot's"
        words = {s.axis.upper(): s for s in target.slots if s.role is not Role.POSITION}
        if "P" in words:
            return "an arc with a P word (turns)"
        centre = {w: words[w] for w in "IJK" if w in words}
        if any(CENTRE_AXIS[w] not in letters for w in centre) or ("R" in words and centre):
            return "an arc whose centre words are not its plane's"
        tokens = tuple(where[centre[w].value.span.start] if w in centre else -1
                       for a in letters for w in "IJK" if CENTRE_AXIS[w] == a)
        radius = where[words["R"].value.span.start] if "R" in words else -1
        return ArcShape(plane, letters, tokens, radius, target.kind is MotionKind.ARC_CW,  # type: ignore[arg-type]
                        target.modal.arc_distance is Reference.ABSOLUTE)

    def _new(self, modal_after: ModalState, declined: str = "", **fields: object) -> Transition:
        after = self.modal_id(modal_after)
        transition = Transition(len(self.transitions), after, declined, **fields)  # type: ignore[arg-type]
        self.transitions.append(transition)
        return transition


_BOOKS: dict[Binding, ShapeBook] = {}


def shared_book(binding: Binding) -> ShapeBook:
    """One book per binding and process: a batch of programs reads each shape once, not once per file.

    The book only caches what the grammar and the extractor say about a
    shape, so sharing it changes no result. A book half full is replaced by
    a fresh one before the next program, so a long batch never fills it.
    """
    book = _BOOKS.get(binding)
    if book is None or len(book.shapes) > _MAX_SHAPES // 2:
        book = _BOOKS[binding] = ShapeBook(binding)
    return book


def _split_number(line: str, block: Block) -> str:
    """Why the lane's tokens would misread this line's numbers ('' when they read them as the grammar does).

    A number with blanks inside it (``C1 0``) is one NUMBER to the grammar but
    a token and skeleton text to :data:`TOKEN`; so is any other disagreement
    between the grammar's plain numbers and the tokens.
    """
    spread = _NUMBER_GOES_ON.search(line)
    if spread:
        return f"a number with blanks inside it ({spread.group()!r}: RS274NGC ignores them)"
    # A number that does not start at a token lies wholly in the skeleton (a token needs a letter
    # right before it, and a number holds none): every line of the shape has it, the same.
    ends = {m.start(): m.end() for m in TOKEN.finditer(line)}
    for word in block.words:
        end = ends.get(word.start)
        if word.unresolved is None and end is not None and end != word.start + len(word.text):
            return f"the {word.letter} number {word.text!r} is not one token"
    return ""


def _word_style(line: str, number_start: int) -> tuple[bool, bool]:
    """As :func:`rewriter.text.words.word_style`, within one line: glued ``X1Y2``, lower-case ``x1``."""
    letter = number_start - 1
    while letter > 0 and line[letter] in " \t":
        letter -= 1
    glued = letter >= 1 and not line[letter - 1].isspace()
    return glued, line[letter].islower()


__all__ = ["PLACEHOLDER", "TOKEN", "ArcShape", "Declined", "Shape", "ShapeBook", "Transition", "shared_book"]
