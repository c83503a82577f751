"""The application layer: the ``rksp`` CLI now, the REST service (FastAPI) later.

Imports ``planner`` and ``dynamics``.
"""
