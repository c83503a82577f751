"""The marine exports (rksp_client.export): golden files of a small fixed plan, the NED ->
ENU conversions on known poses and round trips, GeoJSON against pyproj, every ExportError.

The plan is a literal fixture, ``golden/small-plan.json`` (17 samples: north, a 90 deg
turn of 31 m radius to the east, slowly descending; steps of 0.1 to 5 s), not a planner
run.  ``RKSP_UPDATE_GOLDEN=1`` rewrites the golden files after a deliberate change.
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pyproj
import pytest
import yaml

from rksp_client import Plan
from rksp_client.export import EXPORT_FORMATS, ExportError, export_plan, frames, plan_data
from rksp_client.export.csv import COLUMNS
from rksp_client.export.moos import moos_behaviors
from rksp_client.export.ros import path_message

GOLDEN = Path(__file__).parent / "golden"
ORIGIN = (43.0, -70.0)          # (lat, lon) deg: the Gulf of Maine
SUFFIX = {"moos": "bhv", "ros-json": "ros.json", "ros-yaml": "ros.yaml", "geojson": "geojson",
          "csv": "csv"}
#: the small plan (the JSON of rksp plan -o), a literal file
SMALL_PLAN: dict[str, Any] = json.loads((GOLDEN / "small-plan.json").read_text(encoding="utf-8"))


def _plan(**changes: Any) -> dict[str, Any]:
    plan = copy.deepcopy(SMALL_PLAN)
    plan.update(changes)
    return plan


# --- golden files -------------------------------------------------------------------------

@pytest.mark.parametrize("fmt", EXPORT_FORMATS)
def test_export_matches_its_golden_file(fmt: str) -> None:
    text = export_plan(SMALL_PLAN, fmt, origin=ORIGIN)
    golden = GOLDEN / f"small-plan.{SUFFIX[fmt]}"
    if os.environ.get("RKSP_UPDATE_GOLDEN") == "1":
        golden.write_text(text, encoding="utf-8")
    assert text == golden.read_text(encoding="utf-8")


def test_typed_plan_exports_as_its_json_does() -> None:
    typed = Plan.model_validate({**_plan(), "plan_id": "p1", "version": 1})
    for fmt in ("csv", "ros-json", "moos"):
        # the typed plan carries no scenario name; otherwise the same text
        expected = export_plan(_plan(scenario=None), fmt)
        assert export_plan(typed, fmt) == expected


# --- MOOS ---------------------------------------------------------------------------------

def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    s = 0.0 if not ab.any() else float(np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + s * ab)))


def test_moos_points_are_east_north_and_follow_the_plan_within_the_tolerance() -> None:
    text = export_plan(SMALL_PLAN, "moos")
    points_line = next(line for line in text.splitlines() if line.strip().startswith("points"))
    points = [tuple(map(float, p.split(","))) for p in points_line.split("=", 1)[1].split(":")]
    depth_of = {}
    for line in text.splitlines():
        cells = line.lstrip("/ ").split()
        if len(cells) == 6 and cells[0].isdigit():
            depth_of[(float(cells[1]), float(cells[2]))] = float(cells[3])
    samples = SMALL_PLAN["trajectory"]
    positions = np.array([s["position"] for s in samples])
    # each point is a sample's (x east, y north) to 1 cm; the last one the plan's end
    for x, y in points:
        assert np.min(np.hypot(positions[:, 1] - x, positions[:, 0] - y)) <= 0.0051
    assert points[-1] == pytest.approx((242.305, 161.0), abs=0.0051)
    assert 2 < len(points) < len(samples)     # the straight legs reduced, the turn kept
    polyline = np.array([positions[0]] + [[y, x, depth_of[(x, y)]] for x, y in points])
    for p in positions:
        assert min(_segment_distance(p, a, b)
                   for a, b in itertools.pairwise(polyline)) <= 1.01
    # one depth behaviour per point, on WPT_INDEX 0 .. n-1, at the point's depth
    assert text.count("Behavior = BHV_ConstantDepth") == len(points)
    for i, (x, y) in enumerate(points):
        assert f"condition = WPT_INDEX = {i}\n" in text
        block = text.split(f"name      = rksp_depth_{i}\n", 1)[1].split("}", 1)[0]
        assert f"depth     = {depth_of[(x, y)]:g}" in block
        assert "duration  = no-time-limit" in block


def test_moos_speed_is_the_median_water_speed_and_origin_is_noted() -> None:
    text = export_plan(SMALL_PLAN, "moos", origin=ORIGIN)
    assert f"speed          = {math.hypot(1.4, 0.05):.3f}" in text
    assert "LatOrigin = 43, LongOrigin = -70" in text
    assert "LatOrigin" not in export_plan(SMALL_PLAN, "moos")


# --- ROS ----------------------------------------------------------------------------------

def test_ros_path_is_enu_with_stamps_and_poses_at_most_a_second_apart() -> None:
    message = json.loads(export_plan(SMALL_PLAN, "ros-json", frame_id="odom"))
    assert message["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": "odom"}
    times = [p["header"]["stamp"]["sec"] + 1e-9 * p["header"]["stamp"]["nanosec"]
             for p in message["poses"]]
    assert times == [0.0, 1.0, 5.0, *map(float, range(10, 65, 5))]   # 0.1-0.3 s dropped
    by_time = {s["t"]: s for s in SMALL_PLAN["trajectory"]}
    for pose, t in zip(message["poses"], times, strict=True):
        north, east, depth = by_time[t]["position"]
        assert pose["header"]["frame_id"] == "odom"
        assert pose["pose"]["position"] == {"x": east, "y": north, "z": -depth}
        q = pose["pose"]["orientation"]
        assert math.isclose(math.sqrt(sum(v * v for v in q.values())), 1.0, rel_tol=1e-8)


def test_ros_yaml_reads_back_as_the_json_message() -> None:
    text = export_plan(SMALL_PLAN, "ros-yaml")
    assert "e-" not in text      # no exponent: PyYAML (ros2 topic pub) would read a string
    assert yaml.safe_load(text) == json.loads(export_plan(SMALL_PLAN, "ros-json"))


def test_ros_stamp_splits_seconds_and_nanoseconds() -> None:
    plan = _plan(trajectory=[SMALL_PLAN["trajectory"][0],
                             {**SMALL_PLAN["trajectory"][1], "t": 1234.5678901}])
    stamps = [p["header"]["stamp"] for p in json.loads(export_plan(plan, "ros-json"))["poses"]]
    assert stamps[-1] == {"sec": 1234, "nanosec": 567890100}


# --- NED -> ENU -----------------------------------------------------------------------------

def _matrix(q: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _ned_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


@pytest.mark.parametrize(("attitude", "forward", "left"), [
    ((0.0, 0.0, 0.0), (0, 1, 0), (-1, 0, 0)),                         # north: ENU yaw +90
    ((0.0, 0.0, math.pi / 2), (1, 0, 0), (0, 1, 0)),                  # east: ENU yaw 0
    ((0.0, 0.0, math.pi), (0, -1, 0), (1, 0, 0)),                     # south: ENU yaw -90
    ((0.0, math.radians(10), 0.0),                                    # nose 10 deg up, north
     (0, math.cos(math.radians(10)), math.sin(math.radians(10))), (-1, 0, 0)),
    ((math.radians(20), 0.0, 0.0),                                    # right wing 20 deg down
     (0, 1, 0), (-math.cos(math.radians(20)), 0, math.sin(math.radians(20)))),
])
def test_known_poses_give_the_enu_flu_axes(attitude: tuple[float, float, float],
                                           forward: tuple[float, ...],
                                           left: tuple[float, ...]) -> None:
    rotation = _matrix(frames.ned_attitude_to_enu(*attitude))
    assert np.allclose(rotation @ [1, 0, 0], forward, atol=1e-12)      # FLU x: the nose
    assert np.allclose(rotation @ [0, 1, 0], left, atol=1e-12)         # FLU y: port
    assert np.allclose(rotation @ [0, 0, 1], np.cross(forward, left), atol=1e-12)


def test_known_yaws_as_enu_quaternions() -> None:
    half = math.sqrt(0.5)
    assert np.allclose(frames.ned_attitude_to_enu(0.0, 0.0, 0.0), (0, 0, half, half))
    assert np.allclose(frames.ned_attitude_to_enu(0.0, 0.0, math.pi / 2), (0, 0, 0, 1))
    roll, pitch, yaw = frames.quaternion_to_euler_zyx(
        frames.ned_attitude_to_enu(0.1, 0.2, 0.3))
    assert np.allclose((roll, pitch, yaw), (0.1, -0.2, math.pi / 2 - 0.3))


def test_enu_orientation_is_t_r_b_and_round_trips() -> None:
    t = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
    b = np.diag([1, -1, -1])
    rng = np.random.default_rng(7)
    for roll, pitch, yaw in rng.uniform([-math.pi, -1.4, -math.pi], [math.pi, 1.4, math.pi],
                                        (200, 3)):
        q = frames.ned_attitude_to_enu(roll, pitch, yaw)
        assert np.allclose(_matrix(q), t @ _ned_matrix(roll, pitch, yaw) @ b, atol=1e-12)
        assert np.allclose(frames.enu_orientation_to_ned(q), (roll, pitch, yaw), atol=1e-9)
    for p in rng.uniform(-1000, 1000, (20, 3)):
        assert frames.enu_to_ned(frames.ned_to_enu(tuple(p))) == tuple(p)


# --- GeoJSON ------------------------------------------------------------------------------

def _topocentric(origin: tuple[float, float]) -> pyproj.Transformer:
    """pyproj's geodetic (lat, lon, h) -> topocentric ENU at ``origin`` (WGS-84)."""
    lat, lon = origin
    return pyproj.Transformer.from_pipeline(
        "+proj=pipeline +step +proj=axisswap +order=2,1 +step +proj=unitconvert +xy_in=deg"
        " +xy_out=rad +step +proj=cart +ellps=WGS84"
        f" +step +proj=topocentric +ellps=WGS84 +lat_0={lat} +lon_0={lon} +h_0=0")


