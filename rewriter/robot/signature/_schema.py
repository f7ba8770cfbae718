"""The on-disk signature format ``rewriter-signature/1`` (TOML) -> :class:`Signature`.

Every check raises :class:`~rewriter.errors.SignatureError` naming the file
and the dotted key (``actuator[2].lead_error``, ``identified.s``; actuator
indices count from 0 as in TOML tooling). Units are converted here, once:
everything past this module is SI.
"""

from __future__ import annotations

import datetime
import hashlib
import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

from rewriter.robot.drive import Actuator
from rewriter.errors import SignatureError
from rewriter.robot.kinematics import (
    JointKind,
    KinematicModel,
    ParamKey,
    Table,
    joint_counts,
    model_for,
    model_names,
)
from rewriter.robot.kinematics._grid import ErrorMap
from rewriter.robot.signature._map import read_map
from rewriter.robot.signature._mission import MAX_SITE_EXTENT, MAX_SITE_OFFSET, mission_content, read_mission_tables
from rewriter.robot.signature._types import GcodeMapping, ParameterCovariance, Signature
from rewriter.dialects.gcode.work_offsets import SYSTEMS as WORK_SYSTEMS

__all__ = ["ANGLE_UNITS", "LENGTH_UNITS", "SCHEMA", "load_signature", "parse_signature"]

SCHEMA = "rewriter-signature/1"
#: Metres per length unit (the inch is exactly 25.4 mm).
LENGTH_UNITS: Mapping[str, float] = MappingProxyType({"mm": 1e-3, "um": 1e-6, "in": 0.0254, "m": 1.0})
#: Radians per angle unit.
ANGLE_UNITS: Mapping[str, float] = MappingProxyType({"deg": math.pi / 180.0, "rad": 1.0})

_TOP_KEYS = ("schema", "robot", "provenance", "structure", "nominal", "identified", "actuator", "gcode",
             "uncertainty", "site", "mavlink")
_UNCERTAINTY_KEYS = ("names", "covariance")
_ROBOT_KEYS = ("serial", "model", "description", "length_unit", "angle_unit")
_ACTUATOR_KEYS = (
    "joint", "axis", "lead", "counts_per_rev", "lead_error", "travel", "error_table", "error_table_reverse",
)
_TABLE_KEYS = ("at", "error")
#: RS274/NGC axis words (LinuxCNC G-code reference, "Axis words"): the only
#: letters a pose component or joint may map to.
_GCODE_AXIS_WORDS = frozenset("XYZABCUVW")
_SPACES = ("cartesian", "joint")


def load_signature(path: str | Path) -> Signature:
    """Read and validate a signature file (TOML, schema ``rewriter-signature/1``)."""
    name = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as error:
        raise SignatureError(name, "", f"cannot read the file: {error.strerror or error}") from None
    return parse_signature(data.decode("utf-8", errors="replace"), name)


def parse_signature(text: str, path: str = "<string>") -> Signature:
    """Validate signature text; ``path`` is used in error messages and kept on the result."""
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SignatureError(path, "", f"not valid TOML: {error}") from None
    return _Reader(path).signature(document)


