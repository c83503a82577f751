"""Frames: the planner's NED world and FRD body, ROS's ENU world and FLU body, WGS-84.

Positions.  The planner's world is North-East-Down (x north, y east, z depth,
m).  ROS (REP-103, REP-105) uses East-North-Up: ``(x, y, z)_ENU = (y, x, -z)_NED``;
the map is its own inverse (:func:`ned_to_enu`, :func:`enu_to_ned`).

Attitudes.  The planner's attitude is roll, pitch, yaw (ZYX Euler, rad) of the
forward-right-down body (FRD) in NED: ``R_ned_frd = Rz(yaw) Ry(pitch) Rx(roll)``.
REP-103's body is forward-left-up (FLU), so the pose ROS wants is

    R_enu_flu = T  R_ned_frd  B,   T = [[0, 1, 0], [1, 0, 0], [0, 0, -1]],
                                   B = diag(1, -1, -1)

(``T`` takes NED vectors to ENU, ``B`` FLU vectors to FRD; both are proper
rotations by 180 deg: ``T`` about (1, 1, 0)/sqrt(2), ``B`` about x).  As
quaternions (Hamilton, ``(x, y, z, w)`` as in geometry_msgs):
``q_enu_flu = q_T (x) q_ned_frd (x) q_B`` with ``q_T = (1/sqrt2, 1/sqrt2, 0, 0)``
and ``q_B = (1, 0, 0, 0)``.  In ENU Euler angles this is roll unchanged, pitch
negated (FLU's y points left: nose up is a negative pitch) and yaw
``pi/2 - yaw`` (yaw 0, north, is ENU yaw +90 deg; yaw 90 deg, east, is ENU 0).

Geodesy.  The scenario's NED frame is taken as the local tangent plane at an
origin on the WGS-84 ellipsoid (``h = 0``: the sea surface there): a point is
turned into Earth-centred, Earth-fixed (ECEF) coordinates exactly and from there
into latitude and longitude (:func:`ned_to_geodetic`; :func:`geodetic_to_ned`
the inverse).  A flat "metres per degree" conversion (north over the meridional
radius, east over the prime-vertical radius times the cosine of the latitude)
differs from it by the convergence of meridians and the plane's departure from
the ellipsoid: at 45 deg, 0.16 m east and 0.08 m north for a point 1 km north and
1 km east, growing with the square of the distance (1.4 m and 0.7 m at 3 km).
"""

from __future__ import annotations

import math

Quaternion = tuple[float, float, float, float]   # (x, y, z, w), Hamilton
Vector = tuple[float, float, float]

#: WGS-84 semi-major axis (m) and flattening
WGS84_A, WGS84_F = 6378137.0, 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)          # first eccentricity squared

_HALF = math.sqrt(0.5)
#: NED -> ENU (world) and FLU -> FRD (body) as quaternions
Q_NED_TO_ENU: Quaternion = (_HALF, _HALF, 0.0, 0.0)
Q_FLU_TO_FRD: Quaternion = (1.0, 0.0, 0.0, 0.0)


def ned_to_enu(p: Vector) -> Vector:
    """``(north, east, down)`` (m) as ``(east, north, up)``."""
    return p[1], p[0], -p[2]


def enu_to_ned(p: Vector) -> Vector:
    """``(east, north, up)`` (m) as ``(north, east, down)``."""
    return p[1], p[0], -p[2]


def multiply(a: Quaternion, b: Quaternion) -> Quaternion:
    """The Hamilton product ``a (x) b`` (rotate by ``b``, then by ``a``)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def conjugate(q: Quaternion) -> Quaternion:
    """The inverse rotation of a unit quaternion."""
    return -q[0], -q[1], -q[2], q[3]


def canonical(q: Quaternion) -> Quaternion:
    """``q`` normalised, with ``w >= 0`` (``q`` and ``-q`` are the same rotation)."""
    norm = math.sqrt(sum(c * c for c in q))
    sign = -1.0 if q[3] < 0.0 else 1.0
    x, y, z, w = (sign * c / norm for c in q)
    return x, y, z, w


def euler_zyx_to_quaternion(roll: float, pitch: float, yaw: float) -> Quaternion:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (rad) as a quaternion."""
    cr, sr = math.cos(roll / 2.0), math.sin(roll / 2.0)
    cp, sp = math.cos(pitch / 2.0), math.sin(pitch / 2.0)
    cy, sy = math.cos(yaw / 2.0), math.sin(yaw / 2.0)
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def quaternion_to_euler_zyx(q: Quaternion) -> Vector:
    """Roll, pitch, yaw (rad; pitch within +-pi/2) of the rotation ``q``."""
    x, y, z, w = canonical(q)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def ned_attitude_to_enu(roll: float, pitch: float, yaw: float) -> Quaternion:
    """The ENU/FLU orientation (REP-103) of an FRD body at NED roll, pitch, yaw (rad)."""
    q_ned = euler_zyx_to_quaternion(roll, pitch, yaw)
    return canonical(multiply(multiply(Q_NED_TO_ENU, q_ned), Q_FLU_TO_FRD))


