"""Packaging: the wheels of ``rksp`` and ``rksp-client``, installed into fresh venvs.

The source tree is copied to a temporary folder and both distributions are built
there (``pip wheel``), so that nothing (``build/``, ``*.egg-info``) is left in the
checkout.  One fresh virtual environment gets both wheels and runs the ``rksp``
console script from an unrelated folder, the checkout on neither ``sys.path`` nor
``PYTHONPATH``; a second one gets only the client, which must not drag in the planner.
Dependencies come from the package index (pip's cache is used); the compiled-C cache
of the CLI (``$RKSP_CACHE_DIR``, default ``~/.cache/rksp``) is shared.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
import tomllib
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: seconds; building may fetch setuptools into an isolated build environment
BUILD_TIMEOUT = 600
#: seconds; installing resolves CasADi, FCL, matplotlib ... from the index
INSTALL_TIMEOUT = 900
#: seconds; one ``rksp`` command (a few seconds each when the C cache is warm)
RUN_TIMEOUT = 300
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: what a build, a run or a tool leaves in a source tree: not copied to the build folder
NOT_SOURCE = shutil.ignore_patterns(".git", ".venv", "build", "dist", "*.egg-info",
                                    "__pycache__", "*.pyc", ".*_cache")
#: environment variables that could put the checkout (or another tree) on ``sys.path``
LEAKY_VARIABLES = ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "PYTHONUSERBASE",
                   "VIRTUAL_ENV", "__PYVENV_LAUNCHER__")

#: run in the planner venv: where ``rksp`` and its package data were found
WHERE_IS_RKSP = textwrap.dedent("""
    import json, os, sys
    from importlib import resources
    import rksp, rksp.dynamics, rksp.planner, rksp.mission, rksp.service
    scenarios = resources.files("rksp.planner").joinpath("scenarios")
    print(json.dumps({
        "namespace_file": getattr(rksp, "__file__", None),
        "namespace_path": [str(p) for p in rksp.__path__],
        "modules": [m.__file__ for m in (rksp.dynamics, rksp.planner, rksp.mission,
                                         rksp.service)],
        "scenarios": sorted(f.name for f in scenarios.iterdir()),
        "vehicle_table": resources.files("rksp.dynamics").joinpath("vehicle.toml").is_file(),
        "sys_path": [os.path.abspath(p) for p in sys.path],
        "prefix": sys.prefix,
        "base_prefix": sys.base_prefix,
    }))
""")

#: run in the client venv: what of the planner (and of its dependencies) can be imported
WHAT_DOES_THE_CLIENT_SEE = textwrap.dedent("""
    import importlib.metadata, importlib.util, json, os, sys
    import rksp_client
    seen = {"client": rksp_client.__file__, "version": rksp_client.__version__,
            "distributions": sorted(d.metadata["Name"].lower().replace("_", "-")
                                    for d in importlib.metadata.distributions()),
            "sys_path": [os.path.abspath(p) for p in sys.path]}
    try:
        import casadi
    except ModuleNotFoundError:
        seen["casadi"] = None
    else:
        seen["casadi"] = casadi.__file__
    try:
        import rksp
    except ModuleNotFoundError:
        seen["rksp"] = None
    else:
        seen["rksp"] = [str(p) for p in getattr(rksp, "__path__", [])]
        seen["rksp_planner"] = importlib.util.find_spec("rksp.planner") is not None
    print(json.dumps(seen))
