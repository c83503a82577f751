"""LRK: conflict detection in space-time, STILL_VALID, the four methods, tracking back, fallback."""

from __future__ import annotations

import numpy as np
import pytest

from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.reference_numpy import rk4_step
from rksp.dynamics.tracking import FineStepper, lqr_gain, path_frame_error, track_reference
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.flyability import check_flyable
from rksp.planner.core.outcome import RefineStatus, Rejection, ReplanStatus
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario, parse_obstacle
from rksp.planner.core.trajectory import Trajectory
from rksp.planner.core.validity import MovingObstacle, ValidityChecker, first_conflict
from rksp.planner.lrk.conflict import arc_length, detour_points, find_conflict
from rksp.planner.lrk.joining import join_error
from rksp.planner.lrk.replanner import Replanner
from rksp.planner.lrk.section_refine import refine_section
from rksp.planner.lrk.update import (
    FallbackManoeuvre,
    MethodAttempt,
    ObstacleUpdate,
    ReplanMethod,
)
from rksp.planner.pipeline import plan
from rksp.planner.rkp.planner import RKPSettings
from tests.trajectory_check import signed_distance

problem_vehicle = VehicleParameters.default()


@pytest.fixture(scope="module")
def setting() -> tuple[dict, PlanningProblem, Trajectory]:
    raw = builtin_scenario("unknown-static")
    problem = build_problem(raw)
    assert isinstance(problem, PlanningProblem)
    # the unguided plan these cases were laid out on (times of the blockers, the wall);
    # on the guided plan of seed 0, method 1 at t = 100 s starts in a turn and its section
    # breaks the yaw-rate limit (the detour, the default, repairs it)
    result = plan(problem, RKPSettings(seed=0, guide_bias=0.0), Deadline.after(30.0),
                  refine=False)
    assert result.trajectory is not None
    return raw, problem, result.trajectory


def _sphere_on_path(traj: Trajectory, t: float, radius: float, ident: str) -> dict:
    k = int(np.searchsorted(traj.t, t))
    return {"id": ident, "type": "sphere", "center": traj.states[k, :3].tolist(),
            "radius": radius}


def _crossing(traj: Trajectory, t_cross: float, shift: float = 0.0) -> MovingObstacle:
    """A sphere moving east at 0.8 m/s that is on the path at ``t_cross + shift``."""
    k = int(np.searchsorted(traj.t, t_cross))
    velocity = np.array([0.0, 0.8, 0.0])
    centre = traj.states[k, :3] - velocity * (t_cross + shift)
    raw = {"id": "m1", "type": "sphere", "center": centre.tolist(), "radius": 8.0,
           "velocity": velocity.tolist()}
    return MovingObstacle(parse_obstacle(raw, "m1", moving=True), 0.0)


def _assert_repaired(raw: dict, old: Trajectory, new: Trajectory, kept_until: float,
                     added: list[dict]) -> None:
    """``new`` equals ``old`` up to ``kept_until`` (s); from there each sample follows
    the model from the previous one under its held control (independent numpy RK4: no
    jump at LS, LG or where it joins the old plan; every step of the first 2,000
    after ``kept_until``, which cover the new section and its join, and every 10th
    after); it keeps clearance from the known and ``added`` obstacles (independent
    signed distances) and ends in the goal ball."""
    k = int(np.searchsorted(old.t, kept_until))
    assert np.array_equal(new.states[:k + 1], old.states[:k + 1])
    steps = [*range(k, min(k + 2000, len(new.t) - 1)), *range(k + 2000, len(new.t) - 1, 10)]
    for i in steps:
        x, h = new.states[i], float(new.t[i + 1] - new.t[i])
        for _ in range(2):
            x = rk4_step(x, new.controls[i], h / 2, problem_vehicle)
        assert np.abs(x[:3] - new.states[i + 1, :3]).max() < 1e-3, (i, new.t[i])
    for ob in [*raw["obstacles"], *added]:
        assert signed_distance(new.states[:, :3], ob).min() >= raw["clearance"] - 1e-6
    goal = raw["goal"]
    assert np.linalg.norm(new.states[-1, :3] - goal["position"]) <= goal["radius"]