class _Reader:
    """Validation of one document; every method raises with the file's path."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.length_scale = 1.0
        self.angle_scale = 1.0
        self.max_travel = MAX_LENGTH  # a [site] (a mission's vehicle) may span more than a machine
        self.length_slack = LENGTH_SLACK  # and be off by more (a GNSS datum or antenna offset)

    def fail(self, key: str, message: str) -> SignatureError:
        return SignatureError(self.path, key, message)

    # -- structure ----------------------------------------------------------

    def table(self, value: Any, key: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a table, not {_type_name(value)}")
        return value

    def known_keys(self, table: Mapping[str, Any], allowed: Sequence[str], key: str) -> None:
        for name in table:
            if name not in allowed:
                prefix = f"{key}." if key else ""
                raise self.fail(f"{prefix}{name}", f"unknown key (allowed here: {', '.join(allowed)})")

    def required(self, table: Mapping[str, Any], name: str, key: str) -> Any:
        if name not in table:
            prefix = f"{key}." if key else ""
            raise self.fail(f"{prefix}{name}", "missing required key")
        return table[name]

    # -- scalars ------------------------------------------------------------

    def string(self, value: Any, key: str, choices: Sequence[str] | None = None) -> str:
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, not {_type_name(value)}")
        if choices is not None and value not in choices:
            raise self.fail(key, f"{value!r} is not one of {', '.join(choices)}")
        return value

    def one_line(self, text: str, key: str) -> None:
        """Text that is shown on one line: no line break or other control character."""
        bad = next((ch for ch in text if _breaks_a_line(ch)), None)
        if bad is not None:
            raise self.fail(key, f"must be one line of text; it holds the control character {bad!r}")

    def marker_text(self, text: str, key: str) -> None:
        """Text written into a program's marker comment: one line that every dialect's comment holds.

        A line break would end the comment and make the rest a command of the
        program (Galil ``REM`` ends at a CR as well as at an LF); a ``;`` is a
        Galil statement separator and a backtick a Galil line continuation;
        programs are latin-1 bytes, so nothing beyond it can be written.
        """
        self.one_line(text, key)
        bad = next((ch for ch in text if ch in _MARKER_FORBIDDEN or ord(ch) > 0xFF), None)
        if bad is not None:
            raise self.fail(key, f"{bad!r} cannot be written in a program's marker comment "
                                 "(use letters, digits, '-', '_', '.', spaces)")
        if len(text) > _MARKER_TEXT_MAX:
            raise self.fail(key, f"is {len(text)} characters long; at most {_MARKER_TEXT_MAX} fit in a marker")

    def number(self, value: Any, key: str) -> float:
        # bool is an int in Python, but `lead = true` is a mistake, not 1.
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"must be a number, not {_type_name(value)}")
        if not math.isfinite(value):
            raise self.fail(key, f"must be finite, not {value}")
        return float(value)

    def numbers(self, value: Any, key: str, size: int | None = None) -> list[float]:
        if not isinstance(value, list):
            raise self.fail(key, f"must be an array of numbers, not {_type_name(value)}")
        if size is not None and len(value) != size:
            raise self.fail(key, f"must have {size} entries, not {len(value)}")
        return [self.number(v, f"{key}[{i}]") for i, v in enumerate(value)]

    def scale_for(self, kind: JointKind) -> float:
        return self.angle_scale if kind is JointKind.REVOLUTE else self.length_scale

    def lookup(self, value: Any, key: str, at_scale: float, error_scale: float) -> Table:
        """An ``{ at = [...], error = [...] }`` table, converted to SI."""
        table = self.table(value, key)
        self.known_keys(table, _TABLE_KEYS, key)
        at = self.numbers(self.required(table, "at", key), f"{key}.at")
        error = self.numbers(self.required(table, "error", key), f"{key}.error")
        if len(at) < 2:
            raise self.fail(f"{key}.at", f"needs at least 2 points, has {len(at)}")
        if len(error) != len(at):
            raise self.fail(f"{key}.error", f"has {len(error)} entries but {key}.at has {len(at)}")
        for i in range(1, len(at)):
            if not at[i] > at[i - 1]:
                message = f"must be strictly increasing: entry {i} ({at[i]}) <= entry {i - 1} ({at[i - 1]})"
                raise self.fail(f"{key}.at", message)
        return Table([v * at_scale for v in at], [v * error_scale for v in error])

    # -- sections -----------------------------------------------------------

    def signature(self, document: dict[str, Any]) -> Signature:
        self.known_keys(document, _TOP_KEYS, "")
        schema = self.string(self.required(document, "schema", ""), "schema")
        if schema != SCHEMA:
            raise self.fail("schema", f"{schema!r} is not supported (expected {SCHEMA!r})")
        robot = self.robot(self.table(self.required(document, "robot", ""), "robot"))
        raw_actuators = self.required(document, "actuator", "")
        if not isinstance(raw_actuators, list) or not all(isinstance(a, dict) for a in raw_actuators):
            raise self.fail("actuator", "must be an array of tables ([[actuator]] sections)")
        model = self.model(robot["model"], len(raw_actuators))
        # A plug-in model may read a [structure] table and keys of its own in [gcode] (README, "Adding a model").
        structure = self.table(document["structure"], "structure") if "structure" in document else None
        model = model.with_structure(structure, self)
        if "gcode" in document:
            model = model.with_gcode(self.table(document["gcode"], "gcode"), self)
        mission = read_mission_tables(self, document, model.pose_names, model.pose_kinds)
        if mission is not None:  # a vehicle ([mavlink]): a site's extent, and positioning that errs by metres
            self.max_travel, self.length_slack = MAX_SITE_EXTENT, MAX_SITE_OFFSET
        nominal_raw = self.table(self.required(document, "nominal", ""), "nominal")
        nominal_values = self.parameters(nominal_raw, model, "nominal", None)
        identified_raw = self.table(document.get("identified", {}), "identified")
        identified_values = self.parameters(identified_raw, model, "identified", nominal_values)
        self.plausible_parameters(model, nominal_values, identified_values)
        nominal = model.parameters(nominal_values)
        identified = model.parameters(identified_values)
        model.check_reference(nominal, self)
        actuators = tuple(self.actuator(a, i, model) for i, a in enumerate(raw_actuators))
        self.unique_axes(actuators)
        gcode = self.gcode(document["gcode"], model) if "gcode" in document else None
        provenance = _frozen(self.table(document.get("provenance", {}), "provenance"))
        uncertainty = self.uncertainty(document["uncertainty"], model) if "uncertainty" in document else None
        content = {
            "schema": schema,
            "robot": robot,
            "provenance": provenance,
            "nominal": nominal_values,
            "identified": identified_values,
            "actuator": [_actuator_content(a) for a in actuators],
            "gcode": None if gcode is None else {"space": gcode.space, "words": dict(gcode.words),
                                                 **{k: dict(v) for k, v in (("home", gcode.home),
                                                                            ("g30", gcode.g30)) if v},
                                                 **({"work_offsets": {k: dict(v) for k, v in
                                                                      gcode.work_offsets.items()}}
                                                    if gcode.work_offsets else {})},
        }
        if mission is not None:  # only when present: the hashes of files without one stay as they were
            content["mavlink"] = mission_content(mission)
        if model.structure_content() is not None:  # only for models that have one: other hashes stay as they were
            content["structure"] = model.structure_content()
        if uncertainty is not None:  # only when present: the hashes of files without one stay as they were
            content["uncertainty"] = {"names": list(uncertainty.names), "covariance": uncertainty.covariance.tolist()}
        return Signature(
            path=self.path,
            serial=robot["serial"],
            model=robot["model"],
            description=robot["description"],
            length_unit=robot["length_unit"],
            angle_unit=robot["angle_unit"],
            length_scale=self.length_scale,
            angle_scale=self.angle_scale,
            provenance=provenance,
            nominal=nominal,
            identified=identified,
            actuators=actuators,
            gcode=gcode,
            hash=content_hash(content),
            kinematics=model,
            uncertainty=uncertainty,
            mission=mission,
        )

    def robot(self, table: dict[str, Any]) -> dict[str, str]:
        self.known_keys(table, _ROBOT_KEYS, "robot")
        serial = self.string(self.required(table, "serial", "robot"), "robot.serial")
        if not serial.strip():
            raise self.fail("robot.serial", "must not be empty")
        self.marker_text(serial, "robot.serial")
        model = self.string(self.required(table, "model", "robot"), "robot.model", model_names())
        description = self.string(table.get("description", ""), "robot.description")
        self.one_line(description, "robot.description")
        length_unit = self.string(
            self.required(table, "length_unit", "robot"), "robot.length_unit", tuple(LENGTH_UNITS)
        )
        angle_unit = self.string(self.required(table, "angle_unit", "robot"), "robot.angle_unit", tuple(ANGLE_UNITS))
        self.length_scale = LENGTH_UNITS[length_unit]
        self.angle_scale = ANGLE_UNITS[angle_unit]
        return {
            "serial": serial,
            "model": model,
            "description": description,
            "length_unit": length_unit,
            "angle_unit": angle_unit,
        }

    def model(self, name: str, n_actuators: int) -> KinematicModel:
        counts = joint_counts(name)
        if n_actuators not in counts:
            names = " / ".join(", ".join(model_for(name, n).joint_names) for n in counts)
            raise self.fail(
                "actuator",
                f"has {n_actuators} entries; model {name!r} needs one per joint ({names})",
            )
        return model_for(name, n_actuators)

    def parameters(
        self, table: dict[str, Any], model: KinematicModel, section: str, base: Mapping[str, Any] | None
    ) -> dict[str, Any]:
        """SI values of every parameter key: from the table, else ``base`` (nominal), else the default."""
        self.known_keys(table, [k.name for k in model.parameter_keys], section)
        values: dict[str, Any] = {}
        for spec in model.parameter_keys:
            key = f"{section}.{spec.name}"
            if spec.name in table:
                values[spec.name] = self.parameter(table[spec.name], spec, key)
            elif base is not None:
                values[spec.name] = base[spec.name]
            elif spec.default is None and not spec.kind.startswith("table") and spec.kind != "map":
                raise self.fail(key, f"missing required key (model {model.name!r})")
            else:
                values[spec.name] = spec.default
            self.check_parameter(values[spec.name], spec, key)
        return values

    def parameter(self, value: Any, spec: ParamKey, key: str) -> Any:
        if spec.kind == "map":  # the grid model's measured error map (rewriter/robot/signature/_map.py)
            return read_map(self, value, key, spec.size)
        if spec.kind == "length":
            return self.number(value, key) * self.length_scale
        if spec.kind == "angle":
            return self.number(value, key) * self.angle_scale
        if spec.kind == "lengths":
            return tuple(v * self.length_scale for v in self.numbers(value, key, spec.size))
        if spec.kind == "frame":
            numbers = self.numbers(value, key, 6)
            return tuple(v * (self.length_scale if i < 3 else self.angle_scale) for i, v in enumerate(numbers))
        at_scale = self.angle_scale if spec.kind == "table_by_angle" else self.length_scale
        return self.lookup(value, key, at_scale, self.length_scale)

    def check_parameter(self, value: Any, spec: ParamKey, key: str) -> None:
        """Physical sense beyond types, as the model declares it on the key (:class:`ParamKey`)."""
        if spec.positive and not value > 0:
            raise self.fail(key, f"must be positive (it is {value / self.scale_for(_kind_of(spec)):g})")
        if spec.monotone and value is not None and not value.is_invertible_with(1.0, -1.0):
            # X - ex(X) must increase with X, or two joint positions give one pose.
            raise self.fail(key, "error slope must stay below 1 (the corrected axis must be monotone)")
        if spec.max_abs is not None and not abs(value) < spec.max_abs:
            limit = math.degrees(spec.max_abs)
            raise self.fail(key, f"an angle error this large (>= {limit:g}°) is not a calibration result")

    def plausible_parameters(self, model: KinematicModel, nominal: Mapping[str, Any],
                             identified: Mapping[str, Any]) -> None:
        """Bounds no real machine leaves (README, "Signature files"): sizes, and how far calibration moved them."""
        for spec in model.parameter_keys:
            for section, values in (("nominal", nominal), ("identified", identified)):
                key = f"{section}.{spec.name}"
                value = values[spec.name]
                if spec.kind in ("length", "lengths"):
                    for i, v in enumerate(value if spec.kind == "lengths" else (value,)):
                        where = f"{key}[{i}]" if spec.kind == "lengths" else key
                        self.within(v, MAX_LENGTH, where, "a length")
                        if section == "identified":
                            base = nominal[spec.name][i] if spec.kind == "lengths" else nominal[spec.name]
                            self.close_to_nominal(v, base, max(abs(base), self.length_slack), where, self.length_scale)
                elif spec.kind == "angle" and section == "identified":
                    self.close_to_nominal(value, nominal[spec.name], MAX_ANGLE_CHANGE, key, self.angle_scale)
                elif spec.kind == "frame":
                    self.plausible_frame(value, nominal[spec.name], key, section == "identified")
                elif spec.kind.startswith("table") and value is not None:
                    self.plausible_table(value, key, spec.kind == "table_by_angle")

    def plausible_frame(self, value: Sequence[float], base: Sequence[float], key: str, identified: bool) -> None:
        """A frame's lengths as lengths, its angles as angles (identified ones near the nominal)."""
        for i, (v, b) in enumerate(zip(value, base)):
            where = f"{key}[{i}]"
            if i < 3:
                self.within(v, MAX_LENGTH, where, "a length")
                if identified:
                    self.close_to_nominal(v, b, max(abs(b), LENGTH_SLACK), where, self.length_scale)
            elif identified:
                self.close_to_nominal(v, b, MAX_ANGLE_CHANGE, where, self.angle_scale)

    def within(self, value: float, bound: float, key: str, what: str, scale: float | None = None) -> None:
        """``|value| <= bound`` (SI), or an error in the file's unit (``scale``: SI per unit, lengths by default)."""
        scale = self.length_scale if scale is None else scale
        if not abs(value) <= bound:
            raise self.fail(key, f"{what} of {value / scale:g} is beyond any machine (at most {bound / scale:g})")

    def close_to_nominal(self, value: float, base: float, slack: float, key: str, scale: float) -> None:
        """Calibration corrects a model; it does not replace it: the identified value stays near the nominal."""
        if not abs(value - base) <= slack:
            raise self.fail(key, f"is {value / scale:g}, too far from the nominal {base / scale:g} for a "
                                 f"calibration result (at most {slack / scale:g} away)")

    def plausible_table(self, table: Table, key: str, by_angle: bool) -> None:
        bound = MAX_ANGLE if by_angle else MAX_LENGTH
        if not float(max(abs(table.at[0]), abs(table.at[-1]))) <= bound:
            raise self.fail(f"{key}.at", f"reaches beyond any machine's range (at most {bound:g} SI)")
        peak = float(max(abs(table.error)))
        if not peak <= MAX_TABLE_ERROR:
            raise self.fail(f"{key}.error", f"an error of {peak / self.length_scale:g} {_unit_name(self)} is not a "
                                            f"calibration result (at most {MAX_TABLE_ERROR / self.length_scale:g})")

    def actuator(self, raw: dict[str, Any], index: int, model: KinematicModel) -> Actuator:
        key = f"actuator[{index}]"
        self.known_keys(raw, _ACTUATOR_KEYS, key)
        joint = self.string(self.required(raw, "joint", key), f"{key}.joint")
        expected = model.joint_names[index]
        if joint != expected:
            order = ", ".join(model.joint_names)
            raise self.fail(
                f"{key}.joint",
                f"is {joint!r}; actuators must follow the model's joint order ({order}), so this one is {expected!r}",
            )
        axis = self.string(self.required(raw, "axis", key), f"{key}.axis")
        if len(axis) != 1 or not ("A" <= axis <= "Z"):
            raise self.fail(f"{key}.axis", f"must be one upper-case letter, not {axis!r}")
        scale = self.scale_for(model.joint_kinds[index])
        lead = self.number(self.required(raw, "lead", key), f"{key}.lead")
        if not lead > 0:
            raise self.fail(f"{key}.lead", "must be positive")
        if not MIN_LEAD <= lead * scale <= MAX_LEAD:
            raise self.fail(f"{key}.lead", f"{lead:g} per motor revolution is not a real drive's (between "
                                           f"{MIN_LEAD / scale:g} and {MAX_LEAD / scale:g})")
        counts = self.required(raw, "counts_per_rev", key)
        if isinstance(counts, bool) or not isinstance(counts, int) or counts <= 0:
            raise self.fail(f"{key}.counts_per_rev", f"must be a positive integer, not {counts!r}")
        if not counts <= MAX_COUNTS_PER_REV or not MIN_COUNT <= lead * scale / counts <= MAX_COUNT:
            raise self.fail(f"{key}.counts_per_rev", f"{counts} counts a revolution make a count of "
                                                     f"{lead / counts:g}, not a real encoder's (between "
                                                     f"{MIN_COUNT / scale:g} and {MAX_COUNT / scale:g}, at most "
                                                     f"{MAX_COUNTS_PER_REV} counts)")
        lead_error = self.number(raw.get("lead_error", 0.0), f"{key}.lead_error")
        if not abs(lead_error) <= MAX_LEAD_ERROR:
            raise self.fail(f"{key}.lead_error", f"must be a relative error within +-{MAX_LEAD_ERROR:g} "
                                                 "(e.g. -0.690e-3: 0.069% short)")
        travel = self.numbers(self.required(raw, "travel", key), f"{key}.travel", 2)
        if not travel[0] < travel[1]:
            raise self.fail(f"{key}.travel", f"must be [low, high] with low < high, not {travel}")
        for i, end in enumerate(travel):
            self.within(end * scale, self.max_travel, f"{key}.travel[{i}]", "a travel end", scale)
        tables = {
            name: self.drive_table(raw[name], f"{key}.{name}", scale, 1.0 + lead_error) if name in raw else None
            for name in ("error_table", "error_table_reverse")
        }
        return Actuator(
            joint=joint,
            axis=axis,
            lead=lead * scale,
            counts_per_rev=counts,
            lead_error=lead_error,
            travel=(travel[0] * scale, travel[1] * scale),
            **tables,
        )

    def drive_table(self, value: Any, key: str, scale: float, gain: float) -> Table:
        table = self.lookup(value, key, scale, scale)
        if not table.is_invertible_with(gain, 1.0):
            message = "the real drive must move forward when the motor does (error slope > -(1 + lead_error))"
            raise self.fail(key, message)
        self.plausible_table(table, key, scale != self.length_scale)
        return table

    def unique_axes(self, actuators: Sequence[Actuator]) -> None:
        seen: dict[str, int] = {}
        for i, actuator in enumerate(actuators):
            if actuator.axis in seen:
                message = f"axis {actuator.axis!r} is already used by actuator[{seen[actuator.axis]}]"
                raise self.fail(f"actuator[{i}].axis", message)
            seen[actuator.axis] = i

    def uncertainty(self, value: Any, model: KinematicModel) -> ParameterCovariance:
        """``[uncertainty]``: parameter names and their covariance in the file's units, to SI."""
        table = self.table(value, "uncertainty")
        self.known_keys(table, _UNCERTAINTY_KEYS, "uncertainty")
        raw_names = self.required(table, "names", "uncertainty")
        if not isinstance(raw_names, list) or not raw_names:
            raise self.fail("uncertainty.names", "must be a non-empty array of parameter names")
        scales = _uncertainty_scales(model, self.length_scale, self.angle_scale)
        names = [self.string(n, f"uncertainty.names[{i}]", tuple(scales)) for i, n in enumerate(raw_names)]
        if len(set(names)) != len(names):
            raise self.fail("uncertainty.names", "names a parameter twice")
        rows = self.required(table, "covariance", "uncertainty")
        if not isinstance(rows, list) or len(rows) != len(names):
            raise self.fail("uncertainty.covariance", f"must be a {len(names)} x {len(names)} array (one row per name)")
        matrix = [self.numbers(r, f"uncertainty.covariance[{i}]", len(names)) for i, r in enumerate(rows)]
        return ParameterCovariance(tuple(names), _checked_covariance(matrix, [scales[n] for n in names], self))

    def gcode(self, value: Any, model: KinematicModel) -> GcodeMapping:
        table = self.table(value, "gcode")
        space = self.string(self.required(table, "space", "gcode"), "gcode.space", _SPACES)
        names = model.pose_names if space == "cartesian" else model.joint_names
        kinds = model.pose_kinds if space == "cartesian" else model.joint_kinds
        self.known_keys(table, ("space", "home", "g30", "work_offsets", *model.gcode_keys, *names), "gcode")
        words: dict[str, str] = {}
        for name in names:
            if name not in table:
                continue
            word = self.string(table[name], f"gcode.{name}")
            if word not in _GCODE_AXIS_WORDS:
                allowed = " ".join(sorted(_GCODE_AXIS_WORDS))
                raise self.fail(f"gcode.{name}", f"{word!r} is not a G-code axis word ({allowed})")
            if word in words.values():
                raise self.fail(f"gcode.{name}", f"word {word!r} is mapped twice")
            words[name] = word
        if not words:
            raise self.fail("gcode", f"maps no word (give one of {', '.join(names)})")
        missing = [name for name in names if name not in words]
        if missing:
            # Compensating can move every coordinate (a parallel table couples them all), and a word
            # the program cannot carry would be a coordinate the rewriter cannot write.
            raise self.fail(f"gcode.{missing[0]}", f"missing: the {space} words of model {model.name!r} must "
                                                   f"all be mapped ({', '.join(names)})")
        kind_of = dict(zip(names, kinds))
        homes = {key: MappingProxyType(self.home_position(table[key], f"gcode.{key}", words, kind_of))
                 for key in ("home", "g30") if key in table}
        if "work_offsets" in table:
            systems = self.table(table["work_offsets"], "gcode.work_offsets")
            self.known_keys(systems, (*WORK_SYSTEMS, "G92"), "gcode.work_offsets")
            homes["work_offsets"] = MappingProxyType({
                system: MappingProxyType(self.home_position(origin, f"gcode.work_offsets.{system}", words, kind_of))
                for system, origin in systems.items()})
        return GcodeMapping(words=MappingProxyType(words), space=space, **homes)  # type: ignore[arg-type]

    def home_position(self, value: Any, key: str, words: Mapping[str, str],
                      kinds: Mapping[str, JointKind]) -> dict[str, float]:
        """A ``[gcode.home]``-style table: mapped coordinate names to positions, SI."""
        table = self.table(value, key)
        self.known_keys(table, tuple(words), key)
        return {name: self.number(table[name], f"{key}.{name}") * self.scale_for(JointKind(kinds[name]))
                for name in table}


