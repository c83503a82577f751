"""The Python client of the rksp planner service: HTTP only.

A distribution of its own (``rksp-client``), depending on httpx and pydantic
and on nothing of the planner, so that a vehicle's mission software can talk
to a planner server without installing CasADi, FCL or the vehicle model.
The wire types of the REST API (:mod:`rksp_client.types`, shared with the
server) are here; the typed clients (:class:`PlannerClient`,
:class:`AsyncPlannerClient`) are built on them, and raise the exceptions of
:mod:`rksp_client.errors` (all :class:`RkspError`).
"""

from rksp_client._sse import EventStream
from rksp_client._version import __version__
from rksp_client.arrays import trajectory_arrays
from rksp_client.async_client import AsyncPlannerClient
from rksp_client.client import PlannerClient
from rksp_client.errors import (
    APIConnectionError,
    APIError,
    APIResponseValidationError,
    APITimeoutError,
    InternalServerError,
    InvalidRequest,
    MethodNotAllowed,
    NotFound,
    Overloaded,
    PayloadTooLarge,
    PlanNotReady,
    RkspError,
    Unauthorized,
    VersionConflict,
)
from rksp_client.types import (
    ErrorBody,
    ErrorDetail,
    Plan,
    PlanAccepted,
    PlanOptions,
    PlanRequest,
    ReplanRequest,
    ReplanResponse,
    Sample,
    Scenario,
    VehicleState,
    Waypoint,
)

__all__ = [
    "APIConnectionError", "APIError", "APIResponseValidationError", "APITimeoutError",
    "AsyncPlannerClient", "ErrorBody", "ErrorDetail", "EventStream", "InternalServerError",
    "InvalidRequest", "MethodNotAllowed", "NotFound", "Overloaded", "PayloadTooLarge", "Plan",
    "PlanAccepted", "PlanNotReady", "PlanOptions", "PlanRequest", "PlannerClient",
    "ReplanRequest", "ReplanResponse", "RkspError", "Sample", "Scenario", "Unauthorized",
    "VehicleState", "VersionConflict", "Waypoint", "__version__", "trajectory_arrays",
]
