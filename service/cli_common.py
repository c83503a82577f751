"""What every ``rksp`` command shares: exit codes, one-line errors, reading and writing
files, the server client and the parameters the commands have in common (Typer
annotations: ``Scenario``, ``Server``, ``Seed``, ``TimeBudget`` ...).

Exit codes (the CLI's contract, also in ``rksp --help``):

- 0 (:data:`EXIT_OK`): success;
- 1 (:data:`EXIT_NOT_REACHED`): the planning outcome was not reached (a plan not
  ``EXACT``, a mission that did not reach the goal, a re-plan with no safe repair);
- 2 (:data:`EXIT_BAD_INPUT`): bad input (a missing file, bad JSON, an invalid
  scenario, a bad option; Click's own usage errors are 2 too);
- 3 (:data:`EXIT_SERVER`): a server or connection error (the client's errors other than
  a refused input);
- 70 (:data:`EXIT_CRASH`, ``EX_SOFTWARE``): an unexpected error (a bug): one line and
  a hint; ``RKSP_DEBUG=1`` prints the traceback too;
- 130 (:data:`EXIT_INTERRUPTED`): interrupted (Ctrl-C); 141 (:data:`EXIT_BROKEN_PIPE`):
  stdout's reader went away (``rksp export ... | head``), as a shell reports SIGPIPE.

Every error is one line on stderr, ``rksp: ...``.  A command raises
:class:`CliError` for an expected failure; :func:`guarded` turns it, the client's
errors and anything unexpected into that line and the exit code.  ``rksp_client``
is imported only by the commands that talk to a server (or validate against its
wire types): the planner alone (``pip install .``) runs ``demo`` and ``plan``.
"""

from __future__ import annotations

import functools
import json
import math
import os
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, ParamSpec

import typer
from typer.core import TyperGroup

from rksp.planner.core.objective import ObjectiveKind
from rksp.planner.core.scenario import builtin_names, builtin_scenario

if TYPE_CHECKING:
    from rksp_client import PlannerClient

EXIT_OK, EXIT_NOT_REACHED, EXIT_BAD_INPUT, EXIT_SERVER = 0, 1, 2, 3
EXIT_CRASH, EXIT_INTERRUPTED, EXIT_BROKEN_PIPE = 70, 130, 141

#: the exit codes as ``rksp --help`` lists them
EXIT_CODES_HELP = ("Exit codes: 0 success; 1 planning outcome not reached (goal not reached,"
                   " plan not EXACT, no safe re-plan); 2 bad input (file, JSON, scenario,"
                   " option); 3 server or connection error; 70 unexpected error (a bug:"
                   " RKSP_DEBUG=1 shows the traceback); 130 interrupted; 141 stdout closed"
                   " by its reader.")

P = ParamSpec("P")


class CliError(Exception):
    """An expected failure of a command: the one-line ``message`` and the exit ``code``."""

    def __init__(self, message: str, code: int = EXIT_BAD_INPUT) -> None:
        super().__init__(message)
        self.message, self.code = message, code


def say_error(message: str) -> None:
    """``rksp: message`` on stderr, on one line."""
    print(f"rksp: {' '.join(message.split())}", file=sys.stderr)


def client_error(err: BaseException) -> CliError | None:
    """The :class:`CliError` of an ``rksp_client`` error (2 for a refused input, else 3),
    None for any other exception.  Only looked up when the client was imported: an
    error can only be one of its own if it was."""
    errors = sys.modules.get("rksp_client.errors")
    if errors is None or not isinstance(err, errors.RkspError):
        return None
    if isinstance(err, errors.APIError):
        where = f" (field {err.field})" if err.field else ""
        request = f" [request {err.request_id}]" if err.request_id else ""
        bad = isinstance(err, errors.InvalidRequest | errors.PayloadTooLarge)
        return CliError(f"server: {err.status} {err.code or 'HTTP error'}: {err.message}"
                        f"{where}{request}", EXIT_BAD_INPUT if bad else EXIT_SERVER)
    return CliError(f"server: {err}", EXIT_SERVER)


def guarded(command: Callable[P, int]) -> Callable[P, None]:
    """A command whose return value is its exit code, and whose every failure is one
    line on stderr and the documented code (see the module docstring)."""

    @functools.wraps(command)
    def run(*args: P.args, **kwargs: P.kwargs) -> None:
        try:
            code = command(*args, **kwargs)
        except (typer.Exit, typer.TyperException):
            raise   # Click's own: a usage error is the group's one line (``rksp.service.cli``)
        except CliError as err:
            say_error(err.message)
            code = err.code
        except KeyboardInterrupt:
            say_error("interrupted")
            code = EXIT_INTERRUPTED
        except BrokenPipeError:
            # the reader of stdout went away (``rksp export ... | head``): nothing to say
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            code = EXIT_BROKEN_PIPE
        except Exception as err:
            known = client_error(err)
            if known is not None:
                say_error(known.message)
                code = known.code
            else:
                code = _crashed(err)
        raise typer.Exit(code)

    return run


class OneLineErrors(TyperGroup):
    """The ``rksp`` group: a usage error (a bad option, a missing argument, no such
    command) is one line on stderr, ``rksp: <what> (try 'rksp plan --help')``, exit 2;
    the commands' own exit codes pass through (:func:`~rksp.service.cli_common.guarded`)."""

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True,
             windows_expand_args: bool = True, **extra: Any) -> Any:
        argv = list(sys.argv[1:] if args is None else args)
        if not argv:
            with self.make_context(prog_name or "rksp", ["--help"], resilient_parsing=True
                                   ) as ctx:
                print(self.get_help(ctx), file=sys.stderr)
            return self._done(EXIT_BAD_INPUT, standalone_mode)
        try:
            code = super().main(argv, prog_name, complete_var, standalone_mode=False,
                                windows_expand_args=windows_expand_args, **extra)
        except typer.TyperException as err:   # Click's usage errors
            where = getattr(err, "ctx", None)
            hint = f" (try '{where.command_path} --help')" if where is not None else ""
            say_error(f"{err.format_message()}{hint}")
            code = EXIT_BAD_INPUT
        except typer.Abort:
            say_error("interrupted")
            code = EXIT_INTERRUPTED
        return self._done(code if isinstance(code, int) else EXIT_OK, standalone_mode)

    @staticmethod
    def _done(code: int, standalone_mode: bool) -> int:
        if standalone_mode:
            sys.exit(code)
        return code


