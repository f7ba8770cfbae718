"""``rewriter parse``: what the rewriter sees in a program (a debugging view)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rewriter.cli._common import add_dialect_argument, dialect_of, internal_errors_name
from rewriter.text.files import read_program
from rewriter.dialects.galil.groups import Group, Hold, Repeat, assemble
from rewriter.ir import Computed, Dialect, NumberLiteral, Program, Target
from rewriter.dialects import parse_program
from rewriter.text.source import SourceText


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "parse", help="list the motion targets the rewriter finds in a program",
        description="List every motion target with line:col, command, axes and values, and every "
                    "unresolved slot with its reason.")
    parser.add_argument("program", metavar="PROGRAM", help="a program file, or - for standard input")
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    add_dialect_argument(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    dialect = dialect_of(args.program, args.dialect)
    data = sys.stdin.buffer.read() if args.program == "-" else read_program(Path(args.program))
    with internal_errors_name(args.program):
        program = parse_program(SourceText.from_bytes(data, args.program), dialect)
    print(json.dumps(program_as_json(program), indent=1) if args.json else program_as_text(program))
    return 0


def _slot_json(slot) -> dict:
    value = slot.value
    entry = {"axis": slot.axis, "role": slot.role.value, "index": slot.index, "word": slot.word,
             "text": value.text, "span": [value.span.start, value.span.end]}
    if isinstance(value, (NumberLiteral, Computed)):
        entry["value"] = value.value
    else:
        entry["unresolved"] = value.reason.value
        entry["detail"] = value.detail
    return entry


def program_as_json(program: Program) -> dict:
    """The program's targets, events and diagnostics as plain JSON data."""
    targets = [{
        "line": t.line, "column": t.column, "command": t.command, "kind": t.kind.value,
        "reference": t.reference.value, "units": t.modal.units, "slots": [_slot_json(s) for s in t.slots],
    } for t in program.targets]
    resolved = sum(s.resolved for t in program.targets for s in t.positions())
    unresolved = sum(not s.resolved for t in program.targets for s in t.positions())
    groups = _groups(program)
    return {
        "path": program.source.path, "dialect": program.dialect.value, "targets": targets,
        **({"groups": [_group_json(g) for g in groups]} if program.dialect is Dialect.GALIL else {}),
        "events": [{"line": e.line, "column": e.column, "kind": e.kind.value, "command": e.command}
                   for e in program.events],
        "diagnostics": [{"line": d.line, "column": d.column, "severity": d.severity.value,
                         "code": d.code, "message": d.message} for d in program.diagnostics],
        "position_slots": {"resolved": resolved, "unresolved": unresolved},
    }


def _groups(program: Program) -> tuple[Group, ...]:
    """Galil: the PA/PR settings each BG starts (rewriter.dialects.galil.groups)."""
    return assemble(program.items).groups if program.dialect is Dialect.GALIL else ()


def _carried_text(state: object) -> str:
    if isinstance(state, Hold):
        return "holds"
    if isinstance(state, Repeat):
        return f"repeats the {state.setting.place}"
    return f"unknown: {state.why}"


def _group_json(group: Group) -> dict:
    return {
        "line": group.bg.line, "column": group.bg.column, "started": list(group.started),
        "settings": [{"axis": axis, "line": s.statement.line, "column": s.statement.column,
                      "command": s.statement.command, "text": s.slot.value.text,
                      "reference": s.statement.reference.value} for axis, s in group.settings.items()],
        "carried": {axis: _carried_text(state) for axis, state in group.carried.items()},
        **({"unknown_mask": group.unknown_mask} if group.unknown_mask else {}),
    }


def _group_line(group: Group) -> str:
    """``4:1  BG starts ABC: A=64252 (PA at 2:1) ...; D holds``: which lines set which axis."""
    words = [f"{axis}={s.slot.value.text} ({s.place})" for axis, s in group.settings.items()]
    words += [f"{axis} {_carried_text(state)}" for axis, state in group.carried.items()]
    started = "".join(group.started) if not group.unknown_mask else f"? ({group.unknown_mask})"
    return f"{group.bg.line}:{group.bg.column}\tBG starts {started}:\t{'; '.join(words)}"


def _target_line(target: Target) -> str:
    words = []
    for slot in target.slots:
        if isinstance(slot.value, NumberLiteral):
            words.append(f"{slot.axis}={slot.value.text}")
        elif isinstance(slot.value, Computed):
            words.append(f"{slot.axis}={slot.value.text}={slot.value.value:g}")
        else:
            words.append(f"{slot.axis}=<{slot.value.reason.value}: {slot.value.text}>")
    return (f"{target.line}:{target.column}\t{target.command}\t{target.kind.value}, "
            f"{target.reference.value}\t{' '.join(words)}")


def program_as_text(program: Program) -> str:
    """One line per target, then the unresolved slots and the diagnostics."""
    out = [_target_line(t) for t in program.targets]
    out += [_group_line(g) for g in _groups(program)]
    for target in program.targets:
        for slot in target.unresolved():
            out.append(f"{program.source.path}:{target.line}:{target.column}: unresolved "
                       f"{target.command} {slot.axis}: {slot.value.reason.value} {slot.value.text!r}")
    for d in program.diagnostics:
        out.append(f"{program.source.path}:{d.line}:{d.column}: {d.severity.value}: {d.message}")
    counts = program_as_json(program)["position_slots"]
    out.append(f"{len(program.targets)} targets, {counts['resolved']} resolved and "
               f"{counts['unresolved']} unresolved position slots")
    return "\n".join(out)
