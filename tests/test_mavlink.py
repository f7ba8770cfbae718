"""Missions end to end: lossless round trips of our fixtures, landings judged independently, bad input.

The fixtures in ``tests/data/mavlink`` hold what the corpus lacks: CRLF with
comments, blank lines, spaces, 7-8 decimals, integer home rows and no final
line break (``crlf_comments.waypoints``), local NED/ENU frames
(``local_ned.mission``) and a ``.plan`` with odd whitespace and CRLF.
Landings are judged with ``mission_judge`` (WGS-84 by its formulas, the
gantry of ``independent.py``), the rewritten rows read back by ``split()``.
"""

from __future__ import annotations

import json
import random
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mission_judge import decimals, enu, landing, metres_per_degree, signature_text
from rewriter.errors import EXIT_INTERNAL, RewriterError, SignatureError
from rewriter.text.files import discover
from rewriter.ir import Dialect
from rewriter.dialects import dialect_for_path, names_a_program, parse_program
from rewriter.pipeline.rewrite import RewriteOptions, rewrite_text
from rewriter.robot.signature import load_signature, parse_signature
from rewriter.text.source import SourceText

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data" / "mavlink"
SURVEY = ROOT / "examples" / "survey.waypoints"
SITE = (47.397742, 8.545594, 488.0)
IDENTIFIED = {"xy": 0.04, "xz": -0.015, "yz": 0.025, "origin": [-0.07, 0.05, -0.06]}
LEADS = (-1.2e-3, 0.8e-3, 1.5e-3)
GLOBAL, RELATIVE = {0, 5}, {3, 6, 10, 11}
LOCATION_COMMANDS = {16, 18, 21, 22, 201}  # those our fixtures use, each with x/y/z a position


def _signature(tmp_path: Path, origin=SITE, home: bool = False) -> Path:
    path = tmp_path / "vehicle.toml"
    # Without a [site] the travel is a machine's (at most 100 m): a local frame over a yard.
    travel = 5000.0 if origin else 90.0
    path.write_text(signature_text("TEST-VEHICLE", origin, IDENTIFIED, LEADS, travel=travel, home=home))
    return path


def _rewrite(path: Path, signature: Path, **options) -> str:
    source = SourceText.from_bytes(path.read_bytes(), str(path))
    result = rewrite_text(source, dialect_for_path(str(path)), load_signature(signature), RewriteOptions(**options))
    return result.text


def _rows(text: str) -> list[tuple[int, list[str]]]:
    """(line, fields) of every item row, read the way pymavlink does: split(), '#' and blank lines skipped."""
    rows = []
    for number, line in enumerate(re.split(r"\r\n|\n", text)[1:], start=2):
        if line.strip() and not line.startswith("#"):
            rows.append((number, line.split()))
    return rows


def _rewriter(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rewriter", *args], capture_output=True, text=True, cwd=cwd)


# --- lossless -----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["crlf_comments.waypoints", "local_ned.mission", "odd_whitespace.plan",
                                  "fence_rally.plan"])
def test_a_fixture_comes_back_byte_for_byte_under_the_site_identity(name: str) -> None:
    path = DATA / name
    identity = ROOT / "signatures" / "site-nominal.toml"
    assert _rewrite(path, identity).encode("latin-1") == path.read_bytes()
    # Without the identity shortcut the numbers go to ENU and back and are spelled again: still no change.
    assert _rewrite(path, identity, identity_shortcut=False).encode("latin-1") == path.read_bytes()


def test_only_the_targets_numbers_change_and_each_keeps_its_decimals(tmp_path: Path) -> None:
    path = DATA / "crlf_comments.waypoints"
    before = path.read_bytes().decode("latin-1")
    after = _rewrite(path, _signature(tmp_path))
    # CRLF, comments, blank lines, spaces and the missing final line break: every separator as it was.
    number = re.compile(r"[+-]?\d+\.?\d*")
    assert number.split(after) == number.split(before)
    assert after.count("\r\n") == before.count("\r\n") and not after.endswith("\n")
    changed = {}
    for (line, old), (_, new) in zip(_rows(before), _rows(after), strict=True):
        assert old[:8] == new[:8] and old[11] == new[11], line  # seq ... param4, autocontinue
        for i in (8, 9, 10):
            assert decimals(old[i]) == decimals(new[i]), (line, old[i], new[i])
        if old != new:
            changed[line] = old[3]
    # The home row (command 0), the takeoff at 0,0, the DO_JUMP in the MISSION frame stay; every
    # waypoint, ROI and landing with a place moves. The loiter of line 9 is written to 1e-4 degrees
    # (11 m) and whole metres: a correction of centimetres rounds to the number as written.
    assert sorted(changed) == [7, 8, 11, 12, 13]


