"""The flyability check on real flights: a flyable one passes; each one built to break
one limit fails that check alone, at the first sample that breaks it.

Every flight is flown by the closed-loop simulator (autopilot, actuators, model), so its
samples are dynamically consistent; a limit is broken by flying a vehicle whose own limit
is looser than the problem's, by moving the flight (the model is invariant under
translations and turns about the vertical) or by editing the samples.  The expected
first samples are computed here from the arrays, with numpy.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from rksp.dynamics.parameters import VehicleParameters
from rksp.dynamics.simulator import ClosedLoopSimulator
from rksp.dynamics.state import PHI, PSI, THETA, Q, R, U, Z
from rksp.planner.core import flyability
from rksp.planner.core.deadline import Deadline
from rksp.planner.core.flyability import FlyabilityLimits, FlyabilityReport, check_flyable
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import builtin_scenario, parse_obstacle
from rksp.planner.core.trajectory import Trajectory, json_value
from rksp.planner.core.validity import GROWTH, MovingObstacle
from rksp.planner.pipeline import plan
from rksp.planner.rkp.planner import RKPSettings

DEFAULT = VehicleParameters.default()
CLEARANCE = 2.0           # m, the open-water scenario's


@pytest.fixture(scope="module")
def problem() -> PlanningProblem:
    built = build_problem(builtin_scenario("open-water"))
    assert isinstance(built, PlanningProblem)
    return built


def fly(problem: PlanningProblem, reference: tuple[float, float, float], steps: int,
        speed: float | None = None, **vehicle: float) -> Trajectory:
    """The closed-loop flight from the problem's start (at ``speed`` m/s, when given)
    under the autopilot reference ``(heading change rad, depth change m, speed m/s)``,
    of a vehicle with the ``vehicle`` overrides."""
    x0 = problem.start_state.copy()
    if speed is not None:
        x0[U] = speed
    sim = ClosedLoopSimulator(DEFAULT.with_overrides(vehicle), compiled=False)
    d_psi, d_z, u = reference
    roll = sim.rollout(sim.initial_state(x0), np.array([x0[PSI] + d_psi, x0[Z] + d_z, u]),
                       steps)
    return Trajectory(roll.t, roll.states, np.vstack([roll.controls, roll.controls[-1:]]))


def manoeuvre(problem: PlanningProblem) -> Trajectory:
    """A flyable 30 s turn (+34 deg) and dive (+6 m) at cruise speed."""
    return fly(problem, (0.6, 6.0, DEFAULT.cruise_speed), 300)


def first(mask: np.ndarray) -> int:
    """Index of the first True."""
    assert mask.any()
    return int(np.argmax(mask))


def assert_only(report: FlyabilityReport, name: str, index: int) -> None:
    """``report`` fails the check ``name`` alone, first at sample ``index``, and says so."""
    assert report.failed == (name,), report.reason
    check = report.check(name)
    assert check.first_index == index
    assert report.reason is not None and report.reason.startswith(name.replace("_", " "))
    assert f"sample {index})" in report.reason


def test_limits_come_from_the_vehicle_with_a_documented_thrust_slew() -> None:
    limits = FlyabilityLimits.of(DEFAULT)
    assert limits.thrust_slew_max_n_s == pytest.approx(40.0)    # 20 N / 0.5 s
    assert limits.pitch_max_rad == DEFAULT.pitch_cmd_max
    assert limits.yaw_rate_max_rad_s == limits.pitch_rate_max_rad_s == pytest.approx(
        math.radians(3.0))
    assert (limits.fin_max_rad, limits.fin_rate_max_rad_s) == (DEFAULT.fin_max,
                                                               DEFAULT.fin_rate_max)
    assert limits.rate_tolerance == 0.05
    assert FlyabilityLimits.of(DEFAULT, thrust_slew_max_n_s=10.0).thrust_slew_max_n_s == 10.0


def test_a_flyable_manoeuvre_passes_and_renders_as_json(problem: PlanningProblem) -> None:
    report = check_flyable(manoeuvre(problem), problem)
    assert report.passed and report.reason is None and report.failed == ()
    payload = json.loads(json.dumps(json_value(report)))
    assert payload["passed"] is True
    names = [c["name"] for c in payload["checks"]]
    assert len(names) == 16 and "thrust_slew" in names and "dynamics_position" in names
    yaw = report.check("yaw_rate")
    assert yaw.unit == "deg/s" and yaw.limit == pytest.approx(3.0)
    assert yaw.threshold == pytest.approx(3.15) and 2.5 < yaw.worst <= yaw.threshold
    assert report.check("moving_clearance").worst is None           # none given
    assert report.check("dynamics_position").worst < 1e-6


def test_an_rkp_plan_passes(problem: PlanningProblem) -> None:
    sim = ClosedLoopSimulator(problem.vehicle)
    result = plan(problem, RKPSettings(seed=1), Deadline.after(30.0), refine=False, sim=sim)
    assert result.trajectory is not None
    report = check_flyable(result.trajectory, problem)
    assert report.passed, report.reason
    nearest = min(problem.checker.distance(p) for p in result.trajectory.states[:, :3])
    assert report.check("static_clearance").worst == pytest.approx(nearest)


def _euler(traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Euler pitch and yaw rates (deg/s) from the body rates (eq. 5)."""
    x = traj.states
    c, s = np.cos(x[:, PHI]), np.sin(x[:, PHI])
    return (np.degrees(c * x[:, Q] - s * x[:, R]),
            np.degrees((s * x[:, Q] + c * x[:, R]) / np.cos(x[:, THETA])))


