"""The guide of RKP's sampling: the occupancy grid, the grid search, the taut way, and
the guided sampler that draws about it."""

from __future__ import annotations

import numpy as np
import pytest

from rksp.planner.core.deadline import Deadline
from rksp.planner.core.outcome import PlanStatus
from rksp.planner.core.primitive_distance import PrimitiveDistance
from rksp.planner.core.problem import PlanningProblem, build_problem
from rksp.planner.core.scenario import Obstacle, builtin_scenario
from rksp.planner.rkp.guide import (
    CLIMB_COST,
    MAX_CELLS,
    SPACING_M,
    Grid,
    Guide,
    grid_path,
    guide_path,
    occupancy,
)
from rksp.planner.rkp.planner import RKPlanner, RKPProgress, RKPSettings
from rksp.planner.rkp.sampler import GUIDE_AHEAD, GUIDE_BEHIND, GuidedSampler
from tests.planner.core.test_primitive_distance import _map

LOW, HIGH = np.array([-70.0, -70.0, -70.0]), np.array([70.0, 70.0, 70.0])


@pytest.mark.parametrize("count", [1, 30, 300])
def test_occupancy_blocks_exactly_the_cells_near_an_obstacle(count: int) -> None:
    """Cell by cell, the same verdict as the exact distances of every cell centre to
    every obstacle: blocked within the clearance plus half a cell."""
    grid = Grid.over(LOW, HIGH, 7.0)
    obstacles = _map(count)
    free = occupancy(grid, obstacles, 2.0)
    cells = np.argwhere(np.ones(grid.shape, dtype=bool))
    distance = PrimitiveDistance.of(obstacles).distances(grid.centres(cells))
    expected = (distance > 2.0 + 3.5).reshape(grid.shape)
    assert free.shape == grid.shape and (free == expected).all()
    assert 0 < free.sum() < free.size


def _wall(hole: bool) -> np.ndarray:
    free = np.ones((20, 20, 4), dtype=bool)
    free[10, :, :] = False
    if hole:
        free[10, 15, 2] = True
    return free


def test_grid_path_goes_through_the_one_hole_or_reports_none() -> None:
    start, goal = np.array([2, 2, 0]), np.array([18, 3, 3])
    cells = grid_path(_wall(True), start, goal)
    assert cells is not None
    assert (cells[0] == start).all() and (cells[-1] == goal).all()
    assert (np.abs(np.diff(cells, axis=0)).max(axis=1) == 1).all()       # 26-connected
    assert _wall(True)[cells[:, 0], cells[:, 1], cells[:, 2]].all()
    assert any((c == [10, 15, 2]).all() for c in cells)
    assert grid_path(_wall(False), start, goal) is None


def test_grid_path_is_fewest_steps() -> None:
    """In open water, as many steps as the larger index difference (diagonals count one)."""
    free = np.ones((30, 30, 5), dtype=bool)
    cells = grid_path(free, np.array([0, 0, 0]), np.array([25, 10, 4]))
    assert cells is not None and len(cells) == 26


def test_a_way_over_a_wall_costs_its_layer_changes() -> None:
    """A wall in the lower two layers with a gap at its end: over it is two moves shorter
    (16 moves against 18), but its four layer changes cost CLIMB_COST steps each, so the way
    goes round through the gap and stays in its layer."""
    free = np.ones((20, 20, 3), dtype=bool)
    free[10, :19, :2] = False
    start, goal = np.array([2, 10, 0]), np.array([18, 10, 0])
    over = grid_path(free, start, goal, climb_cost=1)
    assert over is not None and len(over) == 17 and over[:, 2].max() == 2
    assert CLIMB_COST > 1
    around = grid_path(free, start, goal)
    assert around is not None and len(around) == 19
    assert (around[:, 2] == 0).all() and any((c[:2] == [10, 19]).all() for c in around)
    assert free[around[:, 0], around[:, 1], around[:, 2]].all()


def test_the_maze_guide_runs_from_start_to_goal_through_free_cells() -> None:
    problem = build_problem(builtin_scenario("maze-like"))
    assert isinstance(problem, PlanningProblem)
    known, start, goal = problem.checker, problem.start_state[:3], problem.goal.position
    guide = guide_path(known.bounds_min, known.bounds_max, known.obstacles, known.clearance,
                       start, goal)
    assert guide is not None
    points = guide.points
    assert np.allclose(points[0], start) and np.allclose(points[-1], goal)
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    assert steps.max() <= SPACING_M + 1e-9
    # the maze's way is long: the straight line crosses its walls
    assert guide.length > 1.5 * np.linalg.norm(goal - start)
    grid = Grid.over(known.bounds_min, known.bounds_max)
    free = occupancy(grid, known.obstacles, known.clearance)
    inner = np.array([grid.cell_of(p) for p in points[1:-1]])
    assert free[inner[:, 0], inner[:, 1], inner[:, 2]].all()


