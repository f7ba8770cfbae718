"""RS274/NGC parameters and expressions, evaluated offline with LinuxCNC's semantics.

The grammar (``grammars/gcode.lark``) already reads expressions with
LinuxCNC's precedence (``overview.adoc``, "Binary Operators"): ``**``; then
``* / MOD``; then ``+ -``; then ``EQ NE GT GE LT LE``; then ``AND OR XOR``,
each level left to right (``interp_read.cc`` ``read_real_expression``). This
module gives the trees their values, as ``interp_execute.cc``
(``execute_binary1``, ``execute_binary2``, ``execute_unary``) does:

- ``MOD`` is never negative (``fmod``, plus ``|b|`` when the result is < 0);
- ``EQ``/``NE`` compare within ``TOLERANCE_EQUAL``; ``AND OR XOR`` give 1 or 0;
- angles are degrees (``SIN COS TAN``, ``ASIN ACOS ATAN``), ``FIX`` floors,
  ``FUP`` ceils, ``ROUND`` rounds half away from zero.

A value only the machine has (a probe result, an INI or HAL value, the tool
table, an offset the program did not set, a parameter the program never set)
is an :class:`Unknown` with the reason, and anything computed from it is too.
What LinuxCNC itself refuses (division by zero, a named parameter read
before it is set, ``SQRT`` of a negative number, ...) is an
:class:`EvaluationError` at the expression.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Union

from lark import Token, Tree

from rewriter.errors import LocatedError, Location
from rewriter.ir import Computed, Unresolvable, UnresolvedValue, Value
from rewriter.text.source import Span

#: EQ and NE compare within this (interp_internal.hh TOLERANCE_EQUAL).
TOLERANCE_EQUAL = 0.0001
#: Numbered parameters are #1 .. #5601 (RS274NGC_MAX_PARAMETERS is 5602).
MAX_PARAMETER = 5601
#: #1..#30 are a subroutine's arguments, local to each call level (o-code.adoc, "O- Call").
LOCAL_PARAMETERS = 30

#: Predefined named parameters (overview.adoc, "Predefined Named Parameters"): machine state.
PREDEFINED = frozenset(
    "_vmajor _vminor _line _motion_mode _plane _ccomp _metric _imperial _absolute _incremental"
    " _inverse_time _units_per_minute _units_per_rev _coord_system _tool_offset _retract_r_plane"
    " _retract_old_z _spindle_rpm_mode _spindle_css_mode _ijk_absolute_mode _lathe_diameter_mode"
    " _lathe_radius_mode _spindle_on _spindle_cw _mist _flood _speed_override _feed_override"
    " _adaptive_feed _feed_hold _feed _rpm _x _y _z _a _b _c _u _v _w _abs_x _abs_y _abs_z _abs_a"
    " _abs_b _abs_c _abs_u _abs_v _abs_w _current_tool _current_pocket _selected_tool"
    " _selected_pocket _value _value_returned _task _call_level _remap_level".split()
)

# What the numbered system parameters hold (overview.adoc, "Numbered Parameters").
_SYSTEM_RANGES = (
    (5061, 5070, "a probe result (G38)"),
    (5161, 5169, "the G28 home position"),
    (5181, 5189, "the G30 position"),
    (5211, 5219, "a G92 offset"),
    (5220, 5220, "the selected coordinate system"),
    (5221, 5390, "a work offset"),
    (5399, 5399, "an M66 input"),
    (5400, 5413, "the tool table"),
    (5420, 5428, "the current position"),
)


@dataclass(frozen=True, slots=True)
class Unknown:
    """A value only the machine knows, and why."""

    reason: str


Number = Union[float, Unknown]


class EvaluationError(LocatedError):
    """An expression LinuxCNC would refuse, or a flow it would not finish."""

    kind = "evaluation error"


@dataclass
class Frame:
    """One call level: its #1..#30 and its local named parameters."""

    numbered: dict[int, Number] = field(default_factory=dict)
    named: dict[str, Number] = field(default_factory=dict)
    repeats: dict[int, float] = field(default_factory=dict)  # repeat line -> iterations left


class Parameters:
    """The numbered and named parameters of a running program."""

    def __init__(self) -> None:
        self.numbered: dict[int, Number] = {}  # #31 and up: global
        self.named: dict[str, Number] = {}  # #<_global>
        self.frames: list[Frame] = [Frame()]

    @property
    def frame(self) -> Frame:
        return self.frames[-1]

    def read(self, index: int) -> Number:
        store = self.frame.numbered if index <= LOCAL_PARAMETERS else self.numbered
        if index in store:
            return store[index]
        return Unknown(f"#{index} is {_numbered_meaning(index)}")

    def write(self, index: int, value: Number) -> None:
        store = self.frame.numbered if index <= LOCAL_PARAMETERS else self.numbered
        store[index] = value

    def read_named(self, name: str) -> Number | None:
        """The value of ``#<name>``, an :class:`Unknown` for machine values, ``None`` if undefined."""
        if not name.startswith("_"):
            return self.frame.named.get(name)
        if name in self.named:
            return self.named[name]
        if name.startswith("_ini["):
            return Unknown(f"#<{name}> is read from the machine's INI file")
        if name.startswith("_hal["):
            return Unknown(f"#<{name}> is a HAL value on the machine")
        if name in PREDEFINED:
            return Unknown(f"#<{name}> is the machine's state")
        return None

    def write_named(self, name: str, value: Number) -> None:
        (self.named if name.startswith("_") else self.frame.named)[name] = value


