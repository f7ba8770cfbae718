"""What a review page shows, computed from a rewrite's result without touching HTML or plots.

Every number per target comes from :func:`rewriter.pipeline.report.target_report`,
the function that writes ``rewrite --report``, so the page and the JSON
report agree by construction; the pose-error *vectors* the path plot needs
(the report keeps only their lengths) come from the same
:class:`~rewriter.pipeline.rewrite.TargetReport` values, scaled by the same
:func:`~rewriter.pipeline.report.pose_units`.
"""

from __future__ import annotations

import bisect
import hashlib
import re
from dataclasses import dataclass, field

import numpy as np

from rewriter.pipeline.binding import angular_poses
from rewriter.text.edits import Edit
from rewriter.errors import LocatedError, MultipleErrors, RewriterError
from rewriter.ir import Dialect
from rewriter.pipeline.report import ProgramReport, pose_units, target_report
from rewriter.pipeline.rewrite import RewriteResult
from rewriter.robot.signature import Signature
from rewriter.text.source import LINE_BREAK, SourceText

#: How many of the largest corrections the summary lists.
LARGEST = 5


@dataclass(frozen=True)
class Problem:
    """An error or warning at a place in the program (line 0: the program as a whole)."""

    line: int
    column: int
    severity: str  # "error" | "warning"
    kind: str  # e.g. "unresolved target", "syntax error", "warning"
    message: str
    hint: str = ""


@dataclass
class Review:
    """One program's review: its outcome, its numbers and its problems."""

    path: str
    dialect: Dialect
    signature: Signature
    source: SourceText
    status: str  # "rewritten" | "unchanged" | "failed"
    result: RewriteResult | None = None
    report: ProgramReport | None = None  # target_report(...): what --report writes for this program
    problems: list[Problem] = field(default_factory=list)
    #: For each edit of the result, the index of its target in report.targets, or None (the marker).
    edit_targets: list[int | None] = field(default_factory=list)
    marker_edits: set[int] = field(default_factory=set)

    @property
    def failed(self) -> bool:
        return self.status == "failed"

    @property
    def program_hash(self) -> str:
        return hashlib.sha256(self.source.to_bytes()).hexdigest()

    @property
    def output_hash(self) -> str | None:
        if self.result is None:
            return None
        return hashlib.sha256(self.result.text.encode("latin-1")).hexdigest()

    @property
    def errors(self) -> list[Problem]:
        return [p for p in self.problems if p.severity == "error"]

    @property
    def warnings(self) -> list[Problem]:
        return [p for p in self.problems if p.severity == "warning"]


def review_of(source: SourceText, dialect: Dialect, signature: Signature,
              result: RewriteResult | None, error: RewriterError | None = None) -> Review:
    """The review of one rewrite: its result, or the error it failed with."""
    if result is None:
        return Review(source.path, dialect, signature, source, "failed", problems=_error_problems(error))
    pose_names = tuple(signature.kinematics.pose_names)
    report = target_report(signature, pose_names, result.targets)
    review = Review(source.path, dialect, signature, source, "rewritten" if result.changed else "unchanged",
                    result, report, _warning_problems(source.path, result.warnings))
    review.marker_edits = {i for i, e in enumerate(result.edits) if _is_marker(e, signature)}
    review.edit_targets = list(result.edit_owners) if result.edit_owners else _edit_targets(
        source, result.edits, report.targets, review.marker_edits)
    return review


def _is_marker(edit: Edit, signature: Signature) -> bool:
    return "rewriter" in edit.new_text + edit.old_text and signature.hash[:16] in edit.new_text + edit.old_text


def _edit_targets(source: SourceText, edits: tuple[Edit, ...], targets: list[dict],
                  markers: set[int]) -> list[int | None]:
    """The target each edit belongs to: the last target that starts before it.

    A line added after a target's line (its split points) starts at column 1
    of the next line, so it is placed just before that line to count as the
    previous target's.
    """
    keys = [(t.line, t.column) for t in targets]
    owners: list[int | None] = []
    for index, edit in enumerate(edits):
        if index in markers:
            owners.append(None)
            continue
        line, column = source.line_col(edit.span.start)
        if not edit.old_text and column == 1 and LINE_BREAK.search(edit.new_text[-2:]) and line > 1:
            key = (line - 1, 1 << 30)
        else:
            key = (line, column)
        owner = bisect.bisect_right(keys, key) - 1
        owners.append(owner if owner >= 0 else None)
    return owners


