"""Project contracts: import layering, static checks, the CLI demo, no ../shared at run time."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from rksp.planner.core.scenario import builtin_names, builtin_scenario

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("dynamics", "planner", "mission", "service", "clients", "bench")
#: the folders that make up the ``rksp`` namespace, as the wheel installs them
NAMESPACE = ("dynamics", "planner", "mission", "service")


def _tool(name: str) -> str:
    found = shutil.which(name, path=str(Path(sys.executable).parent)) or shutil.which(name)
    assert found, f"{name} is a dev dependency: pip install -e '.[dev]'"
    return found


def _run(*cmd: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)


@pytest.fixture(scope="module")
def namespace_tree(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """An environment whose PYTHONPATH/MYPYPATH hold the installed layout of the source
    tree (``rksp/dynamics`` ... as links to the folders, ``rksp_client``), for the tools
    that read packages from the file system (import-linter, mypy)."""
    tree = tmp_path_factory.mktemp("layout")
    (tree / "rksp").mkdir()
    for folder in NAMESPACE:
        (tree / "rksp" / folder).symlink_to(ROOT / folder, target_is_directory=True)
    (tree / "rksp_client").symlink_to(ROOT / "clients" / "rksp_client",
                                      target_is_directory=True)
    return dict(os.environ, PYTHONPATH=str(tree), MYPYPATH=str(tree))


def test_import_contracts_hold(namespace_tree: dict[str, str]) -> None:
    result = _run(_tool("lint-imports"), "--no-cache", env=namespace_tree)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "3 kept, 0 broken" in result.stdout


def test_a_wrong_import_breaks_the_contracts(tmp_path: Path) -> None:
    """The contracts are not vacuous: a core module importing a stage, a stage importing
    the mission, and the client importing the planner each break one."""
    tree = tmp_path / "layout"
    (tree / "rksp").mkdir(parents=True)
    skip = shutil.ignore_patterns("__pycache__", "*.json")
    for folder in NAMESPACE:
        shutil.copytree(ROOT / folder, tree / "rksp" / folder, ignore=skip)
    shutil.copytree(ROOT / "clients" / "rksp_client", tree / "rksp_client", ignore=skip)
    (tree / "rksp" / "planner" / "core" / "wrong.py").write_text(
        "from rksp.planner.lrk import replanner\n")
    (tree / "rksp" / "planner" / "npo" / "wrong.py").write_text("import rksp.mission.flight\n")
    (tree / "rksp_client" / "wrong.py").write_text("import rksp.planner.pipeline\n")
    result = _run(_tool("lint-imports"), "--no-cache",
                  env=dict(os.environ, PYTHONPATH=str(tree)))
    assert result.returncode != 0
    assert "0 kept, 3 broken" in result.stdout, result.stdout
    for arrow in ("rksp.planner.core.wrong -> rksp.planner.lrk.replanner",
                  "rksp.planner.npo.wrong -> rksp.mission.flight",
                  "rksp_client.wrong -> rksp.planner.pipeline"):
        assert arrow in result.stdout, result.stdout


def test_ruff_is_clean() -> None:
    result = _run(_tool("ruff"), "check", *PACKAGES, "tests")
    assert result.returncode == 0, result.stdout + result.stderr


def test_mypy_is_clean(namespace_tree: dict[str, str]) -> None:
    packages = [arg for folder in NAMESPACE for arg in ("-p", f"rksp.{folder}")]
    result = _run(_tool("mypy"), *packages, "-p", "rksp_client", "-p", "bench",
                  env=namespace_tree)
    assert result.returncode == 0, result.stdout + result.stderr


def test_no_code_reads_the_shared_folder() -> None:
    offenders = []
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            if "../shared" in path.read_text(encoding="utf-8"):
                offenders.append(str(path))
    assert not offenders


def test_public_scenarios_are_built_in() -> None:
    names = builtin_names()
    assert names == ("dynamic", "maze-like", "narrow-passage", "open-water", "river-crossing",
                     "unknown-static")
    for name in names:
        assert {"bounds", "start", "goal", "obstacles"} <= set(builtin_scenario(name))


def test_cli_demo_prints_figures_and_writes_png(tmp_path: Path) -> None:
    plot = tmp_path / "demo.png"
    env = dict(os.environ, MPLBACKEND="Agg")
    result = subprocess.run([sys.executable, "-m", "rksp.service.cli", "demo", "--plot", str(plot)],
                            cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 0, result.stderr
    assert "radius 31." in result.stdout
    assert "depth step 30 -> 50 m" in result.stdout
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_rejects_unknown_command() -> None:
    result = subprocess.run([sys.executable, "-m", "rksp.service.cli", "fly"], cwd=ROOT,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr == "rksp: No such command 'fly'. (try 'rksp --help')\n"


@pytest.mark.parametrize("figure", ["31.0 m", "2.55 m", "1.088 m/s"])
def test_readme_states_the_documented_figures(figure: str) -> None:
    assert figure in (ROOT / "README.md").read_text(encoding="utf-8")