def _uncertainty_scales(model: KinematicModel, length: float, angle: float) -> dict[str, float]:
    """SI per file unit of every name ``[uncertainty]`` may use: vector entries and lead errors."""
    scales: dict[str, float] = {}
    for key in model.parameter_keys:
        scales.update({entry: angle if kind == "angle" else length for entry, kind in key.entries()})
    scales.update({f"{joint}.lead_error": 1.0 for joint in model.joint_names})
    return scales


def _checked_covariance(matrix: list[list[float]], scales: list[float], reader: _Reader) -> Any:
    """The covariance in SI, read-only; symmetric and positive semi-definite or an error."""
    import numpy as np

    values = np.array(matrix, dtype=np.float64)
    if not np.allclose(values, values.T, rtol=1e-6, atol=0.0):
        raise reader.fail("uncertainty.covariance", "must be symmetric")
    largest = float(np.max(np.abs(np.diag(values)))) if values.size else 0.0
    if np.any(np.diag(values) < 0) or np.min(np.linalg.eigvalsh(values)) < -1e-9 * largest:
        raise reader.fail("uncertainty.covariance", "must be positive semi-definite (a variance cannot be negative)")
    s = np.array(scales)
    si = values * np.outer(s, s)
    si.flags.writeable = False
    return si


# Physical plausibility (README, "Signature files"): bounds in SI that no real machine leaves. Each is
# orders of magnitude beyond the machines the papers and the shipped signatures describe, so it only
# refuses values that are typos or garbage (lead 1e-300, x_r = -1e300), which would crash or mislead.
MAX_LENGTH = 100.0  # m: a length, travel end or table position (lengths); no machine is 100 m long
MAX_ANGLE = 100.0  # rad: a table position by angle (16 turns)
LENGTH_SLACK = 0.1  # m: an identified length differs from its nominal by at most max(|nominal|, this)
MAX_ANGLE_CHANGE = math.pi / 4  # rad: an identified angle differs from its nominal by at most this
MAX_TABLE_ERROR = 0.01  # m: a tabulated error (calibrations tabulate um to tenths of mm)
MIN_LEAD, MAX_LEAD = 1e-7, 10.0  # per motor revolution: 0.1 um (a piezo screw) to 10 m (or rad)
MAX_COUNTS_PER_REV = 2**32
MIN_COUNT, MAX_COUNT = 1e-12, 1e-3  # one encoder count: 1 pm to 1 mm (or 1 mrad)
MAX_LEAD_ERROR = 0.1  # a screw 10% off its nominal lead is a wrong lead, not a calibration result


