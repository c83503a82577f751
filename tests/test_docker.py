"""The container files in ``docker/``, checked without a Docker engine.

No engine runs on the development machines or in CI, so the image is never built
here: the Dockerfile is read by a small parser of its own (instructions and their
arguments, continuation lines, comments, stages) and the compose file by
``yaml.safe_load`` when PyYAML is installed, else by a reader of the small YAML
subset the file is written in (block mappings and sequences, flow sequences,
scalars; anything else is refused, so the file stays in that subset).  What is
checked: the stages and their base, the non-root user, the health check, the port
and command, gcc and the warm compiled cache, the COPY sources against the tree
and the ignore file, no package-registry host; the topology's services and their
wiring to Redis.
"""

from __future__ import annotations

import ast
import fnmatch
import json
import re
import shlex
import tomllib
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

import pytest

from rksp.planner.core.scenario import builtin_names
from rksp.service.cli import parse_command

ROOT = Path(__file__).resolve().parent.parent
DOCKER = ROOT / "docker"
DOCKERFILE = DOCKER / "Dockerfile"
DOCKERIGNORE = DOCKER / "Dockerfile.dockerignore"
COMPOSE = DOCKER / "compose.yaml"
#: the base image every stage starts from
PYTHON_311 = re.compile(r"^python:3\.11(\.\d+)?(-slim)?(-[a-z]+)?$")
#: package-registry hosts (and the flags that point pip at one) the files must not name
REGISTRY_NAMES = ("pypi.org", "pypi.python.org", "files.pythonhosted", "pythonhosted.org",
                  "docker.io", "registry-1.docker", "ghcr.io", "quay.io", "gcr.io",
                  "--index-url", "--extra-index-url", "PIP_INDEX_URL", "PIP_EXTRA_INDEX_URL")
REDIS_URL = "redis://redis:6379/0"
SERVE = ["rksp", "serve", "--host", "0.0.0.0", "--port", "8000"]


# --- the Dockerfile -------------------------------------------------------------------


@dataclass(frozen=True)
class Instruction:
    """One Dockerfile instruction: keyword (upper case), its arguments as written (the
    continuation lines joined), and the line it starts on."""

    keyword: str
    args: str
    line: int

    @property
    def exec_form(self) -> list[str] | None:
        """The JSON array of an exec-form instruction (``CMD ["a", "b"]``), else None."""
        return _json_array(self.args)

    @property
    def words(self) -> list[str]:
        """The arguments split as a shell would."""
        return shlex.split(self.args)


def _json_array(text: str) -> list[str] | None:
    if not text.lstrip().startswith("["):
        return None
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        return None
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return value
    return None


def parse_dockerfile(text: str) -> list[Instruction]:
    """The instructions of ``text``: comment and blank lines dropped (also inside a
    continued instruction, as Docker does), lines ending in the escape character ``\\``
    joined with the next."""
    instructions: list[Instruction] = []
    pending: list[str] = []
    start = 0
    for number, raw in enumerate(text.splitlines(), 1):
        stripped = raw.strip()
        if not stripped or stripped.startswith("#"):
            continue
        if not pending:
            start = number
        if stripped.endswith("\\"):
            pending.append(stripped[:-1].strip())
            continue
        pending.append(stripped)
        joined = " ".join(part for part in pending if part)
        pending = []
        keyword, _, args = joined.partition(" ")
        instructions.append(Instruction(keyword.upper(), args.strip(), start))
    assert not pending, "the Dockerfile ends inside a continued instruction"
    return instructions


@dataclass(frozen=True)
class Stage:
    """A build stage: its base image, its name (``AS``), and its instructions after
    ``FROM``."""

    image: str
    name: str | None
    instructions: list[Instruction]

    def of(self, keyword: str) -> list[Instruction]:
        return [i for i in self.instructions if i.keyword == keyword]


def stages_of(instructions: list[Instruction]) -> list[Stage]:
    stages: list[Stage] = []
    for instruction in instructions:
        if instruction.keyword == "FROM":
            words = [w for w in instruction.words if not w.startswith("--")]
            name = words[2] if len(words) == 3 and words[1].upper() == "AS" else None
            assert len(words) in (1, 3), f"line {instruction.line}: FROM {instruction.args}"
            stages.append(Stage(words[0], name, []))
        else:
            assert stages or instruction.keyword == "ARG", \
                f"line {instruction.line}: {instruction.keyword} before the first FROM"
            if stages:
                stages[-1].instructions.append(instruction)
    return stages


