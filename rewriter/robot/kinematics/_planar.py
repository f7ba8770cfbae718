"""Planar 2-DOF robots of Briot and Bonev (2007): RR serial, RRRRR five-bar, PRRRP.

Notation of the paper's Figs. 1 and 2: the RR arm turns about O, its elbow is
A and its tool point P (links ``OA``, ``AP``); the five-bar has base joints
A1, A2, elbows B1, B2 and the tool point P where its distal links meet
(``A1A2``, ``A1B1``, ``A2B2``, ``B1P``, ``B2P``); the PRRRP has carriages A1,
A2 on two parallel guides ``a`` apart and links ``A1P``, ``A2P`` to P. The
tool point is the pose (``x y``, in the base frame; ``origin`` shifts it).

Each mechanism has more than one branch, and a model fixes one so that the
forward and inverse maps agree (documented per class; a robot built the other
way is described by mirroring its frame). Both directions are closed form, a
circle–circle intersection at most. For a pose out of reach the inverse gives
the nearest configuration, which ``inverse`` reports as not converged; joints the legs cannot close
on, or that put the mechanism on another branch, give a NaN pose, so a
program's target there is an error rather than a silent change of branch.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rewriter.robot.kinematics._base import JointKind, KinematicModel, ParamKey, VectorParameters, wrap_angle

__all__ = [
    "PrrrpModel",
    "PrrrpParameters",
    "RrModel",
    "RrParameters",
    "RrrrrModel",
    "RrrrrParameters",
]

Array = NDArray[np.float64]


def _circle_intersection(c1: Array, r1: Array | float, c2: Array, r2: Array | float, side: float,
                         nearest: bool = False) -> Array:
    """The intersection of two circles on one side of the line c1 -> c2, shape (..., 2).

    ``side`` +1 takes the point to the left of c1 -> c2 (counterclockwise),
    -1 the one to the right. Where the circles do not meet: NaN, or with
    ``nearest`` the point of the line c1 -> c2 where they come closest (the
    inverse's answer for a pose out of reach, which its residual check then
    reports as not converged instead of a NaN travelling on).
    """
    between = c2 - c1
    d = np.linalg.norm(between, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = between / d[..., None]
        along = (r1**2 - r2**2 + d**2) / (2.0 * d)
        squared = r1**2 - along**2  # negative when they do not meet
        height = np.sqrt(np.maximum(squared, 0.0) if nearest else squared)
    left = np.stack([-u[..., 1], u[..., 0]], axis=-1)
    return c1 + along[..., None] * u + side * height[..., None] * left


def _cross(a: Array, b: Array) -> Array:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _sine_between(a: Array, b: Array) -> Array:
    """|sin| of the angle between two vectors: 0 where they are collinear."""
    return np.abs(_cross(a, b)) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))


def _degrees_from_collinear(a: Array, b: Array) -> float:
    return float(np.degrees(np.arcsin(np.clip(_sine_between(a, b), 0.0, 1.0))))


def _origin(params: Any) -> Array:
    return np.array([params.origin_x, params.origin_y])


def _without_origin(params: Any) -> Any:
    """The same robot with its origin at 0: its closed form starts the Newton solve a few micrometres off,
    so that solve still checks the closed form instead of starting on its answer."""
    return replace(params, origin_x=0.0, origin_y=0.0)


# -- RR serial arm ---------------------------------------------------------------------------


@dataclass(frozen=True)
class RrParameters(VectorParameters):
    """RR arm geometry (SI: m, rad).

    Attributes
    ----------
    OA, AP : float, m
        Link lengths (Fig. 2a).
    theta1_offset, theta2_offset : float, rad
        The joint angles at which the encoders read 0: the angle of OA from +x is
        ``theta1 + theta1_offset``, AP's from OA ``theta2 + theta2_offset``.
    origin_x, origin_y : float, m
        Where O is.
    """

    OA: float
    AP: float
    theta1_offset: float = 0.0
    theta2_offset: float = 0.0
    origin_x: float = 0.0
    origin_y: float = 0.0

    names: ClassVar[tuple[str, ...]] = ("OA", "AP", "theta1_offset", "theta2_offset", "origin_x", "origin_y")


class RrModel(KinematicModel):
    """The RR serial arm. ``theta1 + theta1_offset`` is OA's angle from +x, ``theta2 + theta2_offset`` AP's from OA.

    Branch: the inverse returns the elbow with ``theta2`` (plus its offset) in
    [0°, 180°]; a robot that works with a negative ``theta2`` is this model with
    its y axis mirrored.
    """

    name = "rr"
    parameter_type = RrParameters
    joint_names = ("theta1", "theta2")
    pose_names = ("x", "y")
    joint_kinds = (JointKind.REVOLUTE, JointKind.REVOLUTE)
    pose_kinds = (JointKind.PRISMATIC, JointKind.PRISMATIC)
    parameter_keys = (
        ParamKey("OA", "length", positive=True),
        ParamKey("AP", "length", positive=True),
        ParamKey("theta1_offset", "angle", 0.0),
        ParamKey("theta2_offset", "angle", 0.0),
        ParamKey("origin", "lengths", (0.0, 0.0), size=2),
    )

    def parameters(self, values: Mapping[str, Any]) -> RrParameters:
        origin_x, origin_y = values["origin"]
        return RrParameters(OA=float(values["OA"]), AP=float(values["AP"]),
                            theta1_offset=float(values["theta1_offset"]),
                            theta2_offset=float(values["theta2_offset"]),
                            origin_x=float(origin_x), origin_y=float(origin_y))

    def forward(self, params: RrParameters, joints: ArrayLike) -> Array:
        """Tool points ``(..., 2)`` (m) from ``theta1, theta2`` ``(..., 2)`` (rad)."""
        q = self._check_last_axis(joints, 2, "joints")
        t1 = q[..., 0] + params.theta1_offset
        t12 = t1 + q[..., 1] + params.theta2_offset
        x = params.origin_x + params.OA * np.cos(t1) + params.AP * np.cos(t12)
        y = params.origin_y + params.OA * np.sin(t1) + params.AP * np.sin(t12)
        # The other elbow is another branch: no pose, so nothing downstream flips it silently.
        other_elbow = np.sin(q[..., 1] + params.theta2_offset) < 0.0
        return np.where(other_elbow[..., None], np.nan, np.stack([x, y], axis=-1))

    def _inverse_closed_form(self, params: RrParameters, poses: Array) -> Array:
        d = poses - _origin(params)
        r2 = np.sum(d**2, axis=-1)
        cos2 = (r2 - params.OA**2 - params.AP**2) / (2.0 * params.OA * params.AP)
        # Out of reach, the arm stretched (or folded) towards the pose is the nearest it gets; the
        # residual check then reports the pose as not converged.
        t2 = np.arccos(np.clip(cos2, -1.0, 1.0))  # the [0, π] elbow
        t1 = np.arctan2(d[..., 1], d[..., 0]) - np.arctan2(params.AP * np.sin(t2), params.OA + params.AP * np.cos(t2))
        # Wrapped after the offset, so the readings are continuous about the encoders' zero.
        return np.stack([wrap_angle(t1 - params.theta1_offset), t2 - params.theta2_offset], axis=-1)

    def _initial_guess(self, params: Any, poses: Array) -> Array:
        return self._inverse_closed_form(_without_origin(params), poses)

    def singularity(self, params: RrParameters, joints: ArrayLike) -> str:
        """How far the arm is from stretched or folded (theta2 = 0 or 180°, where it loses a direction)."""
        t2 = abs(float(wrap_angle(np.asarray(joints, dtype=np.float64)[1] + params.theta2_offset)))
        away = np.degrees(min(t2, np.pi - t2))
        return f"the arm is {away:.3g}° from stretched or folded (OA and AP collinear, a serial singularity)"


# -- RRRRR five-bar ---------------------------------------------------------------------------


@dataclass(frozen=True)
class RrrrrParameters(VectorParameters):
    """Five-bar geometry (SI: m, rad).

    Attributes
    ----------
    A1A2 : float, m
        Distance between the base joints; A1 = (-A1A2/2, 0), A2 = (A1A2/2, 0).
    A1B1, A2B2 : float, m
        Proximal (actuated) links.
    B1P, B2P : float, m
        Distal links, meeting at the tool point P.
    theta1_offset, theta2_offset : float, rad
        The angles of A1B1 and A2B2 from +x at which the encoders read 0.
    origin_x, origin_y : float, m
        Where the midpoint of A1A2 is.
    """

    A1A2: float
    A1B1: float
    A2B2: float
    B1P: float
    B2P: float
    theta1_offset: float = 0.0
    theta2_offset: float = 0.0
    origin_x: float = 0.0
    origin_y: float = 0.0

    names: ClassVar[tuple[str, ...]] = ("A1A2", "A1B1", "A2B2", "B1P", "B2P", "theta1_offset", "theta2_offset",
                                        "origin_x", "origin_y")


class RrrrrModel(KinematicModel):
    """The RRRRR five-bar. ``theta_i + theta_i_offset`` is A_iB_i's angle from +x (counterclockwise).

    Branches: the assembly mode with P to the left of B1 -> B2 (above the
    elbows when B1 is left of B2), and the working mode with both elbows
    outward: B1 to the left of the line A1 -> P, B2 to the right of A2 -> P.
    """

    name = "rrrrr"
    parameter_type = RrrrrParameters
    joint_names = ("theta1", "theta2")
    pose_names = ("x", "y")
    joint_kinds = (JointKind.REVOLUTE, JointKind.REVOLUTE)
    pose_kinds = (JointKind.PRISMATIC, JointKind.PRISMATIC)
    parameter_keys = (
        ParamKey("A1A2", "length", positive=True),
        ParamKey("A1B1", "length", positive=True),
        ParamKey("A2B2", "length", positive=True),
        ParamKey("B1P", "length", positive=True),
        ParamKey("B2P", "length", positive=True),
        ParamKey("theta1_offset", "angle", 0.0),
        ParamKey("theta2_offset", "angle", 0.0),
        ParamKey("origin", "lengths", (0.0, 0.0), size=2),
    )

    def parameters(self, values: Mapping[str, Any]) -> RrrrrParameters:
        origin_x, origin_y = values["origin"]
        lengths = {k: float(values[k]) for k in ("A1A2", "A1B1", "A2B2", "B1P", "B2P")}
        return RrrrrParameters(**lengths, theta1_offset=float(values["theta1_offset"]),
                               theta2_offset=float(values["theta2_offset"]),
                               origin_x=float(origin_x), origin_y=float(origin_y))

    @staticmethod
    def _bases(params: RrrrrParameters) -> tuple[Array, Array]:
        return (_origin(params) + np.array([-params.A1A2 / 2.0, 0.0]),
                _origin(params) + np.array([params.A1A2 / 2.0, 0.0]))

    def _elbows(self, params: RrrrrParameters, q: Array) -> tuple[Array, Array]:
        a1, a2 = self._bases(params)
        t1 = q[..., 0] + params.theta1_offset
        t2 = q[..., 1] + params.theta2_offset
        b1 = a1 + params.A1B1 * np.stack([np.cos(t1), np.sin(t1)], axis=-1)
        b2 = a2 + params.A2B2 * np.stack([np.cos(t2), np.sin(t2)], axis=-1)
        return b1, b2

    def forward(self, params: RrrrrParameters, joints: ArrayLike) -> Array:
        """Tool points ``(..., 2)`` (m) from ``theta1, theta2`` ``(..., 2)`` (rad); NaN where the legs cannot close."""
        q = self._check_last_axis(joints, 2, "joints")
        b1, b2 = self._elbows(params, q)
        p = _circle_intersection(b1, params.B1P, b2, params.B2P, +1.0)
        # An inward elbow is another working mode: no pose, so nothing downstream flips it silently.
        a1, a2 = self._bases(params)
        with np.errstate(invalid="ignore"):
            other_mode = (_cross(p - a1, b1 - a1) < 0.0) | (_cross(p - a2, b2 - a2) > 0.0)
        return np.where(other_mode[..., None], np.nan, p)

    def _inverse_closed_form(self, params: RrrrrParameters, poses: Array) -> Array:
        a1, a2 = self._bases(params)
        # Each elbow is where the circle about its base joint meets the circle about P.
        b1 = _circle_intersection(a1 + 0.0 * poses, params.A1B1, poses, params.B1P, +1.0, nearest=True)
        b2 = _circle_intersection(a2 + 0.0 * poses, params.A2B2, poses, params.B2P, -1.0, nearest=True)
        t1 = np.arctan2(b1[..., 1] - a1[1], b1[..., 0] - a1[0]) - params.theta1_offset
        t2 = np.arctan2(b2[..., 1] - a2[1], b2[..., 0] - a2[0]) - params.theta2_offset
        # Wrapped after the offset, so the readings are continuous about the encoders' zero.
        return np.stack([wrap_angle(t1), wrap_angle(t2)], axis=-1)

    def _initial_guess(self, params: Any, poses: Array) -> Array:
        return self._inverse_closed_form(_without_origin(params), poses)

    def singularity(self, params: RrrrrParameters, joints: ArrayLike) -> str:
        """The nearest of the parallel singularity (B1P, B2P collinear) and the legs' serial ones."""
        q = np.asarray(joints, dtype=np.float64)
        b1, b2 = self._elbows(params, q)
        p = self.forward(params, q)
        if not np.all(np.isfinite(p)):
            return "the legs cannot close at this configuration (the distal links do not reach each other)"
        a1, a2 = self._bases(params)
        return (f"B1P and B2P are {_degrees_from_collinear(p - b1, p - b2):.3g}° from collinear (parallel "
                f"singularity); leg 1 (A1B1, B1P) is {_degrees_from_collinear(b1 - a1, p - b1):.3g}° and leg 2 "
                f"{_degrees_from_collinear(b2 - a2, p - b2):.3g}° from stretched or folded (serial singularity)")


