"""Kinematic models by name: forward and inverse maps over batches, SI units.

``model_for(name)`` returns the model; every model has ``joint_names``,
``pose_names``, ``joint_kinds``, a parameter dataclass (flattened by
``to_vector``/``from_vector``), ``forward``, ``inverse`` (closed form where
one exists, else a batched damped Newton solve), ``inverse_newton`` and the
numerical ``forward_jacobian`` with respect to the parameter vector.
"""

from __future__ import annotations

from rewriter.robot.kinematics._base import (
    InverseResult,
    JointKind,
    KinematicModel,
    ParamKey,
    VectorParameters,
    has_orientation,
    wrap_angle,
)
from rewriter.robot.kinematics._cartesian import CartesianModel, CartesianParameters
from rewriter.robot.kinematics._mprs3 import Mprs3Model, Mprs3Parameters
from rewriter.robot.kinematics._newton import DEFAULT_DAMPING, DEFAULT_MAX_ITER, DEFAULT_TOL, damped_newton
from rewriter.robot.kinematics._planar import PrrrpModel, RrModel, RrrrrModel
from rewriter.robot.kinematics._prexyt import PrexytModel, PrexytParameters
from rewriter.robot.kinematics._serial_chain import SerialChainModel, SerialChainParameters
from rewriter.robot.kinematics._table import Table
from rewriter.robot.kinematics._xytheta import XythetaModel, XythetaParameters
from rewriter.robot.kinematics._grid import GridModel

__all__ = [
    "DEFAULT_DAMPING",
    "DEFAULT_MAX_ITER",
    "DEFAULT_TOL",
    "MODEL_NAMES",
    "CartesianModel",
    "CartesianParameters",
    "InverseResult",
    "JointKind",
    "KinematicModel",
    "Mprs3Model",
    "Mprs3Parameters",
    "ParamKey",
    "PrexytModel",
    "PrexytParameters",
    "PrrrpModel",
    "RrModel",
    "RrrrrModel",
    "SerialChainModel",
    "SerialChainParameters",
    "Table",
    "VectorParameters",
    "XythetaModel",
    "XythetaParameters",
    "damped_newton",
    "has_orientation",
    "joint_counts",
    "model_for",
    "model_names",
    "register_model",
    "wrap_angle",
]

_MODELS: dict[str, dict[int, KinematicModel]] = {
    "prexyt": {3: PrexytModel()},
    "xytheta-serial": {3: XythetaModel()},
    # A gantry has 2 or 3 axes; the signature's actuator count says which.
    "cartesian": {3: CartesianModel(3), 2: CartesianModel(2)},
    # The planar 2-DOF robots of Briot and Bonev (2007).
    "rr": {2: RrModel()},
    "rrrrr": {2: RrrrrModel()},
    "prrrp": {2: PrrrpModel()},
    # A measured error map on a 2- or 3-axis machine (issue 16).
    "grid": {3: GridModel(3), 2: GridModel(2)},
    # Serial arms as frames (ROSY §3.3); the signature's [structure] table gives each joint's kind and axis.
    "serial-chain": {n: SerialChainModel(n) for n in range(1, 10)},
    # The 3-mPRS mobile parallel robot of Lin et al.: three mobile bases on rails, PRS limbs.
    "mprs3": {6: Mprs3Model()},
}

#: The model names a signature's ``robot.model`` may take (the built-in ones; see :func:`model_names`).
MODEL_NAMES: tuple[str, ...] = tuple(_MODELS)


def register_model(name: str, variants: dict[int, KinematicModel]) -> None:
    """Make a model known to signatures as ``robot.model = name``, one instance per joint count.

    This is the whole registration of a plug-in model (README, "Adding a
    robot model"): the signature loader, ``signature show``, ``identify`` and
    the rewrite read everything else from the model object.
    """
    if not variants or not all(isinstance(m, KinematicModel) for m in variants.values()):
        raise ValueError(f"model {name!r}: give one KinematicModel per joint count")
    _MODELS[name] = dict(variants)


def model_names() -> tuple[str, ...]:
    """Every registered model name, built-in and plug-in."""
    return tuple(_MODELS)


def joint_counts(name: str) -> tuple[int, ...]:
    """The joint counts a model supports (``KeyError`` for an unknown model)."""
    return tuple(sorted(_MODELS[name]))


def model_for(name: str, n_joints: int | None = None) -> KinematicModel:
    """The kinematic model registered as ``name``.

    ``n_joints`` picks a variant (the cartesian gantry has 2 or 3 axes; the
    default is the largest). Raises ``KeyError`` for an unknown name and
    ``ValueError`` for an unsupported joint count.
    """
    variants = _MODELS[name]
    if n_joints is None:
        return variants[max(variants)]
    if n_joints not in variants:
        counts = " or ".join(str(n) for n in sorted(variants))
        raise ValueError(f"model {name!r} has {counts} joints, not {n_joints}")
    return variants[n_joints]
