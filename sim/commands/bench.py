"""``combined-control bench``: speed figures, each beside its baseline, measured in one run."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from typing import Any, Callable

HELP = "speed figures (derive, model evaluation, controller step, simulation), each beside its baseline in one run"

# figure name -> (module, function). Each function takes the robot and
# measures its figure and its baseline side by side and returns a number or a dict.
SECTIONS: dict[str, tuple[str, str]] = {
    "derive_s": ("numeric.bench", "bench_derive"),
    "derive_scaling": ("numeric.bench", "bench_derive_scaling"),
    "model_eval_us": ("numeric.bench", "bench_model_eval"),
    "controller_step_us": ("numeric.controller_bench", "bench_controller_step"),
    "sim_realtime_factor": ("sim.bench", "bench_sim_realtime"),
    "cli_help_s": ("sim.startup_bench", "bench_cli_help"),
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", default="paper", help="a shipped robot's name or a robot file's path (default: paper)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout and nothing else there")
    p.add_argument(
        "--only", action="append", choices=sorted(SECTIONS), help="measure only this figure (repeatable)"
    )


def _section(name: str) -> Callable[..., Any]:
    module, func = SECTIONS[name]
    return getattr(importlib.import_module(module), func)  # type: ignore[no-any-return]


#: The figures measured on a spatial robot (second-form robot file); the others say why not.
SPATIAL_SECTIONS = ("derive_s", "derive_scaling", "model_eval_us", "sim_realtime_factor", "cli_help_s")
_NOT_SPATIAL = {
    "controller_step_us": "its Pinocchio + NumPy baseline (numeric.controller_bench) is written for the planar robot's "
                          "task; a spatial robot's generated law is timed in closed loop by sim_realtime_factor",
}


def run(args: argparse.Namespace) -> int:
    from symbolic.robot import load_robot

    spec = load_robot(args.robot)
    result: dict[str, Any] = {"robot": spec.name}
    for name in args.only or list(SECTIONS):
        start = time.perf_counter()
        if spec.kind == "spatial" and name not in SPATIAL_SECTIONS:
            result[name] = {"not_measured": _NOT_SPATIAL.get(name, f"{name} is measured on planar robots only")}
            continue
        result[name] = _section(name)(spec)
        if not args.json:
            print(f"{name}: {json.dumps(result[name])}  ({time.perf_counter() - start:.1f} s)", file=sys.stderr)
    print(json.dumps(result, indent=None if args.json else 2))
    return 0
