"""The real missions of ``../shared/corpus/mavlink``: byte for byte under an identity, and pymavlink reads
every rewritten mission to the same items apart from the changed coordinates.

The corpus lives outside the repository; these tests skip with a reason when it is absent.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from pymavlink import mavwp

from mission_judge import metres_per_degree, signature_text
from rewriter.ir import Dialect
from rewriter.dialects import dialect_for_path
from rewriter.pipeline.rewrite import rewrite_text
from rewriter.robot.signature import load_signature, parse_signature
from rewriter.text.source import SourceText

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus" / "mavlink"
NO_CORPUS = f"the shared mission corpus is not at {CORPUS}"
FILES = sorted(p for p in CORPUS.iterdir() if p.suffix in (".txt", ".waypoints")) if CORPUS.is_dir() else []
params = pytest.mark.parametrize("path", FILES or [pytest.param(None, marks=pytest.mark.skip(reason=NO_CORPUS))],
                                 ids=lambda p: p.name if p else "absent")
GLOBAL_FRAMES = {0, 3, 5, 6, 10, 11}  # MAV_FRAME_GLOBAL*, as the MAVLink frame list defines them


def test_the_corpus_holds_the_18_missions() -> None:
    if not FILES:
        pytest.skip(NO_CORPUS)
    assert len(FILES) == 18


@params
def test_a_real_mission_comes_back_byte_for_byte_under_the_site_identity(path: Path) -> None:
    assert dialect_for_path(str(path)) is Dialect.MAVLINK  # .txt: by its QGC WPL header
    data = path.read_bytes()
    identity = load_signature(ROOT / "signatures" / "site-nominal.toml")
    result = rewrite_text(SourceText.from_bytes(data, str(path)), Dialect.MAVLINK, identity)
    assert result.text.encode("latin-1") == data
    assert not result.warnings


def _loaded(path: Path) -> list:
    loader = mavwp.MAVWPLoader()
    loader.load(str(path))
    return [loader.wp(i) for i in range(loader.count())]


def _first_place(path: Path) -> tuple[float, float, float]:
    # Not the home row: a real one may be a continent away (copter_terrain_mission: home in Australia,
    # waypoints in Japan; the autopilot replaces it on upload).
    for row, item in enumerate(_loaded(path)):
        if _is_target(item, row) or (row and item.frame in GLOBAL_FRAMES and (item.x, item.y) != (0, 0)):
            return (float(item.x), float(item.y), 0.0)
    raise AssertionError(f"{path} has no global position")


def _is_target(item, row: int) -> bool:
    """The test's own reading: a location command (pymavlink's flag), a global frame, not 0,0, not home."""
    home = row == 0 and item.command in (0, 16)
    return (mavwp.MAVWPLoader().is_location_command(item.command) and item.frame in GLOBAL_FRAMES
            and (item.x, item.y) != (0, 0) and not home)


@params
def test_pymavlink_reads_a_rewritten_real_mission_as_the_same_items_but_the_targets_coordinates(
        path: Path, tmp_path: Path) -> None:
    site = _first_place(path)
    text = signature_text("CORPUS-SITE", site, {"xy": 0.02, "xz": 0.01, "yz": -0.01, "origin": [0.05, -0.03, 0.04]},
                          (1.0e-3, -2.0e-3, 0.5e-3), travel=20000.0)
    signature = parse_signature(text, str(tmp_path / "site.toml"))
    source = SourceText.from_bytes(path.read_bytes(), str(path))
    result = rewrite_text(source, Dialect.MAVLINK, signature)
    out = tmp_path / path.name
    out.write_bytes(result.text.encode("latin-1"))
    before, after = _loaded(path), _loaded(out)
    assert len(before) == len(after)
    moved = 0
    for row, (a, b) in enumerate(zip(before, after)):
        kept = ("seq", "frame", "command", "current", "autocontinue", "param1", "param2", "param3", "param4")
        assert [getattr(a, k) for k in kept] == [getattr(b, k) for k in kept], f"row {row}"
        if not _is_target(a, row):
            assert (a.x, a.y, a.z) == (b.x, b.y, b.z), f"row {row} is not a target and moved"
            continue
        # Millimetres per metre over a site of a kilometre or two: a few metres at most.
        east, north = metres_per_degree(a.x)
        assert abs(a.x - b.x) * north < 5.0 and abs(a.y - b.y) * east < 5.0 and abs(a.z - b.z) < 5.0
        moved += (a.x, a.y) != (b.x, b.y)
    assert moved > 0 or not any(_is_target(a, row) for row, a in enumerate(before))
    # Every byte that is not a number of a target is as it was: the separators, line breaks, comments.
    separators = re.compile(r"[+-]?\d+\.?\d*")
    assert separators.split(result.text) == separators.split(source.text)
    if any(_is_target(a, row) for row, a in enumerate(before)):
        assert result.changed