def copy_sources(instruction: Instruction) -> tuple[dict[str, str], list[str]]:
    """The ``--flag=value`` options and the source paths of a COPY or ADD."""
    words = instruction.exec_form or instruction.words
    flags = dict(w[2:].partition("=")[::2] for w in words if w.startswith("--"))
    paths = [w for w in words if not w.startswith("--")]
    assert len(paths) >= 2, f"line {instruction.line}: COPY needs sources and a destination"
    return flags, paths[:-1]


def healthcheck_command(instruction: Instruction) -> list[str]:
    """The command of ``HEALTHCHECK [OPTIONS] CMD ...`` (exec form, or ``sh -c``)."""
    head, sep, command = instruction.args.partition("CMD ")
    assert sep, f"line {instruction.line}: HEALTHCHECK without CMD (or NONE)"
    assert all(w.startswith("--") for w in shlex.split(head)), head
    return _json_array(command) or ["/bin/sh", "-c", command]


def python_code(command: list[str]) -> str | None:
    """The code of a ``python -c CODE`` command, else None."""
    if len(command) >= 3 and re.fullmatch(r"python3?(\.\d+)?", Path(command[0]).name) \
            and command[1] == "-c":
        return command[2]
    return None


@pytest.fixture(scope="module")
def stages() -> list[Stage]:
    return stages_of(parse_dockerfile(DOCKERFILE.read_text(encoding="utf-8")))


@pytest.fixture(scope="module")
def final(stages: list[Stage]) -> Stage:
    return stages[-1]


def test_the_parser_joins_continuations_and_drops_comments() -> None:
    parsed = parse_dockerfile("# c\nFROM python:3.11-slim AS a\nRUN a \\\n# inside\n"
                              "    && b \\\n\n    && c\ncmd [\"x\"]\n")
    assert [(i.keyword, i.args, i.line) for i in parsed] == [
        ("FROM", "python:3.11-slim AS a", 2), ("RUN", "a && b && c", 3),
        ("CMD", '["x"]', 8)]
    assert parsed[2].exec_form == ["x"]


def test_every_stage_starts_from_python_311(stages: list[Stage]) -> None:
    assert len(stages) >= 2, "a multi-stage build: build, then runtime"
    for stage in stages:
        assert PYTHON_311.match(stage.image), f"stage {stage.name}: FROM {stage.image}"
    names = [s.name for s in stages]
    assert all(names) and len(set(names)) == len(names), names


def test_the_build_stage_installs_both_distributions(stages: list[Stage]) -> None:
    installs = [i for s in stages[:-1] for i in s.of("RUN") if "pip install" in i.args]
    assert installs, "a build stage runs pip install"
    words = installs[-1].words
    after = words[words.index("install") + 1:]
    assert "./clients" in after and "." in after, installs[-1].args
    assert "-e" not in after and "--editable" not in after, "the wheels, not editable"


def test_the_final_stage_gets_the_built_environment(stages: list[Stage],
                                                    final: Stage) -> None:
    earlier = {s.name for s in stages[:-1]}
    froms = [copy_sources(i)[0].get("from") for i in final.of("COPY")]
    assert any(f in earlier for f in froms), "the runtime copies what the build installed"
    assert not [i for i in final.of("COPY") if "from" not in copy_sources(i)[0]], \
        "no sources in the runtime stage"


def test_the_final_stage_runs_as_a_non_root_user(final: Stage) -> None:
    users = final.of("USER")
    assert users, "the final stage sets USER"
    user = users[-1].args.split(":")[0]
    assert user not in ("root", "0"), user
    assert final.instructions.index(users[-1]) < final.instructions.index(final.of("CMD")[-1])


def test_gcc_is_installed_in_the_final_stage(final: Stage) -> None:
    installs = [i.words for i in final.of("RUN") if "apt-get" in i.args]
    assert any("gcc" in words and "install" in words for words in installs), \
        "the planner compiles its CasADi functions to C at run time"


def test_the_build_warms_the_compiled_cache(final: Stage) -> None:
    body = final.instructions
    install = max(body.index(i) for i in final.of("COPY") if "from" in copy_sources(i)[0])
    cache = [i for i in final.of("ENV") if "RKSP_CACHE_DIR=" in i.args]
    assert cache, "RKSP_CACHE_DIR is set in the image"
    cache_dir = re.search(r"RKSP_CACHE_DIR=(\S+)", cache[-1].args)
    assert cache_dir and cache_dir.group(1).startswith("/"), cache[-1].args
    warm = [i for i in final.of("RUN") if body.index(i) > install
            and re.search(r"\brksp (plan|simulate)\b|ClosedLoopSimulator|warm_up", i.args)]
    assert warm, "a RUN after the install builds the compiled rollouts"
    assert body.index(warm[0]) > body.index(cache[-1]), "warmed into RKSP_CACHE_DIR"
    user = final.of("USER")[-1]
    assert body.index(warm[0]) > body.index(user), \
        "warmed as the run-time user, so the cache stays writable for it"


