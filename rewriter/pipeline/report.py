"""What a rewrite tells the user: per-program outcomes, landing errors, diffs.

The batch runner turns every program into a :class:`FileOutcome` value
(never an exception, as LibCST's codemod runner does); :class:`Summary`
counts them and owns the exit code (black's ``Report``).
"""

from __future__ import annotations

import difflib
import json
import re
from dataclasses import asdict, dataclass, field, fields
from typing import Any
from enum import Enum

import numpy as np

from rewriter.pipeline.binding import angular_poses
from rewriter.errors import EXIT_CHECK_FINDINGS, EXIT_FAILED, EXIT_INTERNAL, RewriterError
from rewriter.pipeline.rewrite import TargetReport
from rewriter.robot.signature import Signature


class Status(str, Enum):
    CHANGED = "rewritten"
    UNCHANGED = "unchanged"
    FAILED = "failed"


@dataclass(frozen=True)
class FileOutcome:
    """What happened to one program."""

    path: str
    status: Status
    output: str = ""
    message: str = ""
    exit_code: int = 0
    diff: str = ""
    warnings: tuple[str, ...] = ()
    report: ProgramReport | None = None


#: What every warning about a target the rewrite leaves as written says (rewriter.pipeline.rewrite), before its reason.
LEFT_AS_WRITTEN = "left as written:"


@dataclass
class Summary:
    """Counts of outcomes, and the command's exit code (black's ``Report``)."""

    check: bool = False
    counts: dict[Status, int] = field(default_factory=lambda: {s: 0 for s in Status})
    internal: int = 0  # failed programs whose failure is a bug of the rewriter (exit code 125)
    left_as_written: int = 0  # targets the rewritten programs leave as written, each with its warning
    quiet: bool = False  # -q: the warnings are not shown

    def add(self, outcome: FileOutcome) -> None:
        self.counts[outcome.status] += 1
        if outcome.status is not Status.FAILED:
            self.left_as_written += sum(": warning: " in w and LEFT_AS_WRITTEN in w for w in outcome.warnings)
        if outcome.status is Status.FAILED and outcome.exit_code == EXIT_INTERNAL:
            self.internal += 1

    @property
    def return_code(self) -> int:
        """125 if any program met an internal error, else 123 if any failed, else 1 for ``--check``
        findings, else 0; always decided after every program ran."""
        if self.internal:
            return EXIT_INTERNAL
        if self.counts[Status.FAILED]:
            return EXIT_FAILED
        if self.check and self.counts[Status.CHANGED]:
            return EXIT_CHECK_FINDINGS
        return 0

    def line(self) -> str:
        """"12 programs rewritten, 3 unchanged, 1 failed" (or "would be rewritten" with --check)."""
        changed = self.counts[Status.CHANGED]
        verb = "would be rewritten" if self.check else "rewritten"
        noun = "program" if changed == 1 else "programs"
        internal = f" ({self.internal} internal error{'s' if self.internal != 1 else ''})" if self.internal else ""
        left = self.left_as_written
        where = "run without -q to see why" if self.quiet else "see the warnings"
        kept = f"; {left} target{'s' if left != 1 else ''} left as written ({where})" if left else ""
        return (f"{changed} {noun} {verb}, {self.counts[Status.UNCHANGED]} unchanged, "
                f"{self.counts[Status.FAILED]} failed{internal}{kept}")


def failed(path: str, error: BaseException) -> FileOutcome:
    """The outcome of a program that raised ``error``: its message names the file, its code is the error's.

    A :class:`RewriterError` is the program's (or the rewriter's own check's);
    anything else is a bug, reported as an internal error for this file only.
    """
    if isinstance(error, RewriterError):
        message = str(error)
        if path not in message:
            message = f"{path}: {message}"
        return FileOutcome(path, Status.FAILED, message=message, exit_code=error.exit_code, warnings=error.warnings)
    return FileOutcome(path, Status.FAILED, exit_code=EXIT_INTERNAL, message=(
        f"{path}: internal error: {type(error).__name__}: {error} "
        "(please report this; nothing was written for this program)"))


def unified_diff(path: str, before: str, after: str) -> str:
    """A unified diff labelled ``path:before`` / ``path:after``; '' when nothing changed.

    Line breaks are kept as they are in the file, and a missing final line
    break is marked the way diff(1) does, so the diff applies with patch.
    """
    if before == after:
        return ""
    lines = difflib.unified_diff(before.splitlines(keepends=True), after.splitlines(keepends=True),
                                 fromfile=f"{path}:before", tofile=f"{path}:after", n=3)
    out = []
    for line in lines:
        if not line.endswith(("\n", "\r")):
            line += "\n\\ No newline at end of file\n"
        out.append(line)
    return "".join(out)


def pose_units(signature: Signature) -> tuple[np.ndarray, tuple[str, ...]]:
    """Scale from SI to the signature's units per pose component, and the unit names."""
    angle = angular_poses(signature)
    scales = np.array([signature.angle_scale if a else signature.length_scale for a in angle])
    names = tuple(signature.angle_unit if a else signature.length_unit for a in angle)
    return scales, names


def position_errors(errors: np.ndarray, signature: Signature) -> np.ndarray:
    """Euclidean norm of the length components of pose errors (k, p) -> (k,), SI."""
    lengths = [i for i, angle in enumerate(angular_poses(signature)) if not angle]
    return np.linalg.norm(errors[:, lengths], axis=1) if len(errors) else np.zeros(0)


