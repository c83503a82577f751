"""The autopilot's detour beside a conflict: tried before the seed's local trees.

Not a method of the seed (:attr:`~rksp.planner.lrk.update.ReplanMethod.AUTOPILOT_DETOUR`).
A lone obstacle dropped on the plan is usually passed by a short sideways jog; a
local tree finds one by search, in tens to hundreds of edges, while the
autopilot flies one in a single simulation.  The section leaves the plan
``DETOUR_RUNUP`` m of path before CP1 (at LS if that is later), bumpless, and
the rate- and pitch-limited line-of-sight autopilot flies it through a route's
waypoints until it is within ``DETOUR_CAPTURE`` m and ``DETOUR_HEADING`` rad of
the plan at the route's end, or in the mission's goal region where the route
ends with the plan (a contact dropped near the goal leaves no plan to return
to) or within ``DETOUR_GOAL_REACH`` m of its end (no room there to turn onto
the plan's heading: on the service bench's pattern, three of four vehicles'
detours circled such an end point and their calls went on to a local tree,
0.4 s instead of 30 ms; a refined plan often ends in a turn at the vehicle's
rate limit onto the goal, 80 m of it on that pattern, and end points on that
arc are missed: at 60 m instead of 40, in process, 122 flights instead of 158
in 48 calls, 51 instead of 89 failed, p95 44 instead of 52 ms; at 80 and 100 m
one call went on to a local tree, 210 ms; ``bench.detour`` p95 25 instead of
41 ms).  Such a route turns into the goal from its last point more than
``GOAL_TURN_IN`` m from the goal's centre (:func:`_into_goal`).  The routes (at
most ``DETOUR_FLIGHTS`` flown):

- the plan's path shifted aside, up or down, shortest first
  (:mod:`rksp.planner.lrk.shift`): where obstacles have piled up beside the
  plan, these follow its bends;
- past one side's chain of detour points
  (:func:`rksp.planner.lrk.conflict.detour_points`), sides shortest first: along
  the plan's path (points every ``DETOUR_SPACING`` m) until ``DETOUR_LEAD`` m
  before CP1, past the chain, then along the plan's path from LG for
  ``DETOUR_ALONG`` m;
- the lattice routes (:mod:`rksp.planner.lrk.lattice`): beside the conflict,
  through a gap; then under or over it, leaving the plan at LS (a descent
  within the pitch limit needs the path's length).

They are flown in this order: the first ``SHIFTS_FIRST`` shifted routes; the
chain routes whose line (from where the detour leaves the plan, through the
chain and back, a point every ``LINE_SPACING`` m) runs into no obstacle; the
other chain routes (a flight cuts the line's corners, and may pass what the
line meets); the other shifted routes; the lattice routes.  On the service
bench's pattern (``run_replan`` in process, open-water seeds 1-4, 8 rounds),
flying the clear chain routes first failed 75 flights in 32 calls (they
often flew into an older sphere), against 17 with the shifted routes first;
``bench.detour`` gave 67 and 70 of 70.  (The line used to be checked from the
chain on only, and as it was: its points tens of metres apart, which a
validity checker takes for a flight's samples with an arc of up to 100 m
between them, so whether a chain counted as clear depended on its points'
spacing; the chain routes it let go first failed 33 flights in those 32
calls.)

A flight counts if it keeps clear of the static obstacles and, at each
sample's time, of the moving ones.  Every state is simulated, so it is
flyable by construction; the replanner joins it to the plan's rest as it
joins a local tree's section, with the same checks.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence

import numpy as np

from rksp.planner.core.deadline import Deadline
from rksp.planner.core.problem import Goal
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import MovingObstacle, first_conflict
from rksp.planner.lrk.conflict import arc_length, shortest_first
from rksp.planner.lrk.lattice import DEPTH, SIDE, lattice_route
from rksp.planner.lrk.sections import SectionBuilder
from rksp.planner.lrk.shift import shifted_routes
from rksp.planner.npo.follow import WaypointFollower

DETOUR_RUNUP = 100.0     # m of path before CP1 where a detour's section begins (LS if later)
DETOUR_SPACING = 20.0    # m between the plan's points a detour flies along before CP1
DETOUR_LEAD = 30.0       # m before CP1 where a detour leaves the plan's path
DETOUR_ALONG = 45.0      # m of the plan's path from LG a detour flies along, to end on it
DETOUR_CAPTURE = 8.0     # m, how near the plan a detour's end must come
DETOUR_HEADING = 0.35    # rad, how near the plan's heading there
DETOUR_STRETCH = 1.6     # a detour may take this many times its route's length
DETOUR_FLIGHTS = 12      # routes flown at most in one call
DETOUR_GOAL_REACH = 60.0  # m of path before the plan's end: a route ending there ends in the goal
GOAL_TURN_IN = 40.0      # m from the goal's centre within which a route into it keeps no point
SHIFTS_FIRST = 3         # shifted routes tried before any chain route
LINE_SPACING = 1.0       # m between the points of a chain route's line when it is checked


def _departure(plan: Trajectory, ls: int, cp1: int) -> tuple[int, np.ndarray]:
    """Where a detour leaves ``plan`` (a sample at or after LS) and the samples of the
    plan's path it flies along before it turns aside."""
    before = arc_length(plan.states[ls:cp1 + 1, :3])
    start = ls + int(np.searchsorted(before, before[-1] - DETOUR_RUNUP))
    run = before[start - ls:] - before[start - ls]          # m of arc from the start
    lead = start + np.searchsorted(run, np.arange(DETOUR_SPACING, run[-1] - DETOUR_LEAD,
                                                  DETOUR_SPACING))
    return start, lead


