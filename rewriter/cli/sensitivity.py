"""``rewriter sensitivity -s SIG --input-error E``: the pose error joint input errors alone can cause.

Per configuration of a grid (over the actuators' travels, or over a workspace
box given with ``--workspace``), the worst corner of the uncertainty zone
(:mod:`rewriter.robot.kinematics.sensitivity`, Briot and Bonev 2007 §3), then its
maximum, mean and standard deviation over the grid; ``--json`` for machines,
``--plot`` a heat map.

Units: ``--input-error`` is each joint's error in the signature's unit for
that joint (its length unit for a prismatic joint, its angle unit for a
revolute one); ``--angle-error`` gives revolute joints their own figure and is
required when a model mixes both kinds, where one number cannot mean both.
"""

from __future__ import annotations

import argparse
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rewriter.cli._common import add_signature_arguments, load_signature_cached, signature_path
from rewriter.robot.drive import travel_violations
from rewriter.errors import RewriterError
from rewriter.text.files import write_atomically
from rewriter.robot.kinematics import JointKind
from rewriter.robot.kinematics.sensitivity import SINGULAR_GAP_RATIO, ZoneErrors, describe_singularity, zone_errors
from rewriter.robot.signature import Signature

#: Grid points per axis when --grid is not given.
DEFAULT_GRID = 21
#: Configurations in one run at most (each costs 2^n forward evaluations and a Jacobian).
MAX_POINTS = 250_000


class SensitivityError(RewriterError):
    """A sensitivity analysis that cannot be done as asked (exit code 123)."""

    exit_code = 123


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "sensitivity", help="maximal pose error caused by joint input errors of ±E, over the workspace",
        description="For each configuration of a grid inside the actuators' travels (or of a --workspace box), "
                    "the worst of the 2^n corners of the uncertainty zone of joint errors ±E through the "
                    "nominal forward kinematics (Briot and Bonev 2007), then max, mean and standard deviation.")
    add_signature_arguments(parser)
    parser.add_argument("--input-error", metavar="E", type=float, required=True,
                        help="each joint's input error, ±E, in the signature's length unit (prismatic joints) "
                             "or angle unit (revolute joints)")
    parser.add_argument("--angle-error", metavar="A", type=float,
                        help="revolute joints' input error in the signature's angle unit (required when the "
                             "model has both prismatic and revolute joints)")
    parser.add_argument("--grid", metavar="N", type=int, default=DEFAULT_GRID,
                        help=f"grid points per joint or per workspace axis (default {DEFAULT_GRID})")
    parser.add_argument("--workspace", metavar="NAME=LO:HI[,...]",
                        help="sample a box of poses instead of the travels, e.g. x=100:1100,y=-500:500 "
                             "(every pose component, a range or one value, in the signature's units)")
    parser.add_argument("--identified", action="store_true",
                        help="use the identified parameters instead of the nominal ones")
    parser.add_argument("--json", action="store_true", help="print the figures (and every point) as JSON")
    parser.add_argument("--plot", metavar="FILE.png", help="write a heat map of the maximal position error")
    parser.set_defaults(func=run)


@dataclass(frozen=True)
class Grid:
    """The configurations analysed: joints and poses (SI), grid shape, what was left out."""

    joints: NDArray[np.float64]  # (points, n)
    poses: NDArray[np.float64]  # (points, p)
    shape: tuple[int, ...]  # the grid's shape; points == prod(shape) before skipping
    kept: NDArray[np.bool_]  # (prod(shape),): which grid points are in ``joints``
    space: str  # "joints" or "workspace"
    axes: dict[str, tuple[float, float, int]]  # axis name -> (lo, hi, count), signature units


def run(args: argparse.Namespace) -> int:
    path = signature_path(args)
    signature = load_signature_cached(path)
    params = signature.identified if args.identified else signature.nominal
    errors_si = input_errors(signature, args.input_error, args.angle_error)
    if args.grid < 2:
        raise SensitivityError(f"--grid must be at least 2, not {args.grid}")
    if args.workspace:
        grid = workspace_grid(signature, params, parse_workspace(signature, args.workspace), args.grid)
    else:
        grid = joint_grid(signature, params, errors_si, args.grid)
    zone = zone_errors(signature.kinematics, params, grid.joints, errors_si)
    check_singular(signature, params, grid, zone, errors_si)
    summary = summarise(signature, params, grid, zone, errors_si, "identified" if args.identified else "nominal")
    print(json.dumps(summary | {"points": points(signature, grid, zone)}, indent=2) if args.json
          else render(summary))
    if args.plot:
        write_plot(Path(args.plot), signature, grid, zone, summary)
    return 0


