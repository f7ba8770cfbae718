"""The validated, immutable signature of one physical robot."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from rewriter.robot.drive import Actuator
from rewriter.robot.kinematics import KinematicModel, Table, VectorParameters
from rewriter.robot.signature._mission import MissionMapping

__all__ = ["GcodeMapping", "ParameterCovariance", "Signature"]


@dataclass(frozen=True)
class GcodeMapping:
    """How G-code words map onto the model.

    Attributes
    ----------
    words : mapping of str to str
        Pose component (``space = "cartesian"``) or joint name (``"joint"``)
        to its G-code word letter, e.g. ``{"x": "X", "y": "Y", "theta": "C"}``.
    space : "cartesian" or "joint"
        ``cartesian``: the words are tool poses and the controller runs the
        nominal model; ``joint``: the words are joint values.
    home, g30 : mapping of str to float, SI
        The robot-frame position after G28 and G30 (``[gcode.home]``,
        ``[gcode.g30]``): a printer homes to its end stops, a mill to its
        reference point. A coordinate left out is unknown after homing.
    work_offsets : mapping of str to mapping, SI
        ``[gcode.work_offsets.G55]``: where a work coordinate system's origin
        is in machine coordinates, for programs that switch systems or use
        G53 without setting the offsets themselves (G10 L2).
    """

    words: Mapping[str, str]
    space: Literal["cartesian", "joint"]
    #: Where G28 (``home``) and G30 (``g30``) leave the robot, by the same names as ``words``, SI.
    home: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    g30: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    #: Work coordinate systems' origins in machine coordinates (``G54`` -> name -> value, SI).
    work_offsets: Mapping[str, Mapping[str, float]] = field(default_factory=lambda: MappingProxyType({}))


@dataclass(frozen=True, eq=False)
class ParameterCovariance:
    """How well the identified parameters are known: their covariance, SI.

    Attributes
    ----------
    names : tuple of str
        Parameter names (``s``, ``tool_x``, ``rho1.lead_error``…); a parameter
        that is not named is taken as exact.
    covariance : array, shape (m, m), read-only
        In SI (m², rad², relative lead errors dimensionless), symmetric, positive semi-definite.
    """

    names: tuple[str, ...]
    covariance: NDArray[np.float64]


@dataclass(frozen=True)
class Signature:
    """What calibration found out about one robot, SI inside.

    Built by :func:`rewriter.robot.signature.load_signature`, which validates it;
    its tables are read-only arrays and its mappings read-only proxies.

    Attributes
    ----------
    path : str
        The file it was loaded from.
    serial, model, description : str
    length_unit, angle_unit : str
        The file's units (``mm``/``um``/``in``, ``deg``/``rad``).
    length_scale, angle_scale : float
        Metres per length unit and radians per angle unit.
    provenance : mapping
        Free-form: who identified it, when, how.
    nominal, identified : the model's parameter dataclass (SI)
        What the controller assumes and what the robot is.
    actuators : tuple of Actuator
        In the model's joint order, SI.
    gcode : GcodeMapping or None
    hash : str
        SHA-256 (hex) of the resolved content: key order, comments, number
        spelling and left-out defaults do not change it.
    kinematics : KinematicModel
        The model object for ``model`` (and the actuator count).
    uncertainty : ParameterCovariance or None
        The ``[uncertainty]`` section (written by ``rewriter identify``), if any.
    mission : MissionMapping or None
        The ``[site]`` and ``[mavlink]`` tables (:mod:`rewriter.robot.signature._mission`), if any.
    """

    path: str
    serial: str
    model: str
    description: str
    length_unit: str
    angle_unit: str
    length_scale: float
    angle_scale: float
    provenance: Mapping[str, Any]
    nominal: VectorParameters
    identified: VectorParameters
    actuators: tuple[Actuator, ...]
    gcode: GcodeMapping | None
    hash: str
    kinematics: KinematicModel
    uncertainty: ParameterCovariance | None = None
    mission: MissionMapping | None = None

    @property
    def is_identity(self) -> bool:
        """Identified equals nominal and every drive is ideal: rewriting changes nothing."""
        return self.identified == self.nominal and all(a.is_ideal for a in self.actuators)

    @property
    def has_tables(self) -> bool:
        """Whether a lookup table enters the model or a drive: its maps are then only piecewise smooth."""
        values = [getattr(p, f.name) for p in (self.nominal, self.identified) for f in fields(p)]
        # A grid model's error map (``piecewise``) is only piecewise smooth too.
        return any(isinstance(v, Table) or getattr(v, "piecewise", False) for v in values) or any(
            a.error_table is not None or a.error_table_reverse is not None for a in self.actuators)

    @property
    def short_hash(self) -> str:
        """The first 12 hex digits of :attr:`hash`, for provenance markers."""
        return self.hash[:12]
