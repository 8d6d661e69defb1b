"""``combined-control sweep``: many runs of one scenario over a grid or random samples, on Dask.

Dimensions name any scalar option of ``simulate`` (by its option name, ``servo_bandwidth_hz``,
or its flag's, ``servo-bandwidth``), and ``robot`` and ``controller``:

* ``--grid NAME=V1,V2,...`` (or ``NAME=LO:HI:N``, ``NAME=log:LO:HI:N`` for N evenly or
  geometrically spaced values): the runs are the Cartesian product of every ``--grid``;
* ``--samples N --range NAME=LO:HI`` (``log:LO:HI`` log-uniform): N seeded draws (``--seed``);
  with ``--grid`` too, the same N draws at every grid point;
* ``--set NAME=VALUE``: an option every run gets (e.g. ``--set duration=0.5``). The scenario's
  own random seed (sonar noise) is an option like the others: ``--set seed=3``, ``--grid seed=0,1,2``.

Rows go to ``--out`` (default ``sweep-<scenario>.csv``) as runs finish; plots are written next
to it. Run again with the same ``--out`` to continue a stopped sweep (or to extend it with new
values): runs already in the table are skipped.

Exit codes: 0 every run of the sweep has its row (diverged and stopped runs are results); 1
some runs raised on their workers and have no row (listed on stderr; a rerun tries them again);
2 bad input (an unknown option, a bad value or range, a bad --out or plot path, a table of
another sweep, an unreachable --scheduler; printed by the dispatcher before any run).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

HELP = "run a scenario over a grid or random samples of options on Dask (local or --scheduler); one CSV row per run + plots"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", required=True, metavar="S", help="the scenario every run runs (see simulate)")
    p.add_argument("--controller", metavar="C", help="the controller (or sweep it: --grid controller=torque,combined)")
    p.add_argument("--robot", metavar="R", help="a shipped robot's name or a robot file's path (default: paper)")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2,...",
                   help="a grid dimension: values, or LO:HI:N / log:LO:HI:N spaced (repeatable; Cartesian product)")
    p.add_argument("--samples", type=int, metavar="N", help="random draws from the --range dimensions")
    p.add_argument("--range", action="append", default=[], metavar="NAME=LO:HI",
                   help="a sampled dimension: uniform in [LO, HI], log-uniform with log:LO:HI (repeatable)")
    p.add_argument("--seed", type=int, default=0, metavar="K", help="seed of the --samples draws (default: 0; the scenario's own seed is --set seed=K or --grid seed=...)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="an option every run gets (repeatable)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler (tcp://host:8786) whose workers have this package; default: a local cluster")
    p.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: one per core)")
    p.add_argument("--out", metavar="FILE.csv", help="the table (default: sweep-<scenario>.csv); plots go next to it")
    p.add_argument("--no-plots", action="store_true", help="write the table only")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout and nothing else there")
    p.add_argument("--progress", action="store_true", default=None,
                   help="draw progress on stderr even when it is not a terminal or with --json")


def _aliases() -> dict[str, str]:
    """``simulate``'s flags, without dashes, → option names: ``servo_bandwidth`` → ``servo_bandwidth_hz``."""
    from .simulate import LABELS

    return {flag[2:].replace("-", "_"): dest for dest, flag in LABELS.items()}


def _pairs(items: list[str], flag: str) -> list[tuple[str, str]]:
    """``NAME=TEXT`` items as (option name, text), names resolved through simulate's flags."""
    from sim.sweep import SweepError, sweepable_options

    known, aliases = set(sweepable_options()), _aliases()
    out = []
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise SweepError(f"{flag} {item!r}: give NAME={'LO:HI' if flag == '--range' else 'VALUE'}...")
        key = name.strip().lstrip("-").replace("-", "_")
        out.append((key if key in known else aliases.get(key, key), text.strip()))
    return out


def _request(args: argparse.Namespace) -> dict[str, Any]:
    """The command line as :func:`sim.sweep.run_sweep` keywords."""
    from sim.sweep.space import Range, SweepError, parse_grid, parse_value

    grid: dict[str, list[Any]] = {}
    for name, text in _pairs(args.grid, "--grid"):
        if name in grid:
            raise SweepError(f"--grid {name} is given twice; list all its values in one --grid")
        grid[name] = parse_grid(name, text)
    ranges: dict[str, Range] = {}
    for name, text in _pairs(args.range, "--range"):
        if name in ranges:
            raise SweepError(f"--range {name} is given twice")
        ranges[name] = Range.parse(name, text)
    fixed: dict[str, Any] = {}
    for name, text in _pairs(args.set, "--set"):
        if name in fixed:
            raise SweepError(f"--set {name} is given twice")
        fixed[name] = parse_value(name, text)
    out = args.out if args.out is not None else f"sweep-{args.scenario}.csv"
    return {"scenario": args.scenario, "controller": args.controller, "robot": args.robot, "grid": grid,
            "ranges": ranges, "samples": args.samples, "seed": args.seed, "fixed": fixed, "out": out,
            "scheduler": args.scheduler, "workers": args.workers, "plots": not args.no_plots}


def run(args: argparse.Namespace) -> int:
    from sim.progress import wanted
    from sim.sweep import run_sweep

    summary = run_sweep(**_request(args), progress=wanted(asked=args.progress, json=args.json))
    if args.json:
        print(json.dumps(summary.to_json()), flush=True)
    else:
        rows = summary.already + summary.ran
        print(f"wrote {summary.table}: {rows} of {summary.runs} runs ({summary.ran} now, {summary.already} already there; "
              f"{summary.diverged} diverged, {summary.stopped} stopped early) in {summary.wall_s:.1f} s on "
              f"{summary.workers} workers ({summary.scheduler})")
        for plot in summary.plots:
            print(f"wrote the plot {plot}")
    for failure in summary.failed[:10]:
        print(f"combined-control sweep: run {failure.label} ({failure.run_id}) failed: {failure.error}", file=sys.stderr)
    if len(summary.failed) > 10:
        print(f"combined-control sweep: ... and {len(summary.failed) - 10} more runs failed", file=sys.stderr)
    return 1 if summary.failed else 0
