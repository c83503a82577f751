"""CSV: one row per sample of a plan, in the planner's NED frame, units in the header.

Columns (:data:`COLUMNS`): time; position (north, east, depth); attitude (roll,
pitch, yaw, ZYX Euler); body-frame velocity over ground and through the water;
body rates; the controls held from the sample on (rudder, elevator, thrust).
Numbers are written as Python writes floats (shortest round-trip form), so the
file holds the plan's values exactly.
"""

from __future__ import annotations

import csv
import io

from rksp_client.export._input import PlanData

#: the header: each column's name with its unit
COLUMNS = (
    "t_s",
    "x_north_m", "y_east_m", "z_depth_m",
    "roll_rad", "pitch_rad", "yaw_rad",
    "u_mps", "v_mps", "w_mps",
    "u_water_mps", "v_water_mps", "w_water_mps",
    "p_radps", "q_radps", "r_radps",
    "rudder_rad", "elevator_rad", "thrust_n",
)


def samples_csv(data: PlanData) -> str:
    """The CSV text of the plan ``data``: the header, then one row per sample."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(COLUMNS)
    for s in data.samples:
        c = s.controls
        writer.writerow([repr(s.t), *map(repr, s.position), *map(repr, s.attitude),
                         *map(repr, s.velocity), *map(repr, s.velocity_water),
                         *map(repr, s.rates), repr(c.rudder), repr(c.elevator),
                         repr(c.thrust)])
    return out.getvalue()
