"""Trajectories as numpy arrays, for callers that have numpy (the client does not
need it: the models hold plain lists, and numpy is imported only when asked for).
"""

from __future__ import annotations

from collections.abc import Sequence
from types import ModuleType
from typing import TYPE_CHECKING

from rksp_client.types import Plan, ReplanResponse, Sample

if TYPE_CHECKING:
    import numpy as np

#: the three-component fields of a sample, each an (N, 3) array
VECTOR_FIELDS = ("position", "attitude", "velocity", "velocity_water", "rates")
#: the columns of the ``controls`` array
CONTROL_COLUMNS = ("rudder", "elevator", "thrust")


def _numpy() -> ModuleType:
    try:
        import numpy
    except ImportError as err:
        raise ImportError("rksp_client.trajectory_arrays needs numpy, which is not"
                          " installed: pip install numpy") from err
    return numpy


def trajectory_arrays(trajectory: Plan | ReplanResponse | Sequence[Sample]
                      ) -> dict[str, np.ndarray]:
    """The samples of a plan's ``trajectory`` (or a re-plan's ``section``, or a list
    of samples) as float arrays: ``t`` (N,) in s; ``position`` (m, NED),
    ``attitude`` (roll, pitch, yaw, rad), ``velocity`` and ``velocity_water`` (m/s,
    body frame), ``rates`` (rad/s), each (N, 3); ``controls`` (N, 3), the columns
    :data:`CONTROL_COLUMNS` (rad, rad, N).  An ``ImportError`` naming numpy when it
    is not installed."""
    np_ = _numpy()
    if isinstance(trajectory, Plan):
        samples: Sequence[Sample] = trajectory.trajectory
    elif isinstance(trajectory, ReplanResponse):
        samples = trajectory.section
    else:
        samples = trajectory
    arrays: dict[str, np.ndarray] = {
        "t": np_.array([s.t for s in samples], dtype=float).reshape(len(samples))}
    for name in VECTOR_FIELDS:
        arrays[name] = np_.array([getattr(s, name) for s in samples],
                                 dtype=float).reshape(len(samples), 3)
    arrays["controls"] = np_.array(
        [[s.controls.rudder, s.controls.elevator, s.controls.thrust] for s in samples],
        dtype=float).reshape(len(samples), 3)
    return arrays
