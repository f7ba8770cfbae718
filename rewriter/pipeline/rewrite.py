"""Rewriting one program: parse, track, correct, plan, splice, verify.

``rewrite_text`` is pure (text in, text out, or a located error); only the
command line and :mod:`rewriter.text.files` touch the file system.
"""

from __future__ import annotations

from collections import Counter
import re
from dataclasses import dataclass, field, replace
from decimal import Decimal

import numpy as np

from rewriter.robot import drive
from rewriter.robot.compensate import affine_counts
from rewriter.pipeline.binding import Binding, Space, binding_for
from rewriter.pipeline.correction import Correction, correct, landing_error
from rewriter.text.edits import Edit, apply_edits, effective_edits, offset_after
from rewriter.errors import (
    AlreadyCompensated,
    CompensationError,
    LocatedError,
    MultipleErrors,
    UnresolvedTarget,
    UnsupportedConstruct,
    VerificationError,
)
from rewriter.pipeline.interior import (
    Commanded,
    Interior,
    PathMaps,
    arc_of,
    commanded_deviations,
    plan_interiors,
    undo_interiors,
)
from rewriter.ir import Diagnostic, Dialect, ModalState, MotionKind, Program, Target
from rewriter.text.limits import check_magnitudes
from rewriter.pipeline.options import (  # noqa: F401 - GALIL_LINE_LENGTH, DEFAULT_MAX_DEVIATION re-exported
    DEFAULT_MAX_DEVIATION,
    GALIL_LINE_LENGTH,
    RewriteOptions,
    Unresolved,
)
from rewriter.pipeline.linearized import UndoError, galil_tags
from rewriter.pipeline.linearized import restorations as linearized_runs
from rewriter.pipeline.marker import add_marker, find_marker, remove_marker
from rewriter.pipeline.splines import SplineInterior, plan_splines
from rewriter.dialects import parse_program
from rewriter.dialects.gcode.evaluate import EvaluationError
from rewriter.robot.path import MAX_DEPTH, radius_mismatches
from rewriter.pipeline.plan import PlannedTarget, decimals_for, plan_edits
from rewriter.pipeline.repeated import arc_problems
from rewriter.pipeline.tool_offsets import tool_offset_notes
from rewriter.robot.signature import Signature
from rewriter.text.source import SourceText, Span
from rewriter.pipeline.track import (
    WRITTEN_ARC_TOLERANCE,
    written_arcs_refused,
    Continuation,
    Issue,
    IssueKind,
    Point,
    Track,
    Resume,
    TrackOptions,
    track_program,
)

@dataclass(frozen=True)
class TargetReport:
    """A rewritten target, for ``--report`` and ``simulate``."""

    line: int
    column: int
    command: str
    intended: tuple[float, ...]  # pose, SI
    original: tuple[float, ...]  # absolute program values as written
    emitted: tuple[float, ...]  # absolute program values after rewriting
    error_before: tuple[float, ...]  # landing pose error of the original command, SI
    error_after: tuple[float, ...]  # landing pose error of the rewritten command, SI
    interior: str = "none"  # "line", "arc kept", "arc linearized", or "none" (rapid, independent axes)
    deviation_before: float | None = None  # largest distance from the intended path, as written, SI
    deviation_after: float | None = None  # the same, rewritten
    lines_added: int = 0


@dataclass(frozen=True)
class RewriteResult:
    """The outcome of rewriting one program."""

    source: SourceText
    dialect: Dialect
    text: str
    edits: tuple[Edit, ...]
    targets: tuple[TargetReport, ...] = ()
    warnings: tuple[str, ...] = ()
    diagnostics: tuple[Diagnostic, ...] = ()
    binding: Binding | None = field(default=None, compare=False)
    #: Per edit, the index in ``targets`` of the target it compensates (None: the marker, or no report).
    #: A Galil BG group's edits are in the statements that set its axes, before the target's own place.
    edit_owners: tuple[int | None, ...] = ()
    continuation: Continuation | None = field(default=None, compare=False)
    #: Galil targets set at run time and corrected in the controller's arithmetic, and the worst rounding
    #: that arithmetic causes in any of them over the actuators' travel, in counts.
    runtime_targets: int = 0
    runtime_rounding: float = 0.0
    #: G-code under cutter compensation: the largest gradient of the correction in its plane, per unit of
    #: tool radius (rewriter.pipeline.tool_offsets); None without cutter compensation.
    cutter_gradient: float | None = None
    #: G-code whose tool length is set after the first robot target: the largest gradient of the correction
    #: along Z over the targets after it, per unit of tool length change; None without such a change.
    tool_length_gradient: float | None = None
    #: What every statement of the output commands, in file order (a split move's pieces each): absolute,
    #: program units; what the read-back checked. The streaming lane checks a part it splices in with it.
    commanded: tuple[tuple[Decimal, ...], ...] = field(default=(), compare=False)

    @property
    def changed(self) -> bool:
        return self.text != self.source.text


def rewrite_text(source: SourceText, dialect: Dialect, signature: Signature,
                 options: RewriteOptions = RewriteOptions(), resume: Resume | None = None) -> RewriteResult:
    """Rewrite one program's text for a signature; raises a located error on failure.

    ``resume``: the text is a part of a G-code program that runs in file order, read from where the
    lines before it left the reader and the machine (the streaming lane hands such parts over).
    """
    if dialect is Dialect.MAVLINK:  # missions: degrees and metres through the site's ENU plane
        from rewriter.dialects.mavlink import rewrite_mission

        return rewrite_mission(source, signature, options)
    if options.undo and dialect is Dialect.GALIL:
        return _undo_galil(source, signature, options)
    result = _rewrite(source, dialect, signature, options, resume=resume)
    if options.undo and dialect is Dialect.GCODE:
        runs = linearized_runs(source)
        if runs:
            return _arcs_restored(result, runs, track_options(signature, result.binding, options))
    return result


def _undo_galil(source: SourceText, signature: Signature, options: RewriteOptions) -> RewriteResult:
    """``--undo`` of a Galil program: refused where a ``CR`` became ``VP`` segments, unless ``--force``.

    The segments, undone, lie on the nominal arc, but the arc itself cannot be
    told from them; with ``--force`` they are undone as segments and the notes go.
    """
    tags = galil_tags(source)
    if tags and not options.force:
        line, match = tags[0]
        raise UndoError(source.location(source.line_span(line).start),
                        f"the rewrite turned {match.group(1)} into {match.group(2)} VP segments; undone they would "
                        "be segments on the nominal arc, not the arc",
                        "rewrite the nominal program again, or pass --force to undo the segments")
    result = _rewrite(source, Dialect.GALIL, signature, options)
    if not tags:
        return result
    lines = [Span(source.line_span(n).start, source.after_line(n)) for n, _ in tags]  # each note and its break
    notes = [Edit(span, source.text[span.start:span.end], "") for span in lines]
    edits = effective_edits([*result.edits, *notes])
    return replace(result, text=apply_edits(source.text, edits), edits=tuple(edits))


