"""G-code programs to the :mod:`rewriter.ir` model.

Each line is read into a :class:`~rewriter.dialects.gcode.block.Block` (lark
LALR with ``grammars/gcode.lark``, or the fast reader for plain lines whose
shape lark has vouched for), then interpreted in file order with LinuxCNC's
modal rules: one line's units, plane, coordinate system and distance mode
apply before its motion (``overview.adoc``, "G-code Order of Execution").

A line the grammar cannot read is kept as an ``UNPARSED`` event with a
warning; parsing never raises for program text, except for what LinuxCNC
itself would refuse when the program's parameters and O-words are
evaluated (:class:`~rewriter.dialects.gcode.evaluate.EvaluationError`).

A program with parameters, expressions or O-words is then run offline
(:mod:`rewriter.dialects.gcode.flow`): its items come in execution order, its
computed values are :class:`~rewriter.ir.Computed`, and a line that runs more
than once gives a target per run.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import replace

from rewriter.ir import (
    Diagnostic,
    Dialect,
    Event,
    EventKind,
    Item,
    ModalState,
    MotionKind,
    NumberLiteral,
    Program,
    Reference,
    Role,
    Severity,
    Slot,
    Target,
    Value,
)
from rewriter.dialects.gcode import modal as gm
from rewriter.dialects.gcode.block import (
    Block,
    BlockKind,
    BlockReader,
    LineSyntaxError,
    Word,
    build_parser,
    shape_of,
)
from rewriter.dialects.gcode.flow import Line, NotFollowed, Runner
from rewriter.text.source import SourceText, Span, line_spans

__all__ = ["build_parser", "line_spans", "parse_gcode"]

# Axis words in a line the grammar could not read (comments removed first):
# such a line is reported as an unparsed *motion*, the louder warning.
_AXIS_WORD = re.compile(
    r"(?<![a-z])[xyzabcuvwe@^][ \t]*(?:[-+.\d#\[]|$)", re.IGNORECASE
)
_COMMENTS = re.compile(r"\([^)\r\n]*\)?|;.*")

#: One reader for every file: plain line shapes vouched for by lark are shared.
_READER = BlockReader()


def parse_gcode(source: SourceText, *, fast_path: bool = True, modal: ModalState | None = None) -> Program:
    """Parse a G-code program; never raises for program text.

    ``fast_path=False`` reads every line with lark (the reference the fast
    reader is tested against). ``modal`` is the state before the first line
    (a part of a program that runs in file order; None: LinuxCNC's start).
    """
    reader = _READER if fast_path else BlockReader(use_fast_path=False)
    extractor = _Extractor(source.text, use_plans=fast_path)
    if modal is not None:
        extractor.modal = modal
    evaluate = False
    end = 0  # the line of the first M2 or M30: when read in file order, LinuxCNC runs nothing after it
    for number, span in enumerate(line_spans(source.text), start=source.first_line):
        try:
            block = reader.read(source.text, span)
        except LineSyntaxError as error:
            extractor.unparsed(number, span, error.offset, error.message)
            continue
        evaluate = evaluate or _needs_evaluator(block)
        extractor.block(number, block)
        if not end and gm.ends_program(block):
            end = number
    in_file_order = Program(
        source, Dialect.GCODE, tuple(extractor.items), tuple(extractor.diagnostics)
    )
    if evaluate:  # the runner knows where the program ends, subroutines and all
        if modal is not None:
            raise ValueError("a part of a program is read from a given state only when it runs in file order")
        return _evaluated(source, reader, fast_path, in_file_order)
    return _ended(in_file_order, end) if end else in_file_order


def _ended(program: Program, end: int) -> Program:
    """A program read in file order, ended by its M2 or M30 at line ``end``: what follows is no target.

    LinuxCNC and Fanuc-style controllers stop there; Grbl resets its modes and goes on with the lines a sender
    streams after it. So a move after it is left as written with a warning, not compensated and not refused.
    """
    after = [item for item in program.items if item.line > end]
    if not after:
        return program
    warnings = tuple(Diagnostic(t.line, t.column, Severity.WARNING, "after-end", (
        f"left as written: {t.command}: it comes after the program's end (line {end}), where LinuxCNC and "
        "Fanuc-style controllers stop; Grbl would run it, uncompensated")) for t in after if isinstance(t, Target))
    diagnostics = tuple(d for d in program.diagnostics if d.line <= end)
    return replace(program, items=tuple(item for item in program.items if item.line <= end),
                   diagnostics=diagnostics + warnings)


def _not_reached(first: int, last: int) -> Diagnostic:
    return Diagnostic(
        first,
        1,
        Severity.NOTE,
        "not-executed",
        (f"lines {first}-{last} are" if last > first else f"line {first} is")
        + " not reached by the program's flow (a subroutine that is not called, a branch"
        " that is not taken, or after the program's end); left as written",
    )


def runs_in_file_order(source: SourceText) -> bool:
    """No parameters, expressions or O-words: the program's items are its lines, in file order.

    Then any leading part of the program reads the same alone as in the whole program.
    """
    for span in line_spans(source.text):
        try:
            if _needs_evaluator(_READER.read(source.text, span)):
                return False
        except LineSyntaxError:
            continue  # an unparsed line is a local warning, not flow
    return True


def ends_program_at(source: SourceText, line: int) -> bool:
    """Whether the line's own M2 or M30 ends the program (as :func:`~.modal.ends_program` reads it)."""
    try:
        return gm.ends_program(_READER.read(source.text, source.line_span(line)))
    except LineSyntaxError:
        return False


def _needs_evaluator(block: Block) -> bool:
    """Parameters, expressions or O-words: the program must be run to know its values."""
    return (
        block.kind is BlockKind.OWORD
        or bool(block.assigns)
        or any(w.expr is not None for w in block.words)
    )


def _evaluated(
    source: SourceText, reader: BlockReader, fast_path: bool, in_file_order: Program
) -> Program:
    """The program run offline: items in execution order, computed values.

    When the flow depends on a value only the machine has, the program is
    read in file order (parameters unresolved, O-words barriers), with a warning.
    """
    lines = []
    for number, span in enumerate(line_spans(source.text), start=source.first_line):
        try:
            lines.append(Line(number, span, reader.read(source.text, span)))
        except LineSyntaxError as error:
            lines.append(Line(number, span, None, error))
    extractor = _Extractor(source.text, use_plans=fast_path, follows_calls=True)

    def unparsed(number: int, span: Span, error: LineSyntaxError) -> None:
        extractor.unparsed(number, span, error.offset, error.message)

    try:
        runner = Runner(source.text, lines, source.location, extractor.block, unparsed, extractor.profile)
        runner.run()
    except NotFollowed as stop:
        location = source.location(stop.offset)
        message = (
            f"the program's flow depends on {stop.reason}, which the rewriter cannot know"
            " offline; the program is read in file order, with its parameters unresolved"
        )
        diagnostic = Diagnostic(
            location.line, location.column, Severity.WARNING, "flow-not-followed", message
        )
        return replace(
            in_file_order, diagnostics=(*in_file_order.diagnostics, diagnostic)
        )
    # Every run of a line is a target of its own: the rewrite makes one edit per line where every run
    # needs the same, or one expression serves them all (rewriter.pipeline.repeated), and says where not.
    items = extractor.items
    notes = [_not_reached(first, last) for first, last in runner.not_executed()]
    diagnostics = list(dict.fromkeys(extractor.diagnostics))  # a loop repeats its lines' notes
    return Program(source, Dialect.GCODE, tuple(items), tuple(diagnostics + notes))


class _Extractor:
    """Interprets blocks in file order, tracking LinuxCNC's modal state."""

    def __init__(self, text: str, use_plans: bool = True, follows_calls: bool = False) -> None:
        self.text = text
        self.follows_calls = follows_calls  # run by the flow's runner, which follows M98 and M99
        # (shape, modal state) -> what such a line gives; see :meth:`planned`.
        self.plans: dict[tuple[object, ...], _Plan] | None = {} if use_plans else None
        # LinuxCNC starts in G90, G91.1 (IJK relative), G17; units depend
        # on the machine's configuration, so they are unknown until set.
        self.modal = ModalState()
        self.items: list[Item] = []
        self.diagnostics: list[Diagnostic] = []
        self.line = 0
        self.line_start = 0
        self.unknown_codes: set[str] = set()  # G codes said to be unknown (once each)

    # -- reporting ----------------------------------------------------------------

    def column(self, offset: int) -> int:
        return offset - self.line_start + 1

    def warn(
        self,
        offset: int,
        code: str,
        message: str,
        severity: Severity = Severity.WARNING,
    ) -> None:
        self.diagnostics.append(
            Diagnostic(self.line, self.column(offset), severity, code, message)
        )

    def event(
        self, kind: EventKind, offset: int, span: Span, command: str, text: str = ""
    ) -> None:
        self.items.append(
            Event(self.line, self.column(offset), span, kind, command, text)
        )

    def profile(self, number: int, block: Block, code: str, phase: str) -> None:
        """Where the contour the lathe cycle ``code`` on line ``number`` reads starts or ends (the flow's runner
        says)."""
        self.line, self.line_start = number, block.span.start
        self.event(EventKind.PROFILE, block.first, block.span, code, phase)

    def unparsed(self, number: int, span: Span, offset: int, reason: str) -> None:
        """Keep a line the grammar cannot read as opaque text, with a warning."""
        self.line, self.line_start = number, span.start
        line = self.text[span.start : span.end]
        self.keep_unparsed(
            span, offset, f"cannot read this line: {reason}", _has_axis_words(line)
        )

    def keep_unparsed(
        self, span: Span, offset: int, message: str, motion: bool
    ) -> None:
        line = self.text[span.start : span.end]
        code = "unparsed-motion" if motion else "unparsed-line"
        self.warn(offset, code, f"{message}; the line is kept unchanged")
        first = span.start + len(line) - len(line.lstrip(" \t"))
        self.event(EventKind.UNPARSED, first, span, "", line)

    # -- blocks ---------------------------------------------------------------------

    def block(self, number: int, block: Block) -> None:
        """Interpret one read line."""
        self.line, self.line_start = number, block.span.start
        if block.block_delete:
            self.warn(
                block.first,
                "block-delete",
                "block delete '/': this line runs only when block delete is off;"
                " its modal settings are assumed to apply",
                Severity.NOTE,
            )
        if block.checksum:
            self.warn(
                block.first,
                "checksum",
                "this line carries a Marlin checksum, which is recomputed when the line is edited",
                Severity.NOTE,
            )
        if (
            block.kind is BlockKind.WORDS
            and self.plans is not None
            and not block.block_delete
            and not block.carried
            and not any(w.computed is not None for w in block.words)
        ):
            self.planned(block)
        elif block.kind is BlockKind.WORDS or block.kind is BlockKind.JOG:
            self.words(block)
        elif block.kind is BlockKind.OWORD:
            self.oword(block)
        elif block.kind is BlockKind.SETTING and block.setting[:2].upper() == "$H":
            self.event(EventKind.HOME, block.first, block.span, "$H")
        elif block.kind is BlockKind.KLIPPER:
            self.klipper(block)

    def klipper(self, block: Block) -> None:
        """A Klipper extended command: a setting, a change of what positions mean, or a macro that may move."""
        name = block.setting
        if name in gm.KLIPPER_SETTINGS or name == "ECHO":
            return
        if name in gm.RRF_META_COMMANDS:
            self.keep_unparsed(block.span, block.first, f"{name.lower()} is a RepRapFirmware meta command (flow or a "
                               "variable), which the rewriter does not run", False)
            return
        if name in gm.KLIPPER_FRAME_COMMANDS:
            self.warn(block.first, "klipper-frame", f"{name} changes what later positions mean, which the rewriter "
                      "does not follow: the targets after it are unknown until each axis is stated again")
            self.event(EventKind.FRAME, block.first, block.span, name)
            return
        line = self.text[block.span.start : block.span.end]
        if "_" not in name and "=" not in line:  # no mark of Klipper's: a word the program's controller may not know
            self.keep_unparsed(block.span, block.first, f"{name} is neither a G-code word nor a Klipper command "
                               "the rewriter knows", False)
            return
        if name not in self.unknown_codes:
            self.unknown_codes.add(name)
            self.warn(block.first, "klipper-macro", f"{name} is a Klipper macro or command the rewriter does not "
                      "know, which may move the machine: where it leaves the axes is unknown, as at the start")
        self.event(EventKind.HOME, block.first, block.span, name)

    def planned(self, block: Block) -> None:
        """Interpret a word line, reusing what the last line of its shape gave.

        A line's result depends only on its shape (letters and G/M codes)
        and the modal state before it, up to the numbers. When a shape's
        first line gave one target (or nothing) and no diagnostic, later
        lines of that shape in that state are built from the recorded plan.
        """
        assert self.plans is not None
        key = (shape_of(block), block.checksum, self.modal)
        plan = self.plans.get(key)
        if plan is not None:
            self.apply(plan, block)
            return
        items, diagnostics = len(self.items), len(self.diagnostics)
        self.words(block)
        if len(self.diagnostics) != diagnostics:
            return
        if len(self.items) == items:
            self.plans[key] = _Plan(None, self.modal)
        elif len(self.items) == items + 1 and isinstance(self.items[-1], Target):
            self.plans[key] = _Plan.of(self.items[-1], block, self.modal)

    def apply(self, plan: _Plan, block: Block) -> None:
        self.modal = plan.modal_after
        target = plan.target
        if target is None:
            return
        words = block.words
        slots = tuple(
            Slot(axis, role, _polar(w) if polar else w.value, None, w.written)
            for w, axis, role, polar in (
                (words[i], a, r, p) for i, a, r, p in plan.slots
            )
        )
        if target.modal.diameter:
            slots = tuple(_radius(slot) for slot in slots)
        column = words[plan.at].offset - self.line_start + 1
        self.items.append(replace_target(target, self.line, column, block.span, slots))

    def oword(self, block: Block) -> None:
        assert block.oword is not None
        name, keyword = block.oword
        kind = EventKind(gm.oword_event_kind(keyword))
        command = f"O{name} {keyword}".rstrip()
        self.event(
            kind,
            block.first,
            block.span,
            command,
            self.text[block.span.start : block.span.end],
        )

    def words(self, block: Block) -> None:
        codes = _codes(block)
        if codes is None:
            bad = next(
                w for w in block.words if w.letter in "GM" and w.unresolved is not None
            )
            message = f"the {bad.written} word has a computed value ({bad.text})"
            self.keep_unparsed(block.span, bad.offset, message, _has_axes(block))
            return
        line = _LineCodes(codes, block)
        if block.flags and not any(name in gm.FLAG_CODES for name, _ in codes):
            letter, offset = block.flags[0]
            self.keep_unparsed(block.span, offset, f"{letter} has no value, and only Marlin's "
                               f"{', '.join(sorted(gm.FLAG_CODES))} take letters alone",
                               _has_axes(block) or any(f in gm.AXES for f, _ in block.flags))
            return
        if len([n for n, _ in line.motions if n != "G80"]) > 1:
            second = line.motions[1][1]
            self.warn(
                second.offset,
                "modal-conflict",
                "two motion codes on one line; the last one is used",
            )
        cycle_before = self.modal.motion_mode is not None and gm.MOTION.get(self.modal.motion_mode) is MotionKind.CANNED
        modal = self.apply_modal(line, block)
        self.frame_events(line, block)
        mesh = not cycle_before and any(name == "G80" for name, _ in line.motions) and self.just_homed_by_marlin()
        if mesh:  # its X Y W H, if any, are the region it probes (Prusa's firmware 3.14), not a move
            self.mesh_levelling(block, next(w for n, w in line.motions if n == "G80"))
        if not self.codes_of_others(block, line) and not mesh:
            self.motion(block, line, modal)
        for name, word in codes:
            # M98 and M99 move the flow elsewhere, unless the runner follows them (rewriter.dialects.gcode.flow).
            if name == "M98" and not self.follows_calls:
                self.event(EventKind.JUMP, word.offset, block.span, name)
            elif name in gm.RETURN_CODES and not (name == "M99" and self.follows_calls):
                self.event(EventKind.RETURN, word.offset, block.span, name)

    def just_homed_by_marlin(self) -> bool:
        """Whether the machine was homed by a G28 with Marlin's flags (Prusa's ``G28 W``) and has not moved since.

        LinuxCNC and Grbl programs home with a bare G28 or $H and then often write G80 in a safety line,
        where it cancels a canned cycle; Prusa's start code always homes with ``G28 W`` right before its G80.
        """
        for item in reversed(self.items):
            if isinstance(item, Target):
                return False
            if item.kind is EventKind.HOME:
                return item.command.upper() == "G28" and bool(item.text)
        return False

    def mesh_levelling(self, block: Block, word: Word) -> None:
        """A G80 right after Marlin's G28 W, with no canned cycle to cancel, is Prusa's mesh bed levelling."""
        self.warn(word.offset, "mesh-levelling", "G80 right after G28 with flags, with no canned cycle to cancel, is "
                  "read as Prusa's mesh bed levelling, which probes the bed: where it leaves the axes is unknown, "
                  "as at the start", Severity.NOTE)
        self.event(EventKind.HOME, word.offset, block.span, "G80")

    def apply_modal(self, line: _LineCodes, block: Block) -> ModalState:
        """The modal state for this line's motion; kept for later lines unless a jog."""
        changes: dict[str, object] = {}
        for name, _word in line.codes:
            if name in gm.UNITS:
                changes["units"] = gm.UNITS[name]
            elif name in gm.PLANES:
                changes["plane"] = gm.PLANES[name]
            elif name in gm.DISTANCE:
                changes["distance"] = gm.DISTANCE[name]
            elif name in gm.ARC_DISTANCE:
                changes["arc_distance"] = gm.ARC_DISTANCE[name]
            elif name in gm.COORDINATE_SYSTEMS:
                changes["coordinate_system"] = name
            elif name in ("G98", "G99"):
                changes["retract"] = name
            elif name in ("G40", "G41", "G42", "G41.1", "G42.1"):
                changes["cutter"] = None if name == "G40" else name
            elif name in ("G7", "G8"):
                changes["diameter"] = name == "G7"
        if line.motions:
            name = line.motions[-1][0]
            changes["motion_mode"] = None if name == "G5.3" else name
        current = self.modal
        # Most lines restate what is in force (G1 on every CAM line): no new state.
        if all(getattr(current, key) == value for key, value in changes.items()):
            return current
        modal = replace(current, **changes)  # type: ignore[arg-type]
        # Grbl jogs do not change the parser state ($J= in Grbl's jogging docs).
        if block.kind is not BlockKind.JOG:
            self.modal = modal
        return modal

    def frame_events(self, line: _LineCodes, block: Block) -> None:
        if block.kind is BlockKind.JOG:
            return
        for name, word in line.codes:
            if (
                name in gm.UNITS
                or name in gm.COORDINATE_SYSTEMS
                or name in gm.FRAME_CODES
            ):
                self.event(EventKind.FRAME, word.offset, block.span, name)

    def codes_of_others(self, block: Block, line: _LineCodes) -> bool:
        """G codes that are not LinuxCNC's, Marlin's or Grbl's; True where they take the line's axis words.

        Another controller's frame code (G68 rotation, G16 polar, G51 scaling)
        changes what every later word means: an event the tracker refuses the
        targets under, until the code that ends it. An unknown code with axis
        words may make them a move, arguments (Fanuc's G65 macro call) or a
        setting: the line is not read as a move, and the machine may be
        anywhere after it. One without them is read as changing nothing, and
        said once.
        """
        for name, word in line.codes:
            if name in gm.FOREIGN_FRAME_CODES or name in gm.FOREIGN_FRAME_ENDS:
                if name in gm.FOREIGN_FRAME_CODES:
                    what, end = gm.FOREIGN_FRAME_CODES[name]
                    self.warn(word.offset, "foreign-frame", f"{name} is {what} on Fanuc and Haas controllers, "
                              f"which the rewriter does not follow: the targets until {end} cannot be compensated")
                self.event(EventKind.FRAME, word.offset, block.span, name)
                return True
            if gm.known_code(name):
                continue
            if _has_axes(block):
                self.keep_unparsed(block.span, word.offset, f"{name} is not a LinuxCNC, Marlin or Grbl code the "
                                   "rewriter knows, so its axis words may be a move, arguments or a setting", True)
                return True
            if name not in self.unknown_codes:
                self.unknown_codes.add(name)
                self.warn(word.offset, "unknown-code", f"{name} is not a LinuxCNC, Marlin or Grbl code the rewriter "
                          "knows; it is read as one that neither moves the machine nor changes what later words mean")
        return False

    def motion(self, block: Block, line: _LineCodes, modal: ModalState) -> None:
        """The target (or event) the line's axis words make, if any."""
        has_axes = _has_axes(block)
        if line.axis_user is not None:
            self.axis_user(block, line, modal, has_axes)
            return
        if block.kind is BlockKind.JOG:
            if has_axes:
                reference = Reference.MACHINE if line.g53 else modal.distance
                self.target(
                    block, "$J", MotionKind.LINEAR, reference, block.first, modal
                )
            return
        code = line.motions[-1][0] if line.motions else modal.motion_mode
        # A lathe cycle (G71 P1 Q8 D0.5) cuts from where the machine is: a motion without axis words.
        lathe_cycle = bool(line.motions) and gm.MOTION.get(code) is MotionKind.LATHE_CYCLE
        if not has_axes and not _is_full_circle(block, code) and not lathe_cycle:
            return
        if code is None or code not in gm.MOTION:
            where = next(
                w
                for w in block.words
                if w.letter in gm.AXES or w.letter in gm.POLAR_WORDS
            )
            mode = code or "none set"
            self.keep_unparsed(
                block.span,
                where.offset,
                f"axis words but no motion mode is in force ({mode})",
                True,
            )
            return
        at = line.motions[-1][1] if line.motions else _first_word(block)
        reference = Reference.MACHINE if line.g53 else modal.distance
        endstop = _endstop_mode(block, line) if code in ("G0", "G1") else None
        if endstop is not None:  # RepRapFirmware's G1 H1: the move ends where the machine finds its endstop
            self.target(block, f"{code} H{endstop}", MotionKind.PROBE, reference, at.offset, modal)
            return
        self.target(block, code, gm.MOTION[code], reference, at.offset, modal)

    def axis_user(
        self, block: Block, line: _LineCodes, modal: ModalState, has_axes: bool
    ) -> None:
        """G92, G52, G10, G28/G30, G43.1, Marlin's G29 and the like: axis words that are not a motion target."""
        assert line.axis_user is not None
        name, word = line.axis_user
        if name in gm.MACHINE_MOVE_CODES:  # its axis words are settings; the machine goes where it will
            self.event(EventKind.HOME, word.offset, block.span, name)
            return
        if name in gm.HOME_CODES:
            if has_axes:
                self.target(
                    block, name, MotionKind.HOME_VIA, modal.distance, word.offset, modal
                )
            else:  # Marlin's flags name the axes it homes; none, all of them
                self.event(EventKind.HOME, word.offset, block.span, name, "".join(f for f, _ in block.flags))
            return
        if name in gm.AXIS_WORD_M_CODES:
            if name in gm.FRAME_M_CODES:
                self.event(EventKind.FRAME, word.offset, block.span, name)
            return
        if name == "G10":
            name = f"G10 L{line.l_number}" if line.l_number is not None else "G10"
        if has_axes and name in ("G92", "G52", "G10 L2", "G10 L20"):
            kind = MotionKind.DEFINE if name == "G92" else MotionKind.OFFSET
            # G10 L2 offsets are machine coordinates; the others are given in
            # the current work coordinates and ignore G91 (coordinates.adoc).
            reference = Reference.MACHINE if name == "G10 L2" else Reference.ABSOLUTE
            self.target(block, name, kind, reference, word.offset, modal)
        else:
            self.event(EventKind.FRAME, word.offset, block.span, name)

    def target(
        self,
        block: Block,
        command: str,
        kind: MotionKind,
        reference: Reference,
        offset: int,
        modal: ModalState,
    ) -> None:
        slots = tuple(_slots(block.words, command, kind))
        if modal.diameter:  # G7: an X word is a diameter, which LinuxCNC halves as it reads it
            slots = tuple(_radius(slot) for slot in slots)
        self.items.append(
            Target(
                self.line,
                self.column(offset),
                block.span,
                command,
                kind,
                reference,
                slots,
                modal,
                block.carried,
            )
        )


def replace_target(
    target: Target, line: int, column: int, span: Span, slots: tuple[Slot, ...]
) -> Target:
    """``target`` with a new place and new slots (everything else is the plan's)."""
    return Target(
        line,
        column,
        span,
        target.command,
        target.kind,
        target.reference,
        slots,
        target.modal,
    )


class _Plan:
    """What a line of one shape gives in one modal state: a target template, slot words."""

    __slots__ = ("at", "modal_after", "slots", "target")

    def __init__(self, target: Target | None, modal_after: ModalState) -> None:
        self.target = target
        self.modal_after = modal_after
        self.slots: tuple[tuple[int, str, Role, bool], ...] = ()
        self.at = 0

    @classmethod
    def of(cls, target: Target, block: Block, modal_after: ModalState) -> _Plan:
        plan = cls(target, modal_after)
        index = {w.start: i for i, w in enumerate(block.words)}
        plan.slots = tuple(
            (index[s.value.span.start], s.axis, s.role, s.axis in gm.POLAR_WORDS)
            for s in target.slots
        )
        offset = block.span.start + target.column - 1
        plan.at = next(i for i, w in enumerate(block.words) if w.offset == offset)
        return plan


class _LineCodes:
    """One line's G and M codes, sorted into what the extractor needs."""

    __slots__ = ("axis_user", "codes", "g53", "l_number", "motions")

    def __init__(self, codes: list[tuple[str, Word]], block: Block) -> None:
        self.codes = codes
        self.motions = [
            (n, w) for n, w in codes if n in gm.MOTION or n in gm.MOTION_CANCEL
        ]
        self.g53 = any(n == "G53" for n, _ in codes)
        users = [
            (n, w) for n, w in codes
            if n in _AXIS_USERS or n in gm.AXIS_WORD_M_CODES or n in gm.MACHINE_MOVE_CODES
        ]
        self.axis_user = users[-1] if users else None
        # G10's L selects what it writes (L2 offsets, L20 offsets from here, L1 tools).
        self.l_number: int | None = None
        for word in block.words:
            if word.letter == "L" and word.number is not None:
                self.l_number = round(word.number)


# Non-modal codes that take the line's axis words for themselves.
_AXIS_USERS = frozenset({"G92", "G52", "G10", "G28", "G30", "G43.1"})


def _endstop_mode(block: Block, line: _LineCodes) -> int | None:
    """RepRapFirmware's ``G1 H1`` (stop at the endstop and take its position), ``H2`` (motors, not axes),
    ``H3`` (measure the axis), ``H4`` (stop at the endstop): the H of a move, where no G43 or G10 owns it."""
    if any(name.startswith(("G43", "G10")) for name, _ in line.codes):
        return None
    for word in block.words:
        if word.letter == "H" and word.number in (1.0, 2.0, 3.0, 4.0):
            return int(word.number)
    return None


def _codes(block: Block) -> list[tuple[str, Word]] | None:
    """The line's G and M codes with their words, or ``None`` if one is computed."""
    codes: list[tuple[str, Word]] = []
    for word in block.words:
        if word.letter == "G" or word.letter == "M":
            number = word.number
            if number is None:
                return None
            codes.append((gm.code_name(word.letter, number), word))
    return codes


def _has_axes(block: Block) -> bool:
    return any(w.letter in gm.AXES or w.letter in gm.POLAR_WORDS for w in block.words)


def _is_full_circle(block: Block, code: str | None) -> bool:
    """G2/G3 with centre words and no axis words: a full circle from where the tool is."""
    return code in ("G2", "G3") and any(w.letter in "IJK" for w in block.words)


def _first_word(block: Block) -> Word:
    """The first axis word, or for a full circle its first centre word."""
    return next(
        w for w in block.words if w.letter in gm.AXES or w.letter in gm.POLAR_WORDS or w.letter in "IJK"
    )


def _has_axis_words(line: str) -> bool:
    return _AXIS_WORD.search(_COMMENTS.sub("", line)) is not None


def _slots(words: tuple[Word, ...], command: str, kind: MotionKind) -> Iterator[Slot]:
    if kind in (MotionKind.DEFINE, MotionKind.OFFSET, MotionKind.HOME_VIA):
        # Only the axis words: R of G10 L2 is a rotation, P a system number.
        for word in words:
            if word.letter in gm.AXES:
                yield Slot(word.letter, Role.POSITION, word.value, None, word.written)
        return
    for word in words:
        role = gm.slot_role(word.letter, command, kind)
        if role is not None:
            yield Slot(
                word.letter,
                role,
                _polar(word) if word.letter in gm.POLAR_WORDS else word.value,
                None,
                word.written,
            )


def _radius(slot: Slot) -> Slot:
    """An X position slot under G7 with the value the controller takes (half the word); its text stays."""
    if slot.axis != "X" or slot.role is not Role.POSITION or not isinstance(slot.value, NumberLiteral):
        return slot
    return replace(slot, value=NumberLiteral(slot.value.text, slot.value.span, slot.value.value / 2))


def _polar(word: Word) -> Value:
    """A polar word's value, as any position word's: the tracker turns ``@``/``^`` into X and Y
    (rewriter.pipeline.polar), and an unknown value stays unresolved with its own reason."""
    return word.value
