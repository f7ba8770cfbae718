"""What G-code words mean: modal groups, motion kinds and which words are slots.

The tables follow LinuxCNC's G-code reference (``docs/src/gcode/g-code.adoc``,
"Modal Groups" in ``overview.adoc``) and the project's notes in
``reference/gcode-and-missions.md`` section 8.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rewriter.ir import MotionKind, Reference, Role

if TYPE_CHECKING:
    from rewriter.dialects.gcode.block import Block

#: Letters whose numbers are axis positions (E is the Marlin extruder).
AXES = frozenset("XYZABCUVWE")
#: LinuxCNC polar words: @ radius, ^ angle (measured from the XY zero).
POLAR_WORDS = frozenset("@^")

#: Modal group 1 (motion), with the motion kind each code gives.
MOTION: dict[str, MotionKind] = {
    "G0": MotionKind.RAPID,
    "G1": MotionKind.LINEAR,
    "G2": MotionKind.ARC_CW,
    "G3": MotionKind.ARC_CCW,
    "G5": MotionKind.SPLINE,
    "G5.1": MotionKind.SPLINE,
    "G5.2": MotionKind.SPLINE,
    # Spindle-synchronised motion moves in a line (g-code.adoc G33, G33.1).
    "G33": MotionKind.LINEAR,
    "G33.1": MotionKind.LINEAR,
    "G38.2": MotionKind.PROBE,
    "G38.3": MotionKind.PROBE,
    "G38.4": MotionKind.PROBE,
    "G38.5": MotionKind.PROBE,
    # LinuxCNC's lathe cycles (g-code.adoc G70, G71, G72): finishing and roughing along the contour of the
    # subroutine Q names.
    **dict.fromkeys(("G70", "G71", "G71.1", "G71.2", "G72", "G72.1", "G72.2"), MotionKind.LATHE_CYCLE),
    "G73": MotionKind.CANNED,
    "G76": MotionKind.CANNED,
    **{f"G{n}": MotionKind.CANNED for n in range(81, 90)},
}
#: Codes that end the motion mode: axis words after them have no motion.
MOTION_CANCEL = frozenset({"G80", "G5.3"})

UNITS = {"G20": "in", "G21": "mm"}
PLANES = {
    "G17": "XY",
    "G18": "ZX",
    "G19": "YZ",
    "G17.1": "UV",
    "G18.1": "WU",
    "G19.1": "VW",
}
DISTANCE = {"G90": Reference.ABSOLUTE, "G91": Reference.RELATIVE}
ARC_DISTANCE = {"G90.1": Reference.ABSOLUTE, "G91.1": Reference.RELATIVE}
COORDINATE_SYSTEMS = frozenset(
    {"G54", "G55", "G56", "G57", "G58", "G59", "G59.1", "G59.2", "G59.3"}
)
#: Codes after which what a number means changes, reported as FRAME events:
#: offset resets, tool length offsets, lathe diameter/radius mode.
FRAME_CODES = frozenset(
    {"G92.1", "G92.2", "G92.3", "G43", "G43.1", "G43.2", "G49", "G7", "G8"}
)
#: Tool length offsets: the controlled point moves along Z by the tool's length (rewriter.pipeline.tool_offsets).
TOOL_LENGTH_CODES = frozenset({"G43", "G43.1", "G43.2", "G49"})
HOME_CODES = frozenset({"G28", "G30"})
#: M codes whose X Y Z ... E words are settings, not targets: Marlin machine
#: limits and offsets (M92 steps, M201-M205 limits, M206 home offset, M290
#: babystep, M851 probe offset, ...), LinuxCNC M66-M68 (E is an I/O index),
#: Prusa's M115 U (the firmware version the file was sliced for).
AXIS_WORD_M_CODES = frozenset(
    f"M{n}"
    for n in (
        66,
        67,
        68,
        92,
        115,
        200,
        201,
        203,
        204,
        205,
        206,
        207,
        208,
        218,
        290,
        425,
        428,
    )
    + (665, 666, 851, 906, 907, 913, 914)
)
#: Of those, the ones that move what later positions mean (FRAME events).
FRAME_M_CODES = frozenset({"M206", "M290", "M428", "M851"})
#: M codes that end the program (RETURN events); M99 returns from a subprogram.
RETURN_CODES = frozenset({"M2", "M30", "M99"})

#: The rest of LinuxCNC's G codes (g-code.adoc), and Marlin's and Grbl's, that neither take positions nor
#: change what later words mean beyond the modal state read above: dwell, stored homes, cutter
#: compensation, path control, feed and spindle modes, canned-cycle return levels, Marlin's firmware retract.
PLAIN_CODES = frozenset({"G4", "G11", "G28.1", "G30.1", "G40", "G41", "G41.1", "G42", "G42.1", "G53", "G61",
                         "G61.1", "G64", "G93", "G94", "G95", "G96", "G97", "G98", "G99"})
#: Marlin codes with which the machine moves on its own, to a place the program does not give: G26 mesh
#: validation, G27 parking, G29 bed levelling, G34/G35 alignment, G425 calibration. (Not G12: Marlin's
#: nozzle cleaning is Haas's circular pocket, whose Z is a depth; it stays an unknown code.)
MACHINE_MOVE_CODES = frozenset({"G26", "G27", "G29", "G34", "G35", "G425"})
#: Marlin codes that take axis letters alone, as flags (``G28 X Y`` homes X and Y; ``M84 X Y E`` turns those
#: steppers off; M17/M18 likewise, M122/M569 are driver settings): no letter alone is a position.
FLAG_CODES = frozenset({"G28", "M17", "M18", "M84", "M122", "M569"})
#: Codes of other controllers (Fanuc, Haas) that change what every later axis word means until they are
#: cancelled, which the rewriter does not follow: what each does, and the code that ends it.
FOREIGN_FRAME_CODES = {
    "G16": ("polar coordinates", "G15"),
    "G51": ("scaling", "G50"),
    "G51.1": ("mirroring", "G50.1"),
    "G68": ("coordinate rotation", "G69"),
    "G68.2": ("a tilted working plane", "G69"),
}
FOREIGN_FRAME_ENDS = frozenset(end for _, end in FOREIGN_FRAME_CODES.values())

#: Klipper's extended commands (docs/G-Codes.md) that neither move the toolhead nor change what later
#: positions mean: object labels, limits, temperatures, fans, extruder and display settings, queries.
#: PAUSE ... RESUME is one of them: RESUME goes back to where PAUSE left before the program goes on.
KLIPPER_SETTINGS = frozenset({
    "EXCLUDE_OBJECT_DEFINE", "EXCLUDE_OBJECT_START", "EXCLUDE_OBJECT_END", "EXCLUDE_OBJECT",
    "SET_VELOCITY_LIMIT", "SET_PRESSURE_ADVANCE", "SET_INPUT_SHAPER", "SET_RETRACTION",
    "SET_FAN_SPEED", "SET_HEATER_TEMPERATURE", "SET_TEMPERATURE_FAN_TARGET", "TEMPERATURE_WAIT",
    "TURN_OFF_HEATERS", "SET_LED", "SET_LED_TEMPLATE", "SET_PIN", "SET_DISPLAY_TEXT", "SET_DISPLAY_GROUP",
    "SET_PRINT_STATS_INFO", "SET_IDLE_TIMEOUT", "SET_TMC_CURRENT", "SET_TMC_FIELD",
    "SET_EXTRUDER_ROTATION_DISTANCE", "SYNC_EXTRUDER_MOTION", "ACTIVATE_EXTRUDER", "SET_FILAMENT_SENSOR",
    "SAVE_VARIABLE", "SET_GCODE_VARIABLE", "UPDATE_DELAYED_GCODE", "SAVE_GCODE_STATE", "RESPOND",
    "STATUS", "HELP", "GET_POSITION", "QUERY_ENDSTOPS", "QUERY_PROBE", "QUERY_FILAMENT_SENSOR",
    "PAUSE", "RESUME", "CLEAR_PAUSE",
    # moonraker-timelapse's macro, which slicers write at every layer change: it parks the head and brings it
    # back (SAVE_GCODE_STATE, then RESTORE_GCODE_STATE MOVE=1) before the program goes on.
    "TIMELAPSE_TAKE_FRAME",
})
#: RepRapFirmware's meta commands (its GCode-Meta-Commands docs), whose lines look like a Klipper command: flow
#: and variables, which the rewriter does not run (``echo`` only prints).
RRF_META_COMMANDS = frozenset({"IF", "ELIF", "ELSE", "WHILE", "BREAK", "CONTINUE", "ABORT", "VAR", "GLOBAL", "SET"})
#: Klipper commands that change what later positions mean (an offset, a set position, a restored state).
KLIPPER_FRAME_COMMANDS = frozenset({"SET_GCODE_OFFSET", "SET_KINEMATIC_POSITION", "RESTORE_GCODE_STATE"})


def ends_program(block: Block) -> bool:
    """An M2 or M30 that runs for sure (not behind a block delete ``/``, which may skip it): the program ends.

    Read by the runner (rewriter.dialects.gcode.flow), the file-order reader and the streaming lane alike.
    """
    return not block.block_delete and any(w.letter == "M" and w.number in (2.0, 30.0) for w in block.words)


def known_code(name: str) -> bool:
    """Whether the reader knows what the G code ``name`` does (an M code is always read as known)."""
    return not name.startswith("G") or (
        name in MOTION or name in MOTION_CANCEL or name in UNITS or name in PLANES or name in DISTANCE
        or name in ARC_DISTANCE or name in COORDINATE_SYSTEMS or name in FRAME_CODES or name in HOME_CODES
        or name in ("G10", "G52", "G92") or name in PLAIN_CODES or name in MACHINE_MOVE_CODES
        or name in FOREIGN_FRAME_CODES or name in FOREIGN_FRAME_ENDS)


def code_name(letter: str, value: float) -> str:
    """``G`` 1.0 -> ``G1``, 38.2 -> ``G38.2``: codes are read to one decimal (LinuxCNC)."""
    if not abs(value) < 1e9:  # G1e400 and the like: no code at all (an unknown one), not an OverflowError
        return f"{letter}{value:g}"
    tenths = round(value * 10)
    whole, fraction = divmod(tenths, 10)
    return f"{letter}{whole}" if fraction == 0 else f"{letter}{whole}.{fraction}"


def slot_role(letter: str, motion: str, kind: MotionKind) -> Role | None:
    """The role a word's number plays in a target of this motion, or ``None``.

    Positions are the axis letters, except E on G76, which is a taper
    (g-code.adoc G76). Arcs add I J K centre, R radius and P turns; canned
    cycles add R, the retract level on the plane's depth axis; splines their
    control words (G5 I J P Q, G5.1 I J, G5.2 P the weight). Other letters
    (F S T P-dwell Q L D H) are not slots.
    """
    if letter in AXES:
        if motion == "G76" and letter == "E":
            return None
        return Role.POSITION
    if letter in POLAR_WORDS:
        return Role.POSITION
    if kind in (MotionKind.ARC_CW, MotionKind.ARC_CCW):
        return _ARC_ROLES.get(letter)
    if kind is MotionKind.CANNED and letter == "R" and motion != "G76":
        return Role.RETRACT
    if kind is MotionKind.SPLINE:
        return _SPLINE_ROLES.get(motion, {}).get(letter)
    return None


#: LinuxCNC's interp_convert.cc (convert_spline, convert_nurbs): G5 adds I J to the start and P Q to the
#: end; G5.1 adds I J to the start; G5.2's P is the weight of the control point its X Y give.
_SPLINE_ROLES = {
    "G5": {"I": Role.START_CONTROL, "J": Role.START_CONTROL, "P": Role.END_CONTROL, "Q": Role.END_CONTROL},
    "G5.1": {"I": Role.START_CONTROL, "J": Role.START_CONTROL},
    "G5.2": {"P": Role.WEIGHT},
}


_ARC_ROLES = {
    "I": Role.CENTRE,
    "J": Role.CENTRE,
    "K": Role.CENTRE,
    "R": Role.RADIUS,
    "P": Role.TURNS,
}


def oword_event_kind(keyword: str) -> str:
    """The :class:`~rewriter.ir.EventKind` value of an O-code keyword.

    Calls, subroutine heads, gotos and loop statements are jumps (control
    arrives or leaves other than by falling through), conditionals are
    branches, ``endsub``/``return`` are returns, a bare program number is a label.
    """
    if keyword in ("if", "elseif", "else", "endif"):
        return "branch"
    if keyword in ("endsub", "return"):
        return "return"
    if keyword == "":
        return "label"
    return "jump"
