"""The Python client of the rksp planner service: HTTP only.

A distribution of its own (``rksp-client``), depending on httpx and pydantic
and on nothing of the planner, so that a vehicle's mission software can talk
to a planner server without installing CasADi, FCL or the vehicle model.
The wire types of the REST API (:mod:`rksp_client.types`, shared with the
server) are here; the typed client (``PlannerClient``,
``AsyncPlannerClient``) is built on them.
"""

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

__version__ = "0.1.0"

__all__ = ["ErrorBody", "ErrorDetail", "Plan", "PlanAccepted", "PlanOptions", "PlanRequest",
           "ReplanRequest", "ReplanResponse", "Sample", "Scenario", "VehicleState", "Waypoint",
           "__version__"]