#: Characters a serial cannot hold (see ``_Reader.marker_text``): Galil's statement separator and
#: its line continuation. (G-code's ``( )`` are written as ``[ ]`` by the marker.)
_MARKER_FORBIDDEN = frozenset(";`")
#: A serial names a robot: this keeps the marker one readable line.
_MARKER_TEXT_MAX = 64


def _kind_of(spec: ParamKey) -> JointKind:
    """The unit kind of a scalar key, for messages in the file's units."""
    return JointKind.REVOLUTE if spec.kind == "angle" else JointKind.PRISMATIC


def _breaks_a_line(char: str) -> bool:
    """Control characters (C0, DEL, C1) and the Unicode line and paragraph separators."""
    code = ord(char)
    return code < 0x20 or 0x7F <= code <= 0x9F or code in (0x2028, 0x2029)


def _unit_name(reader: _Reader) -> str:
    return next((name for name, scale in LENGTH_UNITS.items() if scale == reader.length_scale), "m")


def _type_name(value: Any) -> str:
    names = {dict: "a table", list: "an array", str: "a string", bool: "a boolean"}
    return names.get(type(value), type(value).__name__)


def _frozen(value: Any) -> Any:
    """A read-only copy: tables become mapping proxies, arrays tuples."""
    if isinstance(value, dict):
        return MappingProxyType({k: _frozen(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(_frozen(v) for v in value)
    return value


def _actuator_content(actuator: Actuator) -> dict[str, Any]:
    return {
        "joint": actuator.joint,
        "axis": actuator.axis,
        "lead": actuator.lead,
        "counts_per_rev": actuator.counts_per_rev,
        "lead_error": actuator.lead_error,
        "travel": list(actuator.travel),
        "error_table": actuator.error_table,
        "error_table_reverse": actuator.error_table_reverse,
    }


def _canonical(value: Any) -> Any:
    """JSON-ready form: floats by repr (exact), tables as lists, dates as ISO strings."""
    if isinstance(value, Mapping):
        return {str(k): _canonical(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_canonical(v) for v in value]
    if isinstance(value, Table):
        return {"at": [float(v) for v in value.at], "error": [float(v) for v in value.error]}
    if isinstance(value, ErrorMap):
        return _canonical(value.canonical())
    if isinstance(value, datetime.date | datetime.time):
        return value.isoformat()
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int | float):
        return float(value)
    raise TypeError(f"cannot hash a {type(value).__name__}")


def content_hash(content: Mapping[str, Any]) -> str:
    """SHA-256 of the resolved content (SI values), independent of key order and formatting."""
    text = json.dumps(_canonical(content), sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode("ascii")).hexdigest()
