"""Which program axes are the robot's, and what their numbers mean in SI.

A :class:`Binding` ties a program's axis letters to the coordinates of a
signature's model: joints in controller counts for Galil (the actuators'
``axis`` letters), and for G-code either pose components (``space =
"cartesian"``: the controller runs the nominal model) or joints (``space =
"joint"``) through the signature's ``[gcode]`` table. Everything else in
the program (Z on a planar table, E, F, S, a fourth Galil axis) is not the
robot's and passes through untouched.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from rewriter.errors import InputError
from rewriter.ir import Dialect
from rewriter.robot.signature import Signature

#: Galil's X Y Z W are other names for A B C D (DMC user manual, ch. 5).
GALIL_ALIASES = {"X": "A", "Y": "B", "Z": "C", "W": "D"}

#: SI metres per program length unit, for G-code's G20/G21.
PROGRAM_LENGTH_SCALE = {"mm": 1e-3, "in": 0.0254}


class Space(str, Enum):
    """What the numbers bound to the robot are."""

    COUNTS = "counts"  # Galil: encoder counts per joint
    JOINT = "joint"  # G-code words are joint values in program units
    CARTESIAN = "cartesian"  # G-code words are tool-pose components


@dataclass(frozen=True)
class Binding:
    """The robot's coordinates as program axis letters.

    ``letters[i]`` is the program axis of model coordinate ``i`` (joint order
    for COUNTS and JOINT, pose order for CARTESIAN), or ``None`` when the
    program has no word for it: such a coordinate is held at 0.
    ``revolute[i]`` marks angles (in the signature's angle unit in a G-code
    program) as opposed to lengths.
    """

    space: Space
    letters: tuple[str | None, ...]
    revolute: tuple[bool, ...]
    angle_scale: float  # radians per program angle unit
    #: The finest step an actuator makes in each coordinate (one count), SI; None where none drives it alone.
    steps: tuple[float | None, ...] = ()
    #: Program axis -> its model coordinate (the first, for a repeated letter): :meth:`index` is asked per
    #: target word, so the answer is looked up, not searched for.
    _indices: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        indices: dict[str, int] = {}
        for i, letter in enumerate(self.letters):
            if letter is not None:
                indices.setdefault(letter, i)
        object.__setattr__(self, "_indices", indices)

    @property
    def axes(self) -> tuple[str, ...]:
        """The program axis letters that belong to the robot."""
        return tuple(letter for letter in self.letters if letter is not None)

    def index(self, axis: str) -> int | None:
        """The model coordinate a program axis drives, or None."""
        return self._indices.get(axis)

    @functools.cache  # noqa: B019 - bindings are few and immutable
    def si_scale(self, units: str | None) -> np.ndarray:
        """SI units per program unit for each coordinate, shape (n,).

        Counts are not converted (the drive layer takes counts). G-code
        lengths follow the block's G20/G21; a program that never sets its
        units is read in millimetres, LinuxCNC's usual default.
        """
        if self.space is Space.COUNTS:
            scale = np.ones(len(self.letters))
        else:
            length = PROGRAM_LENGTH_SCALE[units or "mm"]
            scale = np.array([self.angle_scale if r else length for r in self.revolute])
        scale.flags.writeable = False  # cached: shared by every caller
        return scale


def angular_poses(signature: Signature) -> tuple[bool, ...]:
    """Which components of the signature's pose are angles (the others are lengths)."""
    return tuple(kind == "revolute" for kind in signature.kinematics.pose_kinds)


def binding_for(signature: Signature, dialect: Dialect) -> Binding:
    """The binding of a signature's model to a program of the given dialect."""
    model = signature.kinematics
    revolute_joints = tuple(kind == "revolute" for kind in model.joint_kinds)
    if dialect is Dialect.GALIL:
        letters = tuple(GALIL_ALIASES.get(a.axis.upper(), a.axis.upper()) for a in signature.actuators)
        return Binding(Space.COUNTS, letters, revolute_joints, 1.0)
    mapping = signature.gcode
    if mapping is None:
        raise InputError(
            f"{signature.path}: the signature has no [gcode] table, so its words cannot be "
            "bound to the robot; add one (x = \"X\", ..., space = \"cartesian\")"
        )
    space = Space(mapping.space)
    if space is Space.CARTESIAN:
        names, revolute = tuple(model.pose_names), angular_poses(signature)
    else:
        names, revolute = tuple(model.joint_names), revolute_joints
    words = {name: word.upper() for name, word in mapping.words.items()}
    return Binding(space, tuple(words.get(name) for name in names), revolute, signature.angle_scale,
                   _steps(signature, space, revolute, revolute_joints))


def _steps(signature: Signature, space: Space, revolute: tuple[bool, ...],
           revolute_joints: tuple[bool, ...]) -> tuple[float | None, ...]:
    """One count of the drive, per coordinate: a joint's own, or the finest of the joints of its kind.

    For a Cartesian pose the finest actuator of the same kind (length or
    angle) bounds what a written digit needs to resolve; a pose angle that
    only prismatic joints make (the PreXYT's theta) has no such bound here.
    """
    counts = [a.lead / a.counts_per_rev for a in signature.actuators]
    if space is Space.JOINT:
        return tuple(counts)
    finest = {kind: min((c for c, r in zip(counts, revolute_joints) if r is kind), default=None)
              for kind in (True, False)}
    return tuple(finest[r] for r in revolute)