# -- inputs ---------------------------------------------------------------------


def input_errors(signature: Signature, input_error: float, angle_error: float | None) -> NDArray[np.float64]:
    """Each joint's ±E in SI: lengths from --input-error, angles from --angle-error (or --input-error)."""
    kinds = signature.kinematics.joint_kinds
    mixed = len(set(kinds)) > 1
    if mixed and angle_error is None:
        revolute = ", ".join(n for n, k in zip(signature.kinematics.joint_names, kinds) if k is JointKind.REVOLUTE)
        raise SensitivityError(
            f"{signature.path}: model {signature.model!r} has prismatic and revolute joints ({revolute}): give "
            f"--angle-error for the revolute ones in {signature.angle_unit} (--input-error is in "
            f"{signature.length_unit} for the prismatic ones)")
    angle = input_error if angle_error is None else angle_error
    for name, value in (("--input-error", input_error), ("--angle-error", angle)):
        if not (np.isfinite(value) and value > 0):
            raise SensitivityError(f"{name} must be a positive number, not {value}")
    return np.array([angle * signature.angle_scale if k is JointKind.REVOLUTE else input_error * signature.length_scale
                     for k in kinds])


def _unit(signature: Signature, kind: JointKind) -> tuple[str, float]:
    if kind is JointKind.REVOLUTE:
        return signature.angle_unit, signature.angle_scale
    return signature.length_unit, signature.length_scale


def parse_workspace(signature: Signature, text: str) -> dict[str, tuple[float, float]]:
    """``x=LO:HI,y=LO:HI,theta=V`` -> pose component -> (lo, hi) in SI; every component required."""
    model = signature.kinematics
    kinds = dict(zip(model.pose_names, model.pose_kinds, strict=True))
    box: dict[str, tuple[float, float]] = {}
    for item in text.split(","):
        name, sep, span = (part.strip() for part in item.partition("="))
        if not sep or name not in kinds:
            raise SensitivityError(f"--workspace: {item.strip()!r} is not NAME=LO:HI with NAME one of "
                                   f"{', '.join(model.pose_names)}")
        low, colon, high = span.partition(":")
        try:
            lo, hi = float(low), float(high if colon else low)
        except ValueError:
            raise SensitivityError(f"--workspace: {span!r} is not LO:HI or one number (for {name})") from None
        if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
            raise SensitivityError(f"--workspace: {name}={span} must be finite with LO <= HI")
        box[name] = (lo * _unit(signature, kinds[name])[1], hi * _unit(signature, kinds[name])[1])
    missing = [n for n in model.pose_names if n not in box]
    if missing:
        raise SensitivityError(f"--workspace does not give {', '.join(missing)}: give every pose component "
                               f"({', '.join(model.pose_names)}), a range LO:HI or one value")
    return box


def _check_size(shape: tuple[int, ...]) -> None:
    total = int(np.prod(shape))
    if total > MAX_POINTS:
        raise SensitivityError(f"a grid of {' x '.join(map(str, shape))} = {total} configurations is more than "
                               f"{MAX_POINTS}: lower --grid")


def joint_grid(signature: Signature, params: Any, errors_si: NDArray[np.float64], n: int) -> Grid:
    """N values per joint, inside each travel by ±E so that the whole zone stays within it."""
    model = signature.kinematics
    axes, values = {}, []
    for index, (actuator, kind, delta) in enumerate(zip(signature.actuators, model.joint_kinds, errors_si,
                                                        strict=True)):
        unit, scale = _unit(signature, kind)
        lo, hi = actuator.travel
        if not hi - lo > 2 * delta:
            raise SensitivityError(
                f"{signature.path}: actuator[{index}].travel: joint {actuator.joint} travels "
                f"[{lo / scale:g}, {hi / scale:g}] {unit}, no wider than its ±{delta / scale:g} {unit} "
                "uncertainty zone: there is no configuration to analyse (widen the travel or lower the error)")
        values.append(np.linspace(lo + delta, hi - delta, n))
        axes[actuator.joint] = ((lo + delta) / scale, (hi - delta) / scale, n)
    shape = (n,) * len(values)
    _check_size(shape)
    joints = np.stack(np.meshgrid(*values, indexing="ij"), axis=-1).reshape(-1, len(values))
    poses = model.forward(params, joints)
    # A parallel robot's travels form a box that contains joint values its legs cannot close on
    # (or close on another branch than the model's).
    kept = np.all(np.isfinite(poses), axis=-1)
    if not np.any(kept):
        raise SensitivityError(f"{signature.path}: no configuration inside the travels has a pose (the model "
                               "cannot be assembled there): check the travels against the geometry")
    return Grid(joints[kept], poses[kept], shape, kept, "joints", axes)


