"""The AUV model: parameters, 6-DOF dynamics (CasADi), actuators, autopilot, simulator.

Depends on nothing else in rksp; ``planner`` and ``service`` build on it.
"""

from dynamics.parameters import ParameterError, VehicleParameters
from dynamics.simulator import ClosedLoopSimulator, Rollout

__all__ = ["ClosedLoopSimulator", "ParameterError", "Rollout", "VehicleParameters"]
