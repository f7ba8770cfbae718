"""Missions compensated with a measured error map (a ``grid`` signature) only these tests know.

The landing is judged here, not by the rewriter: the rewritten numbers are read back with ``split()``, put
in the site's ENU plane with the textbook WGS-84 formulas of ``tests/mission_judge.py``, and moved by the
tests' own bilinear interpolation of the map (``tests/grid_judge.py``): where the vehicle arrives must be
the intended point, to half a last written digit.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from grid_judge import bilinear, toml_array
from mission_judge import decimals, enu, metres_per_degree

ROOT = Path(__file__).resolve().parents[1]
SURVEY = ROOT / "examples" / "survey.waypoints"
LOCAL = ROOT / "tests" / "data" / "mavlink" / "local_ned.mission"
SITE = (47.397742, 8.545594, 488.0)

# A hidden map over the survey area: a GNSS error field of decimetres that varies across the site.
XS = np.array([-400.0, 0.0, 400.0])
YS = np.array([-300.0, 0.0, 300.0])
EX = np.array([[0.12, -0.05, 0.20], [0.03, 0.08, -0.10], [-0.15, 0.11, 0.04]])
EY = np.array([[-0.07, 0.14, 0.02], [0.09, -0.12, 0.16], [0.05, 0.01, -0.09]])
EZ = np.array([[0.30, -0.20, 0.10], [0.00, 0.25, -0.15], [0.12, -0.08, 0.18]])


#: A local-frame map (a hall with UWB positioning, no [site]): the same errors over a tenth of the extent.
SCALE_LOCAL = 0.1


def _signature(tmp_path: Path, site: bool = True) -> Path:
    actuators = "".join(f'\n[[actuator]]\njoint = "{n}"\naxis = "{n.upper()}"\nlead = 1.0\ncounts_per_rev = 10000\n'
                        f"travel = [-2000.0, 2000.0]\n" for n in "xyz")
    scale = 1.0 if site else SCALE_LOCAL
    site_table = f"[site]\norigin = {{ lat = {SITE[0]}, lon = {SITE[1]}, alt = {SITE[2]} }}\n" if site else ""
    text = (f'schema = "rewriter-signature/1"\n[robot]\nserial = "TEST-SITE-MAP"\nmodel = "grid"\n'
            f'length_unit = "m"\nangle_unit = "deg"\n{site_table}[mavlink]\nx = "east"\ny = "north"\nz = "up"\n'
            f"[nominal]\n[identified.map]\nx = {toml_array(XS * scale)}\ny = {toml_array(YS * scale)}\nex = {toml_array(EX)}\n"
            f"ey = {toml_array(EY)}\nez = {toml_array(EZ)}\n{actuators}")
    path = tmp_path / "site-map.toml"
    path.write_text(text)
    return path


def _reached(command: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """Where the vehicle goes when commanded an ENU point: the command plus the map's error there."""
    x, y = np.array([command[0]]), np.array([command[1]])
    return command + np.array([bilinear(XS * scale, YS * scale, grid, x, y)[0] for grid in (EX, EY, EZ)])


def _rewrite(path: Path, signature: Path, tmp_path: Path) -> str:
    out = tmp_path / f"out{path.suffix}"
    done = subprocess.run([sys.executable, "-m", "rewriter", "rewrite", str(path), "-s", str(signature), "-o",
                           str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return out.read_bytes().decode("latin-1")


def _rows(text: str) -> list[list[str]]:
    return [line.split() for line in text.splitlines()[1:] if line.strip() and not line.startswith("#")]


def test_a_global_survey_lands_on_every_waypoint_through_the_map(tmp_path):
    rewritten = _rewrite(SURVEY, _signature(tmp_path), tmp_path)
    checked = 0
    for old, new in zip(_rows(SURVEY.read_text()), _rows(rewritten), strict=True):
        lat, lon = float(old[8]), float(old[9])
        if old[2] != "3" or old[3] != "16" or (lat, lon) == (0.0, 0.0):
            assert old == new  # home, takeoff, speed change: as written
            continue
        def place(fields: list[str]) -> np.ndarray:  # GLOBAL_RELATIVE_ALT: the altitude is above the site
            return enu(float(fields[8]), float(fields[9]), float(fields[10]) + SITE[2], SITE)

        intended = place(old)
        assert np.linalg.norm(_reached(intended) - intended) > 0.05  # as written it would miss
        east, north = metres_per_degree(lat)
        step = np.linalg.norm([0.5 * 10.0 ** -decimals(new[9]) * east, 0.5 * 10.0 ** -decimals(new[8]) * north,
                               0.5 * 10.0 ** -decimals(new[10])])
        assert np.linalg.norm(_reached(place(new)) - intended) <= step * 1.001 + 1e-9
        checked += 1
    assert checked >= 10


def test_a_local_mission_lands_on_every_waypoint_through_the_map(tmp_path):
    rewritten = _rewrite(LOCAL, _signature(tmp_path, site=False), tmp_path)
    checked = 0
    for old, new in zip(_rows(LOCAL.read_text()), _rows(rewritten), strict=True):
        if old[0] == "0" or old[3] not in ("16",):
            continue
        values = [np.array([float(f) for f in fields[8:11]]) for fields in (old, new)]
        # LOCAL_NED (1) is north, east, down; LOCAL_ENU (4) as it is.
        intended, commanded = ((np.array([v[1], v[0], -v[2]]) if old[2] == "1" else v) for v in values)
        step = np.linalg.norm([0.5 * 10.0 ** -decimals(t) for t in new[8:11]])
        assert np.linalg.norm(_reached(intended, SCALE_LOCAL) - intended) > 0.05  # as written it would miss
        assert np.linalg.norm(_reached(commanded, SCALE_LOCAL) - intended) <= step * 1.001 + 1e-12
        checked += 1
    assert checked == 5