def _return(plan: Trajectory, lg: int) -> np.ndarray:
    """The samples of the plan's path from LG a detour flies along; the last is its end."""
    along = arc_length(plan.states[lg:, :3])
    marks = lg + np.searchsorted(along, np.linspace(0.0, DETOUR_ALONG, 4))
    return np.minimum(marks, len(plan.t) - 1)


def _dense(points: np.ndarray, spacing: float = LINE_SPACING) -> np.ndarray:
    """The polyline through ``points`` (K, 3) with a point every ``spacing`` m or less: a
    validity checker takes consecutive points for samples of a flight, with an arc
    between them bounded by their distance (a sagitta of 100 m for 40 m of line)."""
    pieces = [np.linspace(a, b, max(2, math.ceil(np.linalg.norm(b - a) / spacing) + 1))[:-1]
              for a, b in itertools.pairwise(points)]
    return np.vstack([*pieces, points[-1:]])


def _into_goal(points: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The waypoints of a route that ends in the goal region, up to the first within
    ``GOAL_TURN_IN`` m of the goal's centre: from there the flight turns straight
    into the goal.  A waypoint nearer the goal than the vehicle's turning circle makes
    the autopilot turn onto it and circle back (on the service bench's pattern, where
    earlier detours had pushed a plan's end to 6 m from the bound, every flight that
    kept the plan's last points ran out of bounds or into an older sphere, and the call
    went on to a local tree: 150 ms instead of 30)."""
    near = np.linalg.norm(points - goal, axis=1) <= GOAL_TURN_IN
    return points[:int(np.argmax(near))] if near.any() else points


def _routes(builder: SectionBuilder, plan: Trajectory, ls: int, start: int, lead: np.ndarray,
            cp1: int, cp2: int, chains: Sequence[np.ndarray], lg: int,
            static: list[Obstacle]) -> Iterator[tuple[np.ndarray, int, int]]:
    """Waypoints, first and end sample of each route a detour may fly, in turn (module
    docstring): the first ``SHIFTS_FIRST`` shifted routes that keep clear
    (:func:`rksp.planner.lrk.shift.shifted_routes`, shortest first, leaving the plan
    as early as LS where their ramps need it); the chain routes whose line runs into
    no obstacle (sides shortest first); the other chain routes; the other shifted
    routes; the lattice routes (:mod:`rksp.planner.lrk.lattice`), beside and then
    (from LS) under or over the conflict."""
    marks = _return(plan, lg)
    end = int(marks[-1])
    vehicle, checker = builder.problem.vehicle, builder.checker(static)
    touching = builder.checker(static, clearance=0.0)
    shifted = ((r.waypoints, r.start, r.end) for r in shifted_routes(
        plan, ls, start, cp1, cp2, checker, vehicle.cruise_speed / vehicle.yaw_rate_max))
    yield from itertools.islice(shifted, SHIFTS_FIRST)
    # the chain routes' lines are checked only once the first shifted routes are flown
    clear: list[tuple[np.ndarray, int, int]] = []
    blocked: list[tuple[np.ndarray, int, int]] = []
    for chain in shortest_first(plan.states[start, :3], chains, plan.states[end, :3]):
        line = _dense(np.vstack([plan.states[[start, *lead], :3], chain,
                                 plan.states[marks, :3]]))
        route = np.vstack([plan.states[lead, :3], chain, plan.states[marks[:-1], :3]])
        (clear if touching.valid_prefix(line) == len(line) else blocked).append(
            (route, start, end))
    yield from clear
    yield from blocked
    yield from shifted
    for first, axis in ((start, SIDE), (ls, DEPTH)):
        lattice = lattice_route(plan, first, cp1, cp2, checker, axis)
        if lattice is not None:
            yield lattice.waypoints, lattice.start, lattice.end


def detours(builder: SectionBuilder, plan: Trajectory, ls: int, cp1: int, cp2: int,
            chains: Sequence[np.ndarray], lg: int, static: list[Obstacle],
            moving: Sequence[MovingObstacle], deadline: Deadline
            ) -> Iterator[tuple[Trajectory, int, int]]:
    """The detours (module docstring) that keep clear, route by route
    (:func:`_routes`), at most ``DETOUR_FLIGHTS`` flown and none after ``deadline``:
    each section (its times from 0, as a local tree's), the plan sample it leaves at
    and the one it ends at (the plan's last: the section ends in the goal region)."""
    start, lead = _departure(plan, ls, cp1)
    checker = builder.checker(static)
    clearance = builder.problem.scenario.clearance
    step_length = builder.problem.vehicle.cruise_speed * builder.sim.dt
    routes = _routes(builder, plan, ls, start, lead, cp1, cp2, chains, lg, static)
    # where the plan is about to end, a route flies on into the goal: a heading to match
    # at a point of the plan this near its end leaves too little room to turn
    near_end = len(plan.t) - 1 - int(np.searchsorted(
        arc_length(plan.states[::-1, :3]), DETOUR_GOAL_REACH))
    for points, leave, end in itertools.islice(routes, DETOUR_FLIGHTS):
        if deadline.expired():
            return
        if end >= near_end:
            end = len(plan.t) - 1
            points = _into_goal(points, builder.problem.goal.position)
        s0, t0 = builder.root(plan, leave), float(plan.t[leave])
        goal = (builder.problem.goal if end == len(plan.t) - 1 else
                Goal(plan.states[end, :3].copy(), DETOUR_CAPTURE, float(plan.states[end, 5]),
                     DETOUR_HEADING))
        route = np.vstack([plan.states[leave, :3], points, goal.position])
        length = float(np.linalg.norm(np.diff(route, axis=0), axis=1).sum())
        flight = WaypointFollower(builder.los, checker, goal).fly(
            s0, points, int(DETOUR_STRETCH * length / step_length))
        if flight is None:
            continue
        t = builder.sim.dt * np.arange(len(flight.states))
        if first_conflict(t0 + t, flight.states[:, :3], moving, clearance):
            continue
        controls = np.vstack([flight.controls, flight.controls[-1:]])
        yield Trajectory(t, flight.states, controls), leave, end
