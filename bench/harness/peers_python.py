"""OMPL's Python bindings (PyPI ``ompl`` 2.0.1): the fallback peer without the C++ driver.

The kinematic problem as the C++ driver sets it up (``bench/peers/src``:
``kinematic.cpp``, ``setup.cpp``, ``world.cpp``, ``main.cpp``; the constants below), the
same termination (first exact solution or the budget), seeding (seed + 1) and output.
The propagator, the validity check and the goal are Python callbacks, so it is several
times slower than the driver.  The bindings construct RRT, KPIECE1 and EST only (SST and
PDST have no constructor there); the closed-loop model needs the driver.
"""

from __future__ import annotations

import math
import time
from importlib import metadata
from typing import Any

import numpy as np

from bench.harness.peers import MODELS, PLANNERS, PeerError, PeerResult
from rksp.planner.core.problem import PlanningProblem

#: the planners OMPL's Python bindings construct
PYTHON_PLANNERS = ("RRT", "KPIECE1", "EST")
STEP = 0.5                       # s per propagation step (and between output samples)
SUBSTEP = 0.25                   # s, the longest RK4 sub-step
MIN_STEPS, MAX_STEPS = 1, 20     # a control's duration, in steps
YAW_WEIGHT = 10.0                # m of distance per rad of yaw and of pitch (R^3: 1)
CELL_SIZES = [20.0, 20.0, 10.0]  # m, the position projection's cells (KPIECE1, EST)
GRID_CELL = 25.0                 # m, the cells of the xy obstacle index
COLUMNS = ("x", "y", "z", "yaw", "pitch")
Pose = tuple[float, float, float, float, float]


def ompl_version() -> str | None:
    """The installed ``ompl`` package's version (``"2.0.1"``), None when not installed."""
    try:
        return metadata.version("ompl")
    except metadata.PackageNotFoundError:
        return None


def python_label() -> str:
    """A record's ``implementation`` for this peer: ``"ompl-python <version>"``."""
    version = ompl_version()
    return "ompl-python" if version is None else f"ompl-python {version}"


def _surface_distance(o: tuple[float, ...], x: float, y: float, z: float) -> float:
    """``world.cpp``'s signed distance (m, negative inside) from the point (m) to the
    surface of ``o``: kind (0 sphere, 1 vertical cylinder, 2 box), centre (m), size (m:
    box edges; cylinder radius, radius, height), radius (m), cos and sin of the yaw."""
    kind, cx, cy, cz, sx, sy, sz, r, c, s = o
    dx, dy, dz = x - cx, y - cy, z - cz
    if kind == 0.0:
        return math.sqrt(dx * dx + dy * dy + dz * dz) - r
    if kind == 1.0:
        radial, axial = math.hypot(dx, dy) - r, abs(dz) - 0.5 * sz
        if radial <= 0.0 and axial <= 0.0:
            return max(radial, axial)
        return math.hypot(max(radial, 0.0), max(axial, 0.0))
    # box: into its frame, rotated by -yaw about the vertical
    d = (abs(c * dx + s * dy) - 0.5 * sx, abs(-s * dx + c * dy) - 0.5 * sy, abs(dz) - 0.5 * sz)
    outside = sum(max(v, 0.0) ** 2 for v in d)
    return math.sqrt(outside) if outside > 0.0 else max(d)


class World:
    """``world.cpp``'s free space of ``problem``: inside the bounds and ``reach`` =
    clearance + ``margin_m`` (m) clear of every known obstacle, the obstacles indexed on
    an xy grid of ``cell_m`` (m) cells."""

    def __init__(self, problem: PlanningProblem, margin_m: float, cell_m: float = GRID_CELL):
        sc = problem.scenario
        self.low, self.high = [float(v) for v in sc.bounds_min], [float(v) for v in sc.bounds_max]
        self.reach, self.cell = float(sc.clearance) + margin_m, cell_m
        self.nx, self.ny = (max(1, math.ceil((self.high[i] - self.low[i]) / cell_m))
                            for i in (0, 1))
        self.buckets: list[list[tuple[float, ...]]] = [[] for _ in range(self.nx * self.ny)]
        for o in sc.obstacles:
            kind, r = {"sphere": 0.0, "cylinder": 1.0}.get(o.type, 2.0), float(o.radius)
            sx, sy, sz = (r, r, float(o.height)) if kind == 1.0 else (float(v) for v in o.size)
            c, s = math.cos(o.yaw), math.sin(o.yaw)
            half = ((0.5 * (abs(c) * sx + abs(s) * sy), 0.5 * (abs(s) * sx + abs(c) * sy))
                    if kind == 2.0 else (r, r))
            cx, cy, cz = (float(v) for v in o.center)
            zlow = cz - (r if kind == 0.0 else 0.5 * sz)
            if 2.0 * cz - zlow < self.low[2] - self.reach or zlow > self.high[2] + self.reach:
                continue
            held = (kind, cx, cy, cz, sx, sy, sz, r, c, s)
            for i in range(self._cell(cx - half[0] - self.reach, 0),
                           self._cell(cx + half[0] + self.reach, 0) + 1):
                for j in range(self._cell(cy - half[1] - self.reach, 1),
                               self._cell(cy + half[1] + self.reach, 1) + 1):
                    self.buckets[i * self.ny + j].append(held)

    def _cell(self, v: float, axis: int) -> int:  # the column (axis 0) or row (1) of v
        return min(max(math.floor((v - self.low[axis]) / self.cell), 0),
                   (self.nx, self.ny)[axis] - 1)

    def free(self, x: float, y: float, z: float) -> bool:
        """Whether the point (x, y, z) (m) is inside the bounds and ``reach`` (m) clear."""
        lo, hi = self.low, self.high
        if not (lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and lo[2] <= z <= hi[2]):
            return False
        bucket = self.buckets[self._cell(x, 0) * self.ny + self._cell(y, 1)]
        return all(_surface_distance(o, x, y, z) >= self.reach for o in bucket)