def test_a_plan_changes_only_its_items_positions(tmp_path: Path) -> None:
    path = DATA / "odd_whitespace.plan"
    before = path.read_bytes().decode("latin-1")
    after = _rewrite(path, _signature(tmp_path))
    number = re.compile(r"-?\d+(?:\.\d+)?(?:[eE][+-]?\d+)?")
    assert number.split(after) == number.split(before)  # indentation, CRLF, key order, spaces before ':'
    old, new = json.loads(before), json.loads(after)
    assert new["mission"]["plannedHomePosition"] == old["mission"]["plannedHomePosition"]  # home: as written
    moved = []
    for a, b in zip(old["mission"]["items"], new["mission"]["items"], strict=True):
        assert {k: v for k, v in a.items() if k != "params"} == {k: v for k, v in b.items() if k != "params"}
        assert a["params"][:4] == b["params"][:4]
        moved.append(a["params"][4:] != b["params"][4:])
    assert moved == [False, True, True, False, True]  # takeoff at 0,0 and DO_JUMP stay


# --- landings, judged independently ----------------------------------------------------------------


def _global_landing_errors(path: Path, rewritten: str, signature: Path) -> tuple[np.ndarray, np.ndarray,
                                                                                     np.ndarray]:
    """Per target row: the landing error as written and rewritten (m), and the written digits' half step (m)."""
    before, after, steps = [], [], []
    for (line, old), (_, new) in zip(_rows(path.read_bytes().decode("latin-1")), _rows(rewritten)):
        frame, command = int(old[2]), int(old[3])
        x, y = float(old[8]), float(old[9])
        if frame not in GLOBAL | RELATIVE or command not in LOCATION_COMMANDS or (x, y) == (0, 0) or old[0] == "0":
            continue
        base = 0.0 if frame in GLOBAL else SITE[2]  # a relative altitude is above the site origin

        def place(fields: list[str]) -> np.ndarray:
            return enu(float(fields[8]), float(fields[9]), float(fields[10]) + base, SITE)

        intended = place(old)
        before.append(np.linalg.norm(landing(signature, intended) - intended))
        after.append(np.linalg.norm(landing(signature, place(new)) - intended))
        east, north = metres_per_degree(x)
        steps.append(np.linalg.norm([0.5 * 10.0 ** -decimals(new[9]) * east,
                                     0.5 * 10.0 ** -decimals(new[8]) * north, 0.5 * 10.0 ** -decimals(new[10])]))
    return np.array(before), np.array(after), np.array(steps)


@pytest.mark.parametrize("path", [SURVEY, DATA / "crlf_comments.waypoints"], ids=lambda p: p.name)
def test_a_global_mission_lands_within_its_written_digits(tmp_path: Path, path: Path) -> None:
    signature = _signature(tmp_path)
    before, after, steps = _global_landing_errors(path, _rewrite(path, signature), signature)
    assert len(after) >= 6
    # Half a last digit on each axis, through a map within 0.3% of the identity.
    assert np.all(after <= steps * 1.003 + 1e-9), (after, steps)
    assert np.all(before > 0.05)  # the errors it corrects are centimetres to decimetres


def test_a_local_mission_lands_within_its_written_digits(tmp_path: Path) -> None:
    path = DATA / "local_ned.mission"
    signature = _signature(tmp_path, origin=None)  # local frames need no site
    rewritten = _rewrite(path, signature)
    count = 0
    for (line, old), (_, new) in zip(_rows(path.read_bytes().decode("latin-1")), _rows(rewritten)):
        if old[0] == "0":
            assert old == new  # home
            continue
        values = [np.array([float(f) for f in fields[8:11]]) for fields in (old, new)]
        # NED is (north, east, down); ENU as it is.
        intended, commanded = ([v[1], v[0], -v[2]] if old[2] == "1" else v for v in values)
        error = np.linalg.norm(landing(signature, np.array(commanded)) - np.array(intended))
        step = np.linalg.norm([0.5 * 10.0 ** -decimals(t) for t in new[8:11]])
        assert error <= step * 1.003 + 1e-12, (line, error, step)
        assert np.linalg.norm(landing(signature, np.array(intended)) - np.array(intended)) > 0.05
        count += 1
    assert count == 6