@dataclass(frozen=True)
class ErrorStatistics:
    """max / mean / RMS of a set of non-negative errors, in the report's length unit."""

    max: float
    mean: float
    rms: float

    @classmethod
    def of(cls, values: np.ndarray, scale: float = 1.0) -> ErrorStatistics:
        """The statistics of ``values`` (SI) divided by ``scale`` (0 for none)."""
        if len(values) == 0:
            return cls(0.0, 0.0, 0.0)
        return cls(float(values.max()) / scale, float(values.mean()) / scale,
                   float(np.sqrt(np.mean(values**2))) / scale)


@dataclass(frozen=True)
class TargetRow:
    """One target of a report, in the signature's units (lengths of errors in its length unit)."""

    line: int
    column: int
    command: str
    intended_pose: dict[str, float]  # pose component -> value
    original: tuple[float, ...]  # the numbers as written
    emitted: tuple[float, ...]  # the numbers the rewrite writes
    error_before: float  # landing position error of the program as written
    error_after: float  # and as rewritten
    interior: str  # what happens between this target and the last ("none", "line", "split", "arc", ...)
    path_deviation_before: float | None
    path_deviation_after: float | None
    lines_added: int


@dataclass(frozen=True)
class ProgramReport:
    """What ``--report`` writes for one program, what ``simulate`` prints and ``review`` draws."""

    units: dict[str, str]  # pose component -> unit name
    error_unit: str
    targets: tuple[TargetRow, ...]
    error_before: ErrorStatistics
    error_after: ErrorStatistics
    path_deviation_before: float  # the largest over the program (0 when no interior was measured)
    path_deviation_after: float
    lines_added: int
    #: Galil targets set at run time that the controller corrects, and the worst rounding its arithmetic
    #: causes in any of them over the actuators' travel, in counts (rewriter.dialects.galil.runtime).
    runtime_targets: int = 0
    runtime_rounding_counts: float = 0.0
    #: G-code under cutter compensation (G41/G42): the largest gradient of the correction in the plane, in
    #: the signature's length per unit of tool radius, where the targets (the contour) were corrected and
    #: the tool's centre runs one radius away (rewriter.pipeline.tool_offsets); None without it.
    cutter_gradient: float | None = None
    #: G-code whose tool length is set after the first robot target: the largest gradient of the correction
    #: along Z over the targets after it, per unit of tool length change (rewriter.pipeline.tool_offsets).
    tool_length_gradient: float | None = None

    def to_json(self) -> dict[str, Any]:
        """The report as JSON-ready values (the keys are the field names, in this order).

        Built field by field: ``dataclasses.asdict`` deep-copies every value of every row, a third of a
        170,000-target report's time."""
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        data["targets"] = [dict(vars(row)) for row in self.targets]
        data["error_before"], data["error_after"] = asdict(self.error_before), asdict(self.error_after)
        return data


def reports_json(signature: str, programs: list[dict[str, Any]]) -> str:
    """The ``--report`` file: indented, with each target on a line of its own.

    ``json.dumps`` with an indent runs the encoder in Python, a row's dozen fields on a dozen lines; the
    rows are encoded by the C encoder instead, one to a line, which also keeps a large report readable.
    """
    rows = [",\n".join(f"        {json.dumps(row)}" for row in p.get("targets", [])) for p in programs]
    placeholders = [{**p, "targets": f"\0{i}\0"} if "targets" in p else p for i, p in enumerate(programs)]
    text = json.dumps({"signature": signature, "programs": placeholders}, indent=2)

    def targets(match: re.Match[str]) -> str:  # one pass over the text for every program's rows
        encoded = rows[int(match.group(1))]
        return f"[\n{encoded}\n      ]" if encoded else "[]"

    return re.sub(r'"\\u0000(\d+)\\u0000"', targets, text)


def target_report(signature: Signature, pose_names: tuple[str, ...],
                  targets: tuple[TargetReport, ...], runtime: tuple[int, float] = (0, 0.0),
                  cutter_gradient: float | None = None, tool_length_gradient: float | None = None) -> ProgramReport:
    """The report of one program's targets, in the signature's units; ``runtime`` is the count of run-time
    targets and their worst rounding in counts."""
    scales, units = pose_units(signature)
    before = np.array([t.error_before for t in targets]).reshape(len(targets), len(pose_names))
    after = np.array([t.error_after for t in targets]).reshape(len(targets), len(pose_names))
    length = signature.length_scale
    before_norms, after_norms = position_errors(before, signature), position_errors(after, signature)
    rows = tuple(
        TargetRow(t.line, t.column, t.command, dict(zip(pose_names, (np.array(t.intended) / scales).tolist())),
                  tuple(t.original), tuple(t.emitted), float(b / length), float(a / length), t.interior,
                  None if t.deviation_before is None else t.deviation_before / length,
                  None if t.deviation_after is None else t.deviation_after / length,
                  t.lines_added)
        for t, b, a in zip(targets, before_norms, after_norms))
    return ProgramReport(
        units=dict(zip(pose_names, units)),
        error_unit=signature.length_unit,
        targets=rows,
        error_before=ErrorStatistics.of(before_norms, length),
        error_after=ErrorStatistics.of(after_norms, length),
        path_deviation_before=_largest(t.deviation_before for t in targets) / length,
        path_deviation_after=_largest(t.deviation_after for t in targets) / length,
        lines_added=sum(t.lines_added for t in targets),
        runtime_targets=runtime[0],
        runtime_rounding_counts=runtime[1],
        cutter_gradient=cutter_gradient,
        tool_length_gradient=tool_length_gradient,
    )


def _largest(values) -> float:
    """The largest of the values that are not None (0 when there are none)."""
    return max((v for v in values if v is not None), default=0.0)
