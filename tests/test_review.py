"""``rewriter review`` and ``simulate --plot``: what the page says agrees with ``--report`` and the output.

Every per-target number on the page is compared with the JSON report that
``rewrite --report`` writes for the same program, each marked number with
the values the rewritten program really holds, and the two sides of the
diff with the input and the output files line by line.
"""

from __future__ import annotations

import builtins
import math
import re
import subprocess
import sys

import pytest
from review_pages import (
    EXAMPLES,
    FAILING_GALIL,
    GANTRY,
    NUMBER,
    PREXYT,
    cam_program,
    island,
    read_page,
    report,
    review,
)

from rewriter.cli import main
from rewriter.ir import Dialect
from rewriter.review.lexers import highlight
from rewriter.text.source import LINE_BREAK

pytest.importorskip("matplotlib", reason="the review extra is not installed: pip install -e '.[review]'")

CASES = [(EXAMPLES / "prexyt_pick.dmc", PREXYT), (EXAMPLES / "prexyt_square.ngc", PREXYT),
         (EXAMPLES / "gantry_arcs.ngc", GANTRY), (EXAMPLES / "gantry_slot.dmc", GANTRY)]
IDS = [p.name for p, _ in CASES]


@pytest.fixture(scope="module")
def reviewed(tmp_path_factory):
    """``(report entry, rewritten text, page path)`` per example, each made once for the module."""
    made: dict = {}

    def make(program, signature):
        if program not in made:
            folder = tmp_path_factory.mktemp(program.stem)
            expected, rewritten = report(program, signature, folder)
            page_path = folder / "page.html"
            assert review(program, signature, page_path, "--diff-rows", "100000") == 0
            made[program] = (expected, rewritten, page_path)
        return made[program]
    return make


@pytest.mark.parametrize(("program", "signature"), CASES, ids=IDS)
def test_page_numbers_are_the_json_reports(reviewed, program, signature):
    expected, _, page_path = reviewed(program, signature)
    page = read_page(page_path)
    data = island(page)
    assert data["targets"], "the page carries no target data"
    for key, target in data["targets"].items():
        assert target == expected["targets"][int(key)]
    assert data["units"] == expected["units"] and data["error_unit"] == expected["error_unit"]
    assert int(page.cells["count-targets"]) == len(expected["targets"])
    assert int(page.cells["count-lines-added"].split()[0]) == expected["lines_added"]
    for cell, value in [("worst-before", expected["error_before"]["max"]),
                        ("worst-after", expected["error_after"]["max"]),
                        ("rms-before", expected["error_before"]["rms"]),
                        ("rms-after", expected["error_after"]["rms"])]:
        assert math.isclose(float(page.cells[cell]), value, rel_tol=5e-4, abs_tol=1e-6), cell


@pytest.mark.parametrize(("program", "signature"), CASES, ids=IDS)
def test_each_marked_number_is_a_value_of_its_target(reviewed, program, signature):
    """A mark on the rewritten side holds emitted values of the target it names; as written, original ones.

    Under G91 (``prexyt_square.ngc``) a number is the increment from the previous target; a Galil
    ``VP`` (``gantry_slot.dmc``) is relative to the start of its vector sequence.
    """
    expected, _, page_path = reviewed(program, signature)
    page = read_page(page_path)
    target_marks = [m for m in page.marks if m["target"] is not None]
    axes = set(island(page)["axes"]) - {None}
    assert target_marks, "no marked numbers"
    assert {int(m["target"]) for m in target_marks} == {
        i for i, t in enumerate(expected["targets"]) if t["original"] != t["emitted"]}
    for mark in target_marks:
        index = int(mark["target"])
        side = "emitted" if mark["side"] == "new" else "original"
        values = expected["targets"][index][side]
        for earlier in expected["targets"][:index]:  # G91 from the previous one, Galil VP from the sequence start
            values = values + [a - b for a, b in zip(expected["targets"][index][side], earlier[side])]
        target = expected["targets"][index]
        # A split line's added lines hold the split points, which are not the target's end point.
        if mark["side"] == "new" and target["lines_added"]:
            continue
        if re.search(r"[A-Za-z]", mark["text"]):
            continue  # a whole statement replaced (a Galil CR by VP segments), or words added: below
        if program.suffix != ".dmc" and mark["before"].rstrip()[-1:] not in axes:
            continue  # the number of a centre word (I J K R) or a P count, not an end point
        for number in NUMBER.findall(mark["text"]):
            assert any(math.isclose(float(number), v, abs_tol=1e-6) for v in values), (mark, values)
    assert any("marker" in m["classes"] for m in page.marks)