def test_a_plan_lands_within_its_written_digits(tmp_path: Path) -> None:
    signature = _signature(tmp_path)
    path = DATA / "odd_whitespace.plan"
    old = json.loads(path.read_text())["mission"]["items"]
    new = json.loads(_rewrite(path, signature))["mission"]["items"]
    checked = 0
    for a, b in zip(old, new):
        lat, lon, alt = a["params"][4:]
        if a["frame"] != 3 or (lat, lon) == (0, 0):
            continue
        intended = enu(lat, lon, alt + SITE[2], SITE)
        error = np.linalg.norm(landing(signature, enu(*b["params"][4:6], b["params"][6] + SITE[2], SITE)) - intended)
        east, north = metres_per_degree(lat)
        text = re.findall(r"[\d.]+", json.dumps(a["params"][4:]))
        step = np.linalg.norm([0.5 * 10.0 ** -decimals(text[1]) * east, 0.5 * 10.0 ** -decimals(text[0]) * north,
                               0.5 * 10.0 ** -decimals(text[2])])
        assert error <= step * 1.003 + 1e-9
        checked += 1
    assert checked == 3


def test_the_home_row_moves_only_when_the_signature_asks(tmp_path: Path) -> None:
    path = SURVEY
    kept = _rows(_rewrite(path, _signature(tmp_path)))[0][1]
    moved = _rows(_rewrite(path, _signature(tmp_path, home=True)))[0][1]
    original = _rows(path.read_text())[0][1]
    assert kept == original and moved[8:10] != original[8:10]


def test_undo_gives_the_mission_back_within_its_last_digit(tmp_path: Path) -> None:
    signature = _signature(tmp_path)
    rewritten = tmp_path / "survey.waypoints"
    rewritten.write_text(_rewrite(SURVEY, signature), newline="")
    undone = _rewrite(rewritten, signature, undo=True)
    for (_, a), (_, b) in zip(_rows(SURVEY.read_text()), _rows(undone)):
        assert all(abs(float(p) - float(q)) <= 1.01 * 10.0 ** -decimals(p) for p, q in zip(a, b))


# --- the command line -----------------------------------------------------------------------------------


def test_simulate_review_report_and_diff_work_on_a_mission(tmp_path: Path) -> None:
    signature = str(ROOT / "signatures" / "site-example.toml")
    simulated = _rewriter("simulate", str(SURVEY), "-s", signature, "-q")
    assert simulated.returncode == 0, simulated.stderr
    assert "10 targets" in simulated.stdout and "NAV_WAYPOINT" in simulated.stdout
    report = tmp_path / "report.json"
    diff = _rewriter("rewrite", str(SURVEY), "-s", signature, "--diff", "--report", str(report))
    assert diff.returncode == 0, diff.stderr
    assert diff.stdout.count("\n+") >= 10 and "+++ " in diff.stdout
    targets = json.loads(report.read_text())
    assert targets  # per program, per target
    page = tmp_path / "review.html"
    reviewed = _rewriter("review", str(SURVEY), "-s", signature, "-o", str(page))
    assert reviewed.returncode == 0, reviewed.stderr
    assert "NAV_WAYPOINT" in page.read_text() or "survey.waypoints" in page.read_text()


def test_parse_lists_a_missions_targets() -> None:
    program = parse_program(SourceText.from_bytes(SURVEY.read_bytes(), str(SURVEY)), Dialect.MAVLINK)
    assert [t.line for t in program.targets] == [2, *range(5, 15)]  # the home row is a position too
    assert {s.axis for t in program.targets for s in t.slots} == {"lat", "lon", "alt"}
    listed = _rewriter("parse", str(SURVEY))
    assert listed.returncode == 0, listed.stderr
    assert "NAV_WAYPOINT" in listed.stdout


