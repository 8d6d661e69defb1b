"""``combined-control verify``: not yet built (see the open issues)."""

from __future__ import annotations

import argparse
import sys

HELP = "verify (not yet built)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    print("combined-control verify: not yet built", file=sys.stderr)
    return 3