def test_no_guide_when_the_goal_is_walled_in() -> None:
    walls = [Obstacle("w", "box", np.zeros(3), size=np.full(3, 200.0))]
    guide = guide_path(LOW * 2, HIGH * 2, walls, 2.0, np.array([-130.0, 0.0, 0.0]),
                       np.array([0.0, 0.0, 0.0]))
    # the goal cell counts free, but every way to it is blocked
    assert guide is None


def _guided() -> GuidedSampler:
    problem = build_problem(builtin_scenario("open-water"))
    assert isinstance(problem, PlanningProblem)
    line = np.linspace([0.0, 0.0, 20.0], [800.0, 0.0, 20.0], 81)      # every 10 m
    return GuidedSampler(np.zeros(3), np.array([800.0, 400.0, 50.0]), problem.goal,
                         Guide(line), np.full(81, 10.0), goal_bias=0.0, guide_bias=1.0)


def test_guided_samples_come_from_the_window_about_the_trees_progress() -> None:
    sampler = _guided()
    sd = 5.0                                        # half the 10 m of room
    assert np.allclose(sampler.spread, sd)
    rng = np.random.Generator(np.random.MT19937(0))
    xs = np.array([sampler.sample(rng).point[0] for _ in range(2000)])
    assert xs.min() >= -4 * sd - 1e-9 and xs.max() <= 10.0 * GUIDE_AHEAD + 4 * sd
    # the furthest point within GUIDE_REACH (15 m): point 16, at x = 160 m, 8.9 m away
    sampler.observe(np.array([152.0, 4.0, 20.0]))
    assert sampler.progress == 16
    sampler.observe(np.array([100.0, 0.0, 20.0]))                    # behind: no change
    sampler.observe(np.array([200.0, 60.0, 20.0]))                   # too far off
    # on the guide but further ahead than a vertex is looked for (2 * GUIDE_AHEAD points)
    sampler.observe(np.array([10.0 * (16 + 2 * GUIDE_AHEAD + 2), 0.0, 20.0]))
    assert sampler.progress == 16
    xs = np.array([sampler.sample(rng).point[0] for _ in range(2000)])
    lo, hi = 10.0 * (16 - GUIDE_BEHIND), 10.0 * (16 + GUIDE_AHEAD)
    assert xs.min() >= lo - 4 * sd and xs.max() <= hi + 4 * sd
    assert xs.min() < lo + sd and xs.max() > hi - sd                  # the whole window


def test_the_planner_reports_its_guide_and_the_tree_as_it_ended() -> None:
    problem = build_problem(builtin_scenario("open-water"))
    assert isinstance(problem, PlanningProblem)
    reports: list[RKPProgress] = []
    guided = RKPlanner(problem, RKPSettings(seed=1)).solve(Deadline.after(30.0), reports.append)
    assert guided.status is PlanStatus.EXACT
    straight = float(np.linalg.norm(problem.goal.position - problem.start_state[:3]))
    assert guided.stats.guide_m is not None and guided.stats.guide_m >= straight - 1e-6
    # a tree done before its first periodic report still reports how it ended
    assert reports and reports[-1].vertices == guided.stats.vertices
    assert reports[-1].iterations == guided.stats.iterations
    plain = RKPlanner(problem, RKPSettings(seed=1, guide_bias=0.0)).solve(Deadline.after(30.0))
    assert plain.status is PlanStatus.EXACT and plain.stats.guide_m is None


def test_a_wide_map_gets_a_coarser_grid_of_bounded_size() -> None:
    small = Grid.over(np.zeros(3), np.array([1000.0, 1000.0, 100.0]))
    assert small.shape == (100, 100, 10) and np.allclose(small.cell, 10.0)
    wide = Grid.over(np.zeros(3), np.array([20_000.0, 20_000.0, 200.0]))
    assert np.prod(wide.shape) <= MAX_CELLS and wide.cell[0] > 10.0
    shallow = Grid.over(np.zeros(3), np.array([400.0, 400.0, 8.0]))
    assert shallow.shape[2] == 4 and shallow.cell[2] == pytest.approx(2.0)
