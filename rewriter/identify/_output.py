"""What ``identify`` writes: the identified signature (TOML, layout kept) and the JSON report.

The start file is edited with tomlkit, not re-serialised: its comments, key
order and spelling stay, and only ``[identified]`` (the fitted keys), the
actuators' ``lead_error``, ``[provenance]`` and the new ``[uncertainty]``
change. The text is validated by the signature loader before it is written,
so a file ``identify`` writes always loads.
"""

from __future__ import annotations

import datetime
import json
from pathlib import Path
from typing import Any

import numpy as np
import tomlkit
from numpy.typing import NDArray

from rewriter.text.files import write_atomically
from rewriter.identify._fit import Fit, _frame_unit
from rewriter.identify._parameters import Unit
from rewriter.robot.signature import parse_signature

__all__ = ["correlations", "dump_report", "report", "residual_summary", "signature_text", "write_signature"]

METHOD = "rewriter identify: Levenberg-Marquardt least squares (scipy), identifiability by pivoted QR"


def _number(value: float) -> float:
    # 12 significant digits: far below any measurement's resolution, and short enough to read.
    return float(f"{value:.12g}")


def residual_summary(fit: Fit, residuals: NDArray[np.float64]) -> dict[str, float]:
    """RMS and max of the position residual (each measured point's distance; and of the angle residual, the
    orientation's angle, when measured), file units."""
    s = fit.space.signature
    position = fit.observation.point_errors(residuals) / s.length_scale
    out = {"residual_rms": float(np.sqrt(np.mean(position**2))), "residual_max": float(position.max())}
    angle = fit.observation.angle_errors(residuals)
    if angle is not None:
        angle = angle / s.angle_scale
        out.update({"residual_rms_angle": float(np.sqrt(np.mean(angle**2))), "residual_max_angle": float(angle.max())})
    return out


def signature_text(start_text: str, fit: Fit, measurements: str, today: datetime.date | None = None) -> str:
    """The start file's text with the identified values, provenance and uncertainty filled in."""
    doc = tomlkit.parse(start_text)
    space, s = fit.space, fit.space.signature
    values = dict(zip(space.names, fit.identified, strict=True))
    identified = _table(doc, "identified", after="nominal")
    for key in s.kinematics.parameter_keys:
        entries = key.entries()
        if not any(e in fit.fitted for e, _ in entries):
            continue
        numbers = [_number(values[e] / (s.angle_scale if kind == "angle" else s.length_scale)) for e, kind in entries]
        identified[key.name] = numbers if key.kind in ("lengths", "frame") else numbers[0]
    for actuator, table in zip(s.actuators, doc["actuator"], strict=True):
        name = f"{actuator.joint}.lead_error"
        if name in fit.fitted:
            table["lead_error"] = _number(values[name])
    _provenance(doc, fit, measurements, today or datetime.date.today())
    _uncertainty(doc, fit)
    return tomlkit.dumps(doc)


def _table(doc: Any, name: str, after: str) -> Any:
    """The document's table ``name``, created right after table ``after`` where the file has none."""
    if name not in doc:
        keys = [str(k).strip() if k is not None else None for k, _ in doc.body]
        table = tomlkit.table()
        try:
            # tomlkit has no public insert; a table appended at the end would be valid TOML but
            # would read out of order ([identified] after [[actuator]]).
            doc._insert_at(keys.index(after) + 1, name, table)
        except (ValueError, AttributeError):
            doc.add(name, table)
    return doc[name]


def _provenance(doc: Any, fit: Fit, measurements: str, today: datetime.date) -> None:
    provenance = _table(doc, "provenance", after="robot")
    provenance["identified"] = today.isoformat()
    provenance["method"] = METHOD
    provenance["measurements"] = measurements
    provenance["rows"] = int(fit.residual_after.shape[0])
    for key, value in residual_summary(fit, fit.residual_after).items():
        provenance[key] = _number(value)
    extra = {n: _number(v / _unit(fit, n).scale) for n, v in
             zip(fit.observation.extra_names, fit.extra_identified, strict=True)}
    if fit.observation.frame is not None:
        provenance["instrument_frame"] = {n: v for n, v in extra.items() if n in fit.observation.frame.names}
    reflectors = [n for n in extra if n not in provenance.get("instrument_frame", {})]
    if reflectors:
        # Set-up data, not the robot's: where the reflectors sat in the tool frame (length unit).
        provenance["reflectors"] = {n[:-2]: [extra[n[:-2] + c] for c in ("_x", "_y", "_z")]
                                    for n in reflectors if n.endswith("_x")}
    left = [d.name for d in fit.dependencies]
    if left:
        provenance["not_identifiable"] = left