def _arcs_restored(result: RewriteResult, runs: tuple[Edit, ...], tracking: TrackOptions) -> RewriteResult:
    """``--undo``: each linearized arc's original line in place of its undone chords.

    The chords, undone, lie on the nominal arc and end where it ends; the
    read-back checks that the arc's line ends there too and that nothing
    else moves.
    """
    outside = [e for e in result.edits if not any(r.span.start <= e.span.start and e.span.end <= r.span.end
                                                  for r in runs)]
    edits = effective_edits([*outside, *runs])
    text = apply_edits(result.source.text, edits)
    _verify_restored(result, text, runs, tracking)
    return replace(result, text=text, edits=tuple(edits))


def _verify_restored(result: RewriteResult, text: str, runs: tuple[Edit, ...], tracking: TrackOptions) -> None:
    """The restored program reads back as the undone one with each run of chords one arc, ending as they did
    (to 0.001 in its units: the undone chord's digits against the arc's own)."""
    source = result.source

    def targets(body: str) -> list[Point]:
        program = parse_program(SourceText(body, source.path), Dialect.GCODE)
        return [p for p in track_program(program, result.binding, tracking).points if p.target is not None]

    undone, restored = targets(result.text), targets(text)
    undone_text = SourceText(result.text, source.path)
    undone_offset = offset_after(list(result.edits))  # where a place of the compensated program is, undone

    def undone_line(offset: int) -> int:
        return undone_text.line_col(undone_offset(offset))[0]

    chords = set()  # the lines of each run but its last, whose chord ends where the arc does
    for run in runs:
        chords |= set(range(undone_line(run.span.start), undone_line(run.span.end)))
    collapsed = [p for p in undone if p.target.line not in chords]
    if len(collapsed) != len(restored):
        raise VerificationError(source.path, f"{len(collapsed)} targets undone, {len(restored)} after the arcs' "
                                             "lines were put back")
    for a, b in zip(collapsed, restored):
        if not np.allclose(a.nominal, b.nominal, rtol=0, atol=1e-3):
            raise VerificationError(source.path, f"line {b.target.line}: the restored arc ends at "
                                                 f"{b.nominal.tolist()}, its undone chords at {a.nominal.tolist()}")


def _rewrite(source: SourceText, dialect: Dialect, signature: Signature, options: RewriteOptions,
             refused_lines: dict[tuple[int, int], str] | None = None, resume: Resume | None = None) -> RewriteResult:
    """:func:`rewrite_text` of G-code and Galil programs; ``refused_lines``: lines (statement spans) that run with
    different values no edit serves, left as written under ``--unresolved warn`` (with the reason)."""
    refused_lines = refused_lines or {}
    read = _read(source, dialect, signature, options, None if resume is None else resume.modal)
    if isinstance(read, RewriteResult):
        return read
    rewrite = _Stages(*read, signature, options, refused_lines, resume)
    rewrite.track()
    rewrite.correct()
    repeated = rewrite.plan()
    if repeated and options.unresolved is Unresolved.WARN:
        # Those lines run as written, every run: unresolved targets, after which the machine's place is
        # forgotten (so nothing later is planned from where they would have left it).
        return _rewrite(source, dialect, signature, options, {**refused_lines, **repeated}, resume)
    rewrite.refuse(repeated)
    return rewrite.splice()


def _read(source: SourceText, dialect: Dialect, signature: Signature, options: RewriteOptions,
          modal: ModalState | None = None) -> tuple[Program, list[Edit], list[str]] | RewriteResult:
    """The program, its marker's edits and its parse warnings; or the result already, for an identity
    signature (which changes nothing and is never an error: the program goes back as it is)."""
    identity = signature.is_identity and options.identity_shortcut and not options.undo
    try:
        program = parse_program(source, dialect, modal)
    except EvaluationError as error:
        if not identity:
            raise
        return RewriteResult(source, dialect, source.text, (),
                             warnings=(f"{error.location}: warning: {error.message} (left as it is: the "
                                       "signature is an identity)",))
    # A part of a program (read from a given state) has no top: the streaming lane looked at the file's.
    marker_edits = [] if modal is not None else _marker_edits(program, signature, options)
    warnings = [_diagnostic_text(source, d) for d in program.diagnostics]
    if identity:
        return RewriteResult(source, dialect, source.text, (), (), tuple(warnings), program.diagnostics)
    check_magnitudes(program)  # before any arithmetic: inf and 1e300 would only come back as NaN
    return program, marker_edits, warnings


