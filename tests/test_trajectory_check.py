"""The independent checker catches what it must (so a pass means something)."""

from __future__ import annotations

import numpy as np

from tests.trajectory_check import check_trajectory, signed_distance


def _straight(scenario: dict, n: int = 50) -> list[dict]:
    start = np.asarray(scenario["start"]["position"], float)
    samples = []
    for k in range(n):
        samples.append({"t": 0.5 * k, "position": (start + np.array([0.77 * k, 0, 0])).tolist(),
                        "attitude": [0.0, 0.0, 0.0], "velocity": [1.54, 0.0, 0.0],
                        "rates": [0.0, 0.0, 0.0],
                        "controls": {"rudder": 0.0, "elevator": 0.0, "thrust": 10.0}})
    return samples


SCENARIO = {"bounds": {"min": [0, 0, 0], "max": [200, 200, 50]},
            "start": {"position": [10, 100, 20], "yaw": 0.0},
            "goal": {"position": [47.73, 100, 20], "radius": 5.0},
            "obstacles": [], "clearance": 2.0}


def test_clean_straight_run_passes() -> None:
    assert check_trajectory(_straight(SCENARIO), SCENARIO) == []


def test_detects_obstacle_pitch_fin_and_kinematic_errors() -> None:
    scenario = dict(SCENARIO, obstacles=[
        {"id": "b", "type": "box", "center": [30, 103.5, 20], "size": [4, 4, 4], "yaw": 0.0}])
    samples = _straight(scenario)
    samples[10]["attitude"][1] = 0.3
    samples[11]["controls"]["rudder"] = 0.3
    samples[20]["position"][1] += 1.0
    problems = " | ".join(check_trajectory(samples, scenario))
    assert "obstacle b" in problems
    assert "pitch" in problems and "fin" in problems and "kinematics" in problems


def test_signed_distance_of_shapes() -> None:
    p = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    sphere = {"type": "sphere", "center": [0, 0, 0], "radius": 2.0}
    assert np.allclose(signed_distance(p, sphere), [-2.0, 8.0])
    box = {"type": "box", "center": [0, 0, 0], "size": [2, 4, 6], "yaw": np.pi / 2}
    assert np.allclose(signed_distance(p, box), [-1.0, 8.0])  # rotated: x half-extent 2
    cyl = {"type": "cylinder", "center": [0, 0, 0], "radius": 1.0, "height": 2.0}
    assert np.allclose(signed_distance(np.array([[0, 0, 3.0], [3.0, 0, 0]]), cyl), [2.0, 2.0])
