"""``combined-control derive``: derive, generate and compile a robot's model."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

HELP = "derive the model of a robot file, generate C and NumPy code, compile; print what was written"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", default="paper", help="a shipped robot's name or a robot file's path (default: paper)")
    p.add_argument("--out", type=Path, help="folder for the generated files (default: the private cache, where load_model finds them)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="draw progress on stderr (default: only on a terminal)")


def run(args: argparse.Namespace) -> int:
    from numeric.derive_all import derive_all
    from symbolic.robot import load_robot

    from sim.paths import output_dir
    from sim.progress import Progress, wanted

    if args.out is not None:
        output_dir(args.out, "--out")  # before the derivation, which takes seconds to minutes
    spec = load_robot(args.robot)
    start = time.perf_counter()
    # Into the cache or --out: never into the installed package, even for a shipped robot.
    # Shares of the time on a 4-link arm: CasADi + C, SymPy + NumPy (the compiler runs beside it).
    work = {"C source": 1.0, "NumPy module": 2.0, "library": 0.5}
    with Progress(len(work), "derive", unit="stages", enabled=wanted(asked=args.progress), work=sum(work.values())) as bar:
        result = derive_all(spec, args.out, on_stage=lambda name: bar.done(name, work[name]))
    elapsed = time.perf_counter() - start
    print(f"robot {spec.name!r} ({spec.source}), n={spec.n} (nv={spec.nv}, nt={spec.nt}), m={spec.m}")
    print(f"content hash {spec.content_hash}")
    for label, path in (("C source", result.c_file), ("NumPy module", result.py_file), ("shared library", result.so_file)):
        print(f"  {label:15s} {path}")
    print(f"derived, generated and compiled in {elapsed:.2f} s")
    return 0