def _crashed(err: Exception) -> int:
    """An unexpected error: one line and a hint (the traceback with ``RKSP_DEBUG=1``)."""
    if os.environ.get("RKSP_DEBUG") == "1":
        traceback.print_exception(err, file=sys.stderr)
    say_error(f"unexpected error: {type(err).__name__}: {err}")
    if os.environ.get("RKSP_DEBUG") != "1":
        print("rksp: this is a bug; run again with RKSP_DEBUG=1 for the traceback and"
              " report it", file=sys.stderr)
    return EXIT_CRASH


def read_json(path: Path, what: str = "file") -> Any:
    """The decoded JSON of ``path``; :class:`CliError` (2) naming the file and the reason."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CliError(f"{path}: no such {what}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise CliError(f"{path}: cannot read the {what} ({err})") from None
    try:
        return json.loads(text)
    except (json.JSONDecodeError, ValueError) as err:
        # ValueError: e.g. an integer of more digits than Python converts
        raise CliError(f"{path}: not valid JSON ({err})") from None


def read_scenario(source: str) -> Any:
    """The decoded scenario of a file path, or of a built-in scenario's name."""
    if not Path(source).exists() and source in builtin_names():
        return builtin_scenario(source)
    if not Path(source).exists():
        raise CliError(f"{source}: no such file, nor a built-in scenario"
                       f" ({', '.join(builtin_names())})")
    return read_json(Path(source), "scenario file")


def write_json(payload: Any, output: Path) -> None:
    """Write ``payload`` as JSON to ``output`` (its folder made); :class:`CliError` (2)
    when it cannot be written."""
    try:
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(json.dumps(payload), encoding="utf-8")
    except OSError as err:
        raise CliError(f"{output}: cannot write ({err})") from None


def positive_seconds(value: float | None) -> float | None:
    """Typer callback: a budget must be a positive finite number of seconds."""
    if value is not None and not (math.isfinite(value) and value > 0.0):
        raise typer.BadParameter(f"must be a positive number of seconds, got {value}")
    return value


def planner_client(server: str, api_key: str | None) -> PlannerClient:
    """The SDK's client of ``server`` (``api_key``, else ``RKSP_API_KEY``);
    :class:`CliError` (2) for a malformed URL or without the client distribution."""
    try:
        from rksp_client import PlannerClient
    except ImportError as err:
        raise CliError(f"--server needs the rksp-client distribution: pip install ./clients"
                       f" ({err})") from None
    try:
        return PlannerClient(server, api_key=api_key)
    except ValueError as err:
        raise CliError(f"--server: {err}") from None


#: the built-in scenario ``rksp demo`` plans: RKP needs a real search through its gap
#: (seed 0: 741 vertices, 958 iterations), and NPO a 45-iteration IPOPT solve; the whole
#: plan took 105 s on this 2-core machine at a load average of 5-6 (other jobs)
DEMO_SCENARIO = "narrow-passage"

# the help of the options the commands share
SCENARIO_HELP = ("scenario JSON file (docs/scenario-format.md), or the name of a built-in"
                 f" one ({', '.join(builtin_names())})")
SERVER_HELP = ("plan through the rksp service at URL (e.g. http://127.0.0.1:8000) instead"
               " of in this process")
QUIET_HELP = "no progress display (it is off anyway when stderr is not a terminal)"

# the parameters several commands share, as Typer annotations (one definition each)
Scenario = Annotated[str, typer.Argument(help=SCENARIO_HELP, show_default=False)]
Server = Annotated[str | None, typer.Option("--server", metavar="URL", help=SERVER_HELP)]
ApiKey = Annotated[str | None, typer.Option("--api-key", metavar="KEY",
                                            help="the service's API key (default:"
                                                 " RKSP_API_KEY)")]
Seed = Annotated[int, typer.Option("--seed", min=0, help="RKP's random seed")]
TimeBudget = Annotated[float, typer.Option("--time-budget", metavar="S",
                                           callback=positive_seconds,
                                           help="wall-time budget of the whole plan, s")]
Objective = Annotated[ObjectiveKind | None, typer.Option(
    "--objective", help="what the plan optimises (default cruise: the shortest flyable path"
                        " at --speed)")]
Speed = Annotated[float | None, typer.Option(
    "--speed", metavar="M_S", help="m/s through the water: the cruise speed (cruise), the cap"
                                   " (min_time); default the vehicle's 1.54")]
ArriveBy = Annotated[float | None, typer.Option("--arrive-by", metavar="S",
                                                help="s, latest arrival of a min_energy plan")]
Plot = Annotated[Path | None, typer.Option("--plot", metavar="PNG",
                                           help="write the figure here")]
Quiet = Annotated[bool, typer.Option("--quiet", "-q", help=QUIET_HELP)]


def output_option(what: str) -> Any:
    """``-o FILE``: where to write ``what``."""
    return typer.Option("-o", "--output", metavar="FILE", help=f"write {what} here")


def file_option(help_text: str) -> Any:
    """A JSON file's option."""
    return typer.Option(metavar="JSON", help=help_text)
