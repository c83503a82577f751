"""What a re-planning call takes and gives: obstacle updates, statuses, results."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from rksp.planner.core.moving import MovingObstacle
from rksp.planner.core.scenario import Obstacle
from rksp.planner.core.trajectory import Trajectory


class ReplanStatus(StrEnum):
    """Outcome of a re-planning call."""

    STILL_VALID = "STILL_VALID"
    REPLANNED = "REPLANNED"
    NO_SAFE_REPLAN = "NO_SAFE_REPLAN"


@dataclass(frozen=True)
class ObstacleUpdate:
    """Static obstacles added or updated (by id), removed ids, and moving obstacles."""

    static: tuple[Obstacle, ...] = ()
    removed: tuple[str, ...] = ()
    moving: tuple[MovingObstacle, ...] = ()


@dataclass(frozen=True)
class ReplanResult:
    """The new plan (the old one for STILL_VALID), its version, and what was tried."""

    status: ReplanStatus
    trajectory: Trajectory
    version: int
    method: str | None = None
    tried: tuple[dict[str, Any], ...] = ()
    stats: dict[str, Any] = field(default_factory=dict)



def updated_obstacles(known: Sequence[Obstacle], update: ObstacleUpdate) -> list[Obstacle]:
    """Known static obstacles with the update's additions, replacements and removals."""
    replaced = {ob.id for ob in update.static} | set(update.removed)
    return [ob for ob in known if ob.id not in replaced] + list(update.static)