@pytest.mark.parametrize("origin", [ORIGIN, (-33.9, 151.2), (0.0, 0.0), (78.2, 15.6)])
def test_geojson_coordinates_match_pyproj(origin: tuple[float, float]) -> None:
    points = [(0.0, 0.0, 0.0), (1000.0, 0.0, 25.0), (0.0, 1000.0, 0.0),
              (-2500.0, 3000.0, 80.0), (950.0, 950.0, 30.0)]
    plan = _plan(trajectory=[{**SMALL_PLAN["trajectory"][0], "t": float(i), "position": list(p)}
                             for i, p in enumerate(points)])
    feature = json.loads(export_plan(plan, "geojson", origin=origin))
    assert feature["type"] == "Feature" and feature["geometry"]["type"] == "LineString"
    assert "negative below" in feature["properties"]["elevation"]
    reference = _topocentric(origin)
    for (north, east, depth), (lon, lat, elevation) in zip(
            points, feature["geometry"]["coordinates"], strict=True):
        ref_lat, ref_lon, _ = reference.transform(east, north, -depth, direction="INVERSE")
        assert abs(lat - ref_lat) < 2e-8 and abs(lon - ref_lon) < 2e-8   # 1e-8 deg ~ 1 mm
        assert elevation == -depth


def test_tangent_plane_round_trips_and_matches_pyproj_forward() -> None:
    reference = _topocentric(ORIGIN)
    for p in [(1000.0, -700.0, 40.0), (-12_000.0, 8_000.0, 0.0)]:
        lat, lon, h = frames.ned_to_geodetic(p, ORIGIN)
        assert np.allclose(frames.geodetic_to_ned(lat, lon, h, ORIGIN), p, atol=1e-6)
        east, north, up = reference.transform(lat, lon, h)
        assert np.allclose((north, east, -up), p, atol=1e-6)


