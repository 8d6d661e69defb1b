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


def _chosen(argv: Sequence[str]) -> str | None:
    """The verb on the command line (its first word that is not an option), if it names one."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def _parser(chosen: str | None = None) -> argparse.ArgumentParser:
    """The parser; only the ``chosen`` verb's options are built (the others' need heavy imports).

    ``None`` builds every verb's options (what the tests of the whole surface use).
    """
    parser = argparse.ArgumentParser(
        prog="combined-control",
        description="Combined torque and velocity control of redundant robots (Omrčen, Žlajpah, Nemec).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        module = importlib.import_module(f"sim.commands.{name}")
        p = sub.add_parser(name, help=module.HELP, description=module.HELP)
        if chosen is None or name == chosen:
            module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (2 for a toolkit error before any result)."""
    words = list(sys.argv[1:] if argv is None else argv)
    chosen = _chosen(words)
    # `combined-control --help` lists the verbs without importing what their options need.
    args = _parser(chosen if chosen is not None else "").parse_args(words)
    try:
        return int(args._run(args))
    except CombinedControlError as exc:
        print(f"combined-control {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