def test_the_warm_up_commands_exist(final: Stage) -> None:
    """The warm-up calls the CLI and the library as they are: a built-in scenario,
    names that import, code that compiles."""
    for instruction in final.of("RUN"):
        for name in re.findall(r"\brksp plan (\S+)", instruction.args):
            assert name in builtin_names(), name
        for code in re.findall(r'python3? -c "([^"]*)"', instruction.args):
            tree = ast.parse(code)
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom) and node.module:
                    module = __import__(node.module, fromlist=["_"])
                    for alias in node.names:
                        assert hasattr(module, alias.name), f"{node.module}.{alias.name}"


def test_the_healthcheck_calls_livez_with_python(final: Stage) -> None:
    checks = final.of("HEALTHCHECK")
    assert len(checks) == 1
    command = healthcheck_command(checks[0])
    code = python_code(command)
    assert code is not None, f"python -c (no curl in slim images): {command}"
    assert "urllib.request" in code and "/livez" in code and ":8000/" in code, code
    compile(code, "HEALTHCHECK", "exec")


def test_port_data_and_command(final: Stage) -> None:
    assert any("8000" in i.words for i in final.of("EXPOSE"))
    env = " ".join(i.args for i in final.of("ENV"))
    assert re.search(r"\bRKSP_DATA_DIR=/data\b", env), env
    volumes = [v for i in final.of("VOLUME") for v in (i.exec_form or i.words)]
    assert "/data" in volumes
    assert not final.of("ENTRYPOINT"), "CMD is the whole command"
    assert final.of("CMD")[-1].exec_form == SERVE
    command, params = parse_command(SERVE[1:])
    assert (command, params["host"], params["port"]) == ("serve", "0.0.0.0", 8000)


def test_every_copied_path_exists_and_is_in_the_context(stages: list[Stage]) -> None:
    patterns = [line.strip() for line in DOCKERIGNORE.read_text(encoding="utf-8").splitlines()
                if line.strip() and not line.startswith("#")]
    copied: set[str] = set()
    for stage in stages:
        for instruction in stage.of("COPY") + stage.of("ADD"):
            flags, sources = copy_sources(instruction)
            if "from" in flags:
                continue
            for source in sources:
                assert not re.match(r"[a-z]+://", source), f"ADD of a URL: {source}"
                path = PurePosixPath(source)
                assert not path.is_absolute() and ".." not in path.parts, source
                assert (ROOT / path).exists(), f"line {instruction.line}: {source} is not" \
                    " in the repository"
                ignored = [p for p in patterns if _ignored(path, p)]
                assert not ignored, f"{source} is left out of the context by {ignored}"
                copied.add(str(path))
    # what the two wheels are built from
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    needed = {"pyproject.toml", project["project"]["readme"], "clients",
              *project["tool"]["setuptools"]["package-dir"].values()}
    assert needed <= copied, f"not copied: {sorted(needed - copied)}"


def _ignored(path: PurePosixPath, pattern: str) -> bool:
    """Whether a .dockerignore pattern leaves ``path`` (or a folder holding it) out."""
    pattern = pattern.strip("/")
    if pattern.startswith("**/"):
        return any(fnmatch.fnmatch(part, pattern[3:]) for part in path.parts)
    return any(fnmatch.fnmatch(str(PurePosixPath(*path.parts[:n])), pattern)
               for n in range(1, len(path.parts) + 1))


def test_no_package_registry_is_named() -> None:
    for path in sorted(DOCKER.iterdir()):
        text = path.read_text(encoding="utf-8")
        named = [n for n in REGISTRY_NAMES if n.lower() in text.lower()]
        assert not named, f"{path.name} names {named}"


# --- compose.yaml ---------------------------------------------------------------------


def load_compose() -> Any:
    text = COMPOSE.read_text(encoding="utf-8")
    try:
        import yaml
    except ImportError:
        return load_yaml_subset(text)
    return yaml.safe_load(text)


