"""``combined-control bench``: not yet built (see the open issues)."""

from __future__ import annotations

import argparse
import sys

HELP = "bench (not yet built)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    print("combined-control bench: not yet built", file=sys.stderr)
    return 3