def propagate(pose: Pose, yaw_rate: float, pitch_rate: float, duration: float, speed: float,
              pitch_max: float) -> Pose:
    """The kinematic model's propagation, as ``kinematic.cpp`` does it.

    Parameters
    ----------
    pose : tuple of float
        x, y, z (m, NED), yaw and pitch (rad) at the start.
    yaw_rate, pitch_rate : float
        The controls (rad/s), held over ``duration`` (s; RK4, sub-steps <= 0.25 s).
    duration, speed, pitch_max : float
        s; the constant surge (m/s); the pitch saturates at +-``pitch_max`` (rad).

    Returns
    -------
    tuple of float
        The pose after ``duration`` (m, rad), the yaw wrapped to [-pi, pi].
    """
    x, y, z, yaw, pitch = pose
    n = max(1, math.ceil(duration / SUBSTEP - 1e-9))
    h = duration / n

    def rate(yaw: float, pitch: float) -> tuple[float, float, float]:
        c = math.cos(pitch)
        return speed * c * math.cos(yaw), speed * c * math.sin(yaw), -speed * math.sin(pitch)

    for _ in range(n):
        k1 = rate(yaw, pitch)
        k2 = k3 = rate(yaw + h / 2 * yaw_rate, pitch + h / 2 * pitch_rate)  # no x, y, z in
        k4 = rate(yaw + h * yaw_rate, pitch + h * pitch_rate)
        x += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        y += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        z += h / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
        yaw += h * yaw_rate
        pitch = min(max(pitch + h * pitch_rate, -pitch_max), pitch_max)
    return x, y, z, math.atan2(math.sin(yaw), math.cos(yaw)), pitch


def _setup(problem: PlanningProblem, world: World) -> tuple[Any, tuple[Any, ...]]:
    """``setup.cpp``'s ``make_setup`` for the kinematic model: the simple setup, and the
    Python objects its callbacks are (to hold until the solve is over)."""
    from ompl import base as ob
    from ompl import control as oc
    from ompl import util as ou

    sc, vehicle = problem.scenario, problem.vehicle
    speed, pitch_max = float(vehicle.cruise_speed), float(vehicle.pitch_cmd_max)
    position, pitch, bounds = (ob.RealVectorStateSpace(3), ob.RealVectorStateSpace(1),
                               ob.RealVectorBounds(3))
    bounds.low, bounds.high = list(map(float, sc.bounds_min)), list(map(float, sc.bounds_max))
    position.setBounds(bounds)
    pitch.setBounds(-pitch_max, pitch_max)
    space = ob.CompoundStateSpace()
    for sub, weight in ((position, 1.0), (ob.SO2StateSpace(), YAW_WEIGHT), (pitch, YAW_WEIGHT)):
        space.addSubspace(sub, weight)
    space.lock()
    space.registerDefaultProjection(ob.SubspaceProjectionEvaluator(
        space, 0, ob.RealVectorIdentityProjectionEvaluator(position, CELL_SIZES)))
    controls, limits = oc.RealVectorControlSpace(space, 2), ob.RealVectorBounds(2)
    rates = [float(vehicle.yaw_rate_max), float(vehicle.pitch_rate_max)]
    limits.low, limits.high = [-v for v in rates], rates
    controls.setBounds(limits)
    setup = oc.SimpleSetup(controls)
    si = setup.getSpaceInformation()

    def valid(state: Any) -> bool:
        p = state[0]
        return abs(state[2][0]) <= pitch_max + 1e-12 and world.free(p[0], p[1], p[2])

    def step(start: Any, control: Any, duration: float, result: Any) -> None:
        p, out = start[0], result[0]
        out[0], out[1], out[2], result[1].value, result[2][0] = propagate(
            (p[0], p[1], p[2], start[1].value, start[2][0]), control[0], control[1],
            duration, speed, pitch_max)

    center, radius = [float(v) for v in sc.goal_position], float(sc.goal_radius)

    class BallGoal(ob.GoalSampleableRegion):
        """The goal ball; a goal sample is a uniform state moved to a point of the ball."""

        def __init__(self) -> None:
            super().__init__(si)
            self.setThreshold(radius)
            self.sampler, self.rng = si.allocStateSampler(), ou.RNG()

        def distanceGoal(self, state: Any) -> float:
            p = state[0]
            return math.dist((p[0], p[1], p[2]), center)

        def sampleGoal(self, state: Any) -> None:
            self.sampler.sampleUniform(state)
            while True:
                offset = [self.rng.uniformReal(-radius, radius) for _ in range(3)]
                if sum(v * v for v in offset) <= radius * radius:
                    break
            p = state[0]
            p[0], p[1], p[2] = (c + v for c, v in zip(center, offset, strict=True))

        def maxSampleCount(self) -> int:
            return 2**32 - 1  # unsigned int's largest, as the driver says

    setup.setStateValidityChecker(valid)
    setup.setStatePropagator(step)
    si.setPropagationStepSize(STEP)
    si.setMinMaxControlDuration(MIN_STEPS, MAX_STEPS)
    start = si.allocState()
    start[0][0], start[0][1], start[0][2] = (float(v) for v in sc.start_position)
    start[1].value, start[2][0] = float(sc.start_yaw), float(sc.start_pitch)
    setup.setStartState(start)  # copied (the wrapper frees ``start``: no freeState)
    goal = BallGoal()
    setup.setGoal(goal)
    return setup, (goal, valid, step)


