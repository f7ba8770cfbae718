"""G-code work offsets, followed symbolically: which frame each target's numbers are in.

LinuxCNC (docs/src/gcode/coordinates.adoc) reads a program coordinate as
``machine = program + work offset (G54..G59.3) + axis offset (G92/G52)``,
per axis. The robot's frame is the program frame of the first robot target
(:mod:`rewriter.pipeline.track`), so what a target needs is the difference between
the offsets in force now and those in force then. A register the program
never sets holds a value nothing here knows; it is carried as a named
unknown, which cancels where the same register appears on both sides (a
``G92`` from a known point shifts the frame by a known amount even though the
register's absolute value is never known).

Everything here is in SI per model coordinate, so a G20/G21 switch changes
nothing (LinuxCNC keeps the offsets in its own units).
"""

from __future__ import annotations

from dataclasses import dataclass

#: ``G10 L2 P1`` .. ``P9`` name these systems; ``P0`` is the one in force.
SYSTEMS = ("G54", "G55", "G56", "G57", "G58", "G59", "G59.1", "G59.2", "G59.3")


@dataclass(frozen=True, slots=True)
class Level:
    """One axis of an offset register: a constant (SI) plus unknown starting values of registers.

    ``unknown`` holds ``(register, coefficient)`` pairs, sorted, none zero.
    """

    constant: float = 0.0
    unknown: tuple[tuple[str, int], ...] = ()

    @classmethod
    def of(cls, name: str) -> Level:
        """The value a register had before the program set it."""
        return cls(0.0, ((name, 1),))

    @property
    def known(self) -> bool:
        return not self.unknown

    def __add__(self, other: Level) -> Level:
        terms = dict(self.unknown)
        for name, coefficient in other.unknown:
            terms[name] = terms.get(name, 0) + coefficient
        return Level(self.constant + other.constant, tuple(sorted((n, c) for n, c in terms.items() if c)))

    def __neg__(self) -> Level:
        return Level(-self.constant, tuple((n, -c) for n, c in self.unknown))

    def __sub__(self, other: Level) -> Level:
        return self + -other


class WorkOffsets:
    """The offset registers of one program run, per model coordinate, SI."""

    def __init__(self, size: int, known: dict[str, dict[int, float]] | None = None) -> None:
        self.size = size
        known = dict(known or {})
        start = known.pop("G92", {})  # the G92 offset in force when the program starts, if the signature says
        self.systems: dict[str, list[Level]] = {}
        for name, values in known.items():
            self.systems[name] = [Level(values[i]) if i in values else Level.of(name) for i in range(size)]
        self.axis = [Level(start[i]) if i in start else Level.of("G92") for i in range(size)]  # G92 / G52
        self.saved: list[Level] | None = None  # G92.2 suspends, G92.3 restores
        self._current = "G54"
        self.reference: list[Level] | None = None  # the offsets at the first robot target
        self.rotated: dict[str, str] = {}  # system -> why its frame is rotated (not followed)
        # frame() for every target is the same list until a statement changes an offset: kept until then.
        self._frame: list[Level] | None = None

    @property
    def current(self) -> str:
        """The work coordinate system in force (G54 ... G59.3)."""
        return self._current

    @current.setter
    def current(self, name: str) -> None:
        if name != self._current:
            self._current, self._frame = name, None

    def system(self, name: str) -> list[Level]:
        return self.systems.setdefault(name, [Level.of(name)] * self.size)

    def total(self) -> list[Level]:
        """machine - program, per coordinate, for the system in force."""
        return [w + a for w, a in zip(self.system(self.current), self.axis)]

    def fix_reference(self) -> None:
        """The first robot target: its program frame is the robot's frame."""
        if self.reference is None:
            self.reference, self._frame = self.total(), None

    def frame(self) -> list[Level]:
        """robot - program for the system in force (0 before the first robot target); not to be changed."""
        if self._frame is None:
            self._frame = [Level()] * self.size if self.reference is None else \
                [t - r for t, r in zip(self.total(), self.reference)]
        return self._frame

    def machine_frame(self) -> list[Level]:
        """robot - machine: what a G53 target needs."""
        if self.reference is None:
            return [Level.of("the first work offset")] * self.size
        return [-r for r in self.reference]

    # --- the statements that set them (machine positions p and values v, SI) --------------------

    def set_axis_offset(self, index: int, program: float | None, value: float, line: str) -> None:
        """``G92``: the current point gets coordinate ``value`` (unknown register if ``program`` is)."""
        self._frame = None
        self.axis = list(self.axis)
        if program is None:
            self.axis[index] = Level.of(line)
        else:
            self.axis[index] = self.axis[index] + Level(program - value)

    def set_local_offset(self, index: int, value: float) -> None:
        """``G52``: the axis offset itself (LinuxCNC shares G92's registers)."""
        self._frame = None
        self.axis = list(self.axis)
        self.axis[index] = Level(value)

    def clear_axis_offsets(self, command: str) -> None:
        """``G92.1`` (clear), ``G92.2`` (suspend), ``G92.3`` (restore)."""
        self._frame = None
        if command == "G92.2":
            self.saved = self.axis
        if command == "G92.3":
            self.axis = self.saved if self.saved is not None else self.axis
            return
        self.axis = [Level()] * self.size

    def set_system(self, name: str, index: int, value: float) -> None:
        """``G10 L2``: a system's origin in machine coordinates."""
        self._frame = None
        levels = list(self.system(name))
        levels[index] = Level(value)
        self.systems[name] = levels

    def set_system_here(self, name: str, index: int, program: float | None, value: float, line: str) -> None:
        """``G10 L20``: a system's origin such that the current point has coordinate ``value`` in it."""
        self._frame = None
        levels = list(self.system(name))
        if program is None:
            levels[index] = Level.of(line)
        else:
            levels[index] = self.system(self.current)[index] + Level(program - value)
        self.systems[name] = levels

    def forget_system(self, name: str, index: int, why: str) -> None:
        """A system's origin set to a value nothing here knows (a computed word)."""
        self._frame = None
        levels = list(self.system(name))
        levels[index] = Level.of(why)
        self.systems[name] = levels

    def rotate(self, name: str, why: str) -> None:
        """``G10 L2 R..``: the system is rotated, which the frame arithmetic here does not follow."""
        self._frame = None
        self.rotated[name] = why
        self.systems[name] = [Level.of(f"{name} rotated")] * self.size


def system_of(p_number: float | None, current: str) -> str | None:
    """The system a ``G10`` ``P`` word names (P0: the one in force), or None if it names none."""
    if p_number is None:
        return current
    if p_number != int(p_number) or not 0 <= p_number <= len(SYSTEMS):
        return None
    return current if p_number == 0 else SYSTEMS[int(p_number) - 1]