def test_update_off_the_path_is_still_valid(setting: tuple) -> None:
    _, problem, traj = setting
    far = {"id": "far", "type": "sphere", "center": [990.0, 10.0, 50.0], "radius": 5.0}
    update = ObstacleUpdate(static=(parse_obstacle(far, "far"),))
    result = Replanner(problem).replan(traj, 3, 100.0, update)
    assert result.status is ReplanStatus.STILL_VALID
    assert result.trajectory is traj and result.version == 3
    assert result.stats.latency_ms < 1000.0


def test_moving_conflict_is_detected_in_space_time(setting: tuple) -> None:
    _, _, traj = setting
    on_time = first_conflict(traj.t, traj.states[:, :3], [_crossing(traj, 300.0)], 2.0)
    assert on_time is not None
    assert traj.t[on_time.first] < 300.0 < traj.t[on_time.last]
    # the same obstacle crossing the path two minutes earlier never meets the vehicle
    early = first_conflict(traj.t, traj.states[:, :3], [_crossing(traj, 300.0, -120.0)], 2.0)
    assert early is None


def test_static_obstacle_on_the_path_is_avoided_by_the_autopilot_detour(setting: tuple
                                                                       ) -> None:
    raw, problem, traj = setting
    blocker = _sphere_on_path(traj, 250.0, 15.0, "new1")
    update = ObstacleUpdate(static=(parse_obstacle(blocker, "new1"),))
    result = Replanner(problem, budget=20.0).replan(traj, 1, 100.0, update)
    assert result.status is ReplanStatus.REPLANNED, result.tried
    assert result.method is ReplanMethod.AUTOPILOT_DETOUR
    assert result.tried == (MethodAttempt(ReplanMethod.AUTOPILOT_DETOUR, True),)
    assert result.version == 2 and result.stats.flyability.passed
    # no tree was grown: the detour is the autopilot's flight past the free points
    conflict = result.stats.conflict
    assert conflict.detour_points >= 2 and conflict.ls_t < conflict.cp1_t
    _assert_repaired(raw, traj, result.trajectory, conflict.ls_t, [blocker])


def test_a_wall_from_the_surface_is_passed_under_by_the_autopilot_detour(setting: tuple
                                                                         ) -> None:
    raw, problem, traj = setting
    k = int(np.searchsorted(traj.t, 250.0))
    psi = float(traj.states[k, 5])
    # 400 m wide across the path, from the surface to 40 m (the plan flies at ~25 m):
    # no way beside or over it within a detour's reach, only under it, 20 m down
    wall = {"id": "wall", "type": "box", "center": [*traj.states[k, :2].tolist(), 20.0],
            "size": [6.0, 400.0, 40.0], "yaw": psi}
    update = ObstacleUpdate(static=(parse_obstacle(wall, "wall"),))
    # seen at t = 150 s, about 145 m before it
    result = Replanner(problem, budget=20.0, refine=False).replan(traj, 1, 150.0, update)
    assert result.status is ReplanStatus.REPLANNED, result.tried
    assert result.method is ReplanMethod.AUTOPILOT_DETOUR, result.tried
    assert result.stats.flyability.passed
    assert result.trajectory.states[:, 2].max() > 40.0 + raw["clearance"]
    _assert_repaired(raw, traj, result.trajectory, result.stats.conflict.ls_t, [wall])


def test_static_obstacle_on_the_path_is_avoided_by_method_1(setting: tuple) -> None:
    raw, problem, traj = setting
    blocker = _sphere_on_path(traj, 250.0, 15.0, "new1")
    update = ObstacleUpdate(static=(parse_obstacle(blocker, "new1"),))
    result = Replanner(problem, budget=20.0, detour=False).replan(traj, 1, 100.0, update)
    assert result.status is ReplanStatus.REPLANNED
    assert result.method is ReplanMethod.LOCAL_KINODYNAMIC_PLANNING
    assert result.version == 2
    # unchanged up to LS, continuous in state through the splice
    _assert_repaired(raw, traj, result.trajectory, result.stats.conflict.ls_t, [blocker])