@pytest.mark.parametrize(("program", "signature"), CASES, ids=IDS)
def test_the_two_sides_are_the_input_and_the_output(reviewed, program, signature):
    """Each row's left cell is its line of the input, its right cell its line of the rewritten file.

    Gaps (unchanged lines collapsed) must account for every line not shown.
    """
    _, rewritten, page_path = reviewed(program, signature)
    rows = read_page(page_path).rows
    original_lines = LINE_BREAK.split(program.read_bytes().decode("latin-1"))
    rewritten_lines = LINE_BREAK.split(rewritten)
    seen_old, seen_new = [], []
    for row in rows:
        if row["kind"] == "gap" and "rewritten lines not shown" in row["cells"][0]:
            continue  # the middle of one line split into many
        if row["kind"] == "gap":
            first, last = map(int, re.search(r"lines (\d+)–(\d+)", row["cells"][0]).groups())
            seen_old += range(first, last + 1)
            continue
        if row["kind"].startswith("ann") or len(row["cells"]) != 4:
            continue
        old_number, old_text, new_number, new_text = row["cells"]
        if old_number:
            assert original_lines[int(old_number) - 1] == old_text
            seen_old.append(int(old_number))
        if new_number:
            assert rewritten_lines[int(new_number) - 1] == new_text
            seen_new.append(int(new_number))
    assert seen_old == list(range(1, len(seen_old) + 1)) and len(seen_old) >= len(original_lines) - 1
    assert seen_new == sorted(seen_new) and len(set(seen_new)) == len(seen_new)


def test_a_failed_program_gets_a_page_with_its_errors_at_their_lines(tmp_path, capsys):
    program = tmp_path / "bad.dmc"
    program.write_text(FAILING_GALIL)
    page_path = tmp_path / "bad.html"
    assert review(program, PREXYT, page_path) == 123
    page = read_page(page_path)
    annotations = [r for r in page.rows if r["kind"].startswith("ann")]
    assert len(annotations) == 1 and "unresolved target" in annotations[0]["cells"][1]
    line_of_error = page.rows[page.rows.index(annotations[0]) - 1]
    assert line_of_error["cells"][0] == "5" and "x*2" in line_of_error["cells"][1]
    assert "#L5" in page.links
    assert "5:1" in capsys.readouterr().err


def test_a_batch_index_lists_failures_first(tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "a_good.dmc").write_bytes((EXAMPLES / "prexyt_pick.dmc").read_bytes())
    (folder / "z_bad.dmc").write_text(FAILING_GALIL)
    out = tmp_path / "pages"
    assert main(["review", str(folder), "-s", PREXYT, "-o", str(out), "-q"]) == 123
    assert sorted(p.name for p in out.iterdir()) == ["a_good.dmc.html", "index.html", "z_bad.dmc.html"]
    index = read_page(out / "index.html")
    assert index.links == ["z_bad.dmc.html", "a_good.dmc.html"]
    assert island(read_page(out / "a_good.dmc.html"))["status"] == "rewritten"


def test_several_programs_need_an_output_folder(tmp_path, capsys):
    assert main(["review", str(EXAMPLES / "prexyt_pick.dmc"), str(EXAMPLES / "prexyt_square.dmc"),
                 "-s", PREXYT]) == 123
    assert "-o DIR" in capsys.readouterr().err


def test_a_large_program_page_is_collapsed_and_says_so(tmp_path):
    program = cam_program(tmp_path / "cam.ngc", 6000)
    page_path = tmp_path / "cam.html"
    expected, _ = report(program, PREXYT, tmp_path)
    assert review(program, PREXYT, page_path, "--diff-rows", "800") == 0
    page = read_page(page_path)
    text = page_path.read_text(encoding="utf-8")
    assert "changed lines are not shown" in text
    gaps = [r for r in page.rows if r["kind"] == "gap"]
    assert gaps and any("changed: not shown" in g["cells"][0] for g in gaps)
    assert len(page.rows) < 1000
    data = island(page)
    assert 0 < len(data["targets"]) < len(expected["targets"]) / 4
    largest = max(range(len(expected["targets"])), key=lambda i: expected["targets"][i]["error_before"])
    assert str(largest) in data["targets"], "the largest correction is on the page"
    assert page.svgs == 2  # both plots, and each says it is decimated
    assert re.search(r"one target in 2 of \d+ drawn", text) and "largest of each bin of" in text
    assert len(text.encode()) < 1_500_000


def test_exaggeration_is_stated_on_the_plot(tmp_path):
    page_path = tmp_path / "page.html"
    review(EXAMPLES / "prexyt_pick.dmc", PREXYT, page_path, "--exaggerate", "50")
    assert "exaggerated ×50" in page_path.read_text(encoding="utf-8")


def test_simulate_plot_writes_png_and_svg(tmp_path, capsys):
    png, svg = tmp_path / "plot.png", tmp_path / "plot.svg"
    assert main(["simulate", str(EXAMPLES / "prexyt_square.ngc"), "-s", PREXYT, "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert main(["simulate", str(EXAMPLES / "gantry_arcs.ngc"), "-s", GANTRY, "--plot", str(svg),
                 "--exaggerate", "100"]) == 0
    text = svg.read_text()
    assert text.lstrip().startswith("<?xml") and "exaggerated ×100" in text and "landing error per target" in text
    assert "end points as written" in capsys.readouterr().out  # the table is still printed


def test_simulate_plot_refuses_other_formats(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["simulate", str(EXAMPLES / "prexyt_square.ngc"), "-s", PREXYT, "--plot", str(tmp_path / "plot.jpg")])
    assert exit_.value.code == 2
    assert ".png or .svg" in capsys.readouterr().err


