"""GeoJSON (RFC 7946): a plan as a Feature with a LineString.

Each sample's NED position is placed on the WGS-84 ellipsoid through the local
tangent plane at ``origin`` (latitude, longitude in deg; the scenario's frame
origin, on the sea surface), as :func:`rksp_client.export.frames.ned_to_geodetic`
documents.  A coordinate is ``[longitude, latitude, elevation]``: degrees with 8
decimals (about 1 mm) and the elevation in metres relative to the sea surface,
negative below it, i.e. ``-depth`` (RFC 7946's third position element is a
height; here it is the depth's, not the ellipsoidal one, and the Feature's
``properties.elevation`` says so).  Every sample is a vertex, and
``properties.times_s`` holds their plan times.
"""

from __future__ import annotations

import json
from typing import Any

from rksp_client.export import frames
from rksp_client.export._geometry import clean
from rksp_client.export._input import PlanData

#: decimals of longitude and latitude (deg; 1e-8 deg is about 1 mm) and of elevation (m)
DEGREE_DIGITS, ELEVATION_DIGITS = 8, 3

ELEVATION_CONVENTION = ("metres relative to the sea surface, negative below it (-depth);"
                        " not an ellipsoidal height")


def coordinates(data: PlanData, origin: tuple[float, float]) -> list[list[float]]:
    """``[lon, lat, -depth]`` of every sample of the plan ``data``."""
    out = []
    for s in data.samples:
        north, east, depth = s.position
        lat, lon, _ = frames.ned_to_geodetic((north, east, depth), origin)
        out.append([clean(lon, DEGREE_DIGITS), clean(lat, DEGREE_DIGITS),
                    clean(-depth, ELEVATION_DIGITS)])
    return out


def feature(data: PlanData, origin: tuple[float, float]) -> dict[str, Any]:
    """The GeoJSON Feature of the plan ``data`` placed at ``origin`` (lat_deg, lon_deg)."""
    return {
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": coordinates(data, origin)},
        "properties": {
            "name": data.name,
            "status": data.status,
            "refinement": data.refinement,
            "origin": {"latitude_deg": origin[0], "longitude_deg": origin[1]},
            "frame": "scenario NED (x north, y east, z depth) as the local tangent plane at"
                     " the origin on the WGS-84 ellipsoid",
            "elevation": ELEVATION_CONVENTION,
            "duration_s": clean(data.duration_s, 3),
            "length_m": clean(data.length_m, 3),
            "times_s": [clean(s.t, 3) for s in data.samples],
        },
    }


def feature_json(data: PlanData, origin: tuple[float, float]) -> str:
    """The Feature as GeoJSON text."""
    return json.dumps(feature(data, origin)) + "\n"
