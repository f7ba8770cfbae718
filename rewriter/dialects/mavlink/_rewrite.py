"""Rewriting one mission: read, choose targets, compensate in the site's ENU plane, splice, verify.

The steps are those of :func:`rewriter.pipeline.rewrite.rewrite_text`, with what a
mission needs instead of the G-code and Galil tracking: every target item is
absolute (no modal state, no program start), and its numbers are not lengths
in one unit but degrees and metres, so they go to the model's pose through
:mod:`._geodesy` rather than a per-axis scale. The fake target itself is the
pipeline's (:func:`rewriter.pipeline.correction.cartesian_fake_targets`, a Cartesian-space
correction with its direction-dependent drive tables), and so are the travel
checks and the :class:`~rewriter.pipeline.rewrite.RewriteResult` that ``rewrite``,
``simulate``, ``--diff``, ``--report`` and ``review`` take.
"""

from __future__ import annotations

import bisect

import numpy as np

from rewriter.pipeline.binding import Binding, Space
from rewriter.pipeline.correction import cartesian_fake_targets
from rewriter.dialects.mavlink._definitions import FrameKind
from rewriter.dialects.mavlink._geodesy import from_enu, to_enu
from rewriter.dialects.mavlink._items import MissionItem, raise_all
from rewriter.dialects.mavlink._program import Issue, MissionTarget, classify, read_items
from rewriter.text.edits import Edit, apply_edits, effective_edits
from rewriter.errors import (
    CompensationError,
    InputError,
    LocatedError,
    MultipleErrors,
    UnresolvedTarget,
    ValueOutOfRange,
    VerificationError,
)
from rewriter.ir import Dialect, Program
from rewriter.text.numbers import format_like
from rewriter.pipeline.rewrite import RewriteOptions, RewriteResult, TargetReport, limit_error, rows_beyond_limits
from rewriter.robot.compensate import landing_poses_from_commanded_poses
from rewriter.robot.signature import Signature
from rewriter.robot.signature._mission import DIRECTIONS, MissionMapping
from rewriter.text.source import SourceText

_GLOBAL = (FrameKind.GLOBAL, FrameKind.GLOBAL_RELATIVE)
#: Beyond these a number is not a place on or near the Earth: refused before any arithmetic.
_LIMITS = {"lat": 90.0, "lon": 360.0, "alt": 1e6, "local": 1e7}
#: Which ENU axes each of x, y, z of a frame depends on.
_DIRECTIONS_OF = {
    FrameKind.GLOBAL: ({"east", "north"}, {"east", "north"}, {"up"}),
    FrameKind.GLOBAL_RELATIVE: ({"east", "north"}, {"east", "north"}, {"up"}),
    FrameKind.LOCAL_ENU: ({"east"}, {"north"}, {"up"}),
    FrameKind.LOCAL_NED: ({"north"}, {"east"}, {"up"}),
}
#: A residual this small relative to the pose's size is float64 rounding, not a failed solve.
_RELATIVE_TOLERANCE = 1e-12


def rewrite_mission(source: SourceText, signature: Signature,
                    options: RewriteOptions = RewriteOptions()) -> RewriteResult:
    """Rewrite one mission for a signature; raises a located error on failure, writes nothing."""
    if signature.is_identity and options.identity_shortcut and not options.undo:
        return _as_it_is(source)
    items = read_items(source)
    mapping = _mapping(signature)
    targets, issues = classify(items, mapping.compensate_home)
    errors, warnings = _issue_errors(source, issues, options)
    errors += _range_errors(source, targets) + _site_errors(source, targets, mapping, signature)
    raise_all(errors)
    binding = _binding(signature)
    if not targets:
        return RewriteResult(source, Dialect.MAVLINK, source.text, (), warnings=tuple(warnings), binding=binding)
    columns = [DIRECTIONS.index(mapping.directions[name]) for name in signature.kinematics.pose_names]
    new_enu, intended = _corrected(source, signature, targets, mapping, columns, options.undo)
    edits, planned = _edits(targets, new_enu, mapping)
    edits = effective_edits(edits)
    text = apply_edits(source.text, edits)
    _verify(source, text, items, targets, planned)
    reports = () if options.undo or not options.report else _reports(
        signature, targets, mapping, columns, intended, planned)
    owners = _owners(targets, edits) if reports else ()
    return RewriteResult(source, Dialect.MAVLINK, text, tuple(edits), reports, tuple(warnings), (), binding, owners)


