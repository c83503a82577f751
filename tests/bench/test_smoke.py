"""``python -m bench --quick`` on one scenario: records, report, figures; then it resumes."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pytest

from bench.__main__ import main

ARGS = ["--quick", "--scenarios", "open-water", "--planners", "rksp,KPIECE1/kinematic,RRT",
        "--seeds", "1", "--budget", "3", "--refine-budget", "2"]
FIELDS = ("scenario", "planner", "seed", "verified", "time_first_s", "length_m", "duration_s",
          "vertices")


def test_quick_run_on_one_scenario(peer_driver: Path, tmp_path: Path) -> None:
    started = time.perf_counter()
    assert main([*ARGS, "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "latest.json").read_text())
    runs = data["runs"]
    assert {r["planner"] for r in runs} == {"RKP", "RKP+NPO", "KPIECE1/kinematic",
                                            "RRT/kinematic", "RRT/closed-loop"}
    for r in runs:
        assert all(f in r for f in FIELDS)
        assert r["scenario"] == "open-water" and r["seed"] == 0
        if r["verified"]:
            assert r["time_first_s"] <= 3.0 and r["length_m"] > data["references"][
                "open-water"]["length_m"] * 0.99
    assert any(r["verified"] for r in runs)
    report = (tmp_path / "report.md").read_text()
    assert "| open-water | RKP |" in report and "rksp / best peer" in report
    _check_goal_columns(report, runs)
    for png in ("time_to_first.png", "paths-open-water.png"):
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    first = time.perf_counter() - started
    # resumed: every run is already held, so nothing runs again
    started = time.perf_counter()
    assert main([*ARGS, "--out", str(tmp_path)]) == 0
    assert json.loads((tmp_path / "latest.json").read_text())["runs"] == runs
    assert time.perf_counter() - started < first


def _check_goal_columns(report: str, runs: list[dict[str, Any]]) -> None:
    """The best-peer row's RKP / SST and RKP / RRT columns: SST did not run ('-'); RRT's is
    RKP's time over the faster of RRT's two models, where one of them was verified."""
    header, _, row = report.split("## rksp / best peer")[1].strip().splitlines()[:3]
    cells = dict(zip([c.strip() for c in header.strip("|").split("|")],
                     [c.strip() for c in row.strip("|").split("|")], strict=True))
    assert cells["RKP time / SST"] == "-"
    times = {r["planner"]: float(r["time_first_s"]) for r in runs if r["verified"]}
    rrt = [t for p, t in times.items() if p.startswith("RRT/")]
    if "RKP" in times and rrt:
        assert float(cells["RKP time / RRT"]) == pytest.approx(times["RKP"] / min(rrt),
                                                                abs=6e-4)
    else:
        assert cells["RKP time / RRT"] == "-"
