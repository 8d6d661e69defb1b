"""How long the command line takes to start: ``combined-control --help`` beside a bare interpreter.

Issue 9's budget is 0.5 s for ``--help`` on 2 cores; the interpreter's own start is the floor
under it, measured in the same run so that machine load falls on both alike.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from typing import Any

__all__ = ["HELP_BUDGET_S", "bench_cli_help"]

HELP_BUDGET_S = 0.5


def _wall(argv: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120)
    return time.perf_counter() - start


def bench_cli_help(spec: Any = None, repeats: int = 7) -> dict[str, float]:
    """Median wall time of ``combined-control --help`` and of ``python -c pass``, interleaved.

    ``spec`` is unused (the start does not depend on the robot); it keeps the bench's signature.
    """
    help_cmd = [sys.executable, "-c", "import sys; from sim.cli import main; sys.exit(main(['--help']))"]
    bare = [sys.executable, "-c", "pass"]
    _wall(help_cmd)  # warm the file cache
    helps, bares = [], []
    for _ in range(repeats):
        helps.append(_wall(help_cmd))
        bares.append(_wall(bare))
    h, b = statistics.median(helps), statistics.median(bares)
    return {"help": round(h, 4), "python_startup": round(b, 4), "over_python": round(h / b, 2), "budget": HELP_BUDGET_S}