def _fast_dive(problem: PlanningProblem) -> tuple[Trajectory, dict[str, Any], int]:
    traj = fly(problem, (0.0, 25.0, DEFAULT.cruise_speed), 200,
               pitch_rate_max=math.radians(5.0))
    return traj, {}, first(np.abs(_euler(traj)[0]) > 3.15)


def _steep_dive(problem: PlanningProblem) -> tuple[Trajectory, dict[str, Any], int]:
    traj = fly(problem, (0.0, 25.0, DEFAULT.cruise_speed), 200,
               pitch_cmd_max=math.radians(16.0))
    return traj, {}, first(np.degrees(np.abs(traj.states[:, THETA])) > 12.0 * (1 + 1e-4))


def _fast_turn(problem: PlanningProblem) -> tuple[Trajectory, dict[str, Any], int]:
    traj = fly(problem, (1.0, 0.0, DEFAULT.cruise_speed), 200, yaw_rate_max=math.radians(5.0))
    return traj, {}, first(np.abs(_euler(traj)[1]) > 3.15)


def _big_fins(problem: PlanningProblem) -> tuple[Trajectory, dict[str, Any], int]:
    # at 0.2 m/s the fins are weak: the rudder opens beyond 15 deg for a 1.5 deg/s turn
    # (the autopilot's reference: this vehicle's 1.65 deg/s less its 0.15 deg/s margin)
    traj = fly(problem, (0.5, 0.0, 0.2), 200, speed=0.2, fin_max=math.radians(20.0),
               yaw_rate_max=math.radians(1.65))
    return traj, {}, first(np.degrees(np.abs(traj.controls[:, :2])).max(axis=1) > 15.0)


def _fast_fins(problem: PlanningProblem) -> tuple[Trajectory, dict[str, Any], int]:
    # the first fin step, from centred, already moves at 40 deg/s
    traj = fly(problem, (0.6, 6.0, DEFAULT.cruise_speed), 300, fin_rate_max=math.radians(40.0))
    return traj, {}, 0


def _strong_thrust(problem: PlanningProblem) -> tuple[Trajectory, dict[str, Any], int]:
    traj = fly(problem, (0.0, 0.0, 2.3), 100, thrust_max=25.0)
    return traj, {}, first(traj.controls[:, 2] > 20.0)


def _quick_thrust(problem: PlanningProblem) -> tuple[Trajectory, dict[str, Any], int]:
    # a propeller lag of 0.1 s: from trim (10.3 N) towards 20 N at 62 N/s
    traj = fly(problem, (0.0, 0.0, 2.0), 100, thrust_tau=0.1)
    return traj, {}, 0


def _outside(problem: PlanningProblem) -> tuple[Trajectory, dict[str, Any], int]:
    traj = manoeuvre(problem)
    moved = traj.states.copy()
    moved[:, 0] += 400.0 - 10.0 - traj.states[0, 0]             # from 10 m inside x max
    return (dataclasses.replace(traj, states=moved), {},
            first(moved[:, 0] > problem.checker.bounds_max[0]))


def _near_rock(problem: PlanningProblem) -> tuple[Trajectory, dict[str, Any], int]:
    traj = manoeuvre(problem)
    k = 150
    side = np.array([-np.sin(traj.states[k, PSI]), np.cos(traj.states[k, PSI]), 0.0])
    centre = traj.states[k, :3] + 4.0 * side                    # 1.5 m from the path
    rock = parse_obstacle({"type": "sphere", "center": centre.tolist(), "radius": 2.5},
                          "rock")
    gap = np.linalg.norm(traj.states[:, :3] - centre, axis=1) - 2.5
    return traj, {"static": [rock]}, first(gap < CLEARANCE)


