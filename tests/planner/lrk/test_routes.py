"""The detour's routes beside a conflict: shifted paths and the lattice route."""

from __future__ import annotations

import itertools

import numpy as np

from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario, parse_obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import ValidityChecker
from rksp.planner.lrk.lattice import DEPTH, STATION_SPACING, lattice_route
from rksp.planner.lrk.sections import CHECKERS, SectionBuilder
from rksp.planner.lrk.shift import DEPTH_SLOPE, SHIFT_MARGIN, shifted_routes

CLEARANCE = 2.0
TURN_RADIUS = 29.4       # m, the default vehicle's cruise speed over its yaw-rate limit


def _straight(length: float = 500.0, depth: float = 20.0, speed: float = 1.5) -> Trajectory:
    """A plan along +x at ``depth``, sampled every 0.1 s."""
    t = np.arange(0.0, length / speed, 0.1)
    states = np.zeros((len(t), 12))
    states[:, 0], states[:, 2], states[:, 6] = speed * t, depth, speed
    return Trajectory(t, states, np.zeros((len(t), 3)))


def _checker(*obstacles: dict) -> ValidityChecker:
    parsed = [parse_obstacle(ob, ob["id"]) for ob in obstacles]
    return ValidityChecker(parsed, CLEARANCE, np.array([0.0, -200.0, 0.0]),
                           np.array([600.0, 200.0, 50.0]))


def _sphere(ident: str, x: float, y: float, radius: float = 10.0) -> dict:
    return {"id": ident, "type": "sphere", "center": [x, y, 20.0], "radius": radius}


def _conflict(plan: Trajectory, checker: ValidityChecker) -> tuple[int, int]:
    bad = np.nonzero([not checker.point_valid(p) for p in plan.states[:, :3]])[0]
    return int(bad[0]), int(bad[-1])


def _polyline(start: np.ndarray, waypoints: np.ndarray, end: np.ndarray) -> np.ndarray:
    points = np.vstack([start, waypoints, end])
    fine = [np.linspace(a, b, 20, endpoint=False) for a, b in itertools.pairwise(points)]
    return np.vstack([*fine, end])


def test_shifted_routes_pass_a_sphere_on_the_path_shortest_first() -> None:
    plan = _straight()
    checker = _checker(_sphere("s", 250.0, 0.0))
    cp1, cp2 = _conflict(plan, checker)
    start = int(np.searchsorted(plan.states[:, 0], plan.states[cp1, 0] - 100.0))
    routes = list(shifted_routes(plan, start, start, cp1, cp2, checker, TURN_RADIUS))
    assert routes, "a lone sphere in open water must leave a shifted route"
    # those that keep room from the bounds first (here: beside it, not over or under
    # it, which brings them within 5 m of the surface or the floor), shortest first
    order = [(r.cramped, r.length) for r in routes]
    assert order == sorted(order)
    assert not routes[0].cramped and any(r.cramped for r in routes)
    assert all(r.axis == "depth" for r in routes if r.cramped)
    # the 10 m shift is not enough for a 10 m sphere plus clearance; the first is wider
    assert abs(routes[0].offset) > 10.0 + CLEARANCE
    for route in routes:
        line = _polyline(plan.states[route.start, :3], route.waypoints,
                         plan.states[route.end, :3])
        gaps = np.linalg.norm(line - [250.0, 0.0, 20.0], axis=1) - 10.0
        assert gaps.min() > CLEARANCE, (route.offset, route.axis)
        assert route.end > cp2                 # it ends back on the plan, past the conflict
        assert np.allclose(plan.states[route.end, 1:3], [0.0, 20.0])


def test_shifted_routes_keep_the_side_that_is_free() -> None:
    plan = _straight()
    # a second sphere beside the first, on the +y side (the plan's right, heading +x):
    # every horizontal route that passes on that side within reach of it is refused
    checker = _checker(_sphere("s", 250.0, 0.0), _sphere("flank", 250.0, 24.0))
    cp1, cp2 = _conflict(plan, checker)
    start = int(np.searchsorted(plan.states[:, 0], plan.states[cp1, 0] - 100.0))
    routes = list(shifted_routes(plan, start, start, cp1, cp2, checker, TURN_RADIUS))
    side = [r for r in routes if r.axis == "side"]
    assert side and all(r.offset < 0.0 or r.offset > 34.0 + CLEARANCE + SHIFT_MARGIN
                        for r in side)
    assert side[0].offset < 0.0


def test_no_route_where_a_wall_spans_the_whole_width() -> None:
    plan = _straight()
    wall = {"id": "wall", "type": "box", "center": [250.0, 0.0, 25.0],
            "size": [10.0, 400.0, 50.0], "yaw": 0.0}
    checker = _checker(wall)
    cp1, cp2 = _conflict(plan, checker)
    start = int(np.searchsorted(plan.states[:, 0], plan.states[cp1, 0] - 100.0))
    assert list(shifted_routes(plan, start, start, cp1, cp2, checker, TURN_RADIUS)) == []
    assert lattice_route(plan, start, cp1, cp2, checker) is None


