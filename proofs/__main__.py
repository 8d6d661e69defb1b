"""``python -m proofs [--robot R] [--json] [--verbose]``: run every proof, print its verdict.

Exits 1 if any proof does not reach its expected verdict (a proof that should hold fails, or a
counterexample that should exist is not found).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from .core import run_all


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m proofs", description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="paper", help="shipped robot name or robot file path (default: paper)")
    parser.add_argument("--json", action="store_true", help="print one JSON object and nothing else")
    parser.add_argument("--verbose", "-v", action="store_true", help="print every step and note")
    args = parser.parse_args(argv)

    start = time.perf_counter()
    results = run_all(args.robot)
    elapsed = time.perf_counter() - start
    passed = all(r.ok for r in results)
    if args.json:
        print(json.dumps({"robot": args.robot, "passed": passed, "seconds": round(elapsed, 3),
                          "proofs": [r.to_dict() for r in results]}, ensure_ascii=False))
        return 0 if passed else 1
    width = max(len(r.name) for r in results)
    for r in results:
        flag = "ok" if r.ok else f"UNEXPECTED (expected: {r.expected_verdict})"
        print(f"{r.name:<{width}}  {r.verdict:<26}  {flag}  [{len(r.steps)} steps, {r.seconds:.2f} s]")
        if args.verbose or not r.ok:
            for s in r.steps:
                mark = "skip" if s.skipped else ("pass" if s.passed else "FAIL")
                print(f"    [{mark}|{s.kind}] {s.description}\n           check: {s.check}; {s.detail}")
                if s.correction:
                    print(f"           correction: {s.correction}")
            for note in r.notes:
                print(f"    note: {note}")
    print(f"{sum(r.ok for r in results)}/{len(results)} proofs reached their expected verdict in {elapsed:.1f} s "
          f"(robot {args.robot!r})")
    return 0 if passed else 1


if __name__ == "__main__":
    sys.exit(main())
