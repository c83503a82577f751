"""Closed-loop simulation: autopilot + actuators + 6-DOF model, compiled once.

One control step of length ``dt``: the autopilot computes commands from the
state, the actuators move towards them (:mod:`dynamics.actuators`), and the
vehicle is integrated with RK4 under the resulting deflections and thrust
held constant.  The step is a CasADi SX function; rollouts are its
``mapaccum`` (N steps in one call) and batches are ``map`` of those over
threads, so the planner pays Python overhead once per rollout, not per step.

Closed-loop state layout (19): vehicle state (12), actuator positions (3:
rudder, elevator, thrust) and autopilot integrators (4).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import casadi as ca
import numpy as np

from rksp.dynamics.actuators import actuator_step, trimmed
from rksp.dynamics.autopilot import N_INTEGRATORS, AutopilotGains, autopilot
from rksp.dynamics.compiled import (
    C_BACKEND,
    VM_BACKEND,
    NativeFunction,
    compile_function,
    compile_native,
)
from rksp.dynamics.current import STILL_WATER, CurrentField
from rksp.dynamics.guidance import line_of_sight
from rksp.dynamics.integrator import rk4
from rksp.dynamics.model import auv_ode, water_velocity
from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.state import NU, NX

NS = NX + NU + N_INTEGRATORS
#: what a rollout's 3-vector reference means: autopilot references
#: ``[psi_cmd (rad), z_cmd (m), u_cmd (m/s)]``, or a point ``[x, y, z]`` (m)
#: flown to by line-of-sight guidance (:mod:`dynamics.guidance`)
GUIDANCE_MODES = ("autopilot", "los")
ACTUATORS = slice(NX, NX + NU)


@dataclass(frozen=True)
class Rollout:
    """A simulated trajectory: ``states[k]`` at ``t[k]``; ``controls[k]`` (rudder rad,
    elevator rad, thrust N) is held over ``[t[k], t[k+1])``; ``closed_loop[k]`` is
    the full closed-loop state (19) at ``t[k]``, to continue the simulation from
    any sample."""

    t: np.ndarray
    states: np.ndarray
    controls: np.ndarray
    closed_loop: np.ndarray

    @property
    def final(self) -> np.ndarray:
        """Closed-loop state (19) at the end."""
        return self.closed_loop[-1]


class ClosedLoopSimulator:
    """The vehicle under its autopilot, with step ``dt`` (s) and RK4 ``substeps``.

    Build one per vehicle and reuse it: construction builds (and, with
    ``compiled``, compiles to C: see :mod:`dynamics.compiled`) the step
    function; calls only evaluate it.  ``backend`` says which ran.
    """

    def __init__(self, params: VehicleParameters | None = None,
                 gains: AutopilotGains | None = None, dt: float = 0.1,
                 substeps: int = 1, compiled: bool = True,
                 guidance: str = "autopilot", current: CurrentField = STILL_WATER) -> None:
        if dt <= 0.0:
            raise ValueError("dt must be positive")
        if guidance not in GUIDANCE_MODES:
            raise ValueError(f"guidance must be one of {GUIDANCE_MODES}")
        self.params = params or VehicleParameters.default()
        self.gains = gains or AutopilotGains()
        self.dt = dt
        self.substeps = substeps
        self.guidance = guidance
        self.current = current
        symbolic = closed_loop_step(self.params, self.gains, dt, substeps, guidance, current)
        self.step, self.backend = compile_function(symbolic) if compiled else (symbolic,
                                                                                VM_BACKEND)
        self.vehicle_step = _vehicle_step(self.params, dt, substeps, current)
        self._rollouts: dict[tuple[int, int], ca.Function] = {}
        self._open_loops: dict[int, ca.Function] = {}
        self._native: dict[int, NativeFunction | None] = {}
        self._symbolic = symbolic

    def initial_state(self, x: np.ndarray) -> np.ndarray:
        """Closed-loop state for vehicle state ``x``: fins centred, thrust trimmed
        for its surge speed through the water, integrators empty."""
        s = np.zeros(NS)
        s[:NX] = x
        s[NX:NX + 3] = trimmed(self.params, x, self.current)
        return s

    def _rollout_function(self, n_steps: int, batch: int) -> ca.Function:
        key = (n_steps, batch)
        if key not in self._rollouts:
            roll = self.step.mapaccum("rollout", n_steps)
            self._rollouts[key] = roll if batch == 1 else roll.map(batch, "thread", 2)
        return self._rollouts[key]

    def rollout(self, s0: np.ndarray, reference: np.ndarray, n_steps: int) -> Rollout:
        """Fly ``n_steps`` control steps from closed-loop state ``s0``.

        ``reference`` is ``[psi_cmd (rad), z_cmd (m), u_cmd (m/s)]``, either one
        row held for the whole rollout or one row per step, shape (n_steps, 3).
        """
        refs = _reference_matrix(reference, n_steps)
        native = self._native_rollout(n_steps)
        if native is not None:
            s_next, applied = native(s0, refs.T)
        else:
            s_dm, applied_dm = self._rollout_function(n_steps, 1)(s0, refs.T)
            s_next, applied = s_dm.full(), applied_dm.full()
        closed_loop = np.vstack([np.asarray(s0, dtype=float), s_next.T])
        t = self.dt * np.arange(n_steps + 1)
        return Rollout(t, closed_loop[:, :NX], applied.T, closed_loop)

    def _native_rollout(self, n_steps: int) -> NativeFunction | None:
        """A ctypes-called C rollout of ``n_steps`` (compiled backend only)."""
        if self.backend != C_BACKEND:
            return None
        if n_steps not in self._native:
            rollout = self._symbolic.mapaccum(f"rollout_{self.guidance}_{n_steps}", n_steps)
            self._native[n_steps] = compile_native(rollout)
        return self._native[n_steps]

    def rollout_batch(self, s0: np.ndarray, reference: np.ndarray,
                      n_steps: int) -> tuple[np.ndarray, np.ndarray]:
        """Fly a batch of rollouts (native C calls when compiled, else CasADi ``map``
        over 2 threads).

        Parameters
        ----------
        s0 : (B, 19) closed-loop start states.
        reference : (B, 3) one held reference per rollout.

        Returns
        -------
        states : (B, n_steps + 1, 12) vehicle states.
        controls : (B, n_steps, 3) applied controls.
        """
        batch = s0.shape[0]
        if self._native_rollout(n_steps) is not None:
            # compiled C: sequential native calls beat CasADi's threaded map with its
            # DM conversions (bench/dynamics.py)
            rolls = [self.rollout(s0[i], reference[i], n_steps) for i in range(batch)]
            return (np.stack([r.states for r in rolls]), np.stack([r.controls for r in rolls]))
        refs = np.repeat(reference, n_steps, axis=0).T  # 3 x (B * n_steps)
        s_next, applied = self._rollout_function(n_steps, batch)(s0.T, refs)
        s_next = s_next.full().T.reshape(batch, n_steps, NS)
        states = np.concatenate([s0[:, None, :NX], s_next[:, :, :NX]], axis=1)
        controls = applied.full().T.reshape(batch, n_steps, NU)
        return states, controls

    def open_loop(self, x0: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """Vehicle states (N+1, 12) under given controls (N, 3), no autopilot."""
        n_steps = controls.shape[0]
        if n_steps not in self._open_loops:
            self._open_loops[n_steps] = self.vehicle_step.mapaccum("open_loop", n_steps)
        xs = self._open_loops[n_steps](x0, controls.T).full().T
        return np.vstack([x0, xs])


def _reference_matrix(reference: np.ndarray, n_steps: int) -> np.ndarray:
    ref = np.asarray(reference, dtype=float)
    if ref.shape == (3,):
        return np.tile(ref, (n_steps, 1))
    if ref.shape != (n_steps, 3):
        raise ValueError(f"reference must have shape (3,) or ({n_steps}, 3), got {ref.shape}")
    return ref


@lru_cache(maxsize=16)
def closed_loop_step(p: VehicleParameters, gains: AutopilotGains, dt: float,
                      substeps: int, guidance: str, current: CurrentField) -> ca.Function:
    s = ca.SX.sym("s", NS)
    reference = ca.SX.sym("reference", 3)
    x, actual, integrators = s[:NX], s[NX:NX + NU], s[NX + NU:]
    commanded = line_of_sight(x, reference, p) if guidance == "los" else reference
    # the autopilot's speed loop and sway/heave damping act on the motion through the water
    sensed = ca.vertcat(x[:6], water_velocity(x, current))
    command, integrators_next = autopilot(sensed, integrators, commanded, dt, p, gains)
    applied = actuator_step(actual, command, dt, p)
    x_next = rk4(auv_ode(p, current), x, applied, dt, substeps)
    return ca.Function(f"closed_loop_step_{guidance}", [s, reference],
                       [ca.vertcat(x_next, applied, integrators_next), applied],
                       ["s", "reference"], ["s_next", "applied"])


@lru_cache(maxsize=16)
def _vehicle_step(p: VehicleParameters, dt: float, substeps: int,
                  current: CurrentField) -> ca.Function:
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", NU)
    return ca.Function("vehicle_step", [x, u], [rk4(auv_ode(p, current), x, u, dt, substeps)],
                       ["x", "u"], ["x_next"])
