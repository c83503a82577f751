"""Progress of long work on a terminal (Rich, on stderr): a plan's tree and refinement,
a mission's re-plans.

Shown only when stderr is a terminal and ``--quiet`` was not given; otherwise every
method is a no-op, so that piped output and the tests see the summary lines alone.
A plan's display is fed the same way in process and through a server: RKP's growth
(:meth:`PlanProgress.tree`: iterations, vertices, best distance to the goal (m),
elapsed of the budget (s)), then the first path (:meth:`PlanProgress.first_path`,
when the refinement starts), from :func:`rksp.planner.pipeline.plan`'s callbacks or
from the service's server-sent events (:meth:`PlanProgress.event`).
"""

from __future__ import annotations

from types import TracebackType
from typing import Any, Self

from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    ProgressColumn,
    SpinnerColumn,
    Task,
    TaskID,
    TextColumn,
)
from rich.text import Text


def stderr_console(quiet: bool) -> Console | None:
    """The console to draw progress on (stderr), or None when quiet or not a terminal."""
    console = Console(stderr=True)
    return None if quiet or not console.is_terminal else console


class _ElapsedOfBudget(ProgressColumn):
    """``12.3 / 30 s``: the task's elapsed wall time of its budget (its ``total``)."""

    def render(self, task: Task) -> Text:
        elapsed = task.elapsed or 0.0
        budget = f" / {task.total:g} s" if task.total else " s"
        return Text(f"{elapsed:5.1f}{budget}", style="progress.elapsed")


class Display:
    """A Rich progress display of one task on ``console`` (None: shows nothing)."""

    def __init__(self, console: Console | None, description: str,
                 total_s: float | None = None) -> None:
        self.active = console is not None
        self._progress = Progress(SpinnerColumn(), TextColumn("{task.description}"),
                                  BarColumn(bar_width=20), _ElapsedOfBudget(),
                                  console=console,
                                  transient=True, disable=console is None)
        self._task: TaskID = self._progress.add_task(description, total=total_s, start=False)

    def __enter__(self) -> Self:
        if self.active:
            self._progress.start()
            self._progress.start_task(self._task)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.stop()

    def stop(self) -> None:
        """Take the display off the terminal."""
        if self.active:
            self._progress.stop()

    def show(self, description: str, completed_s: float | None = None) -> None:
        """Say ``description``; move the bar to ``completed_s`` of the budget when given."""
        if self.active:
            self._progress.update(self._task, description=description, completed=completed_s,
                                  refresh=True)

    def note(self, line: str) -> None:
        """Print ``line`` above the display (it stays when the display goes)."""
        if self.active:
            self._progress.console.print(line, highlight=False)


class PlanProgress(Display):
    """The progress of one plan within ``budget_s`` s (a :class:`Display`)."""

    def __init__(self, console: Console | None, budget_s: float, refine: bool) -> None:
        super().__init__(console, "RKP: growing the tree", budget_s)
        self.refine = refine

    def tree(self, iterations: int, vertices: int, best_distance_m: float,
             elapsed_s: float) -> None:
        """RKP's tree: its size, the best vertex's distance to the goal (m), and the
        elapsed time of the budget (s)."""
        self.show(f"RKP: {vertices} vertices, {best_distance_m:.1f} m to the goal",
                  elapsed_s)

    def first_path(self, duration_s: float | None, length_m: float | None) -> None:
        """The first path exists; NPO refines it now."""
        if duration_s is not None and length_m is not None:
            self.note(f"first path: {length_m:.0f} m, {duration_s:.0f} s")
        if self.refine:
            self.show("NPO: pruning, refining")

    def event(self, event: dict[str, Any]) -> None:
        """One of the service's server-sent events (``progress``, ``first_path``,
        ``refined``, ``done``)."""
        name = event.get("event")
        if name == "progress":
            self.tree(int(event.get("iterations", 0)), int(event.get("vertices", 0)),
                      float(event.get("best_distance_m") or float("nan")),
                      float(event.get("elapsed_s") or 0.0))
        elif name == "first_path":
            self.first_path(event.get("duration_s"), event.get("length_m"))
        elif name == "refined":
            self.note(f"refined: version {event.get('version')},"
                      f" {event.get('refinement')}")