def _corrected(source: SourceText, signature: Signature, targets: list[MissionTarget], mapping: MissionMapping,
               columns: list[int], undo: bool) -> tuple[np.ndarray, np.ndarray]:
    """The targets' new east, north, up (k, 3) and their intended poses; located errors for unreachable ones.

    ``columns`` are the ENU axes of the model's pose components; an axis the
    model has no component for (up, for a 2-axis model) stays as written.
    """
    enu = _enu_of(targets, [_written(t, mapping) for t in targets], mapping)
    poses = enu[:, columns]
    out, intended, joints, converged, residual, reasons = cartesian_fake_targets(signature, poses, undo)
    # The models' 1e-12 m is a machine's; kilometres from the origin float64 itself resolves ~1e-13 m.
    converged = converged | (residual <= _RELATIVE_TOLERANCE * np.maximum(1.0, np.abs(poses).max(axis=1)))
    program = Program(source, Dialect.MAVLINK, tuple(t.target for t in targets))
    raise_all([limit_error(program, signature, targets[row].target, converged[row], joints[row],
                           None if reasons is None else reasons[row])
               for row in rows_beyond_limits(signature, converged, joints)])
    new_enu = enu.copy()
    new_enu[:, columns] = out
    return new_enu, intended


def _owners(targets: list[MissionTarget], edits: list[Edit]) -> tuple[int, ...]:
    """The target (report index) each edit belongs to: the last item starting at or before it."""
    starts = [t.item.span.start for t in targets]  # in file order: items are read so
    return tuple(bisect.bisect_right(starts, edit.span.start) - 1 for edit in edits)


def _as_it_is(source: SourceText) -> RewriteResult:
    """An identity signature changes nothing and is never an error: the mission goes back as it is."""
    try:
        read_items(source)
    except (LocatedError, MultipleErrors) as error:
        found = error.errors if isinstance(error, MultipleErrors) else [error]
        return RewriteResult(source, Dialect.MAVLINK, source.text, (), warnings=tuple(
            f"{e.location}: warning: {e.message} (left as it is: the signature is an identity)" for e in found))
    return RewriteResult(source, Dialect.MAVLINK, source.text, ())


def _mapping(signature: Signature) -> MissionMapping:
    if signature.mission is None:
        raise InputError(f"{signature.path}: the signature has no [mavlink] table, so a mission's positions "
                         "cannot be bound to the robot; add one (x = \"east\", y = \"north\", z = \"up\") and, "
                         "for global frames, a [site] origin = { lat, lon, alt }")
    return signature.mission


def _binding(signature: Signature) -> Binding:
    names = tuple(signature.kinematics.pose_names)
    return Binding(Space.CARTESIAN, names, (False,) * len(names), signature.angle_scale)


def _issue_errors(source: SourceText, issues: list[Issue], options: RewriteOptions):
    errors: list[LocatedError] = []
    warnings: list[str] = []
    for issue in issues:
        location = source.location(issue.offset)
        if options.unresolved == "warn":
            warnings.append(f"{location}: warning: not compensated, left as written: {issue.command}: "
                            f"{issue.message}")
        else:
            errors.append(UnresolvedTarget(location, f"{issue.command}: {issue.message}",
                                           "or pass --unresolved warn to leave it as written (uncompensated)"))
    return errors, warnings


def _range_errors(source: SourceText, targets: list[MissionTarget]) -> list[LocatedError]:
    errors: list[LocatedError] = []
    for target in targets:
        for slot in target.target.slots:
            bound = _LIMITS.get(slot.axis, _LIMITS["local"])
            if not abs(slot.value.value) <= bound:
                errors.append(ValueOutOfRange(source.location(slot.value.span.start),
                                              f"{target.target.command}: {slot.axis} {slot.value.text} is not a "
                                              f"position (beyond ±{bound:g})", "check the number"))
                break
    return errors


def _site_errors(source: SourceText, targets: list[MissionTarget], mapping: MissionMapping,
                 signature: Signature) -> list[LocatedError]:
    if mapping.site is not None:
        return []
    first = next((t for t in targets if t.kind in _GLOBAL), None)
    if first is None:
        return []
    return [CompensationError(source.location(first.item.position[0].span.start),
                              f"{first.target.command}: a global-frame position needs the site's origin, and "
                              f"{signature.path} has no [site] table",
                              "add [site] origin = { lat = ..., lon = ..., alt = ... } to the signature")]


