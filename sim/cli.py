"""The ``combined-control`` command line: one verb a module under :mod:`sim.commands`.

Each command module defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int`` (the exit code). Modules are imported only when their verb runs, so
``combined-control derive`` does not pay for importing MuJoCo.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Sequence

from symbolic.errors import CombinedControlError

__all__ = ["main", "COMMANDS"]

COMMANDS = ("derive", "verify", "simulate", "reproduce", "sweep", "bench")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="combined-control",
        description="Combined torque and velocity control of redundant robots (Omrčen, Žlajpah, Nemec).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        module = importlib.import_module(f"sim.commands.{name}")
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (2 for a toolkit error before any result)."""
    args = _parser().parse_args(argv)
    try:
        return int(args._run(args))
    except CombinedControlError as exc:
        print(f"combined-control {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
