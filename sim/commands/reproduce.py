"""``combined-control reproduce``: every paper scenario × controller → ``report.md`` + ``claims.json``.

Exit codes: 0 the report was written and every run and judgement completed (whatever the
verdicts: a claim that does not hold is a result); 1 the report was written but some run
raised or some claim could not be evaluated (both are listed in the report); 2 bad input (an unknown
scenario, a bad worker count, an output folder that cannot be written: checked before any run).
"""

from __future__ import annotations

import argparse
import os
import sys

HELP = "run every paper scenario with every controller it compares; write report.md (figures) and claims.json (verdicts)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", default="reproduce-out", metavar="DIR", help="output folder (default: reproduce-out)")
    p.add_argument("--robot", default="paper",
                   help="a shipped robot's name or a robot file's path (default: paper); on a spatial robot the "
                        "scenarios it cannot run and the sweeps are left out, and the report says why")
    p.add_argument("--quick", action="store_true",
                   help="short runs and thinned sweeps, for tests; the report is labelled QUICK and its verdicts are not the paper's")
    p.add_argument("--scenarios", metavar="LIST", help="comma-separated scenarios to run (default: all)")
    p.add_argument("--workers", type=int, default=2, help="worker processes of the local Dask cluster (default: 2)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster of this scheduler (e.g. tcp://host:8786)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="draw progress on stderr (default: only on a terminal)")
    p.add_argument("--no-sweeps", action="store_true", help="skip the sensitivity sweeps and the linear analysis")


def _names(args: argparse.Namespace) -> "tuple[str, ...] | None":
    return None if args.scenarios is None else tuple(s.strip() for s in args.scenarios.split(",") if s.strip())


def _check(args: argparse.Namespace) -> None:
    """The worker count, the output folder, the robot and its scenarios, before the first of many minutes of runs."""
    from symbolic.errors import ScenarioError

    from sim.paths import output_dir, output_file
    from sim.reproduce import robot_scenarios

    cap = max(2, os.cpu_count() or 1)
    if not 1 <= args.workers <= cap:
        raise ScenarioError(f"--workers must be a positive integer, got {args.workers} (1 to {cap}: more processes than "
                            "this machine's cores only cost memory, each holds MuJoCo and the models)")
    out = output_dir(args.out, "--out")
    if out.is_dir():  # what it holds already must be replaceable too
        output_dir(out / "figures", "--out")
        for name in ("report.md", "claims.json"):
            output_file(out / name, "--out")
    if args.robot != "paper":  # the robot loads and can run what is asked of it (the paper's: checked as always)
        robot_scenarios(_names(args), args.robot)


def run(args: argparse.Namespace) -> int:
    from sim.reproduce import reproduce

    _check(args)
    names = _names(args)

    # progress None: a bar on stderr only when it is a terminal (sim.progress.wanted).
    res = reproduce(args.out, quick=args.quick, scenarios=names, workers=args.workers, sweeps=not args.no_sweeps,
                    progress=args.progress, scheduler=args.scheduler, robot=args.robot)
    width = max((len(c.id) for c in res.claims), default=10)
    for c in res.claims:
        print(f"{c.id:<{width}}  {c.verdict}")
    print(f"wrote {res.report} and {res.claims_json} ({res.runs} runs, {res.wall_s:.1f} s)")
    for key in res.failures:
        print(f"combined-control reproduce: run {key} failed (see the report)", file=sys.stderr)
    for cid in res.evaluation_errors:
        print(f"combined-control reproduce: claim {cid} could not be evaluated (see claims.json)", file=sys.stderr)
    return 1 if res.failures or res.evaluation_errors else 0