# --- CSV ----------------------------------------------------------------------------------

def test_csv_has_a_header_with_units_and_every_sample_exactly() -> None:
    rows = list(csv.reader(io.StringIO(export_plan(SMALL_PLAN, "csv"))))
    assert tuple(rows[0]) == COLUMNS and all("_" in c for c in COLUMNS)
    assert len(rows) == 1 + len(SMALL_PLAN["trajectory"])
    for row, s in zip(rows[1:], SMALL_PLAN["trajectory"], strict=True):
        c = s["controls"]
        expected = [s["t"], *s["position"], *s["attitude"], *s["velocity"],
                    *s["velocity_water"], *s["rates"], c["rudder"], c["elevator"], c["thrust"]]
        assert [float(v) for v in row] == expected


# --- errors -------------------------------------------------------------------------------

def _bad_sample(**changes: Any) -> dict[str, Any]:
    samples = copy.deepcopy(SMALL_PLAN["trajectory"])
    samples[3].update(changes)
    return _plan(trajectory=samples)


@pytest.mark.parametrize(("plan", "fmt", "options", "field", "words"), [
    (SMALL_PLAN, "kml", {}, "format", "must be one of moos, ros-json"),
    (SMALL_PLAN, "geojson", {}, "origin", "required"),
    (SMALL_PLAN, "geojson", {"origin": "43,-70"}, "origin", "must be (lat_deg, lon_deg)"),
    (SMALL_PLAN, "geojson", {"origin": (43.0, -70.0, 0.0)}, "origin", "must be (lat_deg"),
    (SMALL_PLAN, "geojson", {"origin": (True, -70.0)}, "origin", "latitude must be a number"),
    (SMALL_PLAN, "geojson", {"origin": (43.0, math.nan)}, "origin", "longitude must be finite"),
    (SMALL_PLAN, "geojson", {"origin": (90.0, 0.0)}, "origin", "within +-89.9 deg"),
    (SMALL_PLAN, "moos", {"origin": (43.0, 200.0)}, "origin", "within +-180 deg"),
    (SMALL_PLAN, "ros-json", {"frame_id": ""}, "frame_id", "non-empty name"),
    (SMALL_PLAN, "ros-yaml", {"frame_id": "my map"}, "frame_id", "without spaces"),
    ({"status": "TIMEOUT"}, "csv", {}, "trajectory", "missing: not a plan"),
    (_plan(trajectory=[]), "csv", {}, "trajectory", "is empty"),
    (_plan(trajectory={"t": 0}), "csv", {}, "trajectory", "must be a list of samples"),
    (_bad_sample(position=[1.0, 2.0]), "csv", {}, "trajectory[3].position", "at least 3"),
    (_bad_sample(position=[1.0, "x", 2.0]), "csv", {}, "trajectory[3].position[1]",
     "valid number"),
    (_bad_sample(attitude=[0.0, math.inf, 0.0]), "csv", {}, "trajectory[3].attitude[1]",
     "finite"),
    (_bad_sample(controls={"rudder": 0.0, "elevator": 0.0}), "csv", {},
     "trajectory[3].controls.thrust", "required"),
    (_bad_sample(t=0.1), "moos", {}, "trajectory[3].t", "must exceed the previous"),
    (_bad_sample(t=None), "moos", {}, "trajectory[3].t", "valid number"),
    ([1, 2, 3], "csv", {}, "plan", "must be a plan object"),
])
def test_bad_input_is_an_export_error_naming_the_field(plan: Any, fmt: str,
                                                       options: dict[str, Any], field: str,
                                                       words: str) -> None:
    with pytest.raises(ExportError) as raised:
        export_plan(plan, fmt, **options)
    assert raised.value.field == field
    assert words in raised.value.message
    assert str(raised.value).startswith(f"{field}: ")
    assert isinstance(raised.value, ValueError)