def _unit(fit: Fit, name: str) -> Unit:
    space = fit.space
    if name in space.names:
        return space.units[space.names.index(name)]
    observation = fit.observation
    return _frame_unit(space, observation.extra_kinds[observation.extra_names.index(name)])


def _uncertainty(doc: Any, fit: Fit) -> None:
    """``[uncertainty]``: the fitted robot parameters' covariance in the file's units."""
    names = list(fit.fitted)
    scales = np.array([_unit(fit, n).scale for n in names])
    covariance = fit.covariance[: len(names), : len(names)] / np.outer(scales, scales)
    covariance = (covariance + covariance.T) / 2
    table = tomlkit.table()
    table.add(tomlkit.comment("covariance of the identified parameters (1-sigma squared) in the file's units:"))
    table.add(tomlkit.comment("lengths in length_unit, angles in angle_unit, lead errors relative;"))
    table.add(tomlkit.comment("parameters not named here are taken as exact. Written by rewriter identify."))
    table.add("names", names)
    rows = tomlkit.array()
    for row in covariance:
        rows.append([_number(v) for v in row])
    rows.multiline(True)
    table.add("covariance", rows)
    if "uncertainty" in doc:
        del doc["uncertainty"]
    doc.add(tomlkit.nl())
    doc.add("uncertainty", table)


def write_signature(start_path: str, fit: Fit, output: str, measurements: str) -> str:
    """Write the identified signature atomically, after checking that it loads; returns its text."""
    text = signature_text(Path(start_path).read_text(encoding="utf-8"), fit, measurements)
    parse_signature(text, output)  # raises SignatureError: nothing is written
    write_atomically(Path(output), text.encode("utf-8"))
    return text


def report(fit: Fit, measurements: str, lines: NDArray[np.int64]) -> dict[str, Any]:
    """The JSON report: parameters with 1-sigma, strong correlations, residuals per row before/after."""
    std = fit.std()
    start = dict(zip(fit.space.names, fit.start, strict=True))
    identified = dict(zip(fit.space.names, fit.identified, strict=True))
    start.update(zip(fit.observation.extra_names, fit.extra_start, strict=True))
    identified.update(zip(fit.observation.extra_names, fit.extra_identified, strict=True))
    parameters = []
    for name in list(fit.space.names) + list(fit.observation.extra_names):
        unit = _unit(fit, name)
        parameters.append({
            "name": name, "unit": unit.name, "fitted": name in std,
            "start": start[name] / unit.scale, "identified": identified[name] / unit.scale,
            "std": std[name] / unit.scale if name in std else None,
        })
    return {
        "measurements": measurements,
        "rows": int(len(lines)),
        "method": METHOD,
        "frame": "free" if fit.observation.frame is not None else "robot",
        "observed": list(fit.observation.names),
        "noise": _noise(fit),
        "parameters": parameters,
        "not_identifiable": [{"name": d.name, "message": d.message, "step": d.step, "looks_like": d.looks_like}
                             for d in fit.dependencies],
        "correlations": correlations(fit),
        "before": residual_summary(fit, fit.residual_before),
        "after": residual_summary(fit, fit.residual_after),
        "residuals": _rows(fit, lines),
        "evaluations": fit.evaluations,
    }


def correlations(fit: Fit, threshold: float = 0.9) -> list[dict[str, Any]]:
    """Pairs of fitted parameters whose estimates correlate above ``threshold`` in magnitude."""
    names = fit.names_with_frame
    d = np.sqrt(np.diag(fit.covariance))
    r = fit.covariance / np.outer(d, d)
    return [{"a": names[i], "b": names[j], "correlation": float(r[i, j])}
            for i in range(len(names)) for j in range(i + 1, len(names)) if abs(r[i, j]) > threshold]


def _noise(fit: Fit) -> dict[str, float]:
    s = fit.space.signature
    out = {f"length_{s.length_unit}": fit.noise["length"] / s.length_scale}
    if "angle" in fit.noise:
        out[f"angle_{s.angle_unit}"] = fit.noise["angle"] / s.angle_scale
    return out


def _rows(fit: Fit, lines: NDArray[np.int64]) -> list[dict[str, Any]]:
    s = fit.space.signature
    names = fit.observation.names
    scales = [s.length_scale if length else s.angle_scale for length in fit.observation.lengths]
    rows = []
    for line, before, after in zip(lines, fit.residual_before, fit.residual_after, strict=True):
        rows.append({"line": int(line),
                     "before": {n: float(v / c) for n, v, c in zip(names, before, scales, strict=True)},
                     "after": {n: float(v / c) for n, v, c in zip(names, after, scales, strict=True)}})
    return rows


def dump_report(data: dict[str, Any], path: str) -> None:
    write_atomically(Path(path), (json.dumps(data, indent=2) + "\n").encode("utf-8"))