def workspace_grid(signature: Signature, params: Any, box: dict[str, tuple[float, float]], n: int) -> Grid:
    """N values per ranged pose component; every pose must be reachable, inside the travels."""
    model = signature.kinematics
    values = [np.linspace(lo, hi, n) if hi > lo else np.array([lo]) for lo, hi in box.values()]
    shape = tuple(v.size for v in values)
    _check_size(shape)
    poses = np.stack(np.meshgrid(*values, indexing="ij"), axis=-1).reshape(-1, len(values))
    solved = model.inverse(params, poses)
    unreachable = ~solved.converged | ~np.all(np.isfinite(solved.joints), axis=-1)
    if np.any(unreachable):
        where = _pose_text(signature, poses[np.argmax(unreachable)])
        raise SensitivityError(f"{signature.path}: --workspace: the pose {where} is not reachable (the inverse "
                               f"kinematics has no solution there; {int(unreachable.sum())} of {len(poses)} "
                               "grid poses are not): shrink the box")
    outside = travel_violations(signature.actuators, solved.joints)
    if np.any(outside):
        point, joint = np.argwhere(outside)[0]
        actuator = signature.actuators[joint]
        unit, scale = _unit(signature, model.joint_kinds[joint])
        raise SensitivityError(
            f"{signature.path}: --workspace: at {_pose_text(signature, poses[point])} joint {actuator.joint} is at "
            f"{solved.joints[point, joint] / scale:.6g} {unit}, outside its travel [{actuator.travel[0] / scale:g}, "
            f"{actuator.travel[1] / scale:g}] (actuator[{joint}]): shrink the box or widen the travel")
    axes = {name: (lo / _unit(signature, kind)[1], hi / _unit(signature, kind)[1], v.size)
            for (name, (lo, hi)), kind, v in zip(box.items(), model.pose_kinds, values, strict=True)}
    kept = np.ones(len(poses), dtype=bool)
    return Grid(solved.joints, model.forward(params, solved.joints), shape, kept, "workspace", axes)


# -- checks and figures -----------------------------------------------------------


def _values_text(names: tuple[str, ...], kinds: tuple[JointKind, ...], values: NDArray[np.float64],
                 signature: Signature) -> str:
    parts = []
    for name, kind, value in zip(names, kinds, values, strict=True):
        unit, scale = _unit(signature, kind)
        parts.append(f"{name}={np.round(value / scale, 9) + 0.0:.6g} {unit}")
    return ", ".join(parts)


def _pose_text(signature: Signature, pose: NDArray[np.float64]) -> str:
    model = signature.kinematics
    return _values_text(model.pose_names, model.pose_kinds, pose, signature)


def _joints_text(signature: Signature, joints: NDArray[np.float64]) -> str:
    model = signature.kinematics
    return _values_text(model.joint_names, model.joint_kinds, joints, signature)


def check_singular(signature: Signature, params: Any, grid: Grid, zone: ZoneErrors,
                   errors_si: NDArray[np.float64]) -> None:
    """Fail, naming the configuration closest to a singularity, when any zone reaches one.

    Near a singularity of a parallel robot the error is unbounded and the
    corners no longer bound it, so a maximum over such a grid would be a
    number without meaning.
    """
    if not np.any(zone.singular):
        return
    with np.errstate(invalid="ignore", divide="ignore"):
        badness = np.where(np.isnan(zone.linearisation_gap), np.inf, zone.linearisation_gap / zone.position)
    worst = int(np.argmax(np.where(zone.singular, badness, -1.0)))
    q = grid.joints[worst]
    pose = _pose_text(signature, grid.poses[worst]) if np.all(np.isfinite(grid.poses[worst])) else "no pose"
    if np.isfinite(badness[worst]):
        how = (f"the corners depart from the linear map by {badness[worst]:.0%} of the error "
               f"(more than {SINGULAR_GAP_RATIO:.0%})")
    else:
        how = "a corner of the zone has no pose (out of reach, or on another branch than the model's)"
    raise SensitivityError(
        f"{signature.path}: configuration {_joints_text(signature, q)} ({pose}): its uncertainty zone reaches a "
        f"singularity: {how}; {describe_singularity(signature.kinematics, params, q)}. "
        f"{int(zone.singular.sum())} of {len(grid.joints)} grid configurations are affected; the worst corner "
        "does not bound the error there. Analyse a region clear of singularities (--workspace, or narrower travels)")