def test_when_no_section_rejoins_the_plan_a_local_tree_plans_to_the_goal(
        setting: tuple, monkeypatch: pytest.MonkeyPatch) -> None:
    """Boxed in beside the plan (every local tree's section fails to rejoin it, as when
    earlier detours have pushed the plan to the bounds), the re-planner gives up the
    plan's rest and plans from LS to the goal: a repaired, clear plan ending in it."""
    raw, problem, traj = setting
    blocker = _sphere_on_path(traj, 250.0, 15.0, "new1")
    update = ObstacleUpdate(static=(parse_obstacle(blocker, "new1"),))

    def cannot_rejoin(self: Replanner, c: object, base: Trajectory, ls: int, deadline: object,
                      call: object, names: tuple) -> list:
        return [(name, Rejection("the plan cannot be tracked back onto")) for name in names]

    monkeypatch.setattr(Replanner, "_local_methods", cannot_rejoin)
    result = Replanner(problem, budget=20.0, detour=False).replan(traj, 1, 100.0, update)
    assert result.status is ReplanStatus.REPLANNED
    assert result.method is ReplanMethod.LOCAL_PLANNING_TO_GOAL
    assert [a.method for a in result.tried] == [
        ReplanMethod.LOCAL_KINODYNAMIC_PLANNING, ReplanMethod.LOCAL_TREE_PATH_EXTRACTION,
        ReplanMethod.LOCAL_PLANNING_TO_GOAL]
    _assert_repaired(raw, traj, result.trajectory, result.stats.conflict.ls_t, [blocker])


def _corridor(traj: Trajectory, t_now: float, side: float, ahead: float) -> list[dict]:
    """A dead end around the vehicle at ``t_now``: walls ``side`` m to its left and right
    from 300 m behind to ``ahead`` m in front, and a wall across at ``ahead`` m; every wall
    4 m thick and through the whole depth."""
    k = int(np.searchsorted(traj.t, t_now))
    x, psi = traj.states[k], float(traj.states[k, 5])
    forward, left = np.array([np.cos(psi), np.sin(psi)]), np.array([-np.sin(psi), np.cos(psi)])
    depth = [x[0], x[1], 50.0]

    def wall(ident: str, centre: np.ndarray, length: float, across: bool) -> dict:
        size = [4.0, length, 300.0] if across else [length, 4.0, 300.0]
        return {"id": ident, "type": "box", "center": [*centre.tolist(), depth[2]],
                "size": size, "yaw": psi}

    back, length = -300.0, ahead + 300.0
    middle = (back + ahead) / 2
    return [wall("left", x[:2] + middle * forward + (side + 2.0) * left, length, False),
            wall("right", x[:2] + middle * forward - (side + 2.0) * left, length, False),
            wall("end", x[:2] + (ahead + 2.0) * forward, 2 * side + 8.0, True)]


def _fallback_of(problem: PlanningProblem, traj: Trajectory, walls: list[dict]):
    update = ObstacleUpdate(static=tuple(parse_obstacle(w, w["id"]) for w in walls))
    result = Replanner(problem, budget=1.0).replan(traj, 1, 100.0, update)
    assert result.status is ReplanStatus.NO_SAFE_REPLAN, result.tried
    assert result.method is ReplanMethod.FALLBACK
    assert [a.method for a in result.tried][:2] == [ReplanMethod.AUTOPILOT_DETOUR,
                                                    ReplanMethod.LOCAL_KINODYNAMIC_PLANNING]
    assert not any(a.succeeded for a in result.tried)
    assert result.stats.conflict is not None and result.stats.conflict.time_to_conflict_s > 0
    figures = result.stats.fallback
    assert figures is not None and figures.candidates == len(FallbackManoeuvre)
    now = int(np.searchsorted(result.trajectory.t, 100.0))
    assert np.array_equal(result.trajectory.states[:now + 1], traj.states[:now + 1])
    tail = result.trajectory.states[now:]
    assert result.trajectory.t[-1] - result.trajectory.t[now] == pytest.approx(60.0)
    gaps = np.min([signed_distance(tail[:, :3], w) for w in walls], axis=0)
    return figures, gaps, result.trajectory.t[now:] - 100.0


