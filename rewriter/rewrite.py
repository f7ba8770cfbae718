"""Rewriting one program: parse, track, correct, plan, splice, verify.

``rewrite_text`` is pure (text in, text out, or a located error); only the
command line and :mod:`rewriter.files` touch the file system.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rewriter.binding import Binding, binding_for
from rewriter.correction import Correction, correct, landing_error
from rewriter.emit import Edit, apply_edits, effective_edits
from rewriter.errors import (
    AlreadyCompensated,
    CompensationError,
    LocatedError,
    MultipleErrors,
    UnresolvedTarget,
    UnsupportedConstruct,
    VerificationError,
)
from rewriter.ir import Diagnostic, Dialect, Program
from rewriter.marker import add_marker, find_marker, remove_marker
from rewriter.parse import parse_program
from rewriter.plan import PlannedTarget, plan_edits
from rewriter.signature import Signature
from rewriter.source import SourceText
from rewriter.track import Issue, IssueKind, Point, track_program

#: Galil controllers take at most 80 characters a line (DMC-40x0/41x3; error 60 otherwise).
GALIL_LINE_LENGTH = 80


@dataclass(frozen=True)
class RewriteOptions:
    """How to rewrite: policy for unresolved targets, force, undo, controller limits."""

    unresolved: str = "error"  # "error" | "warn"
    force: bool = False
    undo: bool = False
    line_length: int = GALIL_LINE_LENGTH
    identity_shortcut: bool = True  # an identity signature returns the program untouched, never an error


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

    @property
    def changed(self) -> bool:
        return self.text != self.source.text


def rewrite_text(source: SourceText, dialect: Dialect, signature: Signature,
                 options: RewriteOptions = RewriteOptions()) -> RewriteResult:
    """Rewrite one program's text for a signature; raises a located error on failure."""
    program = parse_program(source, dialect)
    marker_edits = _marker_edits(program, signature, options)
    warnings = [_diagnostic_text(source, d) for d in program.diagnostics]
    if signature.is_identity and options.identity_shortcut and not options.undo:
        return RewriteResult(source, dialect, source.text, (), (), tuple(warnings), program.diagnostics)
    binding = binding_for(signature, dialect)
    track = track_program(program, binding)
    errors, notes = _issue_errors(program, track.issues, options)
    warnings += notes
    targets = [i for i, p in enumerate(track.points) if p.target is not None]
    corrected = np.array([p.nominal for p in track.points], dtype=float)
    correction = None
    if targets:
        values = corrected[targets]
        units = [track.points[i].units for i in targets]
        correction = correct(binding, signature, values, units, undo=options.undo)
        corrected[targets] = correction.values
        if not options.undo:
            errors += _limit_errors(program, signature, [track.points[i] for i in targets], correction)
    planned, plan_errors = plan_edits(program, binding, track.points, corrected, undo=options.undo)
    errors += plan_errors
    edits = [e for p in planned for e in p.edits]
    if dialect is Dialect.GALIL:
        errors += _line_length_errors(source, edits, options.line_length)
    if errors:
        raise errors[0] if len(errors) == 1 else MultipleErrors(errors)
    if effective_edits(edits) or options.undo:
        edits += marker_edits
    text = apply_edits(source.text, edits)
    _verify(source, dialect, binding, text, planned)
    reports = () if options.undo or correction is None else _reports(
        binding, signature, planned, correction, [track.points[i].units for i in targets])
    return RewriteResult(source, dialect, text, tuple(effective_edits(edits)), reports,
                         tuple(warnings), program.diagnostics, binding)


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
        if issue.kind is IssueKind.UNSUPPORTED:
            errors.append(UnsupportedConstruct(location, f"{issue.command}: {issue.message}"))
        elif options.unresolved == "warn":
            notes.append(f"{location}: warning: unresolved target left as written: {issue.command}: "
                         f"{issue.message}")
        else:
            errors.append(UnresolvedTarget(
                location, f"{issue.command}: {issue.message}",
                "give the target as a plain number, or pass --unresolved warn to leave it as written"))
    return errors, notes


