"""Independent judges for rewritten missions: WGS-84 by its formulas, rows read with pymavlink or split().

Nothing here uses ``rewriter.dialects.mavlink``, ``rewriter.robot.kinematics`` or
pymap3d: the geodesy is the textbook geodetic -> ECEF -> ENU rotation
(WGS-84 constants of NIMA TR8350.2), and the vehicle is the gantry of
``tests/independent.py`` (origin + scaled joints along skewed axes).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

A = 6378137.0
F = 1 / 298.257223563
E2 = F * (2 - F)


def ecef(lat: float, lon: float, h: float) -> np.ndarray:
    phi, lam = math.radians(lat), math.radians(lon)
    n = A / math.sqrt(1 - E2 * math.sin(phi) ** 2)
    return np.array([(n + h) * math.cos(phi) * math.cos(lam), (n + h) * math.cos(phi) * math.sin(lam),
                     (n * (1 - E2) + h) * math.sin(phi)])


def enu(lat: float, lon: float, h: float, origin: tuple[float, float, float]) -> np.ndarray:
    """East, north, up (m) of a point about ``origin`` = (lat, lon, h)."""
    lat0, lon0, _ = origin
    d = ecef(lat, lon, h) - ecef(*origin)
    phi, lam = math.radians(lat0), math.radians(lon0)
    east = np.array([-math.sin(lam), math.cos(lam), 0.0])
    north = np.array([-math.sin(phi) * math.cos(lam), -math.sin(phi) * math.sin(lam), math.cos(phi)])
    up = np.array([math.cos(phi) * math.cos(lam), math.cos(phi) * math.sin(lam), math.sin(phi)])
    return np.array([east @ d, north @ d, up @ d])


def metres_per_degree(lat: float) -> tuple[float, float]:
    """(east per degree of longitude, north per degree of latitude) at ``lat``: the WGS-84 radii."""
    phi = math.radians(lat)
    w = math.sqrt(1 - E2 * math.sin(phi) ** 2)
    return math.radians(1) * A / w * math.cos(phi), math.radians(1) * A * (1 - E2) / w**3


def decimals(text: str) -> int:
    return len(text.partition(".")[2])


def signature_text(serial: str, origin: tuple[float, float, float] | None, identified: dict,
                   lead_errors: tuple[float, float, float], travel: float = 5000.0, home: bool = False) -> str:
    """A cartesian site signature in metres, x/y/z = east/north/up (a signature only the tests know)."""
    site = "" if origin is None else f"[site]\norigin = {{ lat = {origin[0]!r}, lon = {origin[1]!r}, alt = {origin[2]!r} }}\n"
    actuators = "".join(
        f"[[actuator]]\njoint = \"{j}\"\naxis = \"{a}\"\nlead = 1.0\ncounts_per_rev = 100000\n"
        f"lead_error = {e!r}\ntravel = [{-travel!r}, {travel!r}]\n"
        for j, a, e in zip("xyz", "ABC", lead_errors))
    return (f'schema = "rewriter-signature/1"\n[robot]\nserial = "{serial}"\nmodel = "cartesian"\n'
            f'length_unit = "m"\nangle_unit = "deg"\n{site}'
            f'[mavlink]\nx = "east"\ny = "north"\nz = "up"\ncompensate_home = {"true" if home else "false"}\n'
            f"[nominal]\nxy = 0.0\nxz = 0.0\nyz = 0.0\norigin = [0.0, 0.0, 0.0]\n"
            f"[identified]\nxy = {identified['xy']!r}\nxz = {identified['xz']!r}\nyz = {identified['yz']!r}\n"
            f"origin = {list(identified['origin'])!r}\n{actuators}")


def landing(signature: Path, command_enu: np.ndarray) -> np.ndarray:
    """Where the identified vehicle is when commanded ``command_enu`` (its controller's model is the identity)."""
    from independent import gantry_landing

    return gantry_landing(tomllib.loads(signature.read_text()), command_enu)