def test_dead_end_every_method_fails_and_the_fallback_is_checked_clear(setting: tuple) -> None:
    raw, problem, traj = setting
    figures, gaps, _ = _fallback_of(problem, traj, _corridor(traj, 100.0, 18.0, 45.0))
    # the 90 deg turns meet the side walls; slowing down or stopping stays clear
    assert figures.clear and figures.time_to_conflict_s is None
    assert figures.manoeuvre in (FallbackManoeuvre.SLOW_AHEAD, FallbackManoeuvre.STOP)
    assert gaps.min() >= raw["clearance"]                 # independent signed distance
    assert figures.min_clearance_m is not None and figures.min_clearance_m >= raw["clearance"]
    # it keeps the flight limits, and says so
    assert figures.within_limits
    fallback = result_tail_limits(problem, traj, _corridor(traj, 100.0, 18.0, 45.0))
    assert fallback == set()          # every flight limit kept (clearance is above)


def result_tail_limits(problem: PlanningProblem, traj: Trajectory, walls: list[dict]) -> set:
    """The checks the fallback returned for ``walls`` fails, from the call's time on."""
    update = ObstacleUpdate(static=tuple(parse_obstacle(w, w["id"]) for w in walls))
    result = Replanner(problem, budget=1.0).replan(traj, 1, 100.0, update)
    now = int(np.searchsorted(result.trajectory.t, 100.0))
    tail = Trajectory(result.trajectory.t[now:], result.trajectory.states[now:],
                      result.trajectory.controls[now:])
    report = check_flyable(tail, problem, static=[], initial_control=tail.controls[0])
    return set(report.failed)


def test_a_fallback_that_cannot_be_clear_says_so(setting: tuple) -> None:
    raw, problem, traj = setting
    # walls 4 m to the sides and 14 m ahead: even stopping coasts into the end wall
    figures, gaps, t = _fallback_of(problem, traj, _corridor(traj, 100.0, 4.0, 14.0))
    assert not figures.clear and figures.candidates_clear == 0
    assert figures.time_to_conflict_s is not None and figures.time_to_conflict_s > 0
    # the conflict it reports is real, and not before the time it gives
    inside = np.nonzero(gaps < raw["clearance"])[0]
    assert len(inside) and t[inside[0]] >= figures.time_to_conflict_s - 1.0


def test_crossing_moving_obstacle_is_avoided_in_space_time(setting: tuple) -> None:
    raw, problem, traj = setting
    crossing = _crossing(traj, 300.0)
    result = Replanner(problem, budget=15.0).replan(traj, 1, 100.0,
                                                    ObstacleUpdate(moving=(crossing,)))
    assert result.status is ReplanStatus.REPLANNED
    new = result.trajectory
    ob = crossing.obstacle
    # independent space-time check: obstacle centre at each sample time, its radius
    # grown by the documented 0.05 m per second of prediction
    centres = ob.center + np.outer(new.t - crossing.stamp, ob.velocity)
    gaps = (np.linalg.norm(new.states[:, :3] - centres, axis=1)
            - (ob.radius + 0.05 * np.abs(new.t - crossing.stamp)))
    assert gaps.min() >= raw["clearance"]
    for static in raw["obstacles"]:
        assert signed_distance(new.states[:, :3], static).min() >= raw["clearance"] - 1e-6


