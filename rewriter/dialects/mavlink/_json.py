"""A JSON reader that keeps where every number is: what ``json`` cannot tell.

Python's ``json`` gives values, not positions, and its scanner cannot be
asked for them without patching private hooks. The ``.plan`` file is first
checked by ``json.loads`` (so what is valid JSON is decided by the standard
library, and its error position is the located error); then this small
recursive reader walks the same text and returns the values with a
:class:`JsonNumber` (text, span, value) for every number. It only ever sees
valid JSON, so it has no error recovery.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

from rewriter.errors import ProgramSyntaxError
from rewriter.text.source import SourceText, Span

_WHITESPACE = re.compile(r"[ \t\n\r]*")
_NUMBER = re.compile(r"-?(?:0|[1-9]\d*)(?:\.\d+)?(?:[eE][+-]?\d+)?|NaN|-?Infinity")
_LITERALS = {"true": True, "false": False, "null": None}


@dataclass(frozen=True)
class JsonNumber:
    """A number as written: its text, span and value."""

    text: str
    span: Span
    value: float


@dataclass(frozen=True)
class JsonObject:
    """An object's members (the last of a repeated key wins, as in ``json``) and its span."""

    members: dict[str, Any]
    span: Span


@dataclass(frozen=True)
class JsonArray:
    items: list[Any]
    span: Span


def read_json(source: SourceText) -> Any:
    """The document's values with spans; a located syntax error where ``json`` finds one."""
    try:
        json.loads(source.text)
        value, _ = _Reader(source.text).value(_skip(source.text, 0))
    except json.JSONDecodeError as error:
        raise ProgramSyntaxError(source.location(min(error.pos, len(source.text))),
                                 f"not valid JSON: {error.msg}", "a .plan file is QGroundControl's JSON") from None
    except RecursionError:
        raise ProgramSyntaxError(source.location(0), "the JSON is nested too deeply to read") from None
    return value


def _skip(text: str, at: int) -> int:
    return _WHITESPACE.match(text, at).end()


class _Reader:
    def __init__(self, text: str) -> None:
        self.text = text

    def value(self, at: int) -> tuple[Any, int]:
        char = self.text[at]
        if char == "{":
            return self.object(at)
        if char == "[":
            return self.array(at)
        if char == '"':
            return self.string(at)
        for word, meaning in _LITERALS.items():
            if self.text.startswith(word, at):
                return meaning, at + len(word)
        match = _NUMBER.match(self.text, at)
        return JsonNumber(match.group(), Span(at, match.end()), float(match.group())), match.end()

    def string(self, at: int) -> tuple[str, int]:
        end = at + 1
        while self.text[end] != '"':
            end += 2 if self.text[end] == "\\" else 1
        return json.loads(self.text[at:end + 1]), end + 1

    def object(self, at: int) -> tuple[JsonObject, int]:
        members: dict[str, Any] = {}
        position = _skip(self.text, at + 1)
        while self.text[position] != "}":
            key, position = self.string(position)
            position = _skip(self.text, _skip(self.text, position) + 1)  # past the ':'
            members[key], position = self.value(position)
            position = _skip(self.text, position)
            if self.text[position] == ",":
                position = _skip(self.text, position + 1)
        return JsonObject(members, Span(at, position + 1)), position + 1

    def array(self, at: int) -> tuple[JsonArray, int]:
        items: list[Any] = []
        position = _skip(self.text, at + 1)
        while self.text[position] != "]":
            item, position = self.value(position)
            items.append(item)
            position = _skip(self.text, position)
            if self.text[position] == ",":
                position = _skip(self.text, position + 1)
        return JsonArray(items, Span(at, position + 1)), position + 1