class _Stages:
    """One program through track, correct, plan and splice, each a method; what they pass on is kept here.

    Errors are collected stage by stage and raised together (:meth:`refuse`), so a user sees every
    target that fails, not only the first; a stage raises early only where the next has nothing to work on.
    """

    def __init__(self, program: Program, marker_edits: list[Edit], warnings: list[str], signature: Signature,
                 options: RewriteOptions, refused_lines: dict[tuple[int, int], str], resume: Resume | None) -> None:
        self.program, self.source, self.dialect = program, program.source, program.dialect
        self.marker_edits, self.warnings = marker_edits, warnings
        self.signature, self.options, self.refused_lines = signature, options, refused_lines
        self.binding = binding_for(signature, program.dialect)
        self.tracking = replace(track_options(signature, self.binding, options), refused_runs=refused_lines,
                                resume=resume)
        self.errors: list[LocatedError] = []

    def track(self) -> None:
        """Absolute positions, what is unresolved, and what happens between the targets."""
        program, binding, signature, options = self.program, self.binding, self.signature, self.options
        self.tracked = track = track_program(program, binding, self.tracking)
        _refuse_unstated(program, binding, signature, track.points)
        self.runtime = _runtime_plan(program, binding, signature, track)
        errors, notes = _issue_errors(program, track.issues, options)
        self.errors += errors
        self.warnings += notes
        if options.max_deviation is None and not options.undo:
            self.errors += _circles_need_a_tolerance(program, track.points)
        self.interiors = undo_interiors(track.points, binding, signature) if options.undo else plan_interiors(
            track.points, binding, signature, options.max_deviation, options.arcs, measure=options.report)
        splines, self.refused_splines = plan_splines(program, track.points, binding, signature,
                                                     options.max_deviation, options.arcs, options.undo)
        self.interiors.update(splines)
        self.errors += _unreached_errors(program, signature, track.points, self.interiors, options.max_deviation)

    def correct(self) -> None:
        """Every target and split point corrected in one batch; which run as written, and the travel limits."""
        program, options, points = self.program, self.options, self.tracked.points
        self.corrected, self.vias, self.batch = _correct_all(points, self.interiors, self.binding, self.signature,
                                                             options.undo)
        self.as_written = frozenset() if self.batch is None else self.batch.dependent
        self.warnings += _start_warnings(program, self.binding, points, self.as_written)
        if options.unresolved is Unresolved.WARN:  # a refused spline runs as written
            self.as_written |= {index for index, _ in self.refused_splines}
            self.warnings += [f"{e.location}: warning: not compensated, left as written: {e.message}"
                              for _, e in self.refused_splines if e is not None]
        else:
            self.errors += [error for _, error in self.refused_splines if error is not None]
        if self.batch is not None and not options.undo:
            self.errors += _limit_errors(program, self.signature, self.batch)
            if self.errors and not np.isfinite(self.batch.correction.values).all():
                self.raise_errors()  # a target out of reach has no corrected value to spell: what is known now

    def plan(self) -> dict[tuple[int, int], str]:
        """The edits, one per place; returns the lines whose runs no edit serves, with the reason."""
        program, binding, points = self.program, self.binding, self.tracked.points

        def replan(expressions: dict | None = None) -> tuple:
            planned, plan_errors = plan_edits(program, binding, points, self.corrected, self.vias, self.interiors,
                                              undo=self.options.undo, as_written=self.as_written,
                                              expressions=expressions)
            return (planned, plan_errors, *_one_edit_per_place(planned, runs))

        runs = _runs_per_line(program)
        plan, why = replan(), {}
        if plan[3] and not self.options.undo and self.dialect is Dialect.GCODE:
            # One affine expression may serve every run of a line.
            plan, _, why = _expressions_for_runs(replan, plan, runs, points, self.corrected, binding,
                                                 self.signature, self.options.max_deviation, self.source)
        self.planned, plan_errors, self.edits, self.conflicts = plan
        self.errors += plan_errors
        return _repeat_reasons(self.conflicts, why, runs)

    def refuse(self, repeated: dict[tuple[int, int], str]) -> None:
        """Raise every error found so far, with the lines no edit serves and the controller's limits."""
        hint = ("--undo takes a line that runs with different values back only where every run needs the same "
                "edit (a correction written as one expression for every run is not taken off): rewrite the "
                "original program instead" if self.options.undo else
                "one edit cannot serve every run: write the runs out, or pass --unresolved warn")
        self.errors += [CompensationError(self.source.location(key[0]),
                                          f"{self.conflicts[key][0].target.command}: {reason}", hint)
                        for key, reason in repeated.items()]
        if self.runtime is not None:
            self.edits += self.runtime.edits
        if self.dialect is Dialect.GALIL:
            from rewriter.dialects.galil.buffer import overflow_errors

            self.edits = effective_edits(self.edits)
            self.errors += _line_length_errors(self.source, self.edits, self.options.line_length)
            self.errors += overflow_errors(self.program, {p.target.span.start: len(p.pieces) for p in self.planned})
        if self.errors:
            self.raise_errors()

    def raise_errors(self) -> None:
        """The errors found so far, in file order and each once (a line in a loop fails the same way on every
        run), as one error, with the program's warnings (which often say why)."""
        errors = list({e.render(): e for e in sorted(self.errors, key=lambda e: (e.location.line,
                                                                                  e.location.column))}.values())
        error = errors[0] if len(errors) == 1 else MultipleErrors(errors)
        error.warnings = tuple(self.warnings)
        raise error

    def splice(self) -> RewriteResult:
        """The edits applied to the original text, the output read back and checked, and what to report."""
        source, options, planned, track = self.source, self.options, self.planned, self.tracked
        # Sorted and checked for overlaps once; sorting an already sorted list again is linear.
        edits = effective_edits(self.edits)
        if self.dialect is Dialect.GCODE and edits:
            edits = effective_edits(edits + _checksum_edits(source, edits))
        if (edits or options.undo) and options.mark:
            edits = effective_edits(edits + self.marker_edits)
        text = apply_edits(source.text, edits)
        _verify(source, self.dialect, self.binding, text, planned,
                replace(self.tracking, refused_runs=_moved(self.refused_lines, edits)))
        reports = () if options.undo or self.batch is None or not options.report else _reports(
            self.binding, self.signature, planned, self.batch)
        owners = _edit_owners(edits, planned) if reports else ()
        end = _continuation(track, self.corrected, planned, self.as_written) \
            if self.dialect is Dialect.GCODE and not options.undo else None
        tool = _tool_offsets(self.program, track, self.binding, self.signature, options, self.warnings)
        runtime = self.runtime
        return RewriteResult(source, self.dialect, text, tuple(edits), reports, tuple(self.warnings),
                             self.program.diagnostics, self.binding, owners, end,
                             runtime.targets if runtime else 0, runtime.rounding if runtime else 0.0, *tool,
                             commanded=tuple(piece for plan in planned for piece in plan.pieces))


def _tool_offsets(program: Program, track: Track, binding: Binding, signature: Signature, options: RewriteOptions,
                  warnings: list[str]) -> tuple[float | None, float | None]:
    """G-code: the notes on the tool's radius and length offsets join ``warnings``; the two gradients."""
    if options.undo or program.dialect is not Dialect.GCODE:
        return None, None
    notes, cutter, length = tool_offset_notes(program.source, track, binding, signature)
    warnings += notes
    return cutter, length


def _runtime_plan(program: Program, binding: Binding, signature: Signature, track: Track):
    """The edits of a Galil program's run-time targets (rewriter.dialects.galil.runtime); their issues join
    the track's. ``None`` when the program has none."""
    if not track.runtime:
        return None
    from rewriter.dialects.galil.runtime import plan_runtime

    affine = affine_counts(signature)
    assert affine is not None  # the tracker records run-time groups only for an affine signature
    plan = plan_runtime(program, affine, binding.letters, track.runtime)
    track.issues.extend(plan.issues)
    return plan


def plain_move(point: Point) -> bool:
    """A compensated G0/G1 (G90 or G91) with every coordinate known and no offset: a reader can go on after it
    from the absolute position it commands."""
    target = point.target
    if target is None or target.kind not in (MotionKind.RAPID, MotionKind.LINEAR):
        return False
    offset = point.frame is not None and bool(np.any(point.frame))
    return not (offset or point.free or point.rebase or point.retract is not None or point.rescale is not None)