def test_obstacle_near_the_goal_is_avoided_with_the_goal_as_local_goal(setting: tuple) -> None:
    raw, problem, traj = setting
    # a blocker 40 s before the end of the plan: LG would fall inside the goal region
    blocker = _sphere_on_path(traj, float(traj.t[-1]) - 40.0, 6.0, "late")
    update = ObstacleUpdate(static=(parse_obstacle(blocker, "late"),))
    t_now = float(traj.t[-1]) - 120.0
    result = Replanner(problem, budget=20.0, detour=False).replan(traj, 1, t_now, update)
    assert result.status is ReplanStatus.REPLANNED, result.tried
    goal = raw["goal"]
    lg = int(np.searchsorted(traj.t, result.stats.conflict.lg_t))
    assert np.linalg.norm(traj.states[lg, :3] - goal["position"]) <= goal["radius"] + 40.0
    new = result.trajectory
    assert signed_distance(new.states[:, :3], blocker).min() >= raw["clearance"] - 1e-6
    assert np.linalg.norm(new.states[-1, :3] - goal["position"]) <= goal["radius"]


def test_a_detour_that_would_end_just_before_the_plan_does_flies_into_the_goal(
        setting: tuple) -> None:
    """A route's end within ``DETOUR_GOAL_REACH`` m of the plan's end leaves no room to
    turn onto the plan's heading there: the detour flies on into the goal instead, and
    nothing of the old plan follows its section."""
    raw, problem, traj = setting
    arc = arc_length(traj.states[:, :3])
    k = int(np.searchsorted(arc, arc[-1] - 130.0))
    blocker = _sphere_on_path(traj, float(traj.t[k]), 6.0, "late")
    update = ObstacleUpdate(static=(parse_obstacle(blocker, "late"),))
    t_now = float(traj.t[k]) - 100.0
    result = Replanner(problem, budget=20.0).replan(traj, 1, t_now, update)
    assert result.status is ReplanStatus.REPLANNED, result.tried
    assert result.method is ReplanMethod.AUTOPILOT_DETOUR
    new = result.trajectory
    assert result.stats.section_t is not None
    assert result.stats.section_t[1] == pytest.approx(float(new.t[-1]), abs=0.2)
    _assert_repaired(raw, traj, new, result.stats.conflict.ls_t, [blocker])


@pytest.mark.parametrize(("ahead", "reaction", "method"), [
    # LG lies far enough past the evasive edge's end (SLS): method 3 reaches it
    (45.0, 50.0, "reactive_kinodynamic_planning"),
    # LG lies just past SLS: method 3's tree cannot arrive with LG's heading, and
    # method 4 extracts its branch nearest LG and continues towards LG2
    (25.0, 30.0, "reactive_local_tree_path_extraction"),
])
def test_conflict_sooner_than_reaction_time_uses_reactive_methods(
        setting: tuple, ahead: float, reaction: float, method: str) -> None:
    raw, problem, traj = setting
    t_now = 140.0      # a moment of the seed-0 plan where the two cases arise as described
    blocker = _sphere_on_path(traj, t_now + ahead, 4.0, "close")
    update = ObstacleUpdate(static=(parse_obstacle(blocker, "close"),))
    # the reaction time puts LS beyond CP1: methods 1 and 2 cannot apply
    replanner = Replanner(problem, budget=3.0, reaction_time=reaction)
    result = replanner.replan(traj, 1, t_now, update)
    names = [entry.method for entry in result.tried]
    assert names[:2] == [ReplanMethod.LOCAL_KINODYNAMIC_PLANNING,
                         ReplanMethod.LOCAL_TREE_PATH_EXTRACTION]
    assert not result.tried[0].succeeded
    assert result.tried[0].reason == "conflict sooner than the reaction time"
    assert result.status is ReplanStatus.REPLANNED, result.tried
    assert result.method is ReplanMethod(method)
    _assert_repaired(raw, traj, result.trajectory, t_now, [blocker])