def test_typed_plan_without_samples_and_bad_options_are_export_errors() -> None:
    empty = Plan.model_validate({**_plan(trajectory=[]), "plan_id": "p1", "version": 1})
    with pytest.raises(ExportError, match=r"^trajectory: is empty"):
        export_plan(empty, "csv")
    data = plan_data(SMALL_PLAN)
    for bad in (0.0, -1.0, math.nan, True, "1"):
        with pytest.raises(ExportError, match=r"^tolerance_m: must be a finite number > 0"):
            moos_behaviors(data, tolerance_m=bad)  # type: ignore[arg-type]
    late = plan_data(_plan(trajectory=[{**s, "t": s["t"] - 1.0}
                                       for s in SMALL_PLAN["trajectory"]]))
    with pytest.raises(ExportError, match=r"^trajectory\[0\].t: must be >= 0 s"):
        path_message(late)


def test_exports_need_neither_numpy_nor_the_planner() -> None:
    code = ("import sys\n"
            "for name in ('numpy', 'casadi', 'rksp'): sys.modules[name] = None\n"
            "import json, rksp_client.export as e\n"
            f"plan = json.loads({json.dumps(json.dumps(SMALL_PLAN))})\n"
            "for fmt in e.EXPORT_FORMATS: e.export_plan(plan, fmt, origin=(43.0, -70.0))\n"
            "print('ok')\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"