""")


@dataclass(frozen=True)
class Wheels:
    """The two wheels and the copy of the source tree they were built from."""

    rksp: Path
    client: Path
    source: Path


def _isolated_env() -> dict[str, str]:
    """The current environment without what could leak the checkout onto ``sys.path``.

    Returns
    -------
    dict[str, str]
        ``os.environ`` without :data:`LEAKY_VARIABLES`, with user site-packages off and
        pip non-interactive.  Index settings (pip configuration, ``PIP_*``) and
        ``RKSP_CACHE_DIR`` are kept.
    """
    env = {k: v for k, v in os.environ.items() if k not in LEAKY_VARIABLES}
    env.update(PYTHONNOUSERSITE="1", PIP_NO_INPUT="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
    return env


def _run(cmd: list[str | Path], cwd: Path, timeout: float) -> subprocess.CompletedProcess[str]:
    """Run ``cmd`` in ``cwd`` with :func:`_isolated_env`; assert that it exits 0.

    Parameters
    ----------
    cmd
        The program and its arguments.
    cwd
        The working directory (never the checkout).
    timeout
        Seconds before the command is killed and the test fails.

    Returns
    -------
    subprocess.CompletedProcess[str]
        The finished process, its standard output and error captured as text.
    """
    assert not cwd.resolve().is_relative_to(ROOT), f"{cwd} is inside the checkout {ROOT}"
    result = subprocess.run([str(part) for part in cmd], cwd=cwd, env=_isolated_env(),
                            capture_output=True, text=True, timeout=timeout, check=False)
    assert result.returncode == 0, _report(result)
    return result


def _report(result: subprocess.CompletedProcess[str]) -> str:
    """The command, exit status, standard output and standard error of ``result``.

    Parameters
    ----------
    result
        A finished process run with captured text output.

    Returns
    -------
    str
        A multi-line failure message.
    """
    command = " ".join(str(part) for part in result.args)
    return (f"`{command}` exited {result.returncode}\n"
            f"--- stdout ---\n{result.stdout}\n--- stderr ---\n{result.stderr}")


def _bin(venv: Path, program: str) -> Path:
    """The path of ``program`` installed into the virtual environment ``venv``.

    Parameters
    ----------
    venv
        The root folder of a virtual environment.
    program
        The name of an executable (``python``, a console script).

    Returns
    -------
    Path
        ``venv/bin/program`` (``venv/Scripts/program.exe`` on Windows).
    """
    if os.name == "nt":
        return venv / "Scripts" / f"{program}.exe"
    return venv / "bin" / program


def _make_venv(folder: Path, *wheels: Path) -> Path:
    """A fresh virtual environment (no system site-packages) with ``wheels`` installed.

    Parameters
    ----------
    folder
        An empty temporary folder; the venv is created in ``folder / "venv"``.
    wheels
        Wheel files to install, their dependencies from the package index.

    Returns
    -------
    Path
        The root of the virtual environment.
    """
    venv = folder / "venv"
    _run([sys.executable, "-m", "venv", venv], cwd=folder, timeout=INSTALL_TIMEOUT)
    _run([_bin(venv, "python"), "-m", "pip", "install", *wheels], cwd=folder,
         timeout=INSTALL_TIMEOUT)
    return venv


def _python_json(venv: Path, script: str, cwd: Path) -> Any:
    """Run ``script`` with the venv's interpreter in ``cwd``; decode what it prints.

    Parameters
    ----------
    venv
        The root of a virtual environment.
    script
        Python source that prints one JSON document on its last line.
    cwd
        The working directory (an unrelated temporary folder).

    Returns
    -------
    Any
        The decoded JSON.
    """
    result = _run([_bin(venv, "python"), "-c", script], cwd=cwd, timeout=RUN_TIMEOUT)
    return json.loads(result.stdout.splitlines()[-1])


def _assert_outside_checkout(paths: list[str]) -> None:
    """Assert that none of ``paths`` (``sys.path`` entries, module files) is in the checkout.

    Parameters
    ----------
    paths
        Absolute file system paths (``sys.path`` as made absolute by the process itself:
        its empty entry is *its* working directory).
    """
    inside = [p for p in paths if Path(p).resolve().is_relative_to(ROOT)]
    assert not inside, f"the checkout {ROOT} leaked onto sys.path: {inside}"


def _single(folder: Path, pattern: str) -> Path:
    """The one file in ``folder`` matching ``pattern``.

    Parameters
    ----------
    folder
        Where to look.
    pattern
        A glob pattern such as ``rksp-*.whl``.

    Returns
    -------
    Path
        The matching file; the test fails unless there is exactly one.
    """
    found = sorted(folder.glob(pattern))
    assert len(found) == 1, f"expected one {pattern} in {folder}, found {found}"
    return found[0]


@pytest.fixture(scope="module")
def wheels(tmp_path_factory: pytest.TempPathFactory) -> Wheels:
    """Both wheels, built from a temporary copy of the working tree."""
    folder = tmp_path_factory.mktemp("build")
    source = folder / "source"
    shutil.copytree(ROOT, source, ignore=NOT_SOURCE, symlinks=True)
    dist = folder / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", dist, source,
          source / "clients"], cwd=folder, timeout=BUILD_TIMEOUT)
    return Wheels(rksp=_single(dist, "rksp-*.whl"), client=_single(dist, "rksp_client-*.whl"),
                  source=source)


@pytest.fixture(scope="module")
def planner_venv(tmp_path_factory: pytest.TempPathFactory, wheels: Wheels) -> Path:
    """A fresh venv with the ``rksp`` and ``rksp-client`` wheels installed."""
    return _make_venv(tmp_path_factory.mktemp("planner-venv"), wheels.rksp, wheels.client)


@pytest.fixture(scope="module")
def client_venv(tmp_path_factory: pytest.TempPathFactory, wheels: Wheels) -> Path:
    """A fresh venv with only the ``rksp-client`` wheel installed."""
    return _make_venv(tmp_path_factory.mktemp("client-venv"), wheels.client)


def test_rksp_wheel_installs_under_the_rksp_namespace_only(wheels: Wheels) -> None:
    names = set(zipfile.ZipFile(wheels.rksp).namelist())
    assert "rksp/planner/scenarios/open-water.json" in names
    assert "rksp/dynamics/vehicle.toml" in names
    assert "rksp/__init__.py" not in names, "rksp is a PEP 420 namespace"
    top_level = {name.split("/", 1)[0] for name in names}
    stray = {t for t in top_level if t != "rksp" and not t.endswith(".dist-info")}
    assert not stray, f"top-level entries besides rksp/ in the wheel: {sorted(stray)}"
    assert not top_level & {"dynamics", "planner", "mission", "service", "clients", "tests"}


def test_rksp_wheel_holds_every_module_and_data_file_of_the_source(wheels: Wheels) -> None:
    """Every ``.py`` file of the mapped folders is installed (a sub-package missing from
    ``[tool.setuptools] packages`` would not be), and every declared data file is too."""
    config = tomllib.loads((wheels.source / "pyproject.toml").read_text(encoding="utf-8"))
    setuptools = config["tool"]["setuptools"]
    expected: set[str] = set()
    for package, folder in setuptools["package-dir"].items():
        prefix = package.replace(".", "/")
        root = wheels.source / folder
        expected |= {f"{prefix}/{p.relative_to(root).as_posix()}" for p in root.rglob("*.py")}
    for package, patterns in setuptools["package-data"].items():
        root = wheels.source / setuptools["package-dir"][package]
        prefix = package.replace(".", "/")
        for pattern in patterns:
            matched = {f"{prefix}/{p.relative_to(root).as_posix()}" for p in root.glob(pattern)}
            assert matched, f"package-data {package}: {pattern} matches no source file"
            expected |= matched
    missing = expected - set(zipfile.ZipFile(wheels.rksp).namelist())
    assert not missing, f"source files missing from the wheel: {sorted(missing)}"


def test_client_wheel_holds_the_client_only(wheels: Wheels) -> None:
    names = set(zipfile.ZipFile(wheels.client).namelist())
    assert {"rksp_client/__init__.py", "rksp_client/py.typed",
            "rksp_client/export/__init__.py"} <= names
    top_level = {name.split("/", 1)[0] for name in names}
    assert {t for t in top_level if not t.endswith(".dist-info")} == {"rksp_client"}


def test_installed_rksp_is_the_wheel_not_the_checkout(wheels: Wheels, planner_venv: Path,
                                                      tmp_path: Path) -> None:
    seen = _python_json(planner_venv, WHERE_IS_RKSP, tmp_path)
    assert Path(seen["prefix"]).resolve() == planner_venv.resolve()
    assert seen["prefix"] != seen["base_prefix"]
    assert seen["namespace_file"] is None, "rksp must be a namespace package (no __init__)"
    for found in (*seen["namespace_path"], *seen["modules"]):
        assert Path(found).resolve().is_relative_to(planner_venv.resolve()), found
    _assert_outside_checkout(seen["sys_path"])
    scenarios = sorted(p.name for p in (wheels.source / "planner" / "scenarios").glob("*.json"))
    assert seen["scenarios"] == scenarios
    assert seen["vehicle_table"]


@pytest.mark.slow   # the whole demo again (the checkout's is tests/test_project.py's)
def test_demo_runs_from_the_installed_wheel(planner_venv: Path, tmp_path: Path) -> None:
    result = _run([_bin(planner_venv, "rksp"), "demo", "--plot", "demo.png"], cwd=tmp_path,
                  timeout=RUN_TIMEOUT)
    assert "turning circle under autopilot" in result.stdout, _report(result)
    assert "radius 31." in result.stdout, _report(result)
    assert (tmp_path / "demo.png").read_bytes()[:8] == PNG_SIGNATURE
    assert (tmp_path / "rksp-demo-plan.png").read_bytes()[:8] == PNG_SIGNATURE
    payload = json.loads((tmp_path / "rksp-demo-plan.json").read_text(encoding="utf-8"))
    assert payload["status"] == "EXACT", _report(result)
    assert payload["trajectory"], "an EXACT plan has a trajectory"


def test_plan_of_a_builtin_scenario_from_the_installed_wheel(planner_venv: Path,
                                                             tmp_path: Path) -> None:
    result = _run([_bin(planner_venv, "rksp"), "plan", "maze-like", "--no-refine",
                   "--seed", "0", "-o", "plan.json"], cwd=tmp_path, timeout=RUN_TIMEOUT)
    assert result.stdout.startswith("EXACT"), _report(result)
    payload = json.loads((tmp_path / "plan.json").read_text(encoding="utf-8"))
    assert set(payload) == {"status", "refinement", "message", "trajectory", "waypoints",
                            "stats", "scenario", "plot"}
    assert payload["status"] == "EXACT"
    assert payload["trajectory"] and payload["waypoints"]
    assert payload["stats"]["rkp"]["seed"] == 0
    assert payload["refinement"] == "NOT_REQUESTED"


def test_client_alone_installs_nothing_of_the_planner(client_venv: Path,
                                                      tmp_path: Path) -> None:
    seen = _python_json(client_venv, WHAT_DOES_THE_CLIENT_SEE, tmp_path)
    assert Path(seen["client"]).resolve().is_relative_to(client_venv.resolve())
    _assert_outside_checkout(seen["sys_path"])
    assert seen["casadi"] is None, f"casadi importable from {seen['casadi']}"
    assert seen["rksp"] is None or not seen["rksp_planner"], f"rksp found at {seen['rksp']}"
    assert "rksp-client" in seen["distributions"]
    assert not {"rksp", "casadi", "python-fcl"} & set(seen["distributions"])
