"""Parse + re-emit a G-code file through a peer library (run in the peers' own environment).

The peers are not project dependencies: :func:`ensure_env` installs pinned versions
into ``benchmarks/.work/peers-venv`` from PyPI, and ``run.py`` runs this file with
that environment's Python. Adapters (the same as in the reference notes,
gcode-and-missions.md section 5):

- ``gcode-lib``: ``from_text`` / ``to_text``.
- ``gcodeparser``: ``parse_gcode_lines(text, include_comments=True)``; each result's
  ``gcode_str`` regrouped by ``line_index`` (lines that yield nothing are lost: that
  is the library's behaviour, and it shows in the round-trip count).
- ``pygcode``: ``str(Line(line))`` per line.
- ``tree-sitter-gcode``: parse the bytes, then walk the leaves from Python and
  emit each leaf's bytes plus the gaps between leaves.

Every input is decoded as latin-1 (bytes-exact) for the text-based peers, so any
difference in the output is the peer's own. Usage, one JSON line per file::

    peers-venv/bin/python benchmarks/peers.py PEER IN OUT [IN OUT ...]
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

#: PyPI requirement for each peer (versions of the reference measurements).
REQUIREMENTS: dict[str, list[str]] = {
    "gcode-lib": ["gcode-lib==1.1.13"],
    "gcodeparser": ["gcodeparser==0.3.0"],
    "pygcode": ["pygcode==0.2.1"],
    "tree-sitter-gcode": ["tree-sitter-gcode==0.1.1", "tree-sitter>=0.23"],
}
PEERS = tuple(REQUIREMENTS)
_MODULES = {"gcode-lib": "gcode_lib", "gcodeparser": "gcodeparser", "pygcode": "pygcode",
            "tree-sitter-gcode": "tree_sitter_gcode"}


def ensure_env(venv: Path, python: str = sys.executable) -> Path:
    """Create ``venv`` with the peers installed (once); return its Python.

    Raises ``subprocess.CalledProcessError`` when ``venv`` or ``pip`` fails (no PyPI).
    """
    py = venv / "bin" / "python"
    stamp = venv / "peers-installed.txt"
    wanted = "\n".join(r for reqs in REQUIREMENTS.values() for r in reqs)
    if py.exists() and stamp.exists() and stamp.read_text() == wanted:
        return py
    subprocess.run([python, "-m", "venv", str(venv)], check=True)
    subprocess.run([str(py), "-m", "pip", "install", "-q", *wanted.split("\n")], check=True)
    stamp.write_text(wanted)
    return py


def _gcode_lib(text: str) -> str:
    import gcode_lib

    return gcode_lib.to_text(gcode_lib.from_text(text))


def _gcodeparser(text: str) -> str:
    from gcodeparser import parse_gcode_lines

    lines: dict[int, list[str]] = {}
    for item in parse_gcode_lines(text, include_comments=True):
        lines.setdefault(item.line_index, []).append(item.gcode_str)
    return "".join(" ".join(parts) + "\n" for _, parts in sorted(lines.items()))


def _pygcode(text: str) -> str:
    from pygcode import Line

    out = []
    for number, line in enumerate(text.splitlines(), start=1):
        try:
            out.append(str(Line(line)))
        except Exception as error:  # noqa: BLE001 - the peer's own exception types vary
            raise RuntimeError(f"line {number}: {type(error).__name__}: {error}") from None
    return "\n".join(out) + "\n"


def _tree_sitter(data: bytes) -> tuple[bytes, bool]:
    """Parse with the C parser, re-emit leaves and gaps; also say whether the tree has errors."""
    import tree_sitter_gcode
    from tree_sitter import Language, Parser

    tree = Parser(Language(tree_sitter_gcode.language())).parse(data)
    out: list[bytes] = []
    pos = 0
    cursor = tree.walk()
    while True:
        if cursor.goto_first_child():
            continue
        node = cursor.node
        start, end = node.start_byte, node.end_byte
        if start > pos:
            out.append(data[pos:start])
        if end > max(pos, start):
            out.append(data[max(pos, start):end])
            pos = end
        if cursor.goto_next_sibling():
            continue
        while not cursor.goto_next_sibling():
            if not cursor.goto_parent():
                out.append(data[pos:])
                return b"".join(out), tree.root_node.has_error


_TEXT_PEERS: dict[str, Callable[[str], str]] = {
    "gcode-lib": _gcode_lib, "gcodeparser": _gcodeparser, "pygcode": _pygcode,
}


def round_trip(peer: str, src: Path, dst: Path) -> dict[str, object]:
    """Parse and re-emit one file through ``peer``; the result, with the time in seconds."""
    data = src.read_bytes()
    start = time.perf_counter()
    soft = False
    try:
        if peer == "tree-sitter-gcode":
            out, soft = _tree_sitter(data)
        else:
            out = _TEXT_PEERS[peer](data.decode("latin-1")).encode("latin-1", errors="replace")
    except Exception as error:  # noqa: BLE001 - report any peer failure as a value
        return {"file": str(src), "status": "error", "seconds": time.perf_counter() - start,
                "message": f"{type(error).__name__}: {str(error)[:200]}", "identical": False}
    seconds = time.perf_counter() - start
    dst.write_bytes(out)
    return {"file": str(src), "status": "ok*" if soft else "ok", "seconds": seconds,
            "message": "tree has ERROR/MISSING nodes" if soft else "", "identical": out == data}


def main(argv: list[str]) -> int:
    """``PEER IN OUT [IN OUT ...]``: one JSON line per file."""
    if len(argv) < 3 or len(argv) % 2 == 0 or argv[0] not in PEERS:
        print(f"usage: peers.py {{{','.join(PEERS)}}} IN OUT [IN OUT ...]", file=sys.stderr)
        return 2
    peer = argv[0]
    __import__(_MODULES[peer])  # import once, outside the timed region
    for src, dst in zip(argv[1::2], argv[2::2]):
        print(json.dumps(round_trip(peer, Path(src), Path(dst))), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