def test_method_2_extracts_the_branch_when_the_local_tree_is_cut_short(setting: tuple) -> None:
    raw, problem, traj = setting
    blocker = _sphere_on_path(traj, 300.0, 10.0, "b")
    update = ObstacleUpdate(static=(parse_obstacle(blocker, "b"),))
    # six iterations (a deterministic stand-in for a spent time budget): the local tree
    # cannot reach LG, so method 1 fails and method 2 extracts its branch nearest LG
    replanner = Replanner(problem, budget=5.0, local_iterations=6, detour=False)
    result = replanner.replan(traj, 1, 100.0, update)
    assert result.tried[0] == MethodAttempt(ReplanMethod.LOCAL_KINODYNAMIC_PLANNING, False,
                                            "local tree did not reach LG (APPROXIMATE)")
    assert result.status is ReplanStatus.REPLANNED, result.tried
    assert result.method is ReplanMethod.LOCAL_TREE_PATH_EXTRACTION
    _assert_repaired(raw, traj, result.trajectory, result.stats.conflict.ls_t, [blocker])


def test_detour_points_are_free_and_beside_the_conflict(setting: tuple) -> None:
    raw, problem, traj = setting
    blocker = _sphere_on_path(traj, 250.0, 15.0, "b")
    static = [*problem.scenario.obstacles, parse_obstacle(blocker, "b")]
    checker = ValidityChecker(static, raw["clearance"], problem.scenario.bounds_min,
                              problem.scenario.bounds_max)
    found = find_conflict(traj, 100.0, checker, ())
    assert found is not None
    detours = detour_points(traj, *found, checker)
    points = detours.points
    assert len(points) >= 2 and len(points) == sum(len(c) for c in detours.chains)
    centre = np.asarray(blocker["center"])
    for point in points:
        assert checker.point_valid(point)
        # outside the blocker's clearance, but within reach of it
        assert 15.0 + raw["clearance"] < np.linalg.norm(point - centre) < 15.0 + 110.0


def test_tracking_back_joins_the_old_plan_within_tolerance(setting: tuple) -> None:
    _, problem, traj = setting
    k = int(np.searchsorted(traj.t, 200.0))
    reference = Trajectory(traj.t[k:k + 1200], traj.states[k:k + 1200], traj.controls[k:k + 1200])
    start = reference.states[0].copy()
    start[1] += 6.0          # 6 m to the side, 0.3 rad off the reference heading
    start[5] += 0.3
    flown, applied = track_reference(problem.vehicle, start, reference.controls[0],
                                      reference.t, reference.states, reference.controls)
    error = join_error(flown, reference.states)
    assert error[0] > 1.0 and error[-1] <= 1.0          # off at first, joined at the end
    assert np.abs(applied[:, :2]).max() <= problem.vehicle.fin_max + 1e-12
    # the compiled tracker is the documented law: an independent step-by-step replay, the
    # wanted control reached through the actuators' lags (commanded through them), slew
    # and range
    stepper, gain = FineStepper(problem.vehicle), lqr_gain(problem.vehicle, 0.1)
    x, previous = start.copy(), reference.controls[0].copy()
    vehicle = problem.vehicle
    lag = 1.0 - np.exp(-0.1 / np.array([vehicle.fin_tau, vehicle.fin_tau, vehicle.thrust_tau]))
    low = np.array([-vehicle.fin_max, -vehicle.fin_max, vehicle.thrust_min])
    high = np.array([vehicle.fin_max, vehicle.fin_max, vehicle.thrust_max])
    fin_slew = vehicle.fin_rate_max * 0.1
    for j in range(300):
        wanted = reference.controls[j] - gain @ path_frame_error(x, reference.states[j])
        command = np.clip(previous + (wanted - previous) / lag, low, high)
        change = lag * (command - previous)
        change[:2] = np.clip(change[:2], -fin_slew, fin_slew)
        u = np.clip(previous + change, low, high)
        x = stepper(x, u, float(reference.t[j + 1] - reference.t[j]))
        previous = u
        assert np.allclose(x, flown[j + 1], atol=1e-9)