def _continuation(track: Track, corrected: np.ndarray, planned: list[PlannedTarget],
                  as_written: frozenset[int]) -> Continuation | None:
    """Where the program leaves the machine, when its last point is a plain move a reader can go on from."""
    if not track.settled or not track.points or not planned:
        return None
    index, last, plan = len(track.points) - 1, track.points[-1], planned[-1]
    if plan.point is not last or index in as_written or not plain_move(last):
        return None
    return Continuation(tuple(last.nominal.tolist()), tuple(corrected[index].tolist()), plan.pieces[-1], last.units,
                        last.target.modal)


def _reported(point: Point) -> bool:
    """A landing to report: not a G92 / G10 L20, not a canned cycle's R level (its hole is reported)."""
    return not point.rebase and point.retract is None


def _edit_owners(edits: list[Edit], planned: list[PlannedTarget]) -> tuple[int | None, ...]:
    """Which reported target (``_reports`` order) each final edit came from, by where it starts."""
    reported = [plan for plan in planned if _reported(plan.point)]
    by_start = {edit.span.start: i for i, plan in enumerate(reported) for edit in plan.edits}
    return tuple(by_start.get(edit.span.start) for edit in edits)


def _line_key(point: Point) -> tuple[int, int]:
    return (point.target.span.start, point.target.span.end)


def _runs_per_line(program: Program) -> Counter:
    """How many times each statement (span) runs: a G-code loop or subroutine gives a target per run."""
    return Counter((item.span.start, item.span.end) for item in program.items if isinstance(item, Target))


def _one_edit_per_place(planned: list[PlannedTarget], runs: Counter
                        ) -> tuple[list[Edit], dict[tuple[int, int], list[PlannedTarget]]]:
    """Every planned edit once, and the lines that run several times (a G-code loop, a subroutine called
    twice) whose runs plan different edits (or add lines), or whose edit would also change runs that are not
    planned (unresolved ones, which must run as written), with their runs: one edit cannot serve them."""
    by_line: dict[tuple[int, int, bool], list[PlannedTarget]] = {}
    for plan in planned:
        if plan.point.repeat is not None and plan.point.repeat[0] > 0:
            continue  # a later hole of a G91 canned cycle: the same run of the line as its first
        by_line.setdefault((*_line_key(plan.point), plan.point.retract is None), []).append(plan)
    edits: list[Edit] = []
    conflicts: dict[tuple[int, int], list[PlannedTarget]] = {}
    for (start, end, _), plans in by_line.items():
        first = plans[0]
        if len(plans) == 1 and runs[(start, end)] == 1:  # a line that runs once: nothing to compare
            edits += first.edits
            continue
        planned_runs = len({id(p.target) for p in plans})
        # A split adds lines after the statement, which then run with every run: only one edit per run.
        texts = _edit_texts(first)
        differ = any(_edit_texts(p) != texts or p.lines_added for p in plans)
        unplanned = planned_runs < runs[(start, end)] and bool(texts)
        if (planned_runs > 1 and differ) or unplanned:
            conflicts.setdefault((start, end), []).extend(plans)
        else:
            edits += first.edits
    return edits, conflicts


def _expressions_for_runs(replan, plan: tuple, runs: Counter, points: list[Point], corrected: np.ndarray,
                          binding: Binding, signature: Signature, tolerance: float | None, source: SourceText
                          ) -> tuple:
    """Lines whose runs need different edits, written as one affine expression where it serves them all
    (rewriter.pipeline.repeated). A plan is (planned, plan errors, edits, conflicts); ``replan(expressions)``
    makes one. A line is tried again when the lines around it have become expressions since (the machine is
    elsewhere before it: an expression's value is not rounded to the written digits), and a line whose arcs
    fail as planned is dropped for good. Returns the last plan, the expressions and why the other lines
    could not be one."""
    expressions: dict = {}
    why: dict = {}
    tried: dict = {}  # line -> the expression lines there were when it was last tried
    failed_arcs: set = set()
    dropped = False
    while True:
        fresh = {key: plans for key, plans in plan[3].items()
                 if key not in failed_arcs and tried.get(key) != expressions.keys()
                 and not _partly_followed(key, plans, runs)}
        tried.update(dict.fromkeys(fresh, set(expressions)))
        found, reasons = _expression_lines(fresh, points, corrected, binding, signature, source) if fresh else ({}, {})
        why.update(reasons)
        expressions.update(found)
        if not found and not dropped:
            return plan, expressions, why
        plan = replan(expressions)
        # An arc is checked as planned (its start is where the run before leaves the machine).
        problems = arc_problems({key: [p for p in plan[0] if _line_key(p.point) == key] for key in expressions},
                                binding, signature, tolerance)
        why.update(problems)
        failed_arcs |= problems.keys()
        expressions = {key: line for key, line in expressions.items() if key not in problems}
        dropped = bool(problems)


def _expression_lines(conflicts: dict, points: list[Point], corrected: np.ndarray, binding: Binding,
                      signature: Signature, source: SourceText):
    """rewriter.pipeline.repeated for the conflicting lines' plain runs (a canned cycle's R level is not one)."""
    from rewriter.pipeline.repeated import expression_lines

    runs_of = {key: [p.point for p in plans if p.point.retract is None] for key, plans in conflicts.items()}
    starts_of = {key: [p.start for p in plans if p.point.retract is None] for key, plans in conflicts.items()}
    indices = {id(point): i for i, point in enumerate(points)}
    return expression_lines(runs_of, starts_of, indices, corrected, binding, signature, source)


def _moved(spans: dict[tuple[int, int], str], edits: list[Edit]) -> dict[tuple[int, int], str]:
    """Spans of the source (none inside an edit) where they are in the edited text: shifted by the edits
    that end before them (``edits`` sorted, not overlapping)."""
    if not spans:
        return spans
    after = offset_after(edits)
    return {(after(start), after(start) + end - start): reason for (start, end), reason in spans.items()}


def _repeat_reasons(conflicts: dict, why: dict, runs: Counter) -> dict[tuple[int, int], str]:
    """Why each line whose runs need different edits is refused."""
    reasons = {}
    for key, plans in conflicts.items():
        if _partly_followed(key, plans, runs):
            reasons[key] = (f"the line is executed {runs[key]} times, and on some runs where the machine is "
                            "cannot be followed, so one edit would change runs that must stay as written")
            continue
        detail = f" ({why[key]})" if key in why else ""
        reasons[key] = (f"the line is executed {runs[key]} times with different values, and its runs need "
                        f"different corrections{detail}")
    return reasons


def _partly_followed(key: tuple[int, int], plans: list[PlannedTarget], runs: Counter) -> bool:
    return len({id(p.target) for p in plans}) < runs[key]