def enu_orientation_to_ned(q: Quaternion) -> Vector:
    """NED roll, pitch, yaw (rad) of an FRD body whose ENU/FLU orientation is ``q``."""
    q_ned = multiply(multiply(conjugate(Q_NED_TO_ENU), q), conjugate(Q_FLU_TO_FRD))
    return quaternion_to_euler_zyx(q_ned)


def geodetic_to_ecef(lat_deg: float, lon_deg: float, h: float) -> Vector:
    """ECEF (m) of latitude, longitude (deg) and ellipsoidal height ``h`` (m)."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * math.sin(lat) ** 2)
    return ((n + h) * math.cos(lat) * math.cos(lon),
            (n + h) * math.cos(lat) * math.sin(lon),
            (n * (1.0 - WGS84_E2) + h) * math.sin(lat))


def ecef_to_geodetic(x: float, y: float, z: float) -> Vector:
    """Latitude, longitude (deg) and ellipsoidal height (m) of an ECEF point (m); the
    latitude by fixed-point iteration (converged to 1e-14 rad within a few steps)."""
    p = math.hypot(x, y)
    lat = math.atan2(z, p * (1.0 - WGS84_E2))
    for _ in range(20):
        n = WGS84_A / math.sqrt(1.0 - WGS84_E2 * math.sin(lat) ** 2)
        h = p * math.cos(lat) + z * math.sin(lat) - WGS84_A * math.sqrt(
            1.0 - WGS84_E2 * math.sin(lat) ** 2)
        updated = math.atan2(z, p * (1.0 - WGS84_E2 * n / (n + h)))
        done = abs(updated - lat) < 1e-14
        lat = updated
        if done:
            break
    h = p * math.cos(lat) + z * math.sin(lat) - WGS84_A * math.sqrt(
        1.0 - WGS84_E2 * math.sin(lat) ** 2)
    return math.degrees(lat), math.degrees(math.atan2(y, x)), h


def _enu_axes(lat_deg: float, lon_deg: float) -> tuple[Vector, Vector, Vector]:
    """The east, north and up unit vectors (ECEF) of the tangent plane at the origin."""
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    sl, cl, sp, cp = math.sin(lon), math.cos(lon), math.sin(lat), math.cos(lat)
    return (-sl, cl, 0.0), (-sp * cl, -sp * sl, cp), (cp * cl, cp * sl, sp)


def ned_to_geodetic(p: Vector, origin: tuple[float, float]) -> Vector:
    """Latitude, longitude (deg) and ellipsoidal height (m) of the NED point ``p`` (m)
    of the tangent plane at ``origin`` = (lat_deg, lon_deg), height 0."""
    east_axis, north_axis, up_axis = _enu_axes(*origin)
    east, north, up = ned_to_enu(p)
    base = geodetic_to_ecef(origin[0], origin[1], 0.0)
    ecef = [base[i] + east * east_axis[i] + north * north_axis[i] + up * up_axis[i]
            for i in range(3)]
    return ecef_to_geodetic(ecef[0], ecef[1], ecef[2])


def geodetic_to_ned(lat_deg: float, lon_deg: float, h: float,
                    origin: tuple[float, float]) -> Vector:
    """The NED point (m) of the tangent plane at ``origin`` of a geodetic point."""
    east_axis, north_axis, up_axis = _enu_axes(*origin)
    base = geodetic_to_ecef(origin[0], origin[1], 0.0)
    point = geodetic_to_ecef(lat_deg, lon_deg, h)
    d = [point[i] - base[i] for i in range(3)]

    def dot(axis: Vector) -> float:
        return d[0] * axis[0] + d[1] * axis[1] + d[2] * axis[2]

    return enu_to_ned((dot(east_axis), dot(north_axis), dot(up_axis)))