def test_start_up_does_not_import_the_plotting_libraries():
    code = ("import sys; from rewriter.cli import build_parser; build_parser(); "
            "print(sorted(m for m in ('matplotlib', 'pygments', 'rich') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_a_missing_dependency_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    real_import = builtins.__import__

    def without_matplotlib(name, *args, **kwargs):
        if name == "matplotlib" or name.startswith("matplotlib."):
            raise ImportError("No module named 'matplotlib'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", without_matplotlib)
    assert review(EXAMPLES / "prexyt_pick.dmc", PREXYT, tmp_path / "p.html") == 2
    assert "pip install 'rewriter[review]'" in capsys.readouterr().err
    assert not (tmp_path / "p.html").exists()


@pytest.mark.parametrize("program", sorted(p for p in EXAMPLES.iterdir() if p.is_file()), ids=lambda p: p.name)
def test_highlighting_keeps_every_character(program):
    """Stripping the tags of a highlighted line gives the line back, whatever the lexer made of it."""
    import html

    dialect = Dialect.GALIL if program.suffix == ".dmc" else Dialect.GCODE
    for line in LINE_BREAK.split(program.read_bytes().decode("latin-1")):
        rendered = highlight(line, dialect)
        assert html.unescape(re.sub(r"<[^>]+>", "", rendered)) == line


def test_motions_left_as_written_are_counted_with_their_reason(tmp_path):
    program = tmp_path / "warn.dmc"
    program.write_text("DP 0,0,0\nPA 55118,157480,157480;BG ABC\n#LOOP\nPR 1000,0,0;BG ABC\nJP #LOOP\nEN\n")
    page_path = tmp_path / "warn.html"
    assert review(program, PREXYT, page_path, "--unresolved", "warn") == 0
    page = read_page(page_path)
    text = page_path.read_text(encoding="utf-8")
    assert "1 left as written (--unresolved warn)" in text and "after label #LOOP" in text
    assert "#L4" in page.links  # the warning links to its line, and the line is on the page
    annotation = next(r for r in page.rows if r["kind"].startswith("ann"))
    assert "unresolved target" in annotation["cells"][1]
    assert int(page.cells["count-targets"]) == 1


def test_exaggeration_is_a_round_factor_of_at_least_one():
    import numpy as np

    from rewriter.review.model import Geometry
    from rewriter.review.plots import auto_exaggeration

    def shape(points, errors):
        points, errors = np.array(points, float), np.array(errors, float)
        return Geometry(("x", "y"), ("mm", "mm"), (0, 1), points, errors, errors * 0, np.zeros(len(points), bool))

    # 100 mm of workspace, 1 mm of error: a tenth of the span is 10 mm, ten times the error.
    assert auto_exaggeration(shape([[0, 0], [100, 0]], [[1, 0], [0, 0]])) == 10
    assert auto_exaggeration(shape([[0, 0], [100, 0]], [[0.03, 0], [0, 0]])) == 200  # 333 rounds down to 200
    assert auto_exaggeration(shape([[5, 5]], [[1, 0]])) == 1  # one target: no span to scale by
    assert auto_exaggeration(shape([[0, 0], [1, 0]], [[5, 0], [0, 0]])) == 1  # never shrinks the errors


@pytest.mark.parametrize(("text", "signature", "status"), [
    ("", PREXYT, "unchanged"),
    ((EXAMPLES / "prexyt_pick.dmc").read_text(), str(EXAMPLES.parent / "signatures" / "prexyt-nominal.toml"),
     "unchanged"),
], ids=["empty program", "identity signature"])
def test_a_program_that_does_not_change_gets_a_page(tmp_path, text, signature, status):
    program = tmp_path / "p.dmc"
    program.write_text(text)
    page_path = tmp_path / "p.html"
    assert review(program, signature, page_path) == 0
    page = read_page(page_path)
    assert island(page)["status"] == status
    assert not [m for m in page.marks if m["target"] is not None]


@pytest.mark.parametrize("newline", ["\r\n", "\r"], ids=["CRLF", "CR"])
def test_other_line_breaks_give_the_same_rows(tmp_path, newline):
    """Galil controllers write CR, Windows tools CRLF: the rows hold the lines without their breaks."""
    lf = (EXAMPLES / "prexyt_pick.dmc").read_text()
    program = tmp_path / "pick.dmc"
    program.write_bytes(lf.replace("\n", newline).encode("latin-1"))
    lf_page, other_page = tmp_path / "lf.html", tmp_path / "other.html"
    review(EXAMPLES / "prexyt_pick.dmc", PREXYT, lf_page)
    review(program, PREXYT, other_page)
    assert read_page(other_page).rows == read_page(lf_page).rows
    assert island(read_page(other_page))["targets"] == island(read_page(lf_page))["targets"]


def test_an_output_folder_for_one_program_gets_its_page(tmp_path):
    assert review(EXAMPLES / "prexyt_pick.dmc", PREXYT, tmp_path) == 0
    assert (tmp_path / "prexyt_pick.dmc.review.html").is_file()