def _crossing(problem: PlanningProblem) -> tuple[Trajectory, dict[str, Any], int]:
    """A sphere (r 1 m, 2 m/s) that crosses the path where the vehicle is at t = 20 s;
    a minute earlier, the same crossing would be missed."""
    traj = manoeuvre(problem)
    k = 200
    velocity = np.array([2.0, -2.0, 0.0])
    centre = traj.states[k, :3] - velocity * traj.t[k]
    ob = parse_obstacle({"type": "sphere", "center": centre.tolist(), "radius": 1.0,
                         "velocity": velocity.tolist()}, "fish", moving=True)
    mover = MovingObstacle(ob, stamp=0.0)
    predicted = centre + np.outer(traj.t, velocity)
    gap = np.linalg.norm(traj.states[:, :3] - predicted, axis=1) - (1.0 + GROWTH * traj.t)
    return traj, {"moving": [mover]}, first(gap < CLEARANCE)


def _repeated_sample(problem: PlanningProblem) -> tuple[Trajectory, dict[str, Any], int]:
    traj = manoeuvre(problem)
    k = 120
    keep = np.r_[np.arange(k + 1), k, np.arange(k + 1, len(traj.t))]
    return Trajectory(traj.t[keep], traj.states[keep], traj.controls[keep]), {}, k + 1


def _position_jump(problem: PlanningProblem) -> tuple[Trajectory, dict[str, Any], int]:
    traj = manoeuvre(problem)
    k = 170
    moved = traj.states.copy()
    moved[k:, 1] += 0.01                                        # 1 cm sideways from k on
    return dataclasses.replace(traj, states=moved), {}, k


def _heading_jump(problem: PlanningProblem) -> tuple[Trajectory, dict[str, Any], int]:
    traj = manoeuvre(problem)
    k, turn = 170, 0.005                                        # the tail turned 0.3 deg
    c, s = np.cos(turn), np.sin(turn)
    moved = traj.states.copy()
    rel = moved[k:, :2] - moved[k, :2]
    moved[k:, :2] = moved[k, :2] + rel @ np.array([[c, s], [-s, c]])
    moved[k:, PSI] += turn
    return dataclasses.replace(traj, states=moved), {}, k


