"""Review pages for the review tests: generated through the command line, read back with html.parser.

The tests read what the page *says* (its JSON island, its marks, its
summary cells) and compare it with ``rewrite --report`` and the rewritten
output, which are produced separately by the same command line.
"""

from __future__ import annotations

import importlib.util
import json
import re
import sys
from html.parser import HTMLParser
from pathlib import Path

from independent import ROOT

from rewriter.cli import main

EXAMPLES = ROOT / "examples"
SIGNATURES = ROOT / "signatures"
PREXYT = str(SIGNATURES / "prexyt-ets.toml")
GANTRY = str(SIGNATURES / "cartesian-example.toml")

#: A Galil program that cannot be rewritten: an expression as a target (line 5).
FAILING_GALIL = "REM a program with an unresolved target\nDP 0,0,0\nPA 55118,157480,157480;BG ABC\n" \
                "'the B value is an expression\nPA 1000,x*2,3;BG ABC\nEN\n"


def review(program: Path, signature: str, output: Path, *extra: str) -> int:
    return main(["review", str(program), "-s", signature, "-o", str(output), "-q", *extra])


def report(program: Path, signature: str, tmp: Path, *extra: str) -> tuple[dict, str]:
    """``rewrite --report`` for one program: its JSON report entry and the rewritten text."""
    out, json_path = tmp / f"out{program.suffix}", tmp / "report.json"
    assert main(["rewrite", str(program), "-s", signature, "-o", str(out), "--report", str(json_path),
                 "-q", *extra]) == 0
    return json.loads(json_path.read_text())["programs"][0], out.read_bytes().decode("latin-1")


def cam_program(path: Path, lines: int, seed: int = 3) -> Path:
    """A seeded CAM-style G-code program from the benchmarks' generator."""
    spec = importlib.util.spec_from_file_location("bench_generate_review", ROOT / "benchmarks" / "generate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module.write_gcode(path, lines, seed, profile="prexyt", arcs=False)


class PageReader(HTMLParser):
    """The parts of a review page the tests look at."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.island = ""
        self.marks: list[dict] = []  # {"side", "target", "text", "classes"}
        self.cells: dict[str, str] = {}  # text of elements with an id
        self.rows: list[dict] = []  # diff rows: {"kind", "cells": [text, ...]}
        self.svgs = 0
        self.links: list[str] = []
        self._stack: list[tuple[str, dict]] = []
        self._mark_depth: list[dict] = []
        self._in_island = False
        self._id_text: list[tuple[str, int, list[str]]] = []
        self._row: dict | None = None
        self._cell: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        attributes = dict(attrs)
        if tag == "script" and attributes.get("id") == "review-data":
            self._in_island = True
        if tag == "svg":
            self.svgs += 1
        if tag == "a" and "href" in attributes:
            self.links.append(attributes["href"])
        classes = (attributes.get("class") or "").split()
        if tag == "span" and "chg" in classes:
            mark = {"side": "new" if "new" in classes else "old", "target": attributes.get("data-t"),
                    "text": "", "classes": classes, "before": "".join(self._cell or [])}
            self.marks.append(mark)
            self._mark_depth.append(mark)
        elif tag == "span":
            self._mark_depth.append(None)
        if "id" in attributes:
            self._id_text.append((attributes["id"], len(self._stack), []))
        if tag == "tr" and self._in_diff():
            self._row = {"kind": (attributes.get("class") or "").replace("k-", ""), "cells": []}
        if tag == "td" and self._row is not None:
            self._cell = []
        self._stack.append((tag, attributes))

    def _in_diff(self) -> bool:
        return any(tag == "table" and "diff" in (a.get("class") or "") for tag, a in self._stack)

    def handle_endtag(self, tag):
        if tag == "script":
            self._in_island = False
        if tag == "span" and self._mark_depth:
            self._mark_depth.pop()
        if tag == "td" and self._row is not None and self._cell is not None:
            self._row["cells"].append("".join(self._cell))
            self._cell = None
        if tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None
        while self._stack:
            open_tag, _ = self._stack.pop()
            if self._id_text and self._id_text[-1][1] == len(self._stack):
                name, _, text = self._id_text.pop()
                self.cells[name] = "".join(text)
            if open_tag == tag:
                break

    def handle_data(self, data):
        if self._in_island:
            self.island += data
        for mark in self._mark_depth:
            if mark is not None:
                mark["text"] += data
        for _, _, text in self._id_text:
            text.append(data)
        if self._cell is not None:
            self._cell.append(data)


def read_page(path: Path) -> PageReader:
    reader = PageReader()
    reader.feed(path.read_text(encoding="utf-8"))
    reader.close()
    return reader


def island(page: PageReader) -> dict:
    return json.loads(page.island)


NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)")