def load_yaml_subset(text: str) -> Any:
    """The value of ``text`` in a small YAML subset: block mappings and sequences by
    indentation, flow sequences of scalars, plain and quoted scalars, comments.
    Anchors, flow mappings, multi-line scalars and ``- key: value`` items raise."""
    lines: list[tuple[int, str, int]] = []
    for number, raw in enumerate(text.splitlines(), 1):
        content = _without_comment(raw).rstrip()
        if not content.strip():
            continue
        indent = len(content) - len(content.lstrip(" "))
        if content[indent:indent + 1] == "\t":
            raise ValueError(f"line {number}: a tab in the indentation")
        lines.append((indent, content.strip(), number))
    if not lines:
        return None
    value, end = _block(lines, 0, lines[0][0])
    if end != len(lines):
        raise ValueError(f"line {lines[end][2]}: unexpected indentation")
    return value


def _without_comment(line: str) -> str:
    quote = None
    for k, char in enumerate(line):
        if quote:
            quote = None if char == quote else quote
        elif char in "\"'":
            quote = char
        elif char == "#" and (k == 0 or line[k - 1] in " \t"):
            return line[:k]
    return line


def _is_item(content: str) -> bool:
    return content == "-" or content.startswith("- ")


def _block(lines: list[tuple[int, str, int]], i: int, indent: int) -> tuple[Any, int]:
    if _is_item(lines[i][1]):
        items: list[Any] = []
        while i < len(lines) and lines[i][0] == indent and _is_item(lines[i][1]):
            rest, number = lines[i][1][1:].strip(), lines[i][2]
            if not rest:
                if i + 1 >= len(lines) or lines[i + 1][0] <= indent:
                    raise ValueError(f"line {number}: an empty item")
                value, i = _block(lines, i + 1, lines[i + 1][0])
            elif _split_key(rest) is not None:
                raise ValueError(f"line {number}: '- key: value' items are not in the subset")
            else:
                value, i = _scalar(rest, number), i + 1
            items.append(value)
        return items, i
    mapping: dict[str, Any] = {}
    while i < len(lines) and lines[i][0] == indent and not _is_item(lines[i][1]):
        content, number = lines[i][1], lines[i][2]
        split = _split_key(content)
        if split is None:
            raise ValueError(f"line {number}: expected 'key: value', got {content!r}")
        key, rest = split
        if key in mapping:
            raise ValueError(f"line {number}: duplicate key {key!r}")
        if rest:
            mapping[key], i = _scalar(rest, number), i + 1
        elif i + 1 < len(lines) and (lines[i + 1][0] > indent or (
                lines[i + 1][0] == indent and _is_item(lines[i + 1][1]))):
            mapping[key], i = _block(lines, i + 1, lines[i + 1][0])
        else:
            mapping[key], i = None, i + 1
    return mapping, i


def _split_key(content: str) -> tuple[str, str] | None:
    """``(key, rest)`` of ``key: rest`` (a plain or double-quoted key), else None."""
    match = re.match(r'^("(?:[^"\\]|\\.)*"|[A-Za-z0-9_][A-Za-z0-9_./-]*):(?:\s+(.*))?$',
                     content)
    if match is None:
        return None
    key = match.group(1)
    return (json.loads(key) if key.startswith('"') else key.strip()), (match.group(2) or "")


def _scalar(text: str, number: int) -> Any:
    text = text.strip()
    if text.startswith("[") and text.endswith("]"):
        inner = text[1:-1].strip()
        return [_scalar(part, number) for part in _flow_items(inner, number)] if inner else []
    if text[0] in "{&*!|>%@`":
        raise ValueError(f"line {number}: {text!r} is not in the subset")
    if text.startswith('"'):
        return json.loads(text)
    if text.startswith("'"):
        if not (len(text) >= 2 and text.endswith("'")):
            raise ValueError(f"line {number}: unterminated {text!r}")
        return text[1:-1].replace("''", "'")
    if text in ("null", "~"):
        return None
    if text in ("true", "false"):
        return text == "true"
    if re.fullmatch(r"[-+]?\d+", text):
        return int(text)
    if re.fullmatch(r"[-+]?(\d+\.\d*|\.\d+)([eE][-+]?\d+)?", text):
        return float(text)
    return text


def _flow_items(inner: str, number: int) -> list[str]:
    parts, current, quote = [], "", None
    for char in inner:
        if quote:
            quote = None if char == quote else quote
        elif char in "\"'":
            quote = char
        elif char in "[]{}":
            raise ValueError(f"line {number}: nested flow collections are not in the subset")
        elif char == ",":
            parts.append(current)
            current = ""
            continue
        current += char
    if quote:
        raise ValueError(f"line {number}: unterminated quote")
    return [*parts, current]


