"""``rksp replan``, ``serve``, ``worker``, ``plot`` and ``export``: thin wrappers over
the SDK, the service and the figure and export modules.

Each returns its exit code (:mod:`rksp.service.cli_common`); the modules behind a
command are imported when it runs, so that the planner alone installs and runs
the commands that need nothing else.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import typer

from rksp.service.cli_common import (
    EXIT_BAD_INPUT,
    EXIT_NOT_REACHED,
    EXIT_OK,
    CliError,
    planner_client,
    read_json,
    read_scenario,
    write_json,
)


def obstacle_list(path: Path | None, option: str) -> list[dict[str, Any]]:
    """The JSON list of objects in ``path`` (none without a file); :class:`CliError`
    naming the file and ``option`` otherwise."""
    if path is None:
        return []
    items = read_json(path, f"{option} file")
    if not isinstance(items, list) or not all(isinstance(i, dict) for i in items):
        raise CliError(f"{path} ({option}): must be a JSON list of obstacle objects"
                       " (docs/scenario-format.md)")
    return items


def run_replan(plan_id: str, server: str, api_key: str | None, version: int, t: float,
               files: dict[str, Path | None], remove: list[str], state: Path | None,
               output: Path | None) -> int:
    """``rksp replan``: ``POST /replan`` of ``version`` of ``plan_id`` at ``t`` (s) with the
    obstacles of ``files`` (``add``, ``update``, ``moving``: paths of JSON lists) and the
    ``remove`` ids; 0 unless no safe re-plan was found (1)."""
    if not math.isfinite(t) or t < 0.0:
        raise CliError(f"--t: must be a finite mission time >= 0 s, got {t}")
    lists = {key: obstacle_list(path, f"--{key}") for key, path in files.items()}
    reported = None
    if state is not None:
        reported = read_json(state, "--state file")
        if not isinstance(reported, dict):
            raise CliError(f"{state} (--state): must be a JSON object (position, attitude,"
                           " velocity, rates)")
    with planner_client(server, api_key) as client:
        answer = client.replan(plan_id, version, t, state=reported, add=lists["add"],
                               update=lists["update"], remove=remove, moving=lists["moving"])
    if output is not None:
        write_json(answer.model_dump(mode="json"), output)
    line = f"{answer.status}: plan {answer.plan_id} version {answer.version}"
    if answer.method is not None:
        line += f", {answer.method}"
    if answer.section:
        line += (f"; {len(answer.section)} samples from t={answer.section_from_t:g} s"
                 f" to t={answer.section[-1].t:g} s")
    latency = answer.stats.get("latency_ms")
    if latency is not None:
        line += f"; {latency:.0f} ms"
    if answer.refinement_follows:
        line += f"; the refined plan follows as version {answer.version + 1}"
    print(line)
    return EXIT_NOT_REACHED if answer.status == "NO_SAFE_REPLAN" else EXIT_OK


def _settings() -> Any:
    """The service's settings from the ``RKSP_*`` variables; :class:`CliError` (2)
    naming the variable when one is malformed."""
    from rksp.service.settings import Settings, SettingsError

    try:
        return Settings.from_env()
    except SettingsError as err:
        raise CliError(str(err)) from None


def run_serve(host: str, port: int) -> int:
    """``rksp serve``: the REST service on ``host``:``port`` until stopped."""
    import uvicorn

    try:
        from rksp.service.app import create_app
    except ImportError as err:
        raise CliError(f"rksp serve needs the rksp-client distribution (the wire types):"
                       f" pip install ./clients ({err})") from None
    uvicorn.run(create_app(_settings()), host=host, port=port, log_level="info")
    return EXIT_OK


def run_worker_command(burst: bool, name: str | None) -> int:
    """``rksp worker``: a planning worker of the Redis scale-out
    (:func:`rksp.service.worker.run_worker`: 0 on a clean stop, 2 bad settings, 3 Redis
    unreachable)."""
    from rksp.service.worker import run_worker

    return int(run_worker(_settings(), burst=burst, name=name))


def run_plot(source: Path, output: Path, scenario: str | None) -> int:
    """``rksp plot``: the figure of a plan or run file (``scenario``: a scenario file or
    built-in name, for a document without one)."""
    from rksp.service.plot_input import PlotError
    from rksp.service.plots import plot_file

    if not source.is_file():
        raise CliError(f"{source}: no such file")
    raw = None if scenario is None else read_scenario(scenario)
    if raw is not None and not isinstance(raw, dict):
        raise CliError(f"{scenario} (--scenario): must be a scenario's JSON object")
    try:
        plot_file(source, output, scenario=raw)
    except PlotError as err:   # the field and the reason
        raise CliError(err.message if err.field == "source" else f"{source}: {err}") from None
    print(f"plot written to {output}")
    return EXIT_OK


def parse_origin(text: str | None) -> tuple[float, float] | None:
    """``LAT,LON`` (deg) as a pair; ``typer.BadParameter`` (a usage error, exit 2) when it
    is not two numbers (their range is the exporter's check).  Also the ``--origin``
    option's callback, which checks the text and keeps it."""
    if text is None:
        return None
    try:
        lat, lon = (float(p) for p in text.split(","))
    except ValueError:
        raise typer.BadParameter(f"must be LAT,LON in degrees (e.g. 43.1,5.9), got {text!r}")\
            from None
    return lat, lon


def checked_origin(text: str | None) -> str | None:
    """Typer callback of ``--origin``: ``text`` if :func:`parse_origin` takes it."""
    parse_origin(text)
    return text


def run_export(plan_file: Path, fmt: str, origin: tuple[float, float] | None,
               frame_id: str, output: Path | None) -> int:
    """``rksp export``: the plan file in ``fmt``, to ``output`` or stdout."""
    try:
        from rksp_client.export import ExportError, export_plan
    except ImportError as err:
        raise CliError(f"rksp export needs the rksp-client distribution: pip install"
                       f" ./clients ({err})") from None
    plan = read_json(plan_file, "plan file")
    if not isinstance(plan, dict):
        raise CliError(f"{plan_file}: must be a plan's JSON object")
    try:
        text = export_plan(plan, fmt, origin=origin, frame_id=frame_id)
    except ExportError as err:
        raise CliError(f"{plan_file}: {err}", EXIT_BAD_INPUT) from None
    if output is None:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
        return EXIT_OK
    try:
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(text, encoding="utf-8")
    except OSError as err:
        raise CliError(f"{output}: cannot write ({err})") from None
    print(f"{fmt} written to {output}", file=sys.stderr)
    return EXIT_OK