# -- PRRRP -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PrrrpParameters(VectorParameters):
    """PRRRP geometry (SI: m).

    Attributes
    ----------
    a : float, m
        Distance between the two parallel guides (along x), at y = -a/2 and +a/2.
    A1P, A2P : float, m
        The links from the carriages to the tool point.
    origin_x, origin_y : float, m
        Where carriage positions 0 and the guides' midline put the frame.
    """

    a: float
    A1P: float
    A2P: float
    origin_x: float = 0.0
    origin_y: float = 0.0

    names: ClassVar[tuple[str, ...]] = ("a", "A1P", "A2P", "origin_x", "origin_y")


class PrrrpModel(KinematicModel):
    """The PRRRP with parallel guides: carriage A_i at ``(rho_i, ∓a/2)``, links A_iP to P.

    Branch: both carriages behind P (P at larger x than each carriage, the
    links leaning the same way, as in the paper's compact design): the inverse
    is ``rho_i = x - sqrt(A_iP² - (y - y_i)²)``, and the forward map takes P
    on the +x side of the line A1 -> A2.
    """

    name = "prrrp"
    parameter_type = PrrrpParameters
    joint_names = ("rho1", "rho2")
    pose_names = ("x", "y")
    joint_kinds = (JointKind.PRISMATIC, JointKind.PRISMATIC)
    pose_kinds = (JointKind.PRISMATIC, JointKind.PRISMATIC)
    parameter_keys = (
        ParamKey("a", "length", positive=True),
        ParamKey("A1P", "length", positive=True),
        ParamKey("A2P", "length", positive=True),
        ParamKey("origin", "lengths", (0.0, 0.0), size=2),
    )

    def parameters(self, values: Mapping[str, Any]) -> PrrrpParameters:
        origin_x, origin_y = values["origin"]
        return PrrrpParameters(a=float(values["a"]), A1P=float(values["A1P"]), A2P=float(values["A2P"]),
                               origin_x=float(origin_x), origin_y=float(origin_y))

    def _carriages(self, params: PrrrpParameters, q: Array) -> tuple[Array, Array]:
        half = params.a / 2.0
        a1 = np.stack([q[..., 0] + params.origin_x, np.full(q.shape[:-1], params.origin_y - half)], axis=-1)
        a2 = np.stack([q[..., 1] + params.origin_x, np.full(q.shape[:-1], params.origin_y + half)], axis=-1)
        return a1, a2

    def forward(self, params: PrrrpParameters, joints: ArrayLike) -> Array:
        """Tool points ``(..., 2)`` (m) from ``rho1, rho2`` ``(..., 2)`` (m); NaN where the links cannot meet."""
        q = self._check_last_axis(joints, 2, "joints")
        a1, a2 = self._carriages(params, q)
        p = _circle_intersection(a1, params.A1P, a2, params.A2P, -1.0)  # -1: right of A1 -> A2, the +x side
        # P behind a carriage is another working mode: no pose, so nothing downstream flips it silently.
        with np.errstate(invalid="ignore"):
            other_mode = (p[..., 0] < a1[..., 0]) | (p[..., 0] < a2[..., 0])
        return np.where(other_mode[..., None], np.nan, p)

    def _inverse_closed_form(self, params: PrrrpParameters, poses: Array) -> Array:
        x = poses[..., 0] - params.origin_x
        y = poses[..., 1] - params.origin_y
        half = params.a / 2.0
        # Beyond a link's reach across its guide, the carriage right under P is the nearest it gets;
        # the residual check then reports the pose as not converged.
        rho1 = x - np.sqrt(np.maximum(params.A1P**2 - (y + half) ** 2, 0.0))
        rho2 = x - np.sqrt(np.maximum(params.A2P**2 - (y - half) ** 2, 0.0))
        return np.stack([rho1, rho2], axis=-1)

    def _initial_guess(self, params: Any, poses: Array) -> Array:
        return self._inverse_closed_form(_without_origin(params), poses)

    def singularity(self, params: PrrrpParameters, joints: ArrayLike) -> str:
        """The nearest of the parallel singularity (A1, P, A2 aligned) and the serial ones (a link across its guide)."""
        q = np.asarray(joints, dtype=np.float64)
        p = self.forward(params, q)
        if not np.all(np.isfinite(p)):
            return "the links A1P and A2P cannot meet at this configuration (the carriages are too far apart)"
        a1, a2 = self._carriages(params, q)
        normal = np.array([0.0, 1.0])
        return (f"A1P and A2P are {_degrees_from_collinear(p - a1, p - a2):.3g}° from collinear (parallel "
                f"singularity); A1P is {_degrees_from_collinear(p - a1, normal):.3g}° and A2P "
                f"{_degrees_from_collinear(p - a2, normal):.3g}° from perpendicular to its guide (serial singularity)")