def _stats(values: NDArray[np.float64], scale: float) -> dict[str, float]:
    return {"max": float(np.max(values) / scale), "mean": float(np.mean(values) / scale),
            "std": float(np.std(values) / scale)}


def summarise(signature: Signature, params: Any, grid: Grid, zone: ZoneErrors, errors_si: NDArray[np.float64],
              parameters: str) -> dict[str, Any]:
    """The figures ``--json`` prints (without the points) and the table renders."""
    model = signature.kinematics
    worst = int(np.argmax(zone.position))
    position = _stats(zone.position, signature.length_scale) | {
        "at_joints": dict(zip(model.joint_names, _display(signature, model.joint_kinds, grid.joints[worst]))),
        "at_pose": dict(zip(model.pose_names, _display(signature, model.pose_kinds, grid.poses[worst]))),
        "worst_corner": {n: "+" if s > 0 else "-" for n, s in zip(model.joint_names, zone.worst_corner[worst])},
        "there": describe_singularity(model, params, grid.joints[worst]),
    }
    prismatic = all(k is JointKind.PRISMATIC for k in model.joint_kinds)
    if prismatic and np.ptp(errors_si) == 0:
        position["max_over_input_error"] = float(np.max(zone.position) / errors_si[0])
    return {
        "signature": signature.path, "serial": signature.serial, "model": signature.model,
        "parameters": parameters, "length_unit": signature.length_unit, "angle_unit": signature.angle_unit,
        "input_errors": dict(zip(model.joint_names, _display(signature, model.joint_kinds, errors_si))),
        "input_error_units": {n: _unit(signature, k)[0] for n, k in zip(model.joint_names, model.joint_kinds)},
        "grid": {"space": grid.space, "axes": {k: list(v) for k, v in grid.axes.items()},
                 "configurations": len(grid.joints), "without_pose": int(grid.kept.size - grid.kept.sum())},
        "corners": 2 ** len(model.joint_names),
        "position_error": position,
        "orientation_error": None if zone.orientation is None else _stats(zone.orientation, signature.angle_scale),
        "linearisation_gap_max": float(np.max(zone.linearisation_gap) / signature.length_scale),
    }


def _display(signature: Signature, kinds: tuple[JointKind, ...], values: NDArray[np.float64]) -> list[float]:
    # Rounded to 1e-9 of the unit: a grid's 0 comes back as -2e-13 from the inverse otherwise.
    return [float(np.round(v / _unit(signature, k)[1], 9)) + 0.0 for k, v in zip(kinds, values, strict=True)]


def points(signature: Signature, grid: Grid, zone: ZoneErrors) -> list[dict[str, Any]]:
    """Every configuration with its pose and worst-corner errors, in the signature's units."""
    model = signature.kinematics
    rows = []
    for i in range(len(grid.joints)):
        row = {"joints": _display(signature, model.joint_kinds, grid.joints[i]),
               "pose": _display(signature, model.pose_kinds, grid.poses[i]),
               "position_error": float(zone.position[i] / signature.length_scale)}
        if zone.orientation is not None:
            row["orientation_error"] = float(zone.orientation[i] / signature.angle_scale)
        rows.append(row)
    return rows


