"""The throughput floor: a lossless one-regex G-code tokenizer and its re-emission.

Every byte of the program lands in exactly one token (words, ``( )`` and ``;``
comments, line ends, blanks, and single "other" characters for whatever is
neither: ``#``, ``[``, ``%``, O-words' text...), so joining the tokens gives the
input back byte for byte. This is about the least work any Python program can do
while touching every token (reference notes, gcode-and-missions.md sections 6-7:
the lossless ``finditer`` tokenizer is what the rewriter is measured against).

Run as a script, it reads each input as bytes, decodes latin-1 (one character
per byte), tokenizes, re-emits, writes the output bytes, and prints one JSON line
per file::

    .venv/bin/python benchmarks/floor.py IN OUT [IN OUT ...]
"""

from __future__ import annotations

import json
import re
import sys
import time
from pathlib import Path

#: One alternative per token kind; ``OTHER`` takes any single leftover character,
#: which is what makes the tokenizer total (and so lossless).
TOKEN = re.compile(
    r"(?P<WORD>[A-Za-z][ \t]*[-+]?(?:\d+\.?\d*|\.\d+))"
    r"|(?P<PAREN>\([^)\n]*\))"
    r"|(?P<SEMI>;[^\r\n]*)"
    r"|(?P<EOL>\r\n|\n|\r)"
    r"|(?P<BLANK>[ \t]+)"
    r"|(?P<OTHER>.)",
    re.DOTALL,
)


def tokenize(text: str) -> list[tuple[str, str]]:
    """Split ``text`` into ``(kind, text)`` tokens that cover every character once, in order."""
    return [(m.lastgroup or "OTHER", m.group()) for m in TOKEN.finditer(text)]


def emit(tokens: list[tuple[str, str]]) -> str:
    """Join the tokens' text back into a program."""
    return "".join(text for _, text in tokens)


def other_count(tokens: list[tuple[str, str]]) -> int:
    """How many characters fell in no word/comment token (expressions, ``#`` params, ``%``...)."""
    return sum(1 for kind, _ in tokens if kind == "OTHER")


def round_trip_file(src: Path, dst: Path) -> dict[str, object]:
    """Read, tokenize, re-emit and write one file; timings in seconds."""
    start = time.perf_counter()
    text = src.read_bytes().decode("latin-1")
    tokens = tokenize(text)
    out = emit(tokens)
    dst.write_bytes(out.encode("latin-1"))
    return {"file": str(src), "seconds": time.perf_counter() - start, "tokens": len(tokens),
            "other": other_count(tokens), "identical": out == text}


def main(argv: list[str]) -> int:
    """Round-trip each ``IN OUT`` pair and print one JSON object per file."""
    if not argv or len(argv) % 2:
        print("usage: floor.py IN OUT [IN OUT ...]", file=sys.stderr)
        return 2
    for src, dst in zip(argv[::2], argv[1::2]):
        print(json.dumps(round_trip_file(Path(src), Path(dst))), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