def _edit_texts(plan: PlannedTarget) -> list[tuple[int, int, str]]:
    return sorted((e.span.start, e.span.end, e.new_text) for e in plan.edits if not e.is_noop)


def track_options(signature: Signature, binding: Binding, options: RewriteOptions) -> TrackOptions:
    """``--start`` and the signature's home positions, per model coordinate."""
    mapping = signature.gcode
    if binding.space is Space.COUNTS:  # Galil: run-time targets are corrected where the correction is affine
        return TrackOptions(options.start, runtime_affine=not options.undo and affine_counts(signature) is not None)
    if mapping is None:
        return TrackOptions(options.start)
    names = signature.kinematics.pose_names if binding.space is Space.CARTESIAN else signature.kinematics.joint_names
    index = {name: i for i, name in enumerate(names)}
    return TrackOptions(options.start, {index[n]: v for n, v in mapping.home.items()},
                        {index[n]: v for n, v in mapping.g30.items()},
                        {system: {index[n]: v for n, v in origin.items()}
                         for system, origin in mapping.work_offsets.items()})


def _refuse_unstated(program: Program, binding: Binding, signature: Signature, points: list[Point]) -> None:
    """Targets before the program states a pose component the model cannot do without (an arm's A B C)."""
    required = {signature.kinematics.pose_names.index(n) for n in signature.kinematics.requires_stated}
    if binding.space is not Space.CARTESIAN or not required:
        return
    errors: list[LocatedError] = []
    for point in points:
        missing = sorted(set(point.free) & required) if point.target is not None else []
        if missing:
            letters = " ".join(str(binding.letters[i]) for i in missing)
            errors.append(CompensationError(
                program.source.location(point.target.span.start),
                f"{point.target.command}: the program has not stated {letters} before this target; a "
                f"{signature.kinematics.name} Cartesian program gives the tool's whole pose (X Y Z and the "
                "orientation words), since no value of a missing one can be assumed",
                f"state {letters} on this move or before it, or give --start "
                f"{','.join(f'{binding.letters[i]}=...' for i in missing)}"))
    if errors:
        raise errors[0] if len(errors) == 1 else MultipleErrors(errors)


def _start_warnings(program: Program, binding: Binding, points: list[Point], as_written: frozenset[int]) -> list[str]:
    """Moves before the program states every axis whose correction depends on the axes it has not."""
    warnings = []
    for index in sorted(as_written):
        point = points[index]
        target = point.target
        letters = ", ".join(binding.letters[i] for i in sorted(point.free))
        location = program.source.location(target.span.start)
        hint = "" if "has not set it yet" not in point.free_why else (
            f"; give --start {','.join(f'{binding.letters[i]}=...' for i in sorted(point.free))}")
        warnings.append(
            f"{location}: warning: left as written: {target.command}: the position of axis {letters} is "
            f"unknown ({point.free_why}), and on this robot the correction of the others depends on it{hint}")
    return warnings


def _circles_need_a_tolerance(program: Program, points: list[Point]) -> list[LocatedError]:
    """Galil CR arcs are rewritten as VP chords, which needs a deviation tolerance to choose them."""
    return [UnsupportedConstruct(
        program.source.location(p.target.span.start),
        "CR: a Galil arc is compensated as VP segments on the intended arc, chosen by the deviation "
        "tolerance, and --max-deviation none gives none", "give --max-deviation a length")
        for p in points if p.target is not None and p.target.kind is MotionKind.CIRCLE]


@dataclass(frozen=True)
class _Batch:
    """Every corrected row of a program: each target's split points, then its end point."""

    points: list[Point]  # the target point of each row
    is_end: np.ndarray  # bool per row: the target's own end point (not a split point)
    units: list[str | None]
    correction: Correction
    rows: np.ndarray  # the values corrected: the points' nominal, free coordinates held at a reference pose
    #: Points with free coordinates whose correction depends on them: their statements stay as written.
    dependent: frozenset[int] = frozenset()


def _correct_all(points: list[Point], interiors: dict[int, Interior], binding: Binding, signature: Signature,
                 undo: bool) -> tuple[np.ndarray, dict[int, np.ndarray], _Batch | None]:
    """Correct all targets and split points of a program in one batch."""
    rows: list[np.ndarray] = []
    owners: list[int] = []  # the point index each row belongs to
    is_end: list[bool] = []
    for index, point in enumerate(points):
        if point.target is None or point.rebase:
            continue
        interior = interiors.get(index)
        vias = [] if interior is None or interior.via is None else list(interior.via)
        rows += [*vias, point.nominal]
        owners += [index] * (len(vias) + 1)
        is_end += [False] * len(vias) + [True]
    corrected = np.array([p.nominal for p in points], dtype=float)
    if not rows:
        return corrected, {}, None
    units = [points[i].units for i in owners]
    rows = np.array(rows)
    free_rows = [r for r, owner in enumerate(owners) if points[owner].free]
    dependent: set[int] = set()
    if free_rows and not undo:
        probes = _reference_poses(binding, signature, units)
        for r in free_rows:
            rows[r, list(points[owners[r]].free)] = probes[r, 0, list(points[owners[r]].free)]
        dependent = {owners[r] for r in _depends_on_free(binding, signature, rows, units, free_rows,
                                                         [points[owners[r]] for r in free_rows], probes)}
    correction = correct(binding, signature, rows, units, undo=undo)
    vias: dict[int, list[np.ndarray]] = {}
    for row, (owner, end) in enumerate(zip(owners, is_end)):
        if end:
            corrected[owner] = correction.values[row]
        else:
            vias.setdefault(owner, []).append(correction.values[row])
    batch = _Batch([points[i] for i in owners], np.array(is_end), units, correction, rows, frozenset(dependent))
    return corrected, {k: np.array(v) for k, v in vias.items()}, batch


def _reference_poses(binding: Binding, signature: Signature, units: list[str | None]) -> np.ndarray:
    """Per row, three values of every coordinate at which to hold one the program has not stated.

    Shape (rows, 3, n), program units: the nominal robot at the middle of
    every actuator's travel, and at a quarter and three quarters of it.
    """
    travel = np.array([a.travel for a in signature.actuators], dtype=float)
    joints = travel[:, 0] + np.array([[0.5], [0.25], [0.75]]) * (travel[:, 1] - travel[:, 0])
    if binding.space is Space.CARTESIAN:
        joints = signature.kinematics.forward(signature.nominal, joints)
    elif binding.space is Space.COUNTS:
        joints = drive.counts_from_joints(signature.actuators, joints, real=False)
    scales = np.array([binding.si_scale(u) if binding.space is not Space.COUNTS else np.ones(len(binding.letters))
                       for u in units])
    return joints[None, :, :] / scales[:, None, :]


