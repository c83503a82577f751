"""The ``rksp`` command line.

``rksp demo [--plot PATH]`` flies the dynamics demo on the built-in
vehicle.  Later issues add ``plan`` and ``simulate``; each sub-command is
a thin wrapper over a library call and exits non-zero with a message on
failure.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from dynamics.demo import run_demo


def _demo(args: argparse.Namespace) -> int:
    figures = run_demo(args.plot)
    for line in figures.lines():
        print(line)
    if args.plot is not None:
        print(f"plot written to {args.plot}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``rksp``."""
    parser = argparse.ArgumentParser(prog="rksp", description="AUV trajectory planner")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="dynamics demo: turning circle and depth change")
    demo.add_argument("--plot", type=Path, default=Path("rksp-demo.png"),
                      help="PNG to write (default: rksp-demo.png)")
    demo.set_defaults(handler=_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rksp`` console script."""
    args = build_parser().parse_args(argv)
    handler = args.handler
    return int(handler(args))


if __name__ == "__main__":
    sys.exit(main())
