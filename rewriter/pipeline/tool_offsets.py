"""Offsets the controller applies for the tool, and what correcting the programmed point implies.

- **Cutter radius compensation** (G41/G42, G41.1/G42.1): the controller
  moves the tool's centre one tool radius off the programmed contour, and
  works that offset out itself. The rewriter corrects the *programmed*
  points (the contour), as for any target, so the tool's centre gets the
  correction evaluated one radius away from where it is.
- **Tool length offsets** (G43, G43.1, G43.2, G49): the controller moves the
  spindle by the tool's length along Z. The correction is evaluated at the
  programmed point, in the frame of the first robot target, so where the
  tool length changes after that target (a tool change, a ``G43.1`` with
  another length), the later targets get the correction evaluated that much
  off in Z. The tool table's lengths exist only on the machine.

Either way the difference is at most the correction's gradient (in the plane,
or along Z) times the offset; this module measures that gradient at every
target concerned (the correction's Jacobian by central differences, through
the one correction of :mod:`rewriter.pipeline.correction`), so the rewrite
can say what it costs per millimetre.
"""

from __future__ import annotations

import numpy as np

from rewriter.pipeline.binding import Binding
from rewriter.pipeline.correction import correct
from rewriter.pipeline.track import PLANE_AXES, Point, Track
from rewriter.robot.signature import Signature
from rewriter.text.source import SourceText

#: The central-difference step, in program units: the correction is smooth on this scale (a gantry's is
#: affine; a parallel table's curves over hundreds of millimetres).
_STEP = 0.5


def cutter_gradient(points: list[Point], binding: Binding, signature: Signature) -> tuple[Point, int, float] | None:
    """The first target under cutter compensation, how many there are, and the largest gradient of the
    correction in their plane (program length per program length; 0.0002 is 0.2 µm per mm of tool radius)."""
    under = [p for p in points if p.target is not None and p.target.modal.cutter is not None and not p.free]
    if not under:
        return None
    lengths = [i for i, revolute in enumerate(binding.revolute) if not revolute]
    worst = 0.0
    for units in {p.units for p in under}:
        group = [p for p in under if p.units == units]
        for plane in {p.target.modal.plane for p in group}:
            rows = [p for p in group if p.target.modal.plane == plane]
            columns = [binding.index(axis) for axis in PLANE_AXES[plane]]
            if None in columns:
                continue  # the plane's axes are not the robot's: the tool's offset does not move it
            worst = max(worst, _largest_gradient(np.array([p.nominal for p in rows]), columns, lengths, binding,
                                                 signature, units))
    return under[0], len(under), worst


def tool_length_gradient(points: list[Point], changes: list[tuple[int, int, str, int]], binding: Binding,
                         signature: Signature) -> tuple[tuple[int, int, str], float] | None:
    """Where the tool length is first set after the first robot target (line, column, command), and the
    largest gradient of the correction along Z over the targets after it; None if it never is, or Z is not a
    robot axis."""
    if not changes:
        return None
    after = [p for p in points[changes[0][3]:] if p.target is not None and not p.free]
    gradient = z_gradient(np.array([p.nominal for p in after]), [p.units for p in after], binding, signature)
    return None if gradient is None else (changes[0][:3], gradient)


def z_gradient(nominal: np.ndarray, units: list, binding: Binding, signature: Signature) -> float | None:
    """The largest gradient of the correction along Z at the points ``nominal`` (k, n) (program ``units``
    each); None without points, or where Z is not a robot axis."""
    z = binding.index("Z")
    if z is None or not len(nominal):
        return None
    lengths = [i for i, revolute in enumerate(binding.revolute) if not revolute]
    kinds = np.array(units, dtype=object)
    return max(_largest_gradient(nominal[kinds == u], [z], lengths, binding, signature, u) for u in set(units))


def tool_offset_notes(source: SourceText, track: Track, binding: Binding, signature: Signature
                      ) -> tuple[list[str], float | None, float | None]:
    """What correcting the programmed point implies under the tool's radius and length offsets, as notes;
    and the two gradients (None where there is nothing to say)."""
    notes = []
    cutter = cutter_gradient(track.points, binding, signature)
    if cutter is not None:
        first, count, gradient = cutter
        notes.append(_cutter_note(source, first, count, gradient))
    length = tool_length_gradient(track.points, track.tool_changes, binding, signature)
    if length is not None:
        (line, column, command), gradient = length
        notes.append(tool_length_note(source.path, line, column, command, gradient))
    return notes, None if cutter is None else cutter[2], None if length is None else length[1]


def _cutter_note(source: SourceText, first: Point, count: int, gradient: float) -> str:
    """What correcting the programmed contour means under cutter compensation, in numbers."""
    target = first.target
    return (f"{source.location(target.span.start)}: note: cutter compensation ({target.modal.cutter}) is in "
            f"force for {count} target(s): each is corrected at its programmed point on the contour, while the "
            "controller puts the tool's centre one tool radius away, where the correction differs by up to "
            f"{gradient * 1e3:.3g} µm per mm of tool radius ({gradient * 1e4:.3g} µm for a 10 mm radius)")


def tool_length_note(path: str, line: int, column: int, command: str, gradient: float) -> str:
    """What a tool length set after the first robot target means for the targets after it, in numbers."""
    table = " (a tool table's lengths exist only on the machine)" if command.upper() in ("G43", "G43.2") else ""
    return (f"{path}:{line}:{column}: note: {command} sets a tool length offset after the first robot target: "
            "the targets after it are corrected at their programmed points, in the frame of the first target, "
            "while the controller moves Z by any change in the tool's length, which the rewriter does not "
            f"follow{table}; there the correction differs by up to {gradient * 1e3:.3g} µm per mm of change in "
            f"length ({gradient * 1e5:.3g} µm for 100 mm)")


def _largest_gradient(nominal: np.ndarray, columns: list[int], lengths: list[int], binding: Binding,
                      signature: Signature, units: str | None) -> float:
    """max over the points of the spectral norm of d(correction)/d(plane position), length rows only."""
    k = len(nominal)
    probes = []
    for column in columns:
        for sign in (1.0, -1.0):
            moved = nominal.copy()
            moved[:, column] += sign * _STEP
            probes.append(moved)
    result = correct(binding, signature, np.vstack(probes), units)
    values = (result.values - np.vstack(probes)).reshape(len(columns), 2, k, -1)  # the correction itself
    jacobian = (values[:, 0] - values[:, 1]) / (2 * _STEP)  # (columns, k, n)
    blocks = np.transpose(jacobian[:, :, lengths], (1, 2, 0))  # (k, lengths, columns)
    finite = np.isfinite(blocks).all(axis=(1, 2))
    if not finite.any():
        return 0.0
    return float(np.linalg.norm(blocks[finite], ord=2, axis=(1, 2)).max())