def _limit_errors(program: Program, signature: Signature, points: list[Point],
                  correction: Correction) -> list[LocatedError]:
    """Targets the identified robot cannot reach: no convergence, or out of an actuator's travel."""
    errors: list[LocatedError] = []
    scale = signature.length_scale
    for point, ok, joints in zip(points, correction.converged, correction.real_joints):
        target = point.target
        location = program.source.location(target.span.start)
        if not ok:
            errors.append(CompensationError(location, f"{target.command}: the inverse kinematics did "
                                            "not converge for this target", "check that it is reachable"))
            continue
        for actuator, joint in zip(signature.actuators, joints):
            low, high = actuator.travel
            if not low - 1e-12 <= joint <= high + 1e-12:
                errors.append(CompensationError(
                    location,
                    f"{target.command}: joint {actuator.joint} (axis {actuator.axis}) would go to "
                    f"{joint / scale:.6g} {signature.length_unit}, outside its travel "
                    f"[{low / scale:g}, {high / scale:g}] {signature.length_unit}",
                    "the target is outside the identified robot's workspace"))
    return errors


def _line_length_errors(source: SourceText, edits: list[Edit], limit: int) -> list[LocatedError]:
    errors: list[LocatedError] = []
    growth: dict[int, int] = {}
    for edit in effective_edits(edits):
        line, _ = source.line_col(edit.span.start)
        growth[line] = growth.get(line, 0) + len(edit.new_text) - len(edit.old_text)
    for line, extra in sorted(growth.items()):
        old = len(source.line_text(line))
        if extra > 0 and old + extra > limit:
            errors.append(CompensationError(
                source.location(source.line_span(line).start),
                f"the compensated line would be {old + extra} characters long, over the controller's "
                f"limit of {limit}",
                "split the line at a ';', or pass --line-length for a controller that takes more"))
    return errors


def _verify(source: SourceText, dialect: Dialect, binding: Binding, text: str,
            planned: list[PlannedTarget]) -> None:
    """Re-read the output and check it commands exactly the planned positions."""
    program = parse_program(SourceText(text, source.path), dialect)
    again = [p for p in track_program(program, binding).points if p.target is not None]
    if len(again) != len(planned):
        raise VerificationError(source.path, f"{len(planned)} targets planned, {len(again)} read back")
    for point, plan in zip(again, planned):
        expected = np.array([float(v) for v in plan.commanded])
        if not np.allclose(point.nominal, expected, rtol=0, atol=1e-9 * max(1.0, np.abs(expected).max())):
            raise VerificationError(
                source.path, f"line {plan.target.line}: read back {point.nominal.tolist()}, "
                f"planned {expected.tolist()}")


def _reports(binding: Binding, signature: Signature, planned: list[PlannedTarget],
             correction: Correction, units: list[str | None]) -> tuple[TargetReport, ...]:
    original = np.array([p.nominal for p in planned])
    emitted = np.array([[float(v) for v in p.commanded] for p in planned])
    before = landing_error(binding, signature, original, units, correction.intended)
    after = landing_error(binding, signature, emitted, units, correction.intended)
    return tuple(
        TargetReport(p.target.line, p.target.column, p.target.command, tuple(correction.intended[i]),
                     tuple(original[i]), tuple(emitted[i]), tuple(before[i]), tuple(after[i]))
        for i, p in enumerate(planned))


def _diagnostic_text(source: SourceText, diagnostic: Diagnostic) -> str:
    return (f"{source.path}:{diagnostic.line}:{diagnostic.column}: {diagnostic.severity.value}: "
            f"{diagnostic.message}")


__all__ = ["GALIL_LINE_LENGTH", "RewriteOptions", "RewriteResult", "TargetReport", "rewrite_text"]