_LOCATED = re.compile(r":(\d+):(\d+): (?:(warning|error|note): )?(.*)$", re.S)


def _warning_problems(path: str, warnings: tuple[str, ...]) -> list[Problem]:
    """Warnings as the rewrite words them (``path:line:col: warning: ...``), located."""
    problems = []
    for text in warnings:
        rest = text[len(path):] if text.startswith(path) else text
        match = _LOCATED.match(rest)
        if match:
            kind, message = "warning", match[4]
            for left in ("unresolved target", "not compensated"):
                prefix = f"{left}, left as written: "
                if message.startswith(prefix):
                    kind, message = left, message[len(prefix):]
            problems.append(Problem(int(match[1]), int(match[2]), "warning", kind, message))
        else:
            problems.append(Problem(0, 0, "warning", "warning", text))
    return problems


def _error_problems(error: RewriterError | None) -> list[Problem]:
    """The located errors a failed rewrite raised; an error without a place counts for the whole program."""
    if error is None:
        return []
    errors = error.errors if isinstance(error, MultipleErrors) else [error]
    problems = []
    for item in errors:
        if isinstance(item, LocatedError):
            problems.append(Problem(item.location.line, item.location.column, "error", item.kind,
                                    item.message, item.hint))
        else:
            problems.append(Problem(0, 0, "error", "error", str(item)))
    return problems


@dataclass(frozen=True)
class Geometry:
    """Per target, in the signature's units: intended pose, and the landing pose errors before and after."""

    pose_names: tuple[str, ...]
    units: tuple[str, ...]
    plane: tuple[int, int] | None  # the two length components drawn as the workspace, if the pose has two
    intended: np.ndarray  # (k, p)
    error_before: np.ndarray  # (k, p), landing minus intended
    error_after: np.ndarray
    rapid: np.ndarray  # (k,) bool: no defined path to this target (drawn dashed)


def geometry(review: Review) -> Geometry:
    """The arrays the plots draw, from the rewrite's per-target values."""
    signature = review.signature
    scales, units = pose_units(signature)
    names = tuple(signature.kinematics.pose_names)
    targets = review.result.targets if review.result is not None else ()
    count = len(targets)

    def stack(attribute: str) -> np.ndarray:
        values = np.array([getattr(t, attribute) for t in targets], dtype=float).reshape(count, len(names))
        return values / scales

    lengths = [i for i, angle in enumerate(angular_poses(signature)) if not angle]
    plane = (lengths[0], lengths[1]) if len(lengths) >= 2 else None
    rapid = np.array([t.interior == "none" for t in targets], dtype=bool)
    return Geometry(names, units, plane, stack("intended"), stack("error_before"), stack("error_after"), rapid)


@dataclass(frozen=True)
class Counts:
    """The summary's counts."""

    targets: int
    compensated: int
    unchanged_targets: int  # the correction rounds to the number as written
    left_as_written: int  # unresolved or not compensated, kept as written (--unresolved warn)
    reasons: dict[str, int]
    lines_added: int
    marker_lines: int


def counts(review: Review) -> Counts:
    targets = review.report.targets if review.report else []
    compensated = sum(1 for t in targets if t.original != t.emitted)
    reasons: dict[str, int] = {}
    for problem in review.warnings:
        if problem.kind in ("unresolved target", "not compensated"):
            reason = problem.message.split(": ", 2)[-1] if ": " in problem.message else problem.message
            reasons[reason] = reasons.get(reason, 0) + 1
    marker_lines = 0
    if review.result is not None:
        marker_lines = sum(len(LINE_BREAK.findall(review.result.edits[i].new_text)) for i in review.marker_edits)
    return Counts(len(targets), compensated, len(targets) - compensated, sum(reasons.values()), reasons,
                  review.report.lines_added if review.report else 0, marker_lines)


def largest_corrections(review: Review, count: int = LARGEST) -> list[int]:
    """Indices of the targets the rewrite moves most: the largest landing errors as written."""
    targets = review.report.targets if review.report else []
    order = sorted(range(len(targets)), key=lambda i: -targets[i].error_before)
    return order[:count]


def largest_remaining(review: Review, count: int = 3) -> list[int]:
    """Indices of the targets whose rewritten path strays furthest (or land furthest, for rapids)."""
    targets = review.report.targets if review.report else []

    def left(t: dict) -> float:
        return max(t.error_after, t.path_deviation_after or 0.0)
    return sorted(range(len(targets)), key=lambda i: -left(targets[i]))[:count]
