"""The ``[site]`` and ``[mavlink]`` tables of a signature: where a mission's robot pose lives on the Earth.

A mission names positions in latitude, longitude and altitude (global
frames) or in metres of a local frame (``LOCAL_NED``, ``LOCAL_ENU``). The
robot model's pose is Cartesian metres: ``[mavlink]`` says which pose
component is east, north or up of the local tangent plane, and ``[site]``
where that plane's origin is (WGS-84 latitude and longitude in degrees, an
altitude in metres)::

    [site]
    origin = { lat = 47.397742, lon = 8.545594, alt = 488.0 }
    [mavlink]
    x = "east"
    y = "north"
    z = "up"
    compensate_home = false     # row 0 (the home row) stays as written unless true
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Protocol

__all__ = ["DIRECTIONS", "MAX_SITE_EXTENT", "MAX_SITE_OFFSET", "MissionMapping", "SiteOrigin", "mission_content", "read_mission_tables"]

#: The local tangent plane's axes a pose component may be.
DIRECTIONS = ("east", "north", "up")
#: The largest site a signature may span (a travel end's distance from the origin): beyond 100 km a
#: tangent plane is no longer a survey site, and a number this large is a typo.
MAX_SITE_EXTENT = 100_000.0
#: How far a site's identified lengths (an origin offset) may be from the nominal: a GNSS datum or antenna
#: offset reaches metres, where a machine's calibration moves millimetres (``LENGTH_SLACK``, 0.1 m).
MAX_SITE_OFFSET = 10.0


@dataclass(frozen=True)
class SiteOrigin:
    """The tangent plane's origin: WGS-84 degrees and an altitude in metres (as the missions' GLOBAL frame)."""

    lat: float
    lon: float
    alt: float


@dataclass(frozen=True)
class MissionMapping:
    """How a mission's positions become the model's pose.

    Attributes
    ----------
    directions : mapping of str to str
        Pose component name to ``east``, ``north`` or ``up``.
    site : SiteOrigin or None
        The ``[site]`` origin; global-frame missions need it.
    compensate_home : bool
        Whether the home row (a mission's first row) is a target.
    """

    directions: Mapping[str, str]
    site: SiteOrigin | None
    compensate_home: bool = False


class _Reader(Protocol):  # what rewriter.robot.signature._schema._Reader offers this module
    def fail(self, key: str, message: str) -> Exception: ...
    def table(self, value: Any, key: str) -> dict[str, Any]: ...
    def known_keys(self, table: Mapping[str, Any], allowed: Any, key: str) -> None: ...
    def required(self, table: Mapping[str, Any], name: str, key: str) -> Any: ...
    def number(self, value: Any, key: str) -> float: ...
    def string(self, value: Any, key: str, choices: Any = None) -> str: ...


def read_mission_tables(reader: _Reader, document: Mapping[str, Any], pose_names: tuple[str, ...],
                        pose_kinds: tuple[str, ...]) -> MissionMapping | None:
    """``[site]`` and ``[mavlink]`` validated, or None when the signature has neither."""
    site = _site(reader, document["site"]) if "site" in document else None
    if "mavlink" not in document:
        if site is not None:
            raise reader.fail("mavlink", "missing: a [site] needs a [mavlink] table saying which pose "
                                         "component is east, north, up (x = \"east\", ...)")
        return None
    table = reader.table(document["mavlink"], "mavlink")
    reader.known_keys(table, (*pose_names, "compensate_home"), "mavlink")
    directions: dict[str, str] = {}
    for name, kind in zip(pose_names, pose_kinds):
        if name not in table:
            raise reader.fail(f"mavlink.{name}", "missing: every pose component must be east, north or up "
                                                 f"(the model's pose is {', '.join(pose_names)})")
        if str(kind) != "prismatic":
            raise reader.fail(f"mavlink.{name}", "is an angle; only lengths can be east, north or up")
        direction = reader.string(table[name], f"mavlink.{name}", DIRECTIONS)
        if direction in directions.values():
            raise reader.fail(f"mavlink.{name}", f"{direction!r} is mapped twice")
        directions[name] = direction
    home = table.get("compensate_home", False)
    if not isinstance(home, bool):
        raise reader.fail("mavlink.compensate_home", "must be true or false")
    return MissionMapping(MappingProxyType(directions), site, home)


def _site(reader: _Reader, value: Any) -> SiteOrigin:
    table = reader.table(value, "site")
    reader.known_keys(table, ("origin",), "site")
    origin = reader.table(reader.required(table, "origin", "site"), "site.origin")
    reader.known_keys(origin, ("lat", "lon", "alt"), "site.origin")
    lat, lon, alt = (reader.number(reader.required(origin, k, "site.origin"), f"site.origin.{k}")
                     for k in ("lat", "lon", "alt"))
    if not -90.0 < lat < 90.0:  # ENU at a pole has no east
        raise reader.fail("site.origin.lat", f"{lat} is not a latitude strictly between -90 and 90 degrees")
    if not -180.0 <= lon <= 360.0:
        raise reader.fail("site.origin.lon", f"{lon} is not a longitude in degrees")
    if not -12_000.0 <= alt <= 100_000.0:
        raise reader.fail("site.origin.alt", f"{alt} m is not an altitude on or above the Earth")
    return SiteOrigin(lat, lon, alt)


def mission_content(mapping: MissionMapping) -> dict[str, Any]:
    """What the signature's hash covers of these tables."""
    site = None if mapping.site is None else {"lat": mapping.site.lat, "lon": mapping.site.lon,
                                              "alt": mapping.site.alt}
    return {"directions": dict(mapping.directions), "site": site, "compensate_home": mapping.compensate_home}
