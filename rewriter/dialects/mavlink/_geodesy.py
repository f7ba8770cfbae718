"""Mission positions to the site's local tangent plane (ENU, metres) and back.

Global frames are latitude and longitude on WGS-84 with an altitude; they are
compensated in the east-north-up plane about the signature's ``[site]``
origin, with pymap3d (``geodetic2enu`` / ``enu2geodetic``: through ECEF, exact
on the ellipsoid, no flat-Earth approximation; a round trip is good to well
under a micrometre). Altitudes: a ``MAV_FRAME_GLOBAL`` altitude is above mean
sea level and is used as the height of the point, as the site origin's
``alt`` is; the geoid's separation from the ellipsoid is one constant over a
site, so it cancels. A relative or terrain altitude is taken above the site
origin (home, or the ground, at the origin's height), so ``h = origin.alt +
alt``. Local frames are already metres: ``LOCAL_ENU`` is (east, north, up),
``LOCAL_NED`` (north, east, down), both about the vehicle's local origin,
taken to be the site origin.
"""

from __future__ import annotations

import numpy as np
import pymap3d

from rewriter.dialects.mavlink._definitions import FrameKind
from rewriter.robot.signature._mission import SiteOrigin

__all__ = ["from_enu", "resolution", "to_enu"]

#: WGS-84 semi-major axis and flattening (NIMA TR8350.2), for the size of a written digit.
_A = 6378137.0
_F = 1.0 / 298.257223563


def to_enu(kind: FrameKind, xyz: np.ndarray, site: SiteOrigin | None) -> np.ndarray:
    """Positions (k, 3) as written in their frame -> (k, 3) east, north, up in metres.

    Parameters
    ----------
    kind : FrameKind
        The frame of every row (call once per frame kind).
    xyz : array, shape (k, 3)
        x, y, z as the mission writes them (degrees and metres, or metres).
    site : SiteOrigin or None
        The tangent plane's origin; required for global frames.
    """
    xyz = np.asarray(xyz, dtype=float).reshape(-1, 3)
    if kind is FrameKind.LOCAL_ENU:
        return xyz.copy()
    if kind is FrameKind.LOCAL_NED:
        return np.stack([xyz[:, 1], xyz[:, 0], -xyz[:, 2]], axis=-1)
    height = xyz[:, 2] + _altitude_base(kind, site)
    east, north, up = pymap3d.geodetic2enu(xyz[:, 0], xyz[:, 1], height, site.lat, site.lon, site.alt)
    return np.stack([east, north, up], axis=-1)


def from_enu(kind: FrameKind, enu: np.ndarray, site: SiteOrigin | None) -> np.ndarray:
    """The inverse of :func:`to_enu`: (k, 3) east, north, up -> x, y, z in the frame's own terms."""
    enu = np.asarray(enu, dtype=float).reshape(-1, 3)
    if kind is FrameKind.LOCAL_ENU:
        return enu.copy()
    if kind is FrameKind.LOCAL_NED:
        return np.stack([enu[:, 1], enu[:, 0], -enu[:, 2]], axis=-1)
    lat, lon, height = pymap3d.enu2geodetic(enu[:, 0], enu[:, 1], enu[:, 2], site.lat, site.lon, site.alt)
    return np.stack([lat, lon, height - _altitude_base(kind, site)], axis=-1)


def _altitude_base(kind: FrameKind, site: SiteOrigin) -> float:
    """What a frame's altitude is measured from, as a height: the sea (0), or the site origin."""
    return site.alt if kind is FrameKind.GLOBAL_RELATIVE else 0.0


def resolution(kind: FrameKind, lat: float, decimals: tuple[int, int, int]) -> np.ndarray:
    """The size in metres (east, north, up) of half a unit of the last written digit of x, y, z.

    For a global frame, ``decimals`` of latitude and longitude in degrees
    become metres through the WGS-84 radii of curvature at ``lat`` (meridian
    M, prime vertical N); for local frames the digits are metres already.
    The landing of a rewritten target can be no better than this.
    """
    half = 0.5 * 10.0 ** -np.array(decimals, dtype=float)
    if kind in (FrameKind.LOCAL_ENU, FrameKind.LOCAL_NED):
        return half[[1, 0, 2]] if kind is FrameKind.LOCAL_NED else half
    phi = np.radians(lat)
    e2 = _F * (2.0 - _F)
    w = np.sqrt(1.0 - e2 * np.sin(phi) ** 2)
    meridian, prime = _A * (1.0 - e2) / w**3, _A / w
    per_degree = np.pi / 180.0
    return np.array([half[1] * per_degree * prime * np.cos(phi), half[0] * per_degree * meridian, half[2]])
