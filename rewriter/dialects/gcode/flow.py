"""Running a G-code program's parameters and O-words offline, in execution order.

LinuxCNC's O-codes (``o-code.adoc``): ``sub``/``endsub``/``call`` with up to
30 arguments in ``#1``..``#30`` (local to the call; the caller's values are
restored on return), ``return``, ``if``/``elseif``/``else``/``endif``,
``while``/``endwhile``, ``do``/``while``, ``repeat``/``endrepeat``, ``break``
and ``continue``; and Fanuc-style subprograms (``M98 P1000 L3`` runs the
lines after a bare ``O1000`` three times, each up to its ``M99``), which
LinuxCNC, Mach3 and Fanuc share. :class:`Runner` executes the lines as the controller
would and hands each executed line, its words evaluated, to the G-code
interpreter, so the program's items come out in execution order; lines that
do not run (an uncalled subroutine, an untaken branch) give no items and
are left as written.

Bounds (bad input is a located error, never a hang): subroutine calls nest
at most :data:`MAX_CALL_DEPTH` deep (LinuxCNC's limit), and one program runs
at most :data:`MAX_ITERATIONS` loop iterations in all, and at most
:data:`MAX_EXTRA_LINES` lines more than it has. When the flow depends
on a value only the machine has (``o100 if [#5061 GT 0]``), the runner stops
with :class:`NotFollowed` and the caller reads the program in file order.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field

from lark import Token, Tree

from rewriter.errors import Location
from rewriter.ir import Computed, MotionKind
from rewriter.dialects.gcode import modal as gm
from rewriter.dialects.gcode.block import Block, BlockKind, LineSyntaxError, Word
from rewriter.dialects.gcode.evaluate import (
    LOCAL_PARAMETERS,
    EvaluationError,
    Expression,
    Frame,
    Number,
    Parameters,
    Unknown,
    parameter_name,
    word_value,
)
from rewriter.text.source import Span

#: Subroutine calls nest at most this deep (o-code.adoc: "The maximum subroutine nesting level is 10").
MAX_CALL_DEPTH = 10
#: Loop iterations one program may run offline, all loops together (the rewriter's bound, not LinuxCNC's).
MAX_ITERATIONS = 100_000
#: Lines run beyond the file's own count (a long loop body times many iterations): the rewriter's bound.
MAX_EXTRA_LINES = 1_000_000

_LOOPS = ("while", "do", "repeat")
#: The only codes a lathe cycle's contour lines may have for the cycle to be followed.
_CONTOUR_CODES = frozenset({"G0", "G1", "G2", "G3"})
#: Words that make a line a motion (axes, arc centres and radius, polar words).
_MOTION_LETTERS = gm.AXES | frozenset("IJKR@^")


@dataclass(slots=True)
class Line:
    """One line of the program: its number, span, and block (or why it could not be read)."""

    number: int
    span: Span
    block: Block | None
    error: LineSyntaxError | None = None


#: The start of an O-word line (after a block delete and a line number): o100, o<name>, o[expression].
_OWORD_START = re.compile(r"[ \t]*(?:/[ \t]*)?(?:n[ \t]*\d[\d. \t]*)?o[ \t]*[\d<\[]", re.IGNORECASE)


class NotFollowed(Exception):
    """The flow depends on something the rewriter cannot know offline."""

    def __init__(self, offset: int, reason: str) -> None:
        super().__init__(reason)
        self.offset = offset
        self.reason = reason


@dataclass
class Structure:
    """Which O-word lines belong together, found before running (indices into the lines)."""

    end: dict[int, int] = field(default_factory=dict)  # sub/if/while/do/repeat -> its closing line
    branches: dict[int, list[int]] = field(default_factory=dict)  # if -> its elseif/else lines
    owner: dict[int, int] = field(default_factory=dict)  # closing, branch, break/continue line -> opener
    closes_do: set[int] = field(default_factory=set)  # `while` lines that end a do-loop
    programs: dict[int, int] = field(default_factory=dict)  # a bare program number (O1000) -> its line


class Runner:
    """Executes a program's lines; ``interpret(number, block)`` receives each executed line."""

    def __init__(self, text: str, lines: list[Line], locate: Callable[[int], Location],
                 interpret: Callable[[int, Block], None],
                 unparsed: Callable[[int, Span, LineSyntaxError], None],
                 profile: Callable[[int, Block, str, str], None] | None = None) -> None:
        self.text = text
        self.lines = lines
        self.locate = locate
        self.interpret = interpret
        self.unparsed = unparsed
        self.profile = profile  # told (line, block, code, "start" / "end") around the contour a lathe cycle reads
        self.params = Parameters()
        self.unread_owords()
        self.structure = self.scan()
        self.runs = [0] * len(lines)
        self.iterations = 0
        self.budget = len(lines) + MAX_EXTRA_LINES  # lines left to run
        self.subs: dict[str, int] = {}  # defined so far: name -> its `sub` line
        self.returns: list[int] = []  # the line after each active call
        # Each lathe cycle reading its contour: its line, the call depth of the contour, its code (G71.1).
        self.cycles: list[tuple[int, int, str]] = []
        # Each active M98 call: [the line after it, its subprogram's label line, the runs still to come].
        self.subprograms: list[list[int]] = []
        self.last_expression: dict[str, tuple[int, Word]] = {}  # axis letter -> (line, word) that last set it
        self.repeatable = self._repeatable()  # per line: inside a subroutine or loop (it may run again)

    # --- before running: matching O-words ----------------------------------------

    def unread_owords(self) -> None:
        """An O-word line the grammar cannot read (``o100 callsub``, ``o<l20> if [...] (c):w``): which lines run,
        and how often, is not known (a subroutine that seems not to be called may be, a block may not close)."""
        for line in self.lines:
            if line.block is None and _OWORD_START.match(self.text, line.span.start, line.span.end):
                assert line.error is not None
                where = self.locate(line.span.start)
                raise NotFollowed(line.span.start, f"what the O-word line {where.line} does (the rewriter cannot "
                                                   f"read it: {line.error.message})")

    def scan(self) -> Structure:
        structure = Structure()
        open_: list[tuple[str, str, int]] = []  # (keyword, name, index)
        for index, line in enumerate(self.lines):
            if line.block is None or line.block.kind is not BlockKind.OWORD:
                continue
            name, keyword = line.block.oword  # type: ignore[misc]
            if line.block.oword_number is not None and keyword != "call":
                raise NotFollowed(line.span.start, f"o{name} {keyword}, whose O-number is computed (only a call's "
                                                   "is followed)")
            if keyword == "" and name.isdigit():  # O1000 heads a Fanuc-style subprogram (M98 P1000)
                structure.programs.setdefault(int(name), index)
                continue
            self.match(structure, open_, index, name, keyword)
        if open_:
            keyword, name, index = open_[-1]
            raise self.error(index, f"o{name} {keyword} is never closed", "add its end line")
        return structure

    def match(self, structure: Structure, open_: list[tuple[str, str, int]], index: int,
              name: str, keyword: str) -> None:
        top = open_[-1] if open_ else None
        closing = {"endsub": "sub", "endif": "if", "endwhile": "while", "endrepeat": "repeat"}
        if keyword == "sub" and any(k == "sub" for k, _, _ in open_):
            raise self.error(index, f"o{name} sub inside another subroutine", "subroutines may not be nested")
        if keyword in ("sub", "if", "do", "repeat") or (keyword == "while" and not (
                top and top[0] == "do" and top[1] == name)):
            open_.append((keyword, name, index))
        elif keyword == "while":  # closes the do-loop on top
            assert top is not None
            open_.pop()
            structure.end[top[2]], structure.owner[index] = index, top[2]
            structure.closes_do.add(index)
        elif keyword in closing:
            if top is None or top[0] != closing[keyword] or top[1] != name:
                raise self.error(index, f"o{name} {keyword} does not close an open o{name} {closing[keyword]}",
                                 "check the O-word numbers: each block's lines use the same one")
            open_.pop()
            structure.end[top[2]], structure.owner[index] = index, top[2]
        elif keyword in ("elseif", "else"):
            if top is None or top[0] != "if" or top[1] != name:
                raise self.error(index, f"o{name} {keyword} without an open o{name} if")
            structure.branches.setdefault(top[2], []).append(index)
            structure.owner[index] = top[2]
        elif keyword in ("break", "continue", "return"):
            wanted = ("sub",) if keyword == "return" else _LOOPS
            found = [i for k, n, i in reversed(open_) if k in wanted and (n == name or keyword == "return")]
            if not found:
                what = "a subroutine" if keyword == "return" else f"an o{name} loop"
                raise self.error(index, f"o{name} {keyword} outside {what}")
            structure.owner[index] = found[0]

    def _repeatable(self) -> list[bool]:
        """Per line, whether it is inside a subroutine, an M98 subprogram (its O number to the next M99) or a
        loop body: only those lines can run more than once (O-word gotos are not followed), so only they need
        what a run carries."""
        inside = [False] * len(self.lines)
        for opener, closing in self.structure.end.items():
            if self.lines[opener].block.oword[1] in ("sub", *_LOOPS):
                inside[opener:closing] = [True] * (closing - opener)
        called = {int(w.number) for line in self.lines if "M98" in _m_codes(line.block)
                  for w in line.block.words if w.letter == "P" and w.number is not None}
        for number, label in self.structure.programs.items():
            if number not in called:
                continue  # a program's own number (O0001 at its top)
            closing = next((i for i in range(label, len(self.lines)) if "M99" in _m_codes(self.lines[i].block)),
                           len(self.lines))
            inside[label:closing] = [True] * (closing - label)
        return inside

    # --- running -------------------------------------------------------------------

    def run(self) -> None:
        pc: int | None = 0
        while pc is not None and pc < len(self.lines):
            pc = self.step(pc)

    def step(self, pc: int) -> int | None:
        line = self.lines[pc]
        self.runs[pc] += 1
        self.budget -= 1
        if self.budget < 0:
            raise self.error(pc, f"the program runs more than {MAX_EXTRA_LINES} lines beyond its own length "
                                 "(the rewriter's bound)", "a program this long-running cannot be followed offline")
        if line.block is None:
            assert line.error is not None
            self.unparsed(line.number, line.span, line.error)
            return pc + 1
        block = line.block
        if block.kind is BlockKind.OWORD:
            return self.oword(pc, block)
        if block.kind in (BlockKind.WORDS, BlockKind.JOG):
            carried = self.carried(block) if self.last_expression and self.repeatable[pc] else ()
            block = self.evaluate(pc, block, carried)
            self.remember_axes(pc, block)
        contour = self.contour(block) if block.kind is BlockKind.WORDS and self.profile is not None else None
        if contour is not None:
            self.profile(line.number, block, contour[1], "start")
        self.interpret(line.number, block)
        if contour is not None:
            return self.read_contour(pc, *contour)
        return self.after_codes(pc, block)

    # --- lathe cycles (interp_g7x.cc convert_g7x) ------------------------------------

    def contour(self, block: Block) -> tuple[int, str] | None:
        """The ``sub`` line of the contour a lathe cycle (G70, G71, G72 and their .1 .2) reads, when it is
        followed: Q names a subroutine defined before the cycle (LinuxCNC looks it up then), whose body has
        only motion lines (no code but G0 G1 G2 G3). LinuxCNC reads those lines for their X Z I K R and
        motion codes without running them, so a body with O-words, parameter settings or other codes (an
        M2, an M98 call, a G28, a cycle of its own) would run differently here: such a cycle (and one whose
        contour is lines P to Q) is left to the tracker to refuse. Returned with the cycle's code."""
        code = next((name for w in block.words if w.letter == "G" and w.number is not None
                     and gm.MOTION.get(name := gm.code_name("G", w.number)) is MotionKind.LATHE_CYCLE), None)
        if code is None:
            return None
        q = next((w.number for w in block.words if w.letter == "Q"), None)
        sub = self.subs.get(str(round(q))) if q is not None and abs(q) < 1e9 else None
        if sub is None or len(self.returns) >= MAX_CALL_DEPTH:
            return None
        for line in self.lines[sub + 1:self.structure.end[sub]]:
            body = line.block
            if body is None or body.kind is not BlockKind.WORDS or body.assigns:
                return None
            codes = {gm.code_name(w.letter, w.number) for w in body.words if w.letter in "GM" and w.number is not None}
            if codes - _CONTOUR_CODES:
                return None
        return sub, code

    def read_contour(self, pc: int, sub: int, code: str) -> int:
        """Into the contour's lines as into a call without arguments; its ``endsub`` comes back here."""
        self.enter(pc, [])
        self.cycles.append((pc, len(self.returns), code))
        return sub + 1

    def enter(self, pc: int, arguments: list[Number | Unknown]) -> None:
        """A call from line ``pc``: a new local frame (the caller's #1..#30 seen through, the arguments set)
        and the line to return to."""
        frame = Frame(numbered={i: v for i, v in self.params.frame.numbered.items() if i <= LOCAL_PARAMETERS})
        frame.numbered.update({i + 1: v for i, v in enumerate(arguments)})
        self.params.frames.append(frame)
        self.returns.append(pc + 1)

    def after_codes(self, pc: int, block: Block) -> int | None:
        """``None`` after M2/M30 (the program ends); where an M98 call or its M99 goes."""
        for word in block.words:
            if word.letter != "M" or word.number is None:
                continue
            code = gm.code_name("M", word.number)
            if code in ("M2", "M30") and gm.ends_program(block):
                return None
            if code == "M98":
                return self._m98(pc, block, word)
            if code == "M99":
                return self._m99(pc, word)
        return pc + 1

    def _m98(self, pc: int, block: Block, m98: Word) -> int:
        """``M98 P<n> [L<k>]``: run subprogram ``O<n>`` of this file k times (Fanuc, Mach3 and LinuxCNC)."""
        numbers = {w.letter: w.number for w in block.words if w.letter in "PL"}
        program, repeats = numbers.get("P"), numbers.get("L", 1.0)
        if program is None or repeats is None or program != int(program) or repeats != int(repeats):
            raise NotFollowed(m98.offset, "an M98 whose P or L word is not a whole number known offline")
        label = self.structure.programs.get(int(program))
        if label is None:
            raise NotFollowed(m98.offset, f"M98 P{int(program)}, whose subprogram O{int(program)} is not in this "
                                          "file (one stored on the machine cannot be followed offline)")
        if repeats < 1:
            return pc + 1
        if len(self.returns) + len(self.subprograms) >= MAX_CALL_DEPTH:
            raise self.error(pc, f"M98 P{int(program)} nests calls deeper than {MAX_CALL_DEPTH} levels",
                             "check the subprograms' calls")
        self.subprograms.append([pc + 1, label, int(repeats)])
        return label + 1

    def _m99(self, pc: int, m99: Word) -> int:
        """``M99``: the called subprogram runs again (``L``) or returns after its M98."""
        if not self.subprograms:
            raise NotFollowed(m99.offset, "an M99 outside a called subprogram (the main program starts over)")
        call = self.subprograms[-1]
        call[2] -= 1
        if call[2] > 0:
            return self.iterate(pc, call[1] + 1)
        self.subprograms.pop()
        return call[0]

    def expression(self, pc: int) -> Expression:
        span = self.lines[pc].span
        return Expression(self.params, self.text[span.start:span.end], span.start, self.locate)

    def evaluate(self, pc: int, block: Block, carried: tuple[tuple[str, Computed], ...] = ()) -> Block:
        """The block with its words' values computed; its parameter settings done after the line."""
        if not block.assigns and all(w.expr is None for w in block.words):
            return block.run(block.words, carried) if carried else block
        expression = self.expression(pc)
        words = tuple(self.word(expression, w) if w.expr is not None else w for w in block.words)
        settings = [self.setting(pc, expression, node) for node in block.assigns]
        # All reads on a line see the values from before it (overview.adoc, "Parameters").
        for target, value in settings:
            if isinstance(target, str):
                self.params.write_named(target, value)
            else:
                self.params.write(target, value)
        return block.run(words, carried)

    def carried(self, block: Block) -> tuple[tuple[str, Computed], ...]:
        """The axes a motion line leaves out whose last word was an expression: that expression's value now.

        A line that runs with different values may need such an axis in its
        correction (rewriter.pipeline.repeated); whether the value is still
        where the machine is, the rewrite checks on every run.
        """
        stated = {w.letter for w in block.words}
        if not stated & _MOTION_LETTERS:
            return ()
        carried = []
        for letter, (pc, word) in self.last_expression.items():
            if letter in stated:
                continue
            try:
                value = word_value(word.expr, self.expression(pc).value(word.expr), word.text, word.start)
            except (EvaluationError, NotFollowed):
                continue  # e.g. a subroutine's argument, out of scope here
            if isinstance(value, Computed):
                carried.append((letter, value))
        return tuple(carried)

    def remember_axes(self, pc: int, block: Block) -> None:
        for word in block.words:
            if word.letter in gm.AXES:
                if word.computed is not None:
                    self.last_expression[word.letter] = (pc, word)
                else:
                    self.last_expression.pop(word.letter, None)

    @staticmethod
    def word(expression: Expression, word: Word) -> Word:
        assert word.expr is not None
        return word.evaluated(word_value(word.expr, expression.value(word.expr), word.text, word.start))

    def setting(self, pc: int, expression: Expression, node: Tree) -> tuple[int | str, Number]:
        ref, value = node.children[1:-2], node.children[-1]
        if len(ref) == 1 and isinstance(ref[0], Token) and ref[0].type == "PARAM_NAME":
            target: int | str = parameter_name(ref[0])
        else:
            index = expression.index(node, list(ref))
            if isinstance(index, Unknown):
                raise NotFollowed(self.lines[pc].span.start + node.meta.start_pos,
                                  f"a parameter setting whose parameter number is not known ({index.reason})")
            target = index
        return target, expression.value(value)

    # --- O-words ---------------------------------------------------------------------

    def oword(self, pc: int, block: Block) -> int | None:
        name, keyword = block.oword  # type: ignore[misc]
        if block.oword_number is not None:  # o[150+50] call: the subroutine is the one its value names
            name = self.o_number(pc, block, name)
        handler = getattr(self, f"_o_{keyword}", None)
        if handler is None:
            if keyword == "":
                return pc + 1  # a bare program number
            raise NotFollowed(block.first, f"o{name} {keyword} is not followed offline")
        return handler(pc, block, name)

    def o_number(self, pc: int, block: Block, written: str) -> str:
        """The O-number a computed ``o[...] call`` names, as LinuxCNC reads it (a whole number)."""
        value = self.expression(pc).value(block.oword_number)
        if isinstance(value, Unknown):
            raise NotFollowed(block.first, f"the O-number of o{written} call ({value.reason})")
        if value != int(value) or value < 0:
            raise self.error(pc, f"o{written} call: its O-number is {value:g}, not a whole number")
        return str(int(value))

    def condition(self, pc: int, block: Block) -> float:
        name, keyword = block.oword  # type: ignore[misc]
        if not block.oword_args:
            raise self.error(pc, f"o{name} {keyword} needs a condition in brackets")
        value = self.expression(pc).value(block.oword_args[0])
        if isinstance(value, Unknown):
            raise NotFollowed(block.first, f"the condition of o{name} {keyword} ({value.reason})")
        return value

    def _o_sub(self, pc: int, block: Block, name: str) -> int:
        self.subs[name] = pc  # defined here; the body runs only when called
        return self.structure.end[pc] + 1

    def _o_call(self, pc: int, block: Block, name: str) -> int:
        sub = self.subs.get(name)
        if sub is None:
            raise self.error(pc, f"o{name} call: no subroutine o{name} is defined before this call",
                             f"define 'o{name} sub' ... 'o{name} endsub' earlier in this file (a subroutine "
                             "in a separate file on the machine's SUBROUTINE_PATH cannot be followed offline)")
        if len(self.returns) >= MAX_CALL_DEPTH:
            raise self.error(pc, f"o{name} call nests subroutine calls deeper than LinuxCNC's "
                                 f"{MAX_CALL_DEPTH} levels", "check the recursion's end condition")
        expression = self.expression(pc)
        arguments = [expression.value(node) for node in block.oword_args[:LOCAL_PARAMETERS]]
        # #<_value> is cleared just before a call (o-code.adoc, "Subroutine return values").
        self.params.named["_value"], self.params.named["_value_returned"] = 0.0, 0.0
        self.enter(pc, arguments)
        return sub + 1

    def _o_return(self, pc: int, block: Block, name: str) -> int:
        value = self.expression(pc).value(block.oword_args[0]) if block.oword_args else None
        if not self.returns:
            raise self.error(pc, f"o{name} {block.oword[1]} outside a called subroutine")  # type: ignore[index]
        self.params.frames.pop()
        if value is not None:
            self.params.named["_value"], self.params.named["_value_returned"] = value, 1.0
        if self.cycles and self.cycles[-1][1] == len(self.returns):  # a lathe cycle's contour has been read
            cycle, _, code = self.cycles.pop()
            assert self.profile is not None and self.lines[cycle].block is not None
            self.profile(self.lines[cycle].number, self.lines[cycle].block, code, "end")
        return self.returns.pop()

    _o_endsub = _o_return

    def _o_if(self, pc: int, block: Block, name: str) -> int:
        for index in [pc, *self.structure.branches.get(pc, [])]:
            candidate = self.lines[index].block
            assert candidate is not None and candidate.oword is not None
            if candidate.oword[1] == "else":
                return index + 1
            if self.condition(index, candidate) != 0.0:
                return index + 1
        return self.structure.end[pc] + 1

    def _o_elseif(self, pc: int, block: Block, name: str) -> int:
        return self.structure.end[self.structure.owner[pc]] + 1  # the taken branch ended

    _o_else = _o_elseif

    def _o_endif(self, pc: int, block: Block, name: str) -> int:
        return pc + 1

    def _o_while(self, pc: int, block: Block, name: str) -> int:
        if pc in self.structure.closes_do:
            if self.condition(pc, block) != 0.0:
                return self.iterate(pc, self.structure.owner[pc] + 1)
            return pc + 1
        return pc + 1 if self.condition(pc, block) != 0.0 else self.structure.end[pc] + 1

    def _o_endwhile(self, pc: int, block: Block, name: str) -> int:
        return self.iterate(pc, self.structure.owner[pc])

    def _o_do(self, pc: int, block: Block, name: str) -> int:
        return pc + 1

    def _o_repeat(self, pc: int, block: Block, name: str) -> int:
        count = self.condition(pc, block)
        if count < 1.0:
            return self.structure.end[pc] + 1
        self.params.frame.repeats[pc] = count
        return pc + 1

    def _o_endrepeat(self, pc: int, block: Block, name: str) -> int:
        start = self.structure.owner[pc]
        repeats = self.params.frame.repeats
        repeats[start] = repeats.get(start, 1.0) - 1.0
        if repeats[start] >= 1.0:
            return self.iterate(pc, start + 1)
        del repeats[start]
        return pc + 1

    def _o_break(self, pc: int, block: Block, name: str) -> int:
        loop = self.structure.owner[pc]
        self.params.frame.repeats.pop(loop, None)
        return self.structure.end[loop] + 1

    def _o_continue(self, pc: int, block: Block, name: str) -> int:
        loop = self.structure.owner[pc]
        opener = self.lines[loop].block
        assert opener is not None and opener.oword is not None
        if opener.oword[1] == "while":
            return self.iterate(pc, loop)
        return self.structure.end[loop]  # the do's `while` or the `endrepeat` decides

    def iterate(self, pc: int, to: int) -> int:
        self.iterations += 1
        if self.iterations > MAX_ITERATIONS:
            opener = self.lines[self.structure.owner.get(pc, pc)].block
            what = f"the loop o{opener.oword[0]}" if opener is not None and opener.oword else "an M98 subprogram"
            raise self.error(pc, f"{what} has not ended after {MAX_ITERATIONS} iterations "
                                 "(the rewriter's bound for one program)",
                             "check the loop's condition; a program that needs more iterations cannot be "
                             "followed offline")
        return to

    # --- reporting -------------------------------------------------------------------

    def error(self, index: int, message: str, hint: str = "") -> EvaluationError:
        line = self.lines[index]
        offset = line.block.first if line.block is not None else line.span.start
        shown = self.text[line.span.start:line.span.end].strip()
        return EvaluationError(self.locate(offset), f"{message} (in {shown!r})", hint)

    def not_executed(self) -> list[tuple[int, int]]:
        """Ranges (first, last line number) of lines with words that never ran."""
        ranges: list[tuple[int, int]] = []
        current: list[int] | None = None
        for line, runs in zip(self.lines, self.runs):
            block = line.block
            content = block is not None and bool(block.words or block.assigns)
            if runs:
                if current is not None:
                    ranges.append((current[0], current[1]))
                    current = None
            elif content:
                current = [line.number, line.number] if current is None else [current[0], line.number]
        if current is not None:
            ranges.append((current[0], current[1]))
        return ranges


def _m_codes(block: Block | None) -> set[str]:
    """The M codes a line gives (plain numbers only)."""
    if block is None:
        return set()
    return {gm.code_name("M", w.number) for w in block.words if w.letter == "M" and w.number is not None}
