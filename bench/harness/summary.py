"""Figures per scenario and planner, from the runs: what the report and the plots show.

Only verified runs (solved, and the judged trajectory passed the flyability check) give
times, lengths and durations; the success rate counts them over all runs.  Medians and
90th percentiles are over the verified runs, except the time to the first path that
compares planners (``time_to_first_s``, :func:`versus`): its median is over all runs,
a run without a verified path counting as never finding one (as OMPL's benchmarks count
an unsolved run at the time limit), so a planner that fails often is not judged by its
lucky runs alone.  Ratios are to the scenario's reference: length / reference length,
duration / (reference length / planning speed).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from bench.harness.records import Record


@dataclass(frozen=True)
class Cell:
    """One planner on one scenario: runs, verified runs (and solved ones that failed the
    check), medians and the 90th percentile of the time to the first solution (s),
    medians of length (m), duration (s), tree vertices, the ratios to the reference,
    and the refinement outcomes (RKP+NPO)."""

    scenario: str
    planner: str
    runs: int
    verified: int
    unverified_solutions: int
    time_median_s: float | None
    time_p90_s: float | None
    length_median_m: float | None
    duration_median_s: float | None
    vertices_median: float | None
    length_ratio: float | None
    duration_ratio: float | None
    refinements: dict[str, int]
    replanned_median: float | None
    #: s, the median time to the first verified path over all runs (an unverified run
    #: never finds one); None when fewer than half the runs found one
    time_to_first_s: float | None = None

    @property
    def success_rate(self) -> float:
        """Verified runs over all runs."""
        return self.verified / self.runs if self.runs else 0.0


def _median(values: Iterable[float | int | None]) -> float | None:
    kept = [float(v) for v in values if v is not None]
    return float(np.median(kept)) if kept else None


def _median_time_to_first(records: list[Record]) -> float | None:
    times = [float(r.time_first_s) if r.verified and r.time_first_s is not None
             else math.inf for r in records]
    middle = float(np.median(times)) if times else math.inf
    return middle if math.isfinite(middle) else None


def _p90(values: Iterable[float | None]) -> float | None:
    kept = [float(v) for v in values if v is not None]
    return float(np.percentile(kept, 90)) if kept else None


def cell(records: list[Record], reference: dict[str, float | None] | None) -> Cell:
    """The figures of one scenario-planner pair's runs (all of one scenario and planner)."""
    ok = [r for r in records if r.verified]
    length = _median(r.length_m for r in ok)
    duration = _median(r.duration_s for r in ok)
    ref_length = None if reference is None else reference.get("length_m")
    ref_duration = None if reference is None else reference.get("duration_s")
    refinements: dict[str, int] = {}
    for r in records:
        if r.refinement is not None:
            refinements[r.refinement] = refinements.get(r.refinement, 0) + 1
    return Cell(records[0].scenario, records[0].planner, len(records), len(ok),
                sum(r.solved and not r.verified for r in records),
                _median(r.time_first_s for r in ok), _p90(r.time_first_s for r in ok),
                length, duration, _median(r.vertices for r in ok),
                None if length is None or not ref_length else length / ref_length,
                None if duration is None or not ref_duration else duration / ref_duration,
                refinements, _median(r.replanned_local_paths for r in records),
                _median_time_to_first(records))


def cells(records: list[Record], references: dict[str, dict[str, float | None]]
          ) -> dict[tuple[str, str], Cell]:
    """Every scenario-planner pair's figures, keyed (scenario, planner), in run order."""
    groups: dict[tuple[str, str], list[Record]] = {}
    for r in records:
        groups.setdefault((r.scenario, r.planner), []).append(r)
    return {key: cell(group, references.get(key[0])) for key, group in groups.items()}


@dataclass(frozen=True)
class Versus:
    """rksp against the best peer on one scenario: time to the first path (RKP's median
    over the fastest peer's, both over all runs: ``Cell.time_to_first_s``) and path length
    (RKP+NPO's median over the shortest peer's median); peers count only when at least
    half their runs are verified."""

    scenario: str
    time_peer: str | None
    time_ratio: float | None
    length_peer: str | None
    length_ratio: float | None


def versus(table: dict[tuple[str, str], Cell], scenario: str,
           peers: Iterable[str]) -> Versus:
    """The ratios rksp / best peer on ``scenario`` (see :class:`Versus`)."""
    able = [table[(scenario, p)] for p in peers
            if (scenario, p) in table and table[(scenario, p)].success_rate >= 0.5]
    rkp, npo = table.get((scenario, "RKP")), table.get((scenario, "RKP+NPO"))
    fastest = min((c for c in able if c.time_to_first_s), default=None,
                  key=lambda c: c.time_to_first_s or 0.0)
    shortest = min((c for c in able if c.length_median_m),
                   key=lambda c: c.length_median_m or 0.0, default=None)
    time_ratio = (rkp.time_to_first_s / fastest.time_to_first_s
                  if rkp and rkp.time_to_first_s and fastest and fastest.time_to_first_s
                  else None)
    length_ratio = (npo.length_median_m / shortest.length_median_m
                    if npo and npo.length_median_m and shortest and shortest.length_median_m
                    else None)
    return Versus(scenario, fastest.planner if fastest else None, time_ratio,
                  shortest.planner if shortest else None, length_ratio)