def run_python_peer(problem: PlanningProblem, planner: str, model: str, budget_s: float,
                    seed: int) -> PeerResult:
    """One planning call of OMPL's ``planner`` through its Python bindings.

    Parameters
    ----------
    problem : PlanningProblem
        The scenario (its known obstacles) and the vehicle's limits.
    planner, model : str
        Of :data:`~bench.harness.peers.PLANNERS` and :data:`~bench.harness.peers.MODELS`.
    budget_s : float
        s; the planner stops there or at its first exact solution.
    seed : int
        OMPL's seed is ``seed + 1`` (OMPL refuses 0).

    Returns
    -------
    PeerResult
        As the C++ driver reports it: solved exactly, the solve's wall time (s), the
        tree's vertices, the distance left to the goal (m) when unsolved, the samples
        x, y, z (m), yaw, pitch (rad) every 0.5 s, and the package's version.

    Raises
    ------
    ValueError
        An unknown planner or model.
    PeerError
        No bindings; a planner they do not construct (SST, PDST); the closed-loop model.
    """
    for what, value, known in (("planner", planner, PLANNERS), ("model", model, MODELS)):
        if value not in known:
            raise ValueError(f"{what}: must be one of {', '.join(known)}, got {value!r}")
    version = ompl_version()
    if version is None:
        raise PeerError("the OMPL peer driver is not built (run bench/peers/build.sh) and"
                        " OMPL's Python bindings are not installed (pip install ompl==2.0.1)")
    if planner not in PYTHON_PLANNERS:
        raise PeerError(f"OMPL's Python bindings (ompl {version}) construct no {planner}"
                        " planner; it needs the C++ driver (bench/peers/build.sh)")
    if model != "kinematic":
        raise PeerError("the closed-loop model needs the C++ driver (bench/peers/build.sh)")
    from ompl import base as ob
    from ompl import control as oc
    from ompl import util as ou

    # OMPL warns that re-seeding once generators exist is not deterministic; all of this
    # run's generators are made after it, so the run is (the tests check it)
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    margin = 0.5 * float(problem.vehicle.cruise_speed) * STEP + 0.01  # m, as main.cpp
    setup, _callbacks = _setup(problem, World(problem, margin))
    si = setup.getSpaceInformation()
    setup.setPlanner(getattr(oc, planner)(si))
    objective = ob.PathLengthOptimizationObjective(si)  # any solution satisfies it
    objective.setCostThreshold(ob.Cost(math.inf))
    setup.setOptimizationObjective(objective)
    setup.setup()
    pdef = setup.getProblemDefinition()
    stop = ob.plannerOrTerminationCondition(ob.timedPlannerTerminationCondition(budget_s),
                                            ob.exactSolnPlannerTerminationCondition(pdef))
    started = time.perf_counter()
    setup.solve(stop)
    seconds = time.perf_counter() - started
    exact, data = pdef.hasExactSolution(), ob.PlannerData(si)
    setup.getPlanner().getPlannerData(data)
    left = pdef.getSolutionDifference() if pdef.hasSolution() else -1.0
    rows: list[list[float]] = []
    if exact:
        dense = oc.PathControl(setup.getSolutionPath())
        dense.interpolate()
        rows = [[s[0][0], s[0][1], s[0][2], s[1].value, s[2][0]]
                for s in map(dense.getState, range(dense.getStateCount()))]
        left = 0.0
    return PeerResult(planner, model, exact, seconds, int(data.numVertices()),
                      None if left < 0.0 else float(left), STEP, COLUMNS,
                      np.asarray(rows, dtype=float).reshape(-1, len(COLUMNS)), version)