def test_two_conflicts_in_one_update_are_both_repaired(setting: tuple) -> None:
    raw, problem, traj = setting
    first = _sphere_on_path(traj, 250.0, 10.0, "first")
    second = _sphere_on_path(traj, 420.0, 10.0, "second")
    update = ObstacleUpdate(static=(parse_obstacle(first, "first"),
                                    parse_obstacle(second, "second")))
    result = Replanner(problem, budget=20.0, refine=False).replan(traj, 1, 100.0, update)
    assert result.status is ReplanStatus.REPLANNED, result.tried
    assert result.stats.remaining_conflict is None
    assert [entry.succeeded for entry in result.tried].count(True) == 2
    _assert_repaired(raw, traj, result.trajectory, result.stats.conflict.ls_t, [first, second])


def test_the_re_planned_section_is_refined_when_the_budget_allows(setting: tuple) -> None:
    raw, problem, traj = setting
    blocker = _sphere_on_path(traj, 250.0, 15.0, "new1")
    update = ObstacleUpdate(static=(parse_obstacle(blocker, "new1"),))
    plain = Replanner(problem, budget=20.0, refine=False).replan(traj, 1, 100.0, update)
    refined = Replanner(problem, budget=20.0).replan(traj, 1, 100.0, update)
    assert plain.stats.refinement is None
    figures = refined.stats.refinement
    assert figures is not None and figures.status is RefineStatus.REFINED, figures
    assert figures.reason == "" and figures.ipopt_return == "Solve_Succeeded"
    assert figures.after_s is not None and figures.after_s < figures.before_s
    _assert_repaired(raw, traj, refined.trajectory, refined.stats.conflict.ls_t, [blocker])
    # both fly the cruise speed: the refined section is a shorter path (after_s <
    # before_s above); joined back onto the plan it arrives within 0.5 % of the
    # plain repair (the join back onto the old plan may take back a few seconds)
    assert refined.trajectory.t[-1] <= 1.005 * plain.trajectory.t[-1]


def test_no_budget_left_means_no_refinement_and_says_so(setting: tuple) -> None:
    _, problem, traj = setting
    section = Trajectory(traj.t[:600], traj.states[:600], traj.controls[:600])
    refined, figures = refine_section(problem, section, list(problem.scenario.obstacles),
                                      None, Deadline.after(0.1))
    assert refined is None
    assert figures.status is RefineStatus.OUT_OF_TIME
    assert "of budget left" in figures.reason
    too_long = Trajectory(traj.t[:3000], traj.states[:3000], traj.controls[:3000])
    refined, figures = refine_section(problem, too_long, [], None, Deadline.after(60.0))
    assert refined is None and figures.status is RefineStatus.TOO_LONG
    assert figures.reason == "section too long to refine in a re-plan"


def test_a_conflict_beyond_the_repairs_of_one_call_is_reported(setting: tuple) -> None:
    raw, problem, traj = setting
    # (moments where every join of the three repairs keeps the flight limits; at others a
    # join breaks the pitch limit, that repair is not returned, and its conflict is left)
    blockers = [_sphere_on_path(traj, t, 8.0, f"b{i}")
                for i, t in enumerate((230.0, 350.0, 470.0, 590.0))]
    update = ObstacleUpdate(static=tuple(parse_obstacle(b, b["id"]) for b in blockers))
    result = Replanner(problem, budget=20.0, refine=False).replan(traj, 1, 100.0, update)
    assert result.status is ReplanStatus.REPLANNED, result.tried
    # three conflicts repaired in this call (MAX_REPAIRS), the fourth reported
    assert [entry.succeeded for entry in result.tried].count(True) == 3
    remaining = result.stats.remaining_conflict
    assert remaining is not None and remaining.time_to_conflict_s > 0.0
    fourth = signed_distance(result.trajectory.states[:, :3], blockers[3])
    k = int(np.searchsorted(result.trajectory.t, remaining.cp1_t))
    # CP1 is the first sample of the first 0.8 m chord that comes within clearance
    assert fourth[k] < raw["clearance"] + 0.8 and fourth[k:k + 10].min() < raw["clearance"]
    for ob in [*raw["obstacles"], *blockers[:3]]:
        assert signed_distance(result.trajectory.states[:, :3], ob).min() >= (
            raw["clearance"] - 1e-6)


