"""One record per planning run, and the results file that keeps them (``latest.json``).

A record's key is (scenario, planner, seed, budget, code version): a re-run of the
harness skips the runs whose key is already in the file (resuming an interrupted run),
unless asked to start afresh.  The code version is a hash of the code that decides a
run's outcome (:func:`code_version`), so a change to the planner, the vehicle, the peer
driver or the harness's judging makes old records stale, and they are run again.

The file is rewritten (atomically: a temporary file renamed over it) after every run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rksp.planner.core.trajectory import json_value

ROOT = Path(__file__).resolve().parents[2]
#: the code whose change changes outcomes: the rksp packages, the peer driver's source,
#: and the harness modules that plan, judge or build scenarios
VERSIONED = ("dynamics", "planner", "mission", "bench/peers/src", "bench/peers/CMakeLists.txt",
             *(f"bench/harness/{m}" for m in ("astar.c", "families.py", "harbour.py",
                                               "judge.py", "occupancy.py", "peers.py",
                                               "peers_python.py",
                                               "planners.py", "reference.py", "missions.py")))
FORMAT = 1


@dataclass
class Record:
    """One run: where, what, with which seed and budget (s), and what came of it.

    ``solved``: the planner's own claim (an exact solution within the budget);
    ``verified``: solved and the judged trajectory passed the flyability check
    (:mod:`bench.harness.judge`), the only runs that count.  Times in s, lengths in m.
    ``path`` holds the judged trajectory's positions about every 10 m (for figures).
    """

    scenario: str
    planner: str
    seed: int
    budget_s: float
    code_version: str
    implementation: str
    model: str
    solved: bool
    verified: bool
    time_first_s: float | None = None
    time_total_s: float | None = None
    length_m: float | None = None
    duration_s: float | None = None
    vertices: int | None = None
    reason: str | None = None
    refinement: str | None = None
    model_length_m: float | None = None
    waypoints: int | None = None
    replanned_local_paths: int | None = None
    initial_length_m: float | None = None
    path: list[list[float]] = field(default_factory=list)

    @property
    def key(self) -> tuple[str, str, int, float, str]:
        """What makes two runs the same run."""
        return (self.scenario, self.planner, self.seed, self.budget_s, self.code_version)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Record:
        """A record from its JSON object (unknown keys are an error naming them)."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"record: unknown fields {', '.join(unknown)}")
        return cls(**data)


def code_version(root: Path = ROOT) -> str:
    """A 12-hex-digit hash of the files of :data:`VERSIONED` (their paths and bytes)."""
    digest = hashlib.sha256()
    for entry in VERSIONED:
        path = root / entry
        files = sorted(path.rglob("*")) if path.is_dir() else [path]
        for f in files:
            if f.is_file() and f.suffix in (".py", ".c", ".cpp", ".hpp", ".txt", ".json",
                                            ".toml") and "__pycache__" not in f.parts:
                digest.update(str(f.relative_to(root)).encode())
                digest.update(f.read_bytes())
    return digest.hexdigest()[:12]


@dataclass
class Results:
    """The results file: the runs, the references per scenario, and how they were made."""

    runs: list[Record] = field(default_factory=list)
    references: dict[str, dict[str, Any]] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)

    def keys(self) -> set[tuple[str, str, int, float, str]]:
        """Keys of the runs held."""
        return {r.key for r in self.runs}

    def add(self, records: list[Record]) -> None:
        """Add runs, replacing any of the same key."""
        new = {r.key for r in records}
        self.runs = [r for r in self.runs if r.key not in new] + records

    def to_json(self) -> dict[str, Any]:
        """``{"format", "meta", "references", "runs"}``."""
        return {"format": FORMAT, "meta": json_value(self.meta),
                "references": json_value(self.references),
                "runs": [json_value(dataclasses.asdict(r)) for r in self.runs]}

    @classmethod
    def load(cls, path: Path) -> Results:
        """The file at ``path`` (empty results when there is none)."""
        if not path.exists():
            return cls()
        data = json.loads(path.read_text())
        if data.get("format") != FORMAT:
            raise ValueError(f"{path}: format {data.get('format')!r}, expected {FORMAT}")
        return cls([Record.from_json(r) for r in data["runs"]], dict(data["references"]),
                   dict(data["meta"]))

    def save(self, path: Path) -> None:
        """Write atomically (a temporary file renamed over ``path``)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(json.dumps(self.to_json(), indent=1) + "\n")
        partial.replace(path)
