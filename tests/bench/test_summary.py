"""The table building: medians, ratios, the best peer, and Table 2 beside the paper's."""

from __future__ import annotations

import pytest

from bench.harness import scenarios as catalogue
from bench.harness.missions import MISSION
from bench.harness.records import Record
from bench.harness.summary import cells, versus
from bench.harness.table2 import PAPER, markdown, table2


def _run(planner: str, seed: int, *, verified: bool = True, time: float = 1.0,
         length: float = 1000.0, vertices: int = 100, scenario: str = "maze-like",
         **extra: object) -> Record:
    return Record(scenario=scenario, planner=planner, seed=seed, budget_s=10.0,
                  code_version="v", implementation="test", model="test", solved=verified,
                  verified=verified, time_first_s=time if verified else None,
                  length_m=length if verified else None,
                  duration_s=length / 1.5 if verified else None, vertices=vertices,
                  **extra)  # type: ignore[arg-type]


def test_cells_take_medians_over_verified_runs_and_ratios_to_the_reference() -> None:
    runs = [_run("RKP", 0, time=1.0, length=1200.0), _run("RKP", 1, time=3.0, length=1400.0),
            _run("RKP", 2, verified=False)]
    table = cells(runs, {"maze-like": {"length_m": 1000.0, "duration_s": 1000.0 / 1.5}})
    c = table[("maze-like", "RKP")]
    assert (c.runs, c.verified, c.success_rate) == (3, 2, pytest.approx(2 / 3))
    assert c.time_median_s == 2.0 and c.time_p90_s == pytest.approx(2.8)
    assert c.length_median_m == 1300.0 and c.length_ratio == pytest.approx(1.3)
    assert c.duration_ratio == pytest.approx(1.3)


def test_versus_picks_the_fastest_and_the_shortest_able_peer() -> None:
    runs = [_run("RKP", 0, time=2.0), _run("RKP+NPO", 0, length=900.0),
            _run("SST/kinematic", 0, time=1.0, length=1200.0),
            _run("RRT/kinematic", 0, time=4.0, length=1000.0),
            _run("EST/kinematic", 0, time=0.1, length=500.0),
            _run("EST/kinematic", 1, verified=False), _run("EST/kinematic", 2, verified=False)]
    v = versus(cells(runs, {}), "maze-like", ["SST/kinematic", "RRT/kinematic", "EST/kinematic"])
    # EST solved 1 of 3 runs: not able, whatever its figures
    assert (v.time_peer, v.time_ratio) == ("SST/kinematic", pytest.approx(2.0))
    assert (v.length_peer, v.length_ratio) == ("RRT/kinematic", pytest.approx(0.9))


def test_time_to_first_counts_a_run_without_a_path_as_never_finding_one() -> None:
    # 3 of 5 runs verified: over all runs the median is the third fastest (0.74 s), not
    # the median of the three that found a path (0.3 s); RKP found one in every run
    peer = [_run("RRT/kinematic", 0, time=0.3), _run("RRT/kinematic", 1, time=0.2),
            _run("RRT/kinematic", 2, time=0.74), _run("RRT/kinematic", 3, verified=False),
            _run("RRT/kinematic", 4, verified=False)]
    rkp = [_run("RKP", k, time=0.37) for k in range(5)]
    table = cells([*peer, *rkp], {})
    assert table[("maze-like", "RRT/kinematic")].time_median_s == pytest.approx(0.3)
    assert table[("maze-like", "RRT/kinematic")].time_to_first_s == pytest.approx(0.74)
    v = versus(table, "maze-like", ["RRT/kinematic"])
    assert (v.time_peer, v.time_ratio) == ("RRT/kinematic", pytest.approx(0.5))
    # 2 of 4: the middle pair holds a run that never found one, so no median
    assert cells(peer[1:], {})[("maze-like", "RRT/kinematic")].time_to_first_s is None


def test_table2_puts_our_figures_beside_the_papers() -> None:
    names = ["maze-like", "unknown-static"]
    runs = [_run("RKP", 0, vertices=1500, length=3000.0, waypoints=70),
            _run("RKP", 1, vertices=1700, length=3200.0, waypoints=80),
            _run("RKP", 0, scenario="unknown-static", vertices=200),
            _run(MISSION, 0, scenario="unknown-static", replanned_local_paths=3),
            _run(MISSION, 1, scenario="unknown-static", replanned_local_paths=5)]
    rows = table2({n: catalogue.problem(n).scenario for n in names}, runs)
    by_label = {row.label: row.values for row in rows}
    assert by_label["static known obstacles"]["maze-like"] == ("79", "79")
    assert by_label["static unknown obstacles"]["unknown-static"] == ("3", "3")
    assert by_label["total offspring vertices"]["maze-like"] == ("1600", "8849")
    assert by_label["re-planned local paths"]["unknown-static"] == ("4 (2 missions)", "5")
    assert by_label["re-planned local paths"]["maze-like"][0].startswith("0")
    assert by_label["initial path cost"]["maze-like"] == ("3100 m, 75 waypoints", "48")
    text = markdown(rows)
    assert "| total offspring vertices | 1600 / 8849 | 200 / 1257 |" in text
    assert set(PAPER) == set(catalogue.TABLE2)