def _depends_on_free(binding: Binding, signature: Signature, rows: np.ndarray, units: list[str | None],
                     free_rows: list[int], points: list[Point], probes: np.ndarray) -> list[int]:
    """The rows (of ``free_rows``) whose other coordinates' correction changes with their free ones.

    Each row is corrected again with its free coordinates at the other two
    reference values; a change of more than a tenth of the written
    resolution in any coordinate the statement commands means the
    correction depends on where the free axes are.
    """
    trial = []
    for r, point in zip(free_rows, points):
        for k in (1, 2):
            row = rows[r].copy()
            row[list(point.free)] = probes[r, k, list(point.free)]
            trial.append(row)
    trial_units = [units[r] for r in free_rows for _ in (1, 2)]
    base = correct(binding, signature, rows[free_rows], [units[r] for r in free_rows]).values
    moved = correct(binding, signature, np.array(trial), trial_units).values.reshape(len(free_rows), 2, -1)
    dependent = []
    for j, (r, point) in enumerate(zip(free_rows, points)):
        kept = [i for i in range(rows.shape[1]) if i not in point.free]
        resolution = np.array([10.0 ** -decimals_for(binding, i, units[r]) for i in kept])
        change = np.abs(moved[j][:, kept] - base[j, kept]).max(axis=0)
        if not np.all(change <= 0.1 * resolution):
            dependent.append(r)
    return dependent


def _marker_edits(program: Program, signature: Signature, options: RewriteOptions) -> list[Edit]:
    source = program.source
    marker = find_marker(source)
    if options.undo:
        if marker is None:
            raise CompensationError(
                source.location(0), "the program carries no rewriter marker, so it was not compensated",
                "--undo only takes programs that rewriter compensated")
        if not signature.hash.startswith(marker.hash):
            raise CompensationError(
                source.location(marker.span.start),
                f"the program was compensated for {marker.serial} with signature {marker.hash}, "
                f"not with this signature ({signature.hash[:16]})",
                "undo with the signature named in the marker")
        return [remove_marker(source, marker)]
    if marker is not None and not options.force:
        raise AlreadyCompensated(
            source.location(marker.span.start),
            f"the program was already compensated for {marker.serial} (signature {marker.hash})",
            "rewriting it again would compensate twice; rewrite the original, use --undo, or --force")
    return [add_marker(source, program.dialect, signature.serial, signature.hash, signature.model)]


def _issue_errors(program: Program, issues: list[Issue], options: RewriteOptions):
    errors: list[LocatedError] = []
    notes: list[str] = []
    for issue in issues:
        location = program.source.location(program.source.line_span(issue.line).start + issue.column - 1)
        if issue.kind is IssueKind.NOTE:
            notes.append(f"{location}: note: {issue.command}: {issue.message}")
        elif issue.kind is IssueKind.START:
            notes.append(f"{location}: warning: left as written: {issue.command}: {issue.message}")
        elif options.unresolved is Unresolved.WARN:
            what = "unresolved target" if issue.kind is IssueKind.UNRESOLVED else "not compensated"
            notes.append(f"{location}: warning: {what}, left as written: {issue.command}: {issue.message}")
        elif issue.kind is IssueKind.UNSUPPORTED:
            errors.append(UnsupportedConstruct(
                location, f"{issue.command}: {issue.message}",
                "or pass --unresolved warn to leave it as written (uncompensated) and be told"))
        else:
            errors.append(UnresolvedTarget(
                location, f"{issue.command}: {issue.message}",
                "give the target as a plain number, or pass --unresolved warn to leave it as written"))
    return errors, notes


def _limit_errors(program: Program, signature: Signature, batch: _Batch) -> list[LocatedError]:
    """Targets the identified robot cannot reach: no convergence, or out of an actuator's travel.

    Split points are checked like end points; one error per target is enough.
    """
    errors: dict[int, LocatedError] = {}
    correction = batch.correction
    for row in rows_beyond_limits(signature, correction.converged, correction.real_joints):
        target = batch.points[row].target
        if target.span.start not in errors:
            reason = None if correction.reasons is None else correction.reasons[row]
            error = limit_error(program, signature, target, correction.converged[row], correction.real_joints[row],
                                reason)
            if error is not None:
                errors[target.span.start] = error
    return list(errors.values())


def rows_beyond_limits(signature: Signature, converged: np.ndarray, joints: np.ndarray) -> list[int]:
    """The rows that did not converge or have a joint outside its actuator's travel, in order.

    ``joints`` has shape (rows, actuators); a NaN joint counts as outside, as
    a failed comparison does in :func:`limit_error`.
    """
    joints = np.asarray(joints, dtype=float)
    if not len(joints):
        return []
    count = min(len(signature.actuators), joints.shape[1])
    low = np.array([a.travel[0] for a in signature.actuators[:count]], dtype=float) - 1e-12
    high = np.array([a.travel[1] for a in signature.actuators[:count]], dtype=float) + 1e-12
    inside = (joints[:, :count] >= low) & (joints[:, :count] <= high)
    return np.flatnonzero(~np.asarray(converged, dtype=bool) | ~inside.all(axis=1)).tolist()


def limit_error(program: Program, signature: Signature, target: Target, ok: bool,
                joints: np.ndarray, reason: str | None = None) -> LocatedError | None:
    """The error of one row: no convergence (with the model's reason when it gives one), or the first joint
    outside its travel."""
    location = program.source.location(target.span.start)
    if not ok and reason is not None:
        return CompensationError(location, f"{target.command}: no joints for this target: {reason}",
                                 "move the target, or reach it in the configuration the program keeps")
    if not ok:
        # A model that knows why (a grid model: the command leaves its error map) says so.
        explain = getattr(signature.kinematics, "outside_reason", None)
        reason = explain and explain(signature.identified, joints, signature.length_scale, signature.length_unit)
        if reason:
            return CompensationError(location, f"{target.command}: {reason}",
                                     "measure the map over the whole work area, or keep the program inside it")
        return CompensationError(
            location, f"{target.command}: the inverse kinematics did not converge for this target",
            "check that it is reachable")
    kinds = signature.kinematics.joint_kinds
    for actuator, joint, kind in zip(signature.actuators, joints, kinds):
        low, high = actuator.travel
        if not low - 1e-12 <= joint <= high + 1e-12:
            angle = kind == "revolute"  # a revolute joint's travel is in the angle unit
            scale = signature.angle_scale if angle else signature.length_scale
            unit = signature.angle_unit if angle else signature.length_unit
            return CompensationError(
                location,
                f"{target.command}: joint {actuator.joint} (axis {actuator.axis}) would go to "
                f"{joint / scale:.6g} {unit}, outside its travel [{low / scale:g}, {high / scale:g}] {unit}",
                "the target is outside the identified robot's workspace")
    return None


