"""The parameters ``identify`` can fit, by name, and the robot they describe.

A signature's unknowns are its model's geometric vector (``s``, ``d1``,
``tool_x``…, see :attr:`VectorParameters.vector_names`) and one relative
``lead_error`` per actuator (``rho1.lead_error``). :class:`ParameterSpace`
flattens them into one SI vector, turns a vector back into a model's
parameters and actuators, and knows each entry's display unit.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from rewriter.robot.drive import Actuator, joints_from_counts
from rewriter.robot.kinematics import VectorParameters
from rewriter.robot.signature import Signature

__all__ = ["ParameterSpace", "Unit"]


@dataclass(frozen=True)
class Unit:
    """A display unit: its name and SI per unit (``""`` and 1 for a relative lead error)."""

    name: str
    scale: float


@dataclass(frozen=True)
class ParameterSpace:
    """Geometric parameters then lead errors, as one vector (SI)."""

    signature: Signature
    names: tuple[str, ...]
    units: tuple[Unit, ...]

    @classmethod
    def of(cls, signature: Signature) -> ParameterSpace:
        kinds = _key_kinds(signature)
        length = Unit(signature.length_unit, signature.length_scale)
        angle = Unit(signature.angle_unit, signature.angle_scale)
        geometric = signature.identified.vector_names
        names = geometric + tuple(f"{a.joint}.lead_error" for a in signature.actuators)
        units = tuple(angle if kinds[n] == "angle" else length for n in geometric) + (Unit("", 1.0),) * len(
            signature.actuators)
        return cls(signature, names, units)

    @property
    def n_geometric(self) -> int:
        return len(self.signature.identified.vector_names)

    def start(self) -> NDArray[np.float64]:
        """The start signature's identified values, SI."""
        leads = [a.lead_error for a in self.signature.actuators]
        return np.concatenate([self.signature.identified.to_vector(), leads])

    def scales(self) -> NDArray[np.float64]:
        return np.array([u.scale for u in self.units])

    def robot(self, vector: NDArray[np.float64]) -> tuple[VectorParameters, tuple[Actuator, ...]]:
        """The identified geometry and actuators for a full parameter vector (SI)."""
        g = self.n_geometric
        geometry = self.signature.identified.from_vector(vector[:g])
        actuators = tuple(replace(a, lead_error=float(e)) for a, e in zip(self.signature.actuators, vector[g:],
                                                                          strict=True))
        return geometry, actuators

    def poses(self, vector: NDArray[np.float64], commanded: NDArray[np.float64],
              near: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        """Where the robot with these parameters goes for joints commanded through the nominal drive.

        ``commanded`` (k, n) SI joints -> poses (k, p) SI: counts of the nominal
        drive, the real drive of these lead errors (and the start file's tables,
        which are kept), then the forward model of this geometry (started at
        the poses ``near`` of a nearby robot, when given: ``forward_near``).
        """
        geometry, actuators = self.robot(vector)
        counts = commanded / np.array([a.joint_per_count for a in actuators])
        joints = joints_from_counts(actuators, counts, real=True)
        model = self.signature.kinematics
        return model.forward(geometry, joints) if near is None else model.forward_near(geometry, joints, near)


def _key_kinds(signature: Signature) -> dict[str, str]:
    """``length`` or ``angle`` per vector entry (a ``lengths`` key's entries are ``name_x``…)."""
    kinds: dict[str, str] = {}
    for key in signature.kinematics.parameter_keys:
        if key.kind.startswith("table"):
            kinds[key.name] = key.kind
        kinds.update(dict(key.entries()))
    return kinds