def test_a_txt_is_a_mission_only_by_its_header_and_folders_find_missions(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("not a program\n")
    (tmp_path / "m.txt").write_bytes(SURVEY.read_bytes())
    (tmp_path / "p.plan").write_bytes((DATA / "odd_whitespace.plan").read_bytes())
    assert dialect_for_path(str(tmp_path / "m.txt")) is Dialect.MAVLINK
    with pytest.raises(RewriterError, match="--dialect galil|gcode|mavlink"):
        dialect_for_path(str(tmp_path / "notes.txt"))
    assert sorted(p.name for p, _ in discover([tmp_path], names_a_program)) == ["m.txt", "p.plan"]


BAD = {
    "header": ("QGC WPL 100\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n", "1:1", "QGC WPL 110"),
    "columns": ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n1\t0\t3\t16\t0\t0\t0\t47.39\t8.54\t30\t1\n",
                "3:", "12 columns"),
    "frame": ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n1\t0\t13\t16\t0\t0\t0\t0\t47.39\t8.54\t30\t1\n",
              "3:5", "frame 13"),
    "command": ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n1\t0\t3\t9999\t0\t0\t0\t0\t47.39\t8.54\t3\t1\n",
                "3:7", "command 9999"),
    "travel": ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n1\t0\t3\t16\t0\t0\t0\t0\t47.50\t8.54\t30\t1\n",
               "3:1", "outside its travel"),
    "plan": ('{"fileType": "Plan", "mission": {"items": [\n  {"type": "SimpleItem", "command": 16, "frame": 3,\n'
             '   "params": [0, 0, 0, 0, 47.39, 8.54 30]}]}}\n', "3:39", "not valid JSON"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_a_located_error_and_writes_nothing(tmp_path: Path, case: str) -> None:
    text, where, what = BAD[case]
    program = tmp_path / ("bad.plan" if case == "plan" else "bad.waypoints")
    program.write_text(text)
    out = tmp_path / "out.waypoints"
    done = _rewriter("rewrite", str(program), "-s", str(_signature(tmp_path)), "-o", str(out))
    assert done.returncode == 123, done.stderr
    assert f"{program}:{where}" in done.stderr and what in done.stderr, done.stderr
    assert not out.exists()


def test_a_complex_item_or_a_body_frame_is_an_error_or_with_warn_left_as_written(tmp_path: Path) -> None:
    plan = json.loads((DATA / "odd_whitespace.plan").read_text())
    plan["mission"]["items"].append({"type": "ComplexItem", "complexItemType": "survey", "polygon": [[47.39, 8.54]]})
    path = tmp_path / "complex.plan"
    path.write_text(json.dumps(plan, indent=4))
    signature = str(_signature(tmp_path))
    failed = _rewriter("rewrite", str(path), "-s", signature, "-o", str(tmp_path / "out.plan"))
    assert failed.returncode == 123 and "survey" in failed.stderr and not (tmp_path / "out.plan").exists()
    warned = _rewriter("rewrite", str(path), "-s", signature, "-o", str(tmp_path / "out.plan"), "--unresolved", "warn")
    assert warned.returncode == 0 and "left as written" in warned.stderr
    assert json.loads((tmp_path / "out.plan").read_text())["mission"]["items"][-1] == plan["mission"]["items"][-1]
    body = tmp_path / "body.waypoints"
    body.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n1\t0\t8\t16\t0\t0\t0\t0\t5.0\t2.0\t1\t1\n")
    failed = _rewriter("rewrite", str(body), "-s", signature, "--diff")
    assert failed.returncode == 123 and "MAV_FRAME_BODY_NED" in failed.stderr and f"{body}:3:" in failed.stderr


def test_a_mission_needs_the_signatures_mavlink_and_site_tables(tmp_path: Path) -> None:
    no_site = tmp_path / "no-site.toml"
    no_site.write_text(signature_text("NO-SITE", None, IDENTIFIED, LEADS, travel=90.0))
    done = _rewriter("rewrite", str(SURVEY), "-s", str(no_site), "--diff")
    assert done.returncode == 123 and "[site]" in done.stderr and f"{SURVEY}:5:" in done.stderr
    gantry = _rewriter("rewrite", str(SURVEY), "-s", "signatures/cartesian-example.toml", "--diff")
    assert gantry.returncode == 123 and "[mavlink]" in gantry.stderr


@pytest.mark.parametrize(("change", "key"), [
    (('x = "east"', 'x = "west"'), "mavlink.x"),
    (('y = "north"', 'y = "east"'), "mavlink.y"),
    (('z = "up"\n', ''), "mavlink.z"),
    (("lat = 47.397742", "lat = 91.0"), "site.origin.lat"),
    (("compensate_home = false", "compensate_home = 1"), "mavlink.compensate_home"),
    (("travel = [-5000.0, 5000.0]", "travel = [-5000.0, 500000.0]"), "actuator[0].travel[1]"),
])
def test_a_bad_site_or_mavlink_table_is_refused_naming_the_key(change: tuple[str, str], key: str) -> None:
    text = (ROOT / "signatures" / "site-nominal.toml").read_text().replace(*change, 1)
    with pytest.raises(SignatureError, match=re.escape(key)):
        parse_signature(text, "bad.toml")


def test_mutated_missions_never_meet_an_internal_error(tmp_path: Path) -> None:
    """A seeded fuzz of our missions: a rewrite gives a result or a located error, never a bug."""
    rng = random.Random(16)
    signature = load_signature(ROOT / "signatures" / "site-example.toml")
    seeds = [SURVEY, *sorted(DATA.iterdir())]
    pieces = ["nan", "1e308", "-", ".", "\t", " ", "\r\n", "#", "{", "]", ",", "null", "9" * 30, "0", "QGC", "\"x\""]
    for _ in range(400):
        text = rng.choice(seeds).read_bytes().decode("latin-1")
        for _ in range(rng.randint(1, 3)):
            at = rng.randrange(len(text) + 1)
            cut = rng.randint(0, 3)
            text = text[:at] + rng.choice(pieces) + text[at + cut:]
        path = "mutant.plan" if text.lstrip().startswith("{") else "mutant.waypoints"
        for options in (RewriteOptions(), RewriteOptions(unresolved="warn", report=True)):
            try:
                rewrite_text(SourceText(text, path), Dialect.MAVLINK, signature, options)
            except RewriterError as error:
                assert error.exit_code != EXIT_INTERNAL, str(error)


def test_signature_show_names_the_site_and_the_mavlink_mapping() -> None:
    shown = _rewriter("signature", "show", "signatures/site-example.toml")
    assert shown.returncode == 0, shown.stderr
    assert "x -> east, y -> north, z -> up; home row as written" in shown.stdout
    assert "origin lat 47.397742, lon 8.545594, alt 488 m" in shown.stdout


def test_a_plans_fence_and_rally_points_move_like_waypoints_and_land_within_their_digits(tmp_path: Path) -> None:
    # The vehicle stops where it *believes* the fence is: a fence vertex is compensated like a waypoint.
    signature = _signature(tmp_path)
    path = DATA / "fence_rally.plan"
    before = path.read_text()
    after = _rewrite(path, signature)
    number = re.compile(r"-?\d+(?:\.\d+)?")
    assert number.split(after) == number.split(before)
    old, new = json.loads(before), json.loads(after)
    assert new["geoFence"]["circles"][0]["circle"]["radius"] == 30
    assert new["mission"]["plannedHomePosition"] == old["mission"]["plannedHomePosition"]
    places = [(old["geoFence"]["circles"][0]["circle"]["center"], new["geoFence"]["circles"][0]["circle"]["center"])]
    places += list(zip(old["geoFence"]["polygons"][0]["polygon"], new["geoFence"]["polygons"][0]["polygon"]))
    places += list(zip(old["rallyPoints"]["points"], new["rallyPoints"]["points"]))
    for a, b in places:
        assert a != b
        # No altitude on a fence: on the site origin's level; a rally point's is above home (the origin).
        height = SITE[2] + (a[2] if len(a) == 3 else 0.0)
        intended = enu(a[0], a[1], height, SITE)
        commanded = enu(b[0], b[1], SITE[2] + (b[2] if len(b) == 3 else 0.0), SITE)
        east, north = metres_per_degree(a[0])
        step = np.linalg.norm([0.5e-7 * east, 0.5e-7 * north, 0.005 if len(a) == 3 else 0.0])
        assert np.linalg.norm(landing(signature, commanded)[:2] - intended[:2]) <= step * 1.003 + 1e-9
        if len(a) == 3:
            assert np.linalg.norm(landing(signature, commanded) - intended) <= step * 1.003 + 1e-9


def test_a_corrupted_splice_fails_verification_and_writes_nothing(tmp_path: Path, monkeypatch) -> None:
    import rewriter.dialects.mavlink._rewrite as mission_rewrite

    real = mission_rewrite.apply_edits
    monkeypatch.setattr(mission_rewrite, "apply_edits", lambda text, edits: real(text, list(edits)[:-1]))
    with pytest.raises(RewriterError, match="verification") as failure:
        _rewrite(SURVEY, _signature(tmp_path))
    assert failure.value.exit_code == EXIT_INTERNAL


@pytest.mark.parametrize(("lat", "lon", "float32_north", "float32_east"), [
    (47.397742, 8.545594, 0.424, 0.072),  # the example site
    (-35.3632, 149.1652, 0.423, 1.387),  # the ArduPilot test field (CMAC): longitude above 128 degrees
])
def test_what_the_digits_and_a_float32_resolve_as_the_readme_says(lat: float, lon: float, float32_north: float,
                                                                   float32_east: float) -> None:
    from rewriter.dialects.mavlink._definitions import FrameKind
    from rewriter.dialects.mavlink._geodesy import resolution

    east, north = metres_per_degree(lat)
    # MISSION_ITEM packs x/y as float32: the spacing of the numbers it can hold there, in metres.
    assert abs(float(np.spacing(np.float32(abs(lat)))) * north - float32_north) < 0.001
    assert abs(float(np.spacing(np.float32(abs(lon)))) * east - float32_east) < 0.001
    # Half a unit of the 7th decimal: 5.6 mm north, (3.8 | 4.5) mm east; the module's figure agrees.
    np.testing.assert_allclose(resolution(FrameKind.GLOBAL, lat, (7, 7, 2)), [0.5e-7 * east, 0.5e-7 * north, 0.005],
                               rtol=1e-9)


def test_a_two_axis_model_moves_latitude_and_longitude_and_leaves_the_altitudes(tmp_path: Path) -> None:
    path = tmp_path / "rover.toml"
    path.write_text(
        'schema = "rewriter-signature/1"\n[robot]\nserial = "ROVER"\nmodel = "cartesian"\nlength_unit = "m"\n'
        f'angle_unit = "deg"\n[site]\norigin = {{ lat = {SITE[0]}, lon = {SITE[1]}, alt = {SITE[2]} }}\n'
        '[mavlink]\nx = "east"\ny = "north"\n[nominal]\norigin = [0.0, 0.0]\n'
        '[identified]\nxy = 0.03\norigin = [0.04, -0.02]\n'
        '[[actuator]]\njoint = "x"\naxis = "A"\nlead = 1.0\ncounts_per_rev = 100000\nlead_error = 2e-3\n'
        'travel = [-3000.0, 3000.0]\n'
        '[[actuator]]\njoint = "y"\naxis = "B"\nlead = 1.0\ncounts_per_rev = 100000\nlead_error = -1e-3\n'
        'travel = [-3000.0, 3000.0]\n')
    rewritten = _rewrite(SURVEY, path)
    xy = np.radians(0.03)
    axes = np.array([[1.0, 0.0], [-np.sin(xy), np.cos(xy)]])  # X along east, Y at 90° + xy from it
    checked = 0
    for (_, old), (_, new) in zip(_rows(SURVEY.read_text()), _rows(rewritten)):
        assert old[10] == new[10]  # the altitude is not the rover's
        if old[3] != "16" or old[0] == "0":
            continue
        intended = enu(float(old[8]), float(old[9]), SITE[2], SITE)[:2]
        commanded = enu(float(new[8]), float(new[9]), SITE[2], SITE)[:2]
        landed = np.array([0.04, -0.02]) + (commanded * np.array([1 + 2e-3, 1 - 1e-3])) @ axes
        east, north = metres_per_degree(float(old[8]))
        assert np.linalg.norm(landed - intended) <= 1.003 * np.hypot(0.5e-7 * east, 0.5e-7 * north) + 1e-9
        checked += 1
    assert checked == 10


def test_a_site_may_be_off_by_metres_where_a_machine_may_not(tmp_path: Path) -> None:
    offset = {**IDENTIFIED, "origin": [1.2, -0.8, 0.5]}  # a GNSS datum offset
    path = tmp_path / "gnss.toml"
    path.write_text(signature_text("GNSS-SITE", SITE, offset, LEADS))
    before, after, steps = _global_landing_errors(SURVEY, _rewrite(SURVEY, path), path)
    assert np.all(before > 1.0) and np.all(after <= steps * 1.003 + 1e-9)
    # A machine (no [mavlink] table: no vehicle) keeps the machine's limit of 0.1 m.
    machine = signature_text("YARD", None, offset, LEADS, travel=90.0).replace(
        '[mavlink]\nx = "east"\ny = "north"\nz = "up"\ncompensate_home = false\n', "")
    with pytest.raises(SignatureError, match="too far from the nominal"):
        parse_signature(machine, "yard.toml")
