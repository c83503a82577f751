"""State and control layouts shared by the model, simulator and planner.

Vehicle state (12): ``[x, y, z, phi, theta, psi, u, v, w, p, q, r]`` -
NED position (m, z = depth, positive down), ZYX Euler attitude (rad),
body linear velocity (m/s) and body angular rate (rad/s).

Control (3): ``[rudder, elevator, thrust]`` - fin deflections (rad) and
propeller force (N).
"""

from __future__ import annotations

from typing import Any

STATE_NAMES: tuple[str, ...] = (
    "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r",
)
CONTROL_NAMES: tuple[str, ...] = ("rudder", "elevator", "thrust")

NX = len(STATE_NAMES)
NU = len(CONTROL_NAMES)

# slices into the vehicle state
POSITION = slice(0, 3)
ATTITUDE = slice(3, 6)
VELOCITY = slice(6, 9)
RATES = slice(9, 12)

X, Y, Z, PHI, THETA, PSI, U, V, W, P, Q, R = range(NX)
RUDDER, ELEVATOR, THRUST = range(NU)

#: A CasADi SX or MX expression (CasADi's stubs cannot type SX/MX-generic code).
Expr = Any
