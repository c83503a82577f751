"""The benchmark: every planner on every scenario, one run at a time; results, report, figures.

Run: ``.venv/bin/python -m bench [--quick] [--out DIR]`` (default ``bench/results``);
writes ``DIR/latest.json`` (one record per run), ``DIR/report.md`` and PNG figures.
A re-run resumes: runs already in ``latest.json`` with the same key (scenario,
planner, seed, budget, code version) are skipped unless ``--fresh``.  The OMPL peers
run through their C++ driver (``bench/peers/build.sh``); without it, through OMPL's
Python bindings (RRT, KPIECE1 and EST on the kinematic model; the other peers are
then failed records with the reason), and the report says which ran.
``bench/README.md`` says what each figure means.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from bench.harness import planners as registry
from bench.harness import scenarios as catalogue
from bench.harness.peers import driver
from bench.harness.peers_python import ompl_version
from bench.harness.records import Results
from bench.harness.report import build_report
from bench.harness.runner import RunPlan, run

DEFAULT_OUT = Path(__file__).resolve().parent / "results"


@dataclass(frozen=True)
class Preset:
    """Scenarios, seeds, the search budget and NPO's extra budget (s) of a run."""

    scenarios: tuple[str, ...]
    seeds: int
    budget_s: float
    refine_budget_s: float


FULL = Preset(catalogue.ALL, 2, 10.0, 15.0)
QUICK = Preset(("open-water", "narrow-passage", "unknown-static", "dynamic", "ridge",
                "clutter-100"), 1, 3.0, 6.0)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="a few minutes: fewer scenarios, one seed, short budgets")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="results folder")
    parser.add_argument("--scenarios", help="comma-separated names (default: the preset's)")
    parser.add_argument("--planners", default="rksp,ompl",
                        help="rksp, ompl, a planner (SST), a model (kinematic), PLANNER/MODEL")
    parser.add_argument("--seeds", type=int, help="seeds 0..N-1 (default: the preset's)")
    parser.add_argument("--budget", type=float, help="s per planning call to the first path")
    parser.add_argument("--refine-budget", type=float, help="s NPO gets after RKP's path")
    parser.add_argument("--no-missions", action="store_true", help="skip the Table 2 missions")
    parser.add_argument("--fresh", action="store_true", help="ignore the runs already held")
    parser.add_argument("--report-only", action="store_true",
                        help="rebuild the report and figures from DIR/latest.json")
    return parser


def _plan(args: argparse.Namespace) -> RunPlan:
    preset = QUICK if args.quick else FULL
    names = (tuple(s.strip() for s in args.scenarios.split(",") if s.strip())
             if args.scenarios else preset.scenarios)
    for name in names:
        catalogue.scenario(name)          # a clear error for an unknown name
    chosen = registry.select(args.planners)
    if driver() is None and any(p in registry.PEERS for p in chosen):
        if ompl_version() is None:
            print("OMPL peers left out: their driver is not built (run bench/peers/build.sh)"
                  " and OMPL's Python bindings are not installed", file=sys.stderr)
            chosen = [p for p in chosen if p not in registry.PEERS]
        else:
            print("OMPL peers: no C++ driver (bench/peers/build.sh); running OMPL's Python"
                  " bindings (RRT, KPIECE1, EST on the kinematic model; the others are"
                  " failed records)", file=sys.stderr)
    seeds = args.seeds if args.seeds is not None else preset.seeds
    budget = args.budget if args.budget is not None else preset.budget_s
    refine = args.refine_budget if args.refine_budget is not None else preset.refine_budget_s
    for label, value in (("--seeds", seeds), ("--budget", budget), ("--refine-budget", refine)):
        if value <= 0:
            raise SystemExit(f"{label}: must be positive, got {value}")
    return RunPlan(names, tuple(chosen), tuple(range(seeds)), budget, refine,
                   not args.no_missions)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark (or rebuild its report); 0 when it completed."""
    args = _parser().parse_args(argv)
    out = args.out.resolve()
    if args.report_only:
        results = Results.load(out / "latest.json")
    else:
        try:
            plan = _plan(args)
        except ValueError as err:
            raise SystemExit(str(err)) from None
        print(f"{len(plan.scenarios)} scenarios x {len(plan.planners)} planners x"
              f" {len(plan.seeds)} seeds; every budget spent in full: {plan.bound_s():.0f} s",
              flush=True)
        started = time.perf_counter()
        results = run(plan, out, fresh=args.fresh, log=lambda line: print(line, flush=True))
        results.meta["command"] = shlex.join(["python", "-m", "bench", *(argv or sys.argv[1:])])
        results.meta["elapsed_s"] = round(time.perf_counter() - started, 1)
        results.save(out / "latest.json")
    build_report(results, out)
    print(f"wrote {out / 'latest.json'}, {out / 'report.md'} and the figures", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