def _written(target: MissionTarget, mapping: MissionMapping) -> np.ndarray:
    """x, y, z as written; a z that is not a position is put on the site origin's level."""
    values = np.array([0.0 if p is None else p.value for p in target.item.position])
    if not target.edited[2]:
        values[2] = mapping.site.alt if target.kind is FrameKind.GLOBAL and mapping.site else 0.0
    return values


def _enu_of(targets: list[MissionTarget], rows: list[np.ndarray], mapping: MissionMapping) -> np.ndarray:
    """East, north, up (k, 3) of every target, one conversion per frame kind."""
    rows = np.array(rows, dtype=float).reshape(-1, 3)
    enu = np.empty_like(rows)
    for kind, chosen in _by_kind(targets):
        enu[chosen] = to_enu(kind, rows[chosen], mapping.site)
    return enu


def _by_kind(targets: list[MissionTarget]) -> list[tuple[FrameKind, np.ndarray]]:
    """Each frame kind the targets use, with the mask of its rows (numpy would compare the str enum as text)."""
    kinds = [t.kind for t in targets]
    return [(kind, np.array([k is kind for k in kinds])) for kind in dict.fromkeys(kinds)]


def _from_enu(targets: list[MissionTarget], enu: np.ndarray, mapping: MissionMapping) -> np.ndarray:
    out = np.empty_like(enu)
    for kind, chosen in _by_kind(targets):
        out[chosen] = from_enu(kind, enu[chosen], mapping.site)
    return out


def _edits(targets: list[MissionTarget], new_enu: np.ndarray,
           mapping: MissionMapping) -> tuple[list[Edit], list[tuple[str, ...]]]:
    """Each edited number spelled with its field's own decimals; per target, the x, y, z texts planned."""
    new_xyz = _from_enu(targets, new_enu, mapping)
    mapped = set(mapping.directions.values())
    edits: list[Edit] = []
    planned: list[tuple[str, ...]] = []
    for target, values in zip(targets, new_xyz):
        texts = []
        # An axis the model has no component for is not the robot's (a rover's altitude): as written,
        # although the way back from ENU moves it by micrometres (the plane is tangent, the Earth curved).
        moved = [bool(mapped & needs) for needs in _DIRECTIONS_OF[target.kind]]
        for literal, used, value in zip(target.item.position, map(all, zip(target.edited, moved)), values):
            if literal is None:
                texts.append("")
                continue
            text = format_like(float(value), literal.text) if used else literal.text
            texts.append(text)
            if text != literal.text:
                edits.append(Edit(literal.span, literal.text, text))
        planned.append(tuple(texts))
    return edits, planned


def _verify(source: SourceText, text: str, items: list[MissionItem], targets: list[MissionTarget],
            planned: list[tuple[str, ...]]) -> None:
    """Read the output back: the same items, each with its numbers as written but the planned positions."""
    again = read_items(SourceText(text, source.path))
    if len(again) != len(items):
        raise VerificationError(source.path, f"{len(items)} mission items written, {len(again)} read back")
    expected = {target.item.span.start: texts for target, texts in zip(targets, planned)}
    for item, read in zip(items, again):
        texts = expected.get(item.span.start)
        wanted = tuple("" if p is None else p.text for p in item.params)
        if texts is not None:
            wanted = wanted[:4] + texts
        got = tuple("" if p is None else p.text for p in read.params)
        if got != wanted or (read.command, read.frame, read.home) != (item.command, item.frame, item.home):
            raise VerificationError(source.path, f"line {item.line}: read back {got}, planned {wanted}")


def _reports(signature: Signature, targets: list[MissionTarget], mapping: MissionMapping, columns: list[int],
             intended: np.ndarray, planned: list[tuple[str, ...]]) -> tuple[TargetReport, ...]:
    """Landing errors of each target as written and rewritten, the rewritten one from the digits written."""
    original = np.array([_written(t, mapping) for t in targets])
    emitted = original.copy()
    for row, texts in enumerate(planned):
        for i, text in enumerate(texts):
            if text and targets[row].edited[i]:
                emitted[row, i] = float(text)
    before = landing_poses_from_commanded_poses(signature, _enu_of(targets, list(original), mapping)[:, columns])
    after = landing_poses_from_commanded_poses(signature, _enu_of(targets, list(emitted), mapping)[:, columns])
    return tuple(TargetReport(t.item.line, t.item.column, t.target.command, tuple(intended[i]), tuple(original[i]),
                              tuple(emitted[i]), tuple(before[i] - intended[i]), tuple(after[i] - intended[i]))
                 for i, t in enumerate(targets))
