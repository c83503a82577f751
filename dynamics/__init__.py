"""The AUV model: parameters, 6-DOF dynamics (CasADi), actuators, autopilot, simulator.

Depends on nothing else in rksp; ``planner`` and ``service`` build on it.
"""

from rksp.dynamics.parameters import ParameterError, VehicleParameters
from rksp.dynamics.simulator import ClosedLoopSimulator, Rollout

__all__ = ["ClosedLoopSimulator", "ParameterError", "Rollout", "VehicleParameters"]