def render(summary: dict[str, Any]) -> str:
    """The table a person reads."""
    lu, au = summary["length_unit"], summary["angle_unit"]
    errors = ", ".join(f"{n} ±{v:g} {summary['input_error_units'][n]}" for n, v in summary["input_errors"].items())
    grid = summary["grid"]
    axes = ", ".join(f"{name} {lo:g}..{hi:g} ({count})" for name, (lo, hi, count) in grid["axes"].items())
    what = "joint configurations inside the travels" if grid["space"] == "joints" else "poses of the workspace box"
    position = summary["position_error"]
    lines = [
        f"{summary['signature']}: {summary['serial']} ({summary['model']}, {summary['parameters']} parameters)",
        f"input errors: {errors}",
        f"grid: {grid['configurations']} {what}: {axes}",
    ]
    if grid["without_pose"]:
        lines.append(f"  {grid['without_pose']} configurations of the travels have no pose (the legs cannot "
                     "close there, or they are on another branch than the model's) and are left out")
    ratio = f"  ({position['max_over_input_error']:.4f} x the input error)" if "max_over_input_error" in position else ""
    lines += [
        f"worst of the {summary['corners']} corners of the uncertainty zone at each configuration:",
        f"position error [{lu}]: max {position['max']:.6g}  mean {position['mean']:.6g}  "
        f"std {position['std']:.6g}{ratio}",
        "  max at " + ", ".join(f"{k}={v:.6g}" for k, v in position["at_pose"].items())
        + " (joints " + ", ".join(f"{k}={v:.6g}" for k, v in position["at_joints"].items())
        + "; corner " + " ".join(f"{k}{s}" for k, s in position["worst_corner"].items()) + ")",
        f"  there {position['there']}",
    ]
    if summary["orientation_error"] is not None:
        o = summary["orientation_error"]
        lines.append(f"orientation error [{au}]: max {o['max']:.6g}  mean {o['mean']:.6g}  std {o['std']:.6g}")
    lines.append(f"linearisation gap: the corners depart from the linear map by at most "
                 f"{summary['linearisation_gap_max']:.3g} {lu} (the exact maximum is the worst corner to within "
                 "about twice that)")
    return "\n".join(lines)


# -- the heat map ------------------------------------------------------------------


def write_plot(path: Path, signature: Signature, grid: Grid, zone: ZoneErrors, summary: dict[str, Any]) -> None:
    """A heat map of the maximal position error over the first two position components of the pose."""
    try:
        import matplotlib
    except ImportError:
        raise SensitivityError("--plot needs matplotlib, which is not installed: "
                               "pip install matplotlib (or pip install 'rewriter[plot]')") from None
    matplotlib.use("Agg")  # files only; never a window
    import matplotlib.pyplot as plt

    model = signature.kinematics
    axes_index = [i for i, k in enumerate(model.pose_kinds) if k is JointKind.PRISMATIC][:2]
    scale = signature.length_scale
    figure, ax = plt.subplots(figsize=(6.4, 5.2))
    x, y = grid.poses[:, axes_index[0]] / scale, grid.poses[:, axes_index[1]] / scale
    error = zone.position / scale
    two_d = len([s for s in grid.shape if s > 1]) == 2
    if two_d:
        image = _mesh(ax, grid, x, y, error)
    else:  # a 3-joint grid: every configuration as a dot
        image = ax.scatter(x, y, c=error, s=8, cmap="viridis")
    figure.colorbar(image, ax=ax, label=f"maximal position error [{signature.length_unit}]")
    ax.set_xlabel(f"{model.pose_names[axes_index[0]]} [{signature.length_unit}]")
    ax.set_ylabel(f"{model.pose_names[axes_index[1]]} [{signature.length_unit}]")
    ax.set_aspect("equal", adjustable="datalim")
    errors = ", ".join(f"±{v:g} {summary['input_error_units'][n]}" for n, v in summary["input_errors"].items())
    ax.set_title(f"{signature.serial} ({signature.model}): inputs {errors}\n"
                 f"max {summary['position_error']['max']:.4g}, mean {summary['position_error']['mean']:.4g} "
                 f"{signature.length_unit}")
    buffer = io.BytesIO()
    figure.savefig(buffer, format=path.suffix.lstrip(".").lower() or "png", dpi=120)
    plt.close(figure)
    try:
        write_atomically(path, buffer.getvalue())
    except OSError as error:
        raise SensitivityError(f"{path}: cannot write the plot: {error.strerror or error}") from None


def _mesh(ax: Any, grid: Grid, x: NDArray[np.float64], y: NDArray[np.float64], error: NDArray[np.float64]) -> Any:
    """A curvilinear pcolormesh: the grid's own rows and columns, mapped into the pose plane."""
    shape = tuple(s for s in grid.shape if s > 1)
    full = [np.full(grid.kept.size, np.nan) for _ in range(3)]
    for values, target in zip((x, y, error), full, strict=True):
        target[grid.kept] = values
    xs, ys, es = (np.ma.masked_invalid(a.reshape(shape)) for a in full)
    if np.ma.is_masked(xs):  # left-out configurations: a mesh needs every vertex, so show dots
        return ax.scatter(x, y, c=error, s=12, cmap="viridis")
    return ax.pcolormesh(xs.data, ys.data, es, shading="gouraud", cmap="viridis")  # colours at the vertices