@pytest.fixture(scope="module")
def services() -> dict[str, Any]:
    compose = load_compose()
    assert isinstance(compose, dict) and isinstance(compose.get("services"), dict)
    return compose["services"]


def _environment(service: dict[str, Any]) -> dict[str, str]:
    env = service.get("environment") or {}
    if isinstance(env, list):
        env = dict(item.partition("=")[::2] for item in env)
    return {str(k): str(v) for k, v in env.items()}


def _depends_on(service: dict[str, Any]) -> set[str]:
    depends = service.get("depends_on") or []
    return set(depends)


def _named(services: dict[str, Any], prefix: str) -> dict[str, Any]:
    return {name: s for name, s in services.items() if name.startswith(prefix)}


def test_the_subset_reader() -> None:
    text = ('# top\na:\n  b: [\"x\", \'y\', 3]  # c\n  c:\n    - "8001:8000"\n    - z\n'
            '  d: redis://r:1/0\n  e:\n  f: true\nl:\n- 1\n')
    assert load_yaml_subset(text) == {
        "a": {"b": ["x", "y", 3], "c": ["8001:8000", "z"], "d": "redis://r:1/0",
              "e": None, "f": True}, "l": [1]}
    for bad in ("a: &x 1\n", "a:\n  - k: v\n", "a: {b: 1}\n", "a:\n\t- 1\n"):
        with pytest.raises(ValueError):
            load_yaml_subset(bad)


def test_the_subset_reader_agrees_with_pyyaml() -> None:
    import yaml

    text = COMPOSE.read_text(encoding="utf-8")
    assert load_yaml_subset(text) == yaml.safe_load(text)


def test_redis_persists_with_append_only(services: dict[str, Any]) -> None:
    redis = services["redis"]
    assert str(redis["image"]).split(":")[0] == "redis"
    assert str(redis["image"]).split(":")[1].startswith("7")
    command = redis["command"]
    command = command if isinstance(command, list) else shlex.split(command)
    assert command[0] == "redis-server"
    assert "--appendonly" in command and command[command.index("--appendonly") + 1] == "yes"
    compose = load_compose()
    mounts = [str(v).split(":") for v in redis.get("volumes", [])]
    assert any(m[0] in (compose.get("volumes") or {}) and m[1] == "/data" for m in mounts), \
        "a named volume holds Redis's /data"


def test_two_api_replicas_and_two_workers(services: dict[str, Any]) -> None:
    assert set(_named(services, "api-")) == {"api-a", "api-b"}
    assert set(_named(services, "worker-")) == {"worker-a", "worker-b"}
    assert set(services) == {"redis", "api-a", "api-b", "worker-a", "worker-b"}


def test_every_api_and_worker_runs_the_image_against_the_one_redis(
        services: dict[str, Any]) -> None:
    url = re.match(r"redis://([^:/]+)", REDIS_URL)
    assert url and url.group(1) in services, "the URL's host is the redis service"
    for name, service in {**_named(services, "api-"), **_named(services, "worker-")}.items():
        assert _environment(service).get("RKSP_REDIS_URL") == REDIS_URL, name
        assert "redis" in _depends_on(service), name
        build = service["build"]
        assert (COMPOSE.parent / build["context"]).resolve() == ROOT, name
        assert (ROOT / build["dockerfile"]).resolve() == DOCKERFILE, name


def test_api_ports_and_healthchecks(services: dict[str, Any]) -> None:
    published = set()
    for name, service in _named(services, "api-").items():
        assert "command" not in service, f"{name}: the image's CMD, rksp serve"
        ports = [str(p) for p in service["ports"]]
        assert len(ports) == 1 and ports[0].endswith(":8000"), f"{name}: {ports}"
        published.add(ports[0].split(":")[0])
        test = service["healthcheck"]["test"]
        assert test[0] == "CMD", f"{name}: {test}"
        code = python_code(test[1:])
        assert code is not None, f"{name}: python -c (no curl in slim images)"
        assert re.search(r"127\.0\.0\.1:8000/(livez|readyz)\b", code), code
        compile(code, f"{name} healthcheck", "exec")
    assert published == {"8001", "8002"}


def test_workers_run_rksp_worker(services: dict[str, Any]) -> None:
    for name, service in _named(services, "worker-").items():
        assert service["command"] == ["rksp", "worker"], name
        assert "ports" not in service, name
        assert service.get("healthcheck") == {"disable": True}, \
            f"{name}: the image's HEALTHCHECK probes the API port"


def test_the_worker_command_is_in_the_cli() -> None:
    assert parse_command(["worker"]) == ("worker", {"burst": False, "name": None})