def _numbered_meaning(index: int) -> str:
    for low, high, meaning in _SYSTEM_RANGES:
        if low <= index <= high:
            return f"{meaning}, known only on the machine"
    return "not set by the program (its value on the machine is whatever it was left at)"


# --- evaluation --------------------------------------------------------------------


@dataclass
class Expression:
    """Evaluates trees of one line; positions in trees are relative to the line start ``base``."""

    params: Parameters
    line: str
    base: int
    locate: Callable[[int], Location]

    def error(self, node: Tree | Token, message: str, hint: str = "") -> EvaluationError:
        start = _start(node)
        return EvaluationError(self.locate(self.base + start), message, hint)

    def text(self, node: Tree | Token) -> str:
        return self.line[_start(node) : _end(node)]

    def value(self, node: Tree | Token) -> Number:
        if isinstance(node, Token):
            return self.token(node)
        handler = getattr(self, f"_{node.data}", None)
        if handler is None:
            return self.chain(node)
        return handler(node)

    def token(self, token: Token) -> float:
        if token.type != "NUMBER":
            raise self.error(token, f"unexpected {str(token)!r} in an expression")
        return float(str(token).replace(" ", "").replace("\t", ""))

    # Value forms (the grammar's aliases and rules).

    def _number(self, node: Tree) -> Number:
        return self.token(node.children[0])

    def _bracket(self, node: Tree) -> Number:
        return self.value(node.children[1])

    def _signed(self, node: Tree) -> Number:
        sign, operand = node.children
        value = self.value(operand)
        return value if isinstance(value, Unknown) or sign.type == "PLUS" else -value

    def _atom(self, node: Tree) -> Number:
        if len(node.children) == 3:  # [ expr ]
            return self.value(node.children[1])
        return self._signed(node)

    def _param(self, node: Tree) -> Number:
        ref = node.children[1:]
        if len(ref) == 1 and isinstance(ref[0], Token) and ref[0].type == "PARAM_NAME":
            name = parameter_name(ref[0])
            value = self.params.read_named(name)
            if value is None:
                raise self.error(node, f"the named parameter #<{name}> is read before it is set "
                                       f"(in {self.text(node)!r})",
                                 "set it earlier in the program (a local #<name> is seen only at its call level)")
            return value
        index = self.index(node, ref)
        return index if isinstance(index, Unknown) else self.params.read(index)

    def index(self, node: Tree, ref: list[Tree | Token]) -> int | Unknown:
        """The number of a ``#n``, ``#[expr]`` or ``##n`` reference, checked as LinuxCNC does."""
        raw = self.value(ref[1] if len(ref) == 3 else ref[0])
        if isinstance(raw, Unknown):
            return Unknown(f"the parameter number {self.text(node)!r} is not known ({raw.reason})")
        index = round(raw)
        if abs(raw - index) >= TOLERANCE_EQUAL:
            raise self.error(node, f"parameter number {raw:g} is not an integer (in {self.text(node)!r})")
        if not 1 <= index <= MAX_PARAMETER:
            raise self.error(node, f"parameter number {index} is out of range 1..{MAX_PARAMETER} "
                                   f"(in {self.text(node)!r})")
        return index

    def _func(self, node: Tree) -> Number:
        name = str(node.children[0]).lower()
        if name == "atan":
            y, x = self.value(node.children[2]), self.value(node.children[6])
            if isinstance(y, Unknown):
                return y
            return x if isinstance(x, Unknown) else math.degrees(math.atan2(y, x))
        if name == "exists":
            return self.exists(node.children[2])
        argument = self.value(node.children[2])
        if isinstance(argument, Unknown):
            return argument
        return self.unary(node, name, argument)

    def exists(self, node: Tree | Token) -> Number:
        if not (isinstance(node, Tree) and node.data == "param" and len(node.children) == 2
                and isinstance(node.children[1], Token) and node.children[1].type == "PARAM_NAME"):
            raise self.error(node, f"EXISTS takes a named parameter, not {self.text(node)!r}")
        value = self.params.read_named(parameter_name(node.children[1]))
        if isinstance(value, Unknown) and not parameter_name(node.children[1]) in PREDEFINED:
            return value  # an INI or HAL name: whether it exists is the machine's business
        return 0.0 if value is None else 1.0

    def unary(self, node: Tree, name: str, x: float) -> float:
        shown = self.text(node)
        if name in ("acos", "asin") and not -1.0 <= x <= 1.0:
            raise self.error(node, f"the argument of {name.upper()} is {x:g}, outside -1..1 (in {shown!r})")
        if name == "ln" and x <= 0.0:
            raise self.error(node, f"the argument of LN is {x:g}, not positive (in {shown!r})")
        if name == "sqrt" and x < 0.0:
            raise self.error(node, f"the argument of SQRT is {x:g}, negative (in {shown!r})")
        functions: dict[str, Callable[[float], float]] = {
            "abs": abs,
            "acos": lambda v: math.degrees(math.acos(v)),
            "asin": lambda v: math.degrees(math.asin(v)),
            "cos": lambda v: math.cos(math.radians(v)),
            "sin": lambda v: math.sin(math.radians(v)),
            "tan": lambda v: math.tan(math.radians(v)),
            "exp": math.exp,
            "fix": lambda v: float(math.floor(v)),
            "fup": lambda v: float(math.ceil(v)),
            "ln": math.log,
            "round": lambda v: float(math.trunc(v + (-0.5 if v < 0.0 else 0.5))),
            "sqrt": math.sqrt,
        }
        try:
            return float(functions[name](x))
        except OverflowError:
            raise self.error(node, f"{name.upper()} of {x:g} overflows (in {shown!r})") from None

    def chain(self, node: Tree) -> Number:
        """``a op b op c ...`` at one precedence level, left to right."""
        children = node.children
        left = self.value(children[0])
        for k in range(1, len(children), 2):
            operator, operand = children[k], children[k + 1]
            right = self.value(operand)
            left = self.binary(node, str(operator).lower(), left, right, operand)
        return left

    def binary(self, node: Tree, op: str, left: Number, right: Number, operand: Tree | Token) -> Number:
        if op in ("/", "mod") and right == 0.0:
            what = "division" if op == "/" else "MOD"
            raise self.error(operand, f"{what} by zero in {self.text(node)!r}")
        if isinstance(left, Unknown):
            return left
        if isinstance(right, Unknown):
            return right
        if op == "**" and left < 0.0 and math.floor(right) != right:
            raise self.error(node, f"a negative number to a non-integer power in {self.text(node)!r}")
        try:
            result = _BINARY[op](left, right)
        except ZeroDivisionError:
            raise self.error(node, f"zero to a negative power in {self.text(node)!r}") from None
        except OverflowError:
            raise self.error(node, f"{self.text(node)!r} overflows") from None
        if not math.isfinite(result):
            raise self.error(node, f"{self.text(node)!r} is not a finite number")
        return result