CASES: dict[str, tuple[str, Callable[[PlanningProblem],
                                     tuple[Trajectory, dict[str, Any], int]]]] = {
    "pitch": ("pitch", _steep_dive),
    "pitch rate": ("pitch_rate", _fast_dive),
    "yaw rate": ("yaw_rate", _fast_turn),
    "fin amplitude": ("fin", _big_fins),
    "fin rate": ("fin_rate", _fast_fins),
    "thrust bound": ("thrust_max", _strong_thrust),
    "thrust slew": ("thrust_slew", _quick_thrust),
    "bounds": ("bounds", _outside),
    "static clearance": ("static_clearance", _near_rock),
    "moving obstacle": ("moving_clearance", _crossing),
    "time": ("time_step", _repeated_sample),
    "position jump": ("dynamics_position", _position_jump),
    "heading jump": ("dynamics_attitude", _heading_jump),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_each_broken_limit_fails_its_check_alone_at_its_first_sample(
        problem: PlanningProblem, case: str) -> None:
    name, build = CASES[case]
    trajectory, options, index = build(problem)
    report = check_flyable(trajectory, problem, **options)
    assert_only(report, name, index)
    assert report.check(name).first_t_s == trajectory.t[index]


def _segment_gaps(a: np.ndarray, b: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Distance (m) from ``centre`` to each segment ``a[i]``-``b[i]``."""
    ab = b - a
    along = np.clip(((centre - a) * ab).sum(axis=1) / (ab * ab).sum(axis=1), 0.0, 1.0)
    return np.linalg.norm(a + along[:, None] * ab - centre, axis=1)


def test_clearance_between_samples_is_checked(problem: PlanningProblem) -> None:
    """A straight cruise (an exact equilibrium) sampled every second, 1.54 m apart, past
    a sphere that every sample clears but the path between samples 4 and 5 does not.
    The swept check allows the path between two samples to bow out by the sagitta
    of a 2 m turning radius (step^2 / 16 m): the first step it cannot clear ends there."""
    sim = ClosedLoopSimulator(problem.vehicle, dt=1.0, compiled=False)
    x0 = problem.start_state
    roll = sim.rollout(sim.initial_state(x0), np.array([x0[PSI], x0[Z], x0[U]]), 10)
    trajectory = Trajectory(roll.t, roll.states, np.vstack([roll.controls, roll.controls[-1:]]))
    p = trajectory.states[:, :3]
    side = np.array([-np.sin(x0[PSI]), np.cos(x0[PSI]), 0.0])
    centre, radius = p[4:6].mean(axis=0) + 5.0 * side, 3.03
    assert np.linalg.norm(p - centre, axis=1).min() - radius > CLEARANCE
    rock = parse_obstacle({"type": "sphere", "center": centre.tolist(), "radius": radius},
                          "rock")
    report = check_flyable(trajectory, problem, static=[rock])
    sagitta = (np.linalg.norm(np.diff(p, axis=0), axis=1).max()) ** 2 / 16.0
    swept = _segment_gaps(p[:-1], p[1:], centre) - radius < CLEARANCE + sagitta
    assert_only(report, "static_clearance", first(swept) + 1)
    assert report.check("static_clearance").worst > CLEARANCE    # every sample is clear


def test_the_reason_names_value_limit_and_time(problem: PlanningProblem) -> None:
    trajectory, _, index = _steep_dive(problem)
    report = check_flyable(trajectory, problem)
    pitch = report.check("pitch")
    assert pitch.worst == pytest.approx(np.degrees(np.abs(trajectory.states[:, THETA]).max()))
    assert report.reason == (f"pitch {pitch.worst:.3g} deg > 12 deg"
                             f" (first at t={trajectory.t[index]:.1f} s, sample {index})")


def test_a_jump_from_the_initial_control_is_a_slew_unless_told_otherwise(
        problem: PlanningProblem) -> None:
    trajectory = manoeuvre(problem)
    stepped = trajectory.controls.copy()
    stepped[:, 2] = 20.0            # full thrust from t = 0, the vehicle trimmed at 10.3 N
    jumped = dataclasses.replace(trajectory, controls=stepped)
    report = check_flyable(jumped, problem)
    assert "thrust_slew" in report.failed
    assert report.check("thrust_slew").first_index == 0
    assert report.check("thrust_slew").worst == pytest.approx((20.0 - 4.326 * 1.54**2) / 0.1)
    untold = check_flyable(jumped, problem, initial_control=stepped[0])
    assert "thrust_slew" not in untold.failed


def test_looser_limits_pass_what_the_vehicle_limits_fail(problem: PlanningProblem) -> None:
    trajectory, _, _ = _fast_turn(problem)
    loose = FlyabilityLimits.of(problem.vehicle, yaw_rate_max_rad_s=math.radians(5.0))
    assert check_flyable(trajectory, problem, limits=loose).passed


def test_mismatched_arrays_are_misuse(problem: PlanningProblem) -> None:
    trajectory = manoeuvre(problem)
    with pytest.raises(ValueError, match="controls"):
        check_flyable(dataclasses.replace(trajectory, controls=trajectory.controls[:-1]),
                      problem)


@pytest.mark.parametrize("stretch", [1.0, 3.0])
def test_the_native_replay_matches_the_symbolic_step(problem: PlanningProblem,
                                                     stretch: float) -> None:
    # 600 samples (the last native chunk padded); stretched steps replay in pieces
    sample = manoeuvre(problem)
    n = min(600, len(sample.t))
    traj = Trajectory(stretch * sample.t[:n], sample.states[:n], sample.controls[:n])
    step, chunk = flyability._replay_step(problem.vehicle, problem.current)
    assert chunk is not None                  # a C compiler is part of the set-up
    native = flyability._replay(problem.vehicle, problem.current, traj)
    dt = np.diff(traj.t)
    pieces = math.ceil(float(dt.max()) / flyability.REPLAY_STEP - 1e-6)
    x = traj.states[:-1].T
    for _ in range(pieces):
        x = np.asarray(step.map(dt.size)(x, traj.controls[:-1].T, dt[None, :] / pieces))
    assert native.shape == (n - 1, 12)
    assert np.array_equal(native, x.T)


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_cheap_motion_verdict_fails_exactly_where_the_whole_check_fails_on_motion(
        problem: PlanningProblem, case: str) -> None:
    # motion_failures (pitch, Euler rates) gives the whole check's own summaries of
    # those checks, and None where they pass whatever else fails
    name, build = CASES[case]
    trajectory, _, _ = build(problem)
    report = check_flyable(trajectory, problem)
    motion = [report.check(n).summary for n in ("pitch", "pitch_rate", "yaw_rate")
              if not report.check(n).passed]
    verdict = flyability.motion_failures(trajectory, problem.vehicle)
    assert verdict == ("; ".join(s for s in motion if s) or None)
    if name in ("pitch", "pitch_rate", "yaw_rate"):
        assert verdict is not None and name.replace("_", " ") in verdict