def _unreached_errors(program: Program, signature: Signature, points: list[Point], interiors: dict[int, Interior],
                      tolerance: float | None) -> list[LocatedError]:
    """Segments that splitting cannot bring within ``--max-deviation`` (path.subdivide's last level)."""
    errors = []
    for index, interior in sorted(interiors.items()):
        if interior.reached:
            continue
        target = points[index].target
        errors.append(CompensationError(
            program.source.location(target.span.start),
            f"{target.command}: {2**MAX_DEPTH} pieces still leave this move more than "
            f"{tolerance / signature.length_scale:g} {signature.length_unit} off its path",
            "use a larger --max-deviation, or split the move in the program"))
    return errors


#: A Marlin checksum at the end of a line (before an optional ; comment), as grammars/gcode.lark reads it.
_CHECKSUM = re.compile(r"\*[ \t]*(\d+)(?=[ \t]*(?:;[^\r\n]*)?$)")


def _checksum_edits(source: SourceText, edits: list[Edit]) -> list[Edit]:
    """New Marlin ``*`` checksums for the edited lines that carry one.

    Marlin's checksum is the XOR of every byte of the line before the ``*``
    (Marlin's ``GCodeQueue``, RepRap's G-code wiki): a line whose numbers
    changed would be refused by the printer with its old one. ``edits`` are
    sorted and checked.
    """
    by_line: dict[int, list[Edit]] = {}
    for edit in edits:
        by_line.setdefault(source.line_col(edit.span.start)[0], []).append(edit)
    checksums = []
    for line, line_edits in by_line.items():
        span = source.line_span(line)
        match = _CHECKSUM.search(source.text[span.start:span.end])
        if match is None:
            continue
        rewritten = re.split(r"\r\n|\r|\n", _rewritten_line(source, span, line_edits))[0]
        star = _CHECKSUM.search(rewritten)
        if star is None:
            continue
        value = 0
        for byte in rewritten[:star.start()].encode("latin-1"):
            value ^= byte
        digits = Span(span.start + match.start(1), span.start + match.end(1))
        checksums.append(Edit(digits, match.group(1), str(value)))
    return checksums


def _line_length_errors(source: SourceText, edits: list[Edit], limit: int) -> list[LocatedError]:
    """Galil lines the rewrite makes longer than the controller takes.

    Each input line is rewritten on its own with the edits that fall in it
    (numbers, added words, added statements and lines after it); every line
    that results is checked. A line that was already long and did not grow
    is left to the user, as it was. ``edits`` are sorted and checked, as
    ``effective_edits`` gives them.
    """
    by_line: dict[int, list[Edit]] = {}
    for edit in edits:
        by_line.setdefault(source.line_col(edit.span.start)[0], []).append(edit)
    errors: list[LocatedError] = []
    for line, line_edits in sorted(by_line.items()):
        span = source.line_span(line)
        old = span.end - span.start
        too_long = [n for n in _line_lengths(source, span, line_edits) if n > limit and n > old]
        if too_long:
            errors.append(CompensationError(
                source.location(span.start),
                f"the compensated line would be {too_long[0]} characters long, over the controller's "
                f"limit of {limit}",
                "split the line at a ';', or pass --line-length for a controller that takes more"))
    return errors


def _line_lengths(source: SourceText, span: Span, edits: list[Edit]) -> list[int]:
    """The lengths of the lines that line ``span`` becomes with ``edits``."""
    length = _one_line_length(source, span, edits)
    if length is not None:
        return [length]
    return [len(piece) for piece in re.split(r"\r\n|\r|\n", _rewritten_line(source, span, edits))]


def _one_line_length(source: SourceText, span: Span, edits: list[Edit]) -> int | None:
    """The length of a line after ``edits`` when they keep it one line, counted without splicing.

    ``None`` when an edit adds a line break, reaches past the line or does not
    match the text (splicing then adds the lines, or reports the mismatch).
    """
    length = span.end - span.start
    text = source.text
    for edit in edits:
        start, end = edit.span.start, edit.span.end
        if start < span.start or end > span.end or "\n" in edit.new_text or "\r" in edit.new_text:
            return None
        if text[start:end] != edit.old_text:
            return None
        length += len(edit.new_text) - (end - start)
    return length


def _rewritten_line(source: SourceText, span: Span, edits: list[Edit]) -> str:
    """Line ``span`` of ``source`` with ``edits`` applied (with any lines they add)."""
    shifted = [Edit(Span(e.span.start - span.start, e.span.end - span.start), e.old_text, e.new_text)
               for e in edits]
    return apply_edits(source.text[span.start:span.end], shifted)


def _verify(source: SourceText, dialect: Dialect, binding: Binding, text: str,
            planned: list[PlannedTarget], options: TrackOptions | None = None) -> None:
    """Re-read the output and check it commands exactly the planned positions.

    Every statement's end point must be what was planned (split pieces
    included), and every arc must pass a controller's radius check.
    """
    resume = None if options is None else options.resume
    program = _read_back(SourceText(text, source.path, source.first_line), dialect,
                         None if resume is None else resume.modal)
    if resume is not None:  # the output's reader starts where the text before commands the machine
        end = replace(resume.end, nominal=tuple(float(v) for v in resume.end.commanded))
        options = replace(options, resume=replace(resume, end=end))
    track = track_program(program, binding, options)
    again = [p for p in track.points if p.target is not None]
    pieces = [(plan.point, piece) for plan in planned for piece in plan.pieces]
    if len(again) != len(pieces):
        raise VerificationError(source.path, f"{len(pieces)} statements planned, {len(again)} read back")
    expected = [np.array([float(v) for v in piece]) for _, piece in pieces]
    close = _rows_close([point.nominal for point in again], expected)
    # Only rows that fail or carry an arc need a look, in file order (the first problem is reported).
    for row in (i for i, point in enumerate(again) if not close[i] or point.arc is not None):
        point, target = again[row], pieces[row][0].target
        if not close[row]:
            raise VerificationError(
                source.path, f"line {target.line}: read back {point.nominal.tolist()}, planned {expected[row].tolist()}")
        _check_arc_radius(source.path, point, pieces[row][0])
    for point, plan in zip([p for p in again if p.arc is not None],
                           [p for p in planned if p.interior is not None and p.interior.keep_arc]):
        _check_arc_sweep(source.path, point, plan)
    kept = [p for p in planned if isinstance(p.interior, SplineInterior) and p.interior.keep]
    for point, plan in zip([p for p in again if p.spline is not None and p.spline.code != "G5.2"], kept,
                           strict=True):
        _check_spline_controls(source.path, point, plan)


