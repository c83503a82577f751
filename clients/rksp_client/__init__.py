"""The Python client of the rksp planner service: HTTP only.

A distribution of its own (``rksp-client``), depending on httpx and pydantic
and on nothing of the planner, so that a vehicle's mission software can talk
to a planner server without installing CasADi, FCL or the vehicle model.
The typed client (``PlannerClient``, ``AsyncPlannerClient``) is built on the
REST API; until then this package holds its version only.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