def _shallow_wall() -> dict:
    """A wall across the whole width from the surface to 26 m (the plan flies at 20 m,
    the bounds go to 50 m): the only way is under it."""
    return {"id": "wall", "type": "box", "center": [250.0, 0.0, 13.0],
            "size": [10.0, 400.0, 26.0], "yaw": 0.0}


def _slopes(start: np.ndarray, route_points: np.ndarray, end: np.ndarray) -> np.ndarray:
    points = np.vstack([start, route_points, end])
    step = np.diff(points, axis=0)
    return np.abs(step[:, 2]) / np.maximum(np.linalg.norm(step[:, :2], axis=1), 1e-9)


def test_a_vertical_route_leaves_the_plan_early_where_its_ramp_needs_the_room() -> None:
    plan = _straight()
    checker = _checker(_shallow_wall())
    cp1, cp2 = _conflict(plan, checker)
    ls = int(np.searchsorted(plan.states[:, 0], plan.states[cp1, 0] - 200.0))
    start = int(np.searchsorted(plan.states[:, 0], plan.states[cp1, 0] - 60.0))
    routes = list(shifted_routes(plan, ls, start, cp1, cp2, checker, TURN_RADIUS))
    assert routes and all(r.axis == "depth" and r.offset > 0.0 for r in routes)
    route = routes[0]
    # 28 m plus the margins below the surface, from 20 m: a ramp of ~100 m at the slope,
    # which the 60 m from the detour's own start cannot hold
    assert ls <= route.start < start
    line = _polyline(plan.states[route.start, :3], route.waypoints, plan.states[route.end, :3])
    assert all(checker.distance(p) > CLEARANCE for p in line)
    slopes = _slopes(plan.states[route.start, :3], route.waypoints, plan.states[route.end, :3])
    assert slopes.max() <= DEPTH_SLOPE + 1e-4     # (the samples are 0.15 m apart)


def test_the_depth_lattice_passes_under_a_wall_from_ls() -> None:
    plan = _straight()
    checker = _checker(_shallow_wall())
    cp1, cp2 = _conflict(plan, checker)
    ls = int(np.searchsorted(plan.states[:, 0], plan.states[cp1, 0] - 200.0))
    assert lattice_route(plan, ls, cp1, cp2, checker) is None      # no way beside it
    route = lattice_route(plan, ls, cp1, cp2, checker, DEPTH)
    assert route is not None and route.axis == "depth" and route.start == ls
    assert route.offset > 28.0 + CLEARANCE - 20.0                   # down, below the wall
    line = _polyline(plan.states[ls, :3], route.waypoints, plan.states[route.end, :3])
    assert all(checker.distance(p) > CLEARANCE for p in line)
    # one metre of depth per 6 m station at most: within the pitch limit
    slopes = _slopes(plan.states[ls, :3], route.waypoints, plan.states[route.end, :3])
    assert slopes.max() <= 1.0 / 6.0 + 1e-6


def test_lattice_route_threads_a_gap_between_staggered_obstacles() -> None:
    plan = _straight()
    # a sphere on the path, one ahead on the -y side and one behind on the +y side:
    # a route weaves between them, back on the plan's path at both ends
    checker = _checker(_sphere("s", 250.0, 0.0), _sphere("a", 215.0, -26.0),
                       _sphere("b", 290.0, 26.0))
    cp1, cp2 = _conflict(plan, checker)
    start = int(np.searchsorted(plan.states[:, 0], plan.states[cp1, 0] - 100.0))
    route = lattice_route(plan, start, cp1, cp2, checker)
    assert route is not None and route.axis == "side"
    line = _polyline(plan.states[start, :3], route.waypoints, plan.states[route.end, :3])
    assert all(checker.distance(p) > CLEARANCE for p in line)
    assert route.end > cp2 and abs(route.offset) > 10.0
    straight = plan.states[route.end, 0] - plan.states[start, 0]
    assert route.length < 1.3 * straight


def test_a_section_builder_keeps_the_checkers_of_the_latest_obstacle_sets() -> None:
    problem = build_problem(builtin_scenario("open-water"))
    assert isinstance(problem, PlanningProblem)
    builder = SectionBuilder(problem)
    static = list(problem.scenario.obstacles)
    first = builder.checker(static)
    assert builder.checker(list(static)) is first             # the same obstacles
    assert builder.checker(static, clearance=0.0) is not first
    assert builder.checker(static, clearance=0.0).clearance == 0.0
    grown = [*static, parse_obstacle(_sphere("new", 100.0, 100.0), "new")]
    other = builder.checker(grown)
    assert other is not first and len(other.obstacles) == len(static) + 1
    for k in range(CHECKERS + 1):                              # the oldest are let go
        builder.checker([*static, parse_obstacle(_sphere(f"n{k}", 50.0, 50.0), f"n{k}")])
    assert builder.checker(static) is not first