def _check_spline_controls(path: str, point: Point, plan: PlannedTarget) -> None:
    """A kept G5/G5.1 reads back with the control points planned: the commanded start plus the mapped I J,
    the commanded end plus the mapped P Q (to the printed digits, as arcs' radii are)."""
    plane = list(point.spline.plane)
    offsets = plan.interior.offsets
    start, end = _floats(plan.start)[plane], _floats(plan.commanded)[plane]
    expected = [start + np.array([offsets["I"], offsets["J"]])]
    if point.spline.code == "G5":
        expected.append(end + np.array([offsets["P"], offsets["Q"]]))
    slack = WRITTEN_ARC_TOLERANCE[point.units]
    for read, wanted in zip(point.spline.controls, expected, strict=True):
        if np.abs(read - wanted).max() > slack:
            raise VerificationError(path, f"line {plan.target.line}: the spline's control point reads back at "
                                          f"{read.tolist()}, planned {wanted.tolist()}")


def _read_back(output: SourceText, dialect: Dialect, modal: ModalState | None = None) -> Program:
    """The output as the reader sees it, for :func:`_verify`.

    A Galil read-back leaves out the warnings that need a pass over the whole
    program (rewriter.dialects.galil.read ``program_warnings``): the check looks
    only at what the tracker makes of the output, and the tracker reads none
    of them. The lines are read and tracked in full, as for any dialect.
    """
    if dialect is not Dialect.GALIL:
        return parse_program(output, dialect, modal)
    from rewriter.dialects.galil.read import parse_galil
    from rewriter.text.limits import check_limits

    check_limits(output, dialect)  # as parse_program does: a line no controller takes is an error here too
    return parse_galil(output, program_warnings=False)


def _rows_close(read: list[np.ndarray], planned: list[np.ndarray]) -> list[bool]:
    """Per row, ``np.allclose(read, planned, rtol=0, atol=1e-9 * max(1, max |planned|))``, all rows at once.

    Rows of unequal length (which a read-back of another shape could give)
    are compared one by one, with the same rule.
    """
    if not planned:
        return []
    if len({len(row) for row in read} | {len(row) for row in planned}) != 1:
        return [bool(np.allclose(a, b, rtol=0, atol=1e-9 * max(1.0, np.abs(b).max()))) for a, b in zip(read, planned)]
    a, b = np.array(read, dtype=float), np.array(planned, dtype=float)
    atol = 1e-9 * np.maximum(1.0, np.abs(b).max(axis=1))
    finite = np.isfinite(a) & np.isfinite(b)
    # np.isclose: finite pairs within atol, infinite ones only when equal; NaN never.
    with np.errstate(invalid="ignore"):
        within = np.where(finite, np.abs(a - b) <= atol[:, None], a == b)
    return within.all(axis=1).tolist()


def _check_arc_sweep(path: str, point: Point, plan: PlannedTarget) -> None:
    """A kept arc must turn as far as the intended one (no full turn gained or lost)."""
    read = arc_of(point).sweep
    if abs(read - plan.interior.arc.sweep) > np.pi / 2:
        raise VerificationError(path, f"line {plan.target.line}: the kept arc would turn {np.degrees(read):.1f}°, "
                                      f"the program means {np.degrees(plan.interior.arc.sweep):.1f}°")


def _check_arc_radius(path: str, point: Point, planned: Point) -> None:
    """A read-back arc passes a controller's check and is as round as the program's own (``planned``'s)."""
    plane = list(point.arc.plane)
    start, end, centre = point.start[None, plane], point.nominal[None, plane], point.arc.centre[None]
    own = 0.0
    if planned.arc is not None and planned.start is not None:
        own = radius_mismatches(planned.start[None, plane], planned.nominal[None, plane], planned.arc.centre[None])
    if written_arcs_refused(start, end, centre, [point.units], own)[0]:
        mismatch = float(radius_mismatches(start, end, centre)[0])
        raise VerificationError(path, f"line {point.target.line}: the arc's start and end radii differ by "
                                      f"{mismatch:.6g}, more than a controller accepts")


def _reports(binding: Binding, signature: Signature, planned: list[PlannedTarget],
             batch: _Batch, interiors: dict | None = None) -> tuple[TargetReport, ...]:
    planned = [plan for plan in planned if _reported(plan.point)]
    ends = batch.is_end & np.array([_reported(point) for point in batch.points], dtype=bool)
    intended = batch.correction.intended[ends]
    units = [u for u, end in zip(batch.units, ends) if end]
    # Free coordinates are held where they were corrected (the rows), so their error means something.
    original = batch.rows[ends]
    emitted = np.array([[float(v) for v in p.commanded] for p in planned])
    for i, plan in enumerate(planned):
        emitted[i, list(plan.point.free)] = original[i, list(plan.point.free)]
    before = landing_error(binding, signature, original, units, intended)
    after = landing_error(binding, signature, emitted, units, intended)
    # A spline's path is measured where it is planned (rewriter.pipeline.splines), against its own curve.
    segments = [Commanded(plan.point, plan.interior, _floats(plan.start), np.array([_floats(p) for p in plan.pieces]),
                          None if plan.centre is None else _floats(plan.centre))
                for plan in planned if plan.interior is not None and not isinstance(plan.interior, SplineInterior)]
    deviations = iter(commanded_deviations(segments, PathMaps(binding, signature)))
    reports = []
    for i, plan in enumerate(planned):
        interior = plan.interior
        kind, before_path, after_path = "none", None, None
        if isinstance(interior, SplineInterior):
            kind = "spline kept" if interior.keep else "spline linearized"
            before_path, after_path = interior.deviation_before, interior.deviation_after
        elif interior is not None:
            kind = "line" if interior.arc is None else ("arc kept" if interior.keep_arc else "arc linearized")
            before_path, after_path = interior.deviation_before, next(deviations)
        reports.append(TargetReport(
            plan.target.line, plan.target.column, plan.target.command, tuple(intended[i]), tuple(original[i]),
            tuple(emitted[i]), tuple(before[i]), tuple(after[i]), kind, before_path, after_path, plan.lines_added))
    return tuple(reports)


def _floats(values) -> np.ndarray:
    return np.array([float(v) for v in values])


def _diagnostic_text(source: SourceText, diagnostic: Diagnostic) -> str:
    return (f"{source.path}:{diagnostic.line}:{diagnostic.column}: {diagnostic.severity.value}: "
            f"{diagnostic.message}")


__all__ = ["GALIL_LINE_LENGTH", "RewriteOptions", "RewriteResult", "TargetReport", "rewrite_text"]
