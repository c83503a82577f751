"""The closed-loop mission simulator: a vehicle flying the planner's plans, sensing
hidden and moving obstacles and asking for re-plans through a planner interface.

Imports ``rksp.planner`` and ``rksp.dynamics``; the service builds on it.
"""
