"""Review pages in a real browser: headless Chromium renders them, runs their script, and shows the marks.

Chromium comes from the distribution's packages (``apt-get install chromium``;
``.ci/run`` installs it when apt is there). ``REWRITER_CHROMIUM`` names
another binary. Without one, these tests are skipped, saying so.

The page's script sets ``data-ok`` on ``<body>`` when it has run and
``data-error`` when anything threw; ``--dump-dom`` prints the DOM after the
scripts ran, so a page whose script broke, or that never ran it, fails here.
Host resolution is switched off: a page that fetched anything would show it.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import pytest
from review_pages import EXAMPLES, FAILING_GALIL, GANTRY, PREXYT, cam_program, report, review

from rewriter.cli import main

pytest.importorskip("matplotlib", reason="the review extra is not installed: pip install -e '.[review]'")

CHROMIUM = os.environ.get("REWRITER_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no headless Chromium: apt-get install -y chromium (or set REWRITER_CHROMIUM)")

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--host-resolver-rules=MAP * ~NOTFOUND"]


def chromium(page: Path, *args: str, fragment: str = "") -> str:
    """Run headless Chromium on ``page`` with ``args``; its standard output."""
    with tempfile.TemporaryDirectory() as profile:
        done = subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args,
                               page.resolve().as_uri() + fragment],
                              capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def rendered(page: Path, fragment: str = "") -> str:
    dom = chromium(page, "--dump-dom", fragment=fragment)
    body = re.search(r"<body[^>]*>", dom)
    assert body, "no <body> in the rendered DOM"
    assert "data-error" not in body[0], f"the page's script failed: {body[0]}"
    assert 'data-ok="1"' in body[0], f"the page's script did not run: {body[0]}"
    return dom


def screenshot(page: Path, png: Path) -> None:
    chromium(page, f"--screenshot={png}", "--window-size=1400,1000", "--hide-scrollbars")
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000, "the screenshot is blank or missing"


@pytest.fixture(scope="module")
def pages(tmp_path_factory) -> dict[str, Path]:
    """Review pages of the examples, a failed program, a batch and a CAM program."""
    folder = tmp_path_factory.mktemp("pages")
    made = {}
    for name, program, signature in [("pick", EXAMPLES / "prexyt_pick.dmc", PREXYT),
                                     ("arcs", EXAMPLES / "gantry_arcs.ngc", GANTRY)]:
        made[name] = folder / f"{name}.html"
        assert review(program, signature, made[name]) == 0
    bad = folder / "bad.dmc"
    bad.write_text(FAILING_GALIL)
    made["failed"] = folder / "bad.html"
    assert review(bad, PREXYT, made["failed"]) == 123
    batch = folder / "batch"
    batch.mkdir()
    shutil.copy(EXAMPLES / "prexyt_pick.dmc", batch)
    shutil.copy(bad, batch)
    assert main(["review", str(batch), "-s", PREXYT, "-o", str(folder / "batch-pages"), "-q"]) == 123
    made["index"] = folder / "batch-pages" / "index.html"
    made["cam"] = folder / "cam.html"
    assert review(cam_program(folder / "cam.ngc", 6000), PREXYT, made["cam"]) == 0
    return made


@pytest.mark.parametrize("name", ["pick", "arcs", "cam"])
def test_a_review_page_renders_with_its_marks_and_plots(pages, name, tmp_path):
    page = pages[name]
    started = time.monotonic()
    dom = rendered(page)
    seconds = time.monotonic() - started
    marks = int(re.search(r'data-marks="(\d+)"', dom)[1])
    assert marks > 0 and marks == page.read_text(encoding="utf-8").count('class="chg ')
    assert len(re.findall(r'<span class="chg new"', dom)) > 0
    assert dom.count("<svg") == 2 and "landing error per target" in dom and "exaggerated" in dom
    assert seconds < 60, f"the page took {seconds:.1f} s to load and run"
    screenshot(page, tmp_path / f"{name}.png")


def test_the_page_is_self_contained(pages):
    """No script, style, image or link points outside the file (SVG namespaces are names, not fetches)."""
    for page in pages.values():
        text = page.read_text(encoding="utf-8")
        assert not re.search(r"""(?:src|href)\s*=\s*["']?(?:https?:)?//""", text), page
        assert "<link" not in text and "@import" not in text and "url(http" not in text, page


def test_the_panel_shows_the_reports_numbers_for_the_selected_mark(pages, tmp_path):
    expected, _ = report(EXAMPLES / "prexyt_pick.dmc", PREXYT, tmp_path)
    dom = rendered(pages["pick"], "#select-first")
    title = re.search(r'<h3 id="panel-title">target (\d+):(\d+) (\w+)</h3>', dom)
    assert title, "the panel did not open on the first mark"
    target = next(t for t in expected["targets"] if (t["line"], t["column"]) == (int(title[1]), int(title[2])))
    for key in ("error_before", "error_after"):
        shown = float(re.search(rf'data-k="{key}">([^<]+)<', dom)[1])
        assert math.isclose(shown, target[key], rel_tol=1e-3), key
    for i, value in enumerate(target["emitted"]):
        assert float(re.search(rf'data-k="emitted-{i}">([^<]+)<', dom)[1]) == value
    for name, value in target["intended_pose"].items():
        shown = re.search(rf'data-k="pose-{name}">([-\d.e]+) ', dom)[1]
        assert math.isclose(float(shown), value, abs_tol=1e-6)


def test_a_failed_program_and_a_batch_index_render(pages, tmp_path):
    dom = rendered(pages["failed"])
    assert "unresolved target" in dom and 'id="L5"' in dom
    index = rendered(pages["index"])
    assert index.index("bad.dmc.html") < index.index("prexyt_pick.dmc.html")
    screenshot(pages["failed"], tmp_path / "failed.png")