def test_a_repair_whose_join_breaks_a_flight_limit_is_not_returned(setting: tuple) -> None:
    _, problem, traj = setting
    # here the third repair's every join (tracked back, approached then tracked, or the
    # rest re-flown) breaks the pitch limit: those sections are refused with the reason,
    # the plan's rest is given up and a local tree to the goal repairs it, and the
    # returned plan keeps every limit
    blockers = [_sphere_on_path(traj, t, 8.0, f"b{i}")
                for i, t in enumerate((220.0, 340.0, 460.0, 580.0))]
    static = tuple(parse_obstacle(b, b["id"]) for b in blockers)
    result = Replanner(problem, budget=20.0, refine=False, detour=False).replan(
        traj, 1, 100.0, ObstacleUpdate(static=static))
    assert result.status is ReplanStatus.REPLANNED, result.tried
    refused = [entry for entry in result.tried if not entry.succeeded]
    assert refused and all(entry.reason for entry in refused)
    assert any("not flyable: pitch" in entry.reason for entry in refused)
    last = result.tried[-1]
    assert last.method is ReplanMethod.LOCAL_PLANNING_TO_GOAL and last.succeeded
    report = check_flyable(result.trajectory, problem, static=[*problem.scenario.obstacles,
                                                               *static])
    left = {"static_clearance"} if result.stats.remaining_conflict is not None else set()
    assert set(report.failed) <= left                      # at most a conflict reported
    assert result.stats.flyability is not None
    assert result.stats.flyability.failed == report.failed


def test_every_conflict_is_repaired_before_the_section_is_refined(
        setting: tuple, monkeypatch: pytest.MonkeyPatch) -> None:
    """Three conflicts: each repaired on the one before's repair, the section refined once,
    after all three (the order is recorded, not inferred from what a tight budget
    let through: a 0.8 s budget left the third repair no time on a slower machine
    running the suite in two processes)."""
    raw, problem, traj = setting
    blockers = [_sphere_on_path(traj, t, 8.0, f"b{i}") for i, t in enumerate((220.0, 340.0,
                                                                             460.0))]
    update = ObstacleUpdate(static=tuple(parse_obstacle(b, b["id"]) for b in blockers))
    order: list[str] = []
    repair, refined = Replanner._repair, Replanner._refined

    def recorded_repair(self: Replanner, *args: object, **kwargs: object) -> object:
        outcome = repair(self, *args, **kwargs)
        order.append("repaired" if outcome[0] is not None else "not repaired")
        return outcome

    def recorded_refined(self: Replanner, *args: object, **kwargs: object) -> object:
        order.append("refined")
        return refined(self, *args, **kwargs)

    monkeypatch.setattr(Replanner, "_repair", recorded_repair)
    monkeypatch.setattr(Replanner, "_refined", recorded_refined)
    result = Replanner(problem, budget=3.0).replan(traj, 1, 100.0, update)
    assert result.status is ReplanStatus.REPLANNED, result.tried
    assert order == ["repaired", "repaired", "repaired", "refined"]
    assert [entry.succeeded for entry in result.tried].count(True) == 3
    assert result.stats.remaining_conflict is None
    figures = result.stats.refinement
    assert figures is not None          # refined once, after the repairs, in what was left
    for ob in [*raw["obstacles"], *blockers]:
        assert signed_distance(result.trajectory.states[:, :3], ob).min() >= (
            raw["clearance"] - 1e-6)
