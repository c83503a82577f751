"""Front ends: the ``rksp`` CLI, the demo and plots now; the REST service (FastAPI)
with the service issue.

Imports ``rksp.mission``, ``rksp.planner`` and ``rksp.dynamics``.
"""