def test_near_the_plans_end_the_lattice_route_ends_with_it() -> None:
    plan = _straight()                          # 500 m long
    checker = _checker(_sphere("s", 420.0, 0.0))
    cp1, cp2 = _conflict(plan, checker)
    start = int(np.searchsorted(plan.states[:, 0], plan.states[cp1, 0] - 100.0))
    # 68 m of plan past CP2: less than the route's ramp room and tail, enough to come back
    route = lattice_route(plan, start, cp1, cp2, checker)
    assert route is not None                     # (the old rule asked 117 m past CP2)
    assert plan.states[-1, 0] - plan.states[route.end, 0] < STATION_SPACING   # its last station
    line = _polyline(plan.states[start, :3], route.waypoints, plan.states[route.end, :3])
    assert all(checker.distance(p) > CLEARANCE for p in line)


class _Builder:
    """What the detour's route list asks of a section builder: the vehicle and the
    checkers of an obstacle set (with or without clearance)."""

    def __init__(self, *obstacles: dict) -> None:
        problem = build_problem(builtin_scenario("open-water"))
        assert isinstance(problem, PlanningProblem)
        self.problem = problem
        self.obstacles = obstacles

    def checker(self, static: object, clearance: float | None = None) -> ValidityChecker:
        base = _checker(*self.obstacles)
        if clearance is None:
            return base
        return ValidityChecker(base.obstacles, clearance, base.bounds_min, base.bounds_max)


def test_a_chain_whose_approach_meets_an_older_obstacle_comes_after_the_clear_ones() -> None:
    from rksp.planner.lrk import detour
    from rksp.planner.lrk.conflict import detour_points, local_goal

    plan = _straight()
    # the new sphere on the path; an older, smaller one beside it before CP1, on the
    # straight line from the plan to the +y side's chain (the plan itself clears it)
    obstacles = (_sphere("new", 250.0, 0.0), _sphere("old", 222.0, 9.0, 3.0))
    builder, checker = _Builder(*obstacles), _checker(*obstacles)
    cp1, cp2 = _conflict(plan, checker)
    assert plan.states[cp1, 0] > 235.0                      # only the new one conflicts
    ls = int(np.searchsorted(plan.t, plan.t[cp1] - 80.0))
    start, lead = detour._departure(plan, ls, cp1)
    chains = detour_points(plan, cp1, cp2, checker).chains
    routes = [points for points, _, _ in detour._routes(
        builder, plan, ls, start, lead, cp1, cp2, chains, local_goal(plan, cp2, checker),
        list(checker.obstacles))]

    def index_of(chain: np.ndarray) -> int:
        return next(i for i, r in enumerate(routes)
                    if len(r) >= len(chain) and any(np.array_equal(r[k:k + len(chain)], chain)
                                                    for k in range(len(r))))

    plus_y = next(c for c in chains if c[:, 1].max() > 15.0)
    minus_y = next(c for c in chains if c[:, 1].min() < -15.0)
    first_chain = min(index_of(c) for c in chains)
    assert first_chain == detour.SHIFTS_FIRST              # three shifted routes first
    assert index_of(minus_y) < index_of(plus_y)             # the blocked side after
    line = detour._dense(np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 2.5, 0.0]]))
    assert np.linalg.norm(np.diff(line, axis=0), axis=1).max() <= detour.LINE_SPACING
    assert line[0].tolist() == [0.0, 0.0, 0.0] and line[-1].tolist() == [10.0, 2.5, 0.0]


def test_a_route_into_the_goal_turns_in_before_its_points_near_the_goal() -> None:
    """Where a detour flies on into the goal, its route ends at its last point farther
    than ``GOAL_TURN_IN`` m from the goal's centre: the plan's own last points (a
    hook onto the goal, say) would make the autopilot circle back onto them."""
    from rksp.planner.lrk import detour

    goal = np.array([370.0, 370.0, 15.0])
    route = np.array([[300.0, 257.0, 38.0], [364.0, 327.0, 28.0], [394.0, 352.0, 19.0],
                      [386.0, 364.0, 17.0], [300.0, 380.0, 15.0]])
    cut = detour._into_goal(route, goal)
    assert cut.tolist() == route[:2].tolist()       # the third lies 31 m from the goal
    assert (np.linalg.norm(cut - goal, axis=1) > detour.GOAL_TURN_IN).all()
    far = route[:2]
    assert detour._into_goal(far, goal).tolist() == far.tolist()
    assert detour._into_goal(route[2:4], goal).shape == (0, 3)   # straight into the goal