def _mod(a: float, b: float) -> float:
    result = math.fmod(a, b)
    return result + abs(b) if result < 0.0 else result


_BINARY: dict[str, Callable[[float, float], float]] = {
    "**": lambda a, b: float(a**b),
    "*": lambda a, b: a * b,
    "/": lambda a, b: a / b,
    "mod": _mod,
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "eq": lambda a, b: float(abs(a - b) < TOLERANCE_EQUAL),
    "ne": lambda a, b: float(abs(a - b) >= TOLERANCE_EQUAL),
    "gt": lambda a, b: float(a > b),
    "ge": lambda a, b: float(a >= b),
    "lt": lambda a, b: float(a < b),
    "le": lambda a, b: float(a <= b),
    "and": lambda a, b: float(a != 0.0 and b != 0.0),
    "or": lambda a, b: float(a != 0.0 or b != 0.0),
    "xor": lambda a, b: float((a != 0.0) != (b != 0.0)),
}


def parameter_name(token: Token) -> str:
    """``<Name Here>`` as LinuxCNC keys it: blanks dropped, lower case."""
    return str(token)[1:-1].replace(" ", "").replace("\t", "").lower()


def _start(node: Tree | Token) -> int:
    return node.start_pos if isinstance(node, Token) else node.meta.start_pos


def _end(node: Tree | Token) -> int:
    return node.end_pos if isinstance(node, Token) else node.meta.end_pos


def appendable(node: Tree | Token) -> bool:
    """True for ``[e]`` whose top level binds at least as tightly as ``+``: ``+d`` may go before ``]``."""
    if not (isinstance(node, Tree) and node.data == "bracket"):
        return False
    inner = node.children[1]
    return not (isinstance(inner, Tree) and inner.data in ("expr", "compare"))


def word_value(node: Tree, value: Number, text: str, start: int) -> Value:
    """A word's value for the IR: :class:`Computed`, or unresolved with the machine's reason."""
    span = Span(start, start + len(text))
    if isinstance(value, Unknown):
        is_param = node.data == "param" or (node.data == "signed" and getattr(node.children[1], "data", "") == "param")
        reason = Unresolvable.PARAMETER if is_param else Unresolvable.EXPRESSION
        return UnresolvedValue(text, span, reason, value.reason)
    return Computed(text, span, value, appendable(node))
