"""The Python client SDK of the rksp REST API.

Speaks HTTP only: imports none of ``dynamics``, ``planner`` or ``service``.
"""
