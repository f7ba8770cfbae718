"""What ``rewriter signature show`` prints of a signature's ``[mavlink]`` and ``[site]`` tables."""

from __future__ import annotations

from rewriter.robot.signature._mission import MissionMapping


def mission_lines(mapping: MissionMapping) -> list[str]:
    """``mavlink x -> east, ...`` and the site origin, one line each."""
    directions = ", ".join(f"{name} -> {direction}" for name, direction in mapping.directions.items())
    home = "compensated" if mapping.compensate_home else "as written"
    lines = [f"mavlink      {directions}; home row {home}"]
    if mapping.site is not None:
        site = mapping.site
        lines.append(f"site         origin lat {site.lat:.9g}, lon {site.lon:.9g}, alt {site.alt:g} m (WGS-84, ENU)")
    return lines
