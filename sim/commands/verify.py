"""``combined-control verify``: the identity, consistency and stability checks, and the proofs.

JSON (with ``--json``, one object on stdout)::

    {"robot": str, "passed": bool,
     "checks": [{"name", "weight", "method", "expect", "max_residual", "tolerance", "samples", "passed"}, ...],
     "lyapunov": {weight: {"kn_bound_full": float, "kn_bound_null": float}, ...},
     "proofs": [{"name": str, "verdict": str}, ...]}

``passed`` is true when every check's verdict is its expected outcome and every proof reached
its expected verdict; the exit code is then 0, else 1 (2 for bad input, as for every command).

With two cores the proofs run in a forked process while this one runs the checks and the K_n
bounds (they share nothing); the summary line then gives the proofs' own time.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from typing import Any

HELP = "identity, dynamic-consistency and stability checks and the paper's proofs; exit 1 if any verdict is unexpected"


#: Joint speeds up to this (rad/s, m/s): C(q, q̇) q̇ grows as the speed squared and leaves the
#: float range near 1e154, and no robot's joints move at 10⁶ rad/s.
MAX_SPEED = 1e6
#: Random states at most (10 × the default): the float checks keep H, C, Ḣ, J, J̇ and what the
#: weights derive from them for every state, ~7 kB and ~1 ms a state on the paper robot (n = 7),
#: so 10⁵ take ~0.7 GB and two minutes (more for a larger robot).
MAX_SAMPLES = 100_000
#: Lyapunov configurations at most (10 × the default): each costs n Ḣ evaluations and an
#: eigensolve per speed-box vertex, ~3 ms on the paper robot, so 2·10⁴ take about a minute.
MAX_LYAPUNOV_STATES = 20_000


def _speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text[:40]!r}") from None
    if not (math.isfinite(value) and 0 < value <= MAX_SPEED):
        raise argparse.ArgumentTypeError(f"must be a positive finite number up to {MAX_SPEED:g} (rad/s, m/s), got {text[:40]!r}")
    return value


def _integer(text: str, low: int, high: int | None, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be {what}, got {text[:40]!r}") from None
    if value < low or (high is not None and value > high):
        raise argparse.ArgumentTypeError(f"must be {what}, got {text[:40]!r}")
    return value


def _samples(text: str) -> int:
    return _integer(text, 1, MAX_SAMPLES, f"a positive integer up to {MAX_SAMPLES}")


def _lyapunov_states(text: str) -> int:
    return _integer(text, 1, MAX_LYAPUNOV_STATES, f"a positive integer up to {MAX_LYAPUNOV_STATES}")


def _seed(text: str) -> int:
    return _integer(text, 0, None, "an integer >= 0 (a NumPy seed)")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", default="paper", help="a shipped robot's name or a robot file's path (default: paper)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout and nothing else there")
    p.add_argument("--speed", type=_speed, default=1.0, metavar="S",
                   help=f"joint speeds up to S (rad/s, m/s) in the sampled states and the K_n bounds (default 1.0, at most {MAX_SPEED:g})")
    p.add_argument("--samples", type=_samples, default=None, metavar="N",
                   help=f"random float states (default 10000, at most {MAX_SAMPLES}; near-singular states are added)")
    p.add_argument("--lyapunov-states", type=_lyapunov_states, default=None, metavar="N",
                   help=f"configurations for the K_n bounds (default 2000, at most {MAX_LYAPUNOV_STATES})")
    p.add_argument("--seed", type=_seed, default=0, help="seed of every sampled state, an integer >= 0 (default 0)")
    p.add_argument("--states", action="store_true",
                   help="with --json, add worst_state, largest_residual, largest_state and note to each check")
    p.add_argument("--no-proofs", action="store_true", help="skip proofs.run_all()")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="draw progress on stderr (default: only on a terminal, never with --json)")


# Configurations for the Lyapunov suprema: each costs n Ḣ evaluations and one eigensolve per
# speed-box vertex; 2000 keep the paper robot's bounds within a few seconds.
LYAPUNOV_STATES = 2000


def _lyapunov(
    model: Any, weights: dict[str, Any], states: int, speed: float, seed: int, progress: Any = None
) -> tuple[dict[str, Any], list[str]]:
    """Per weight kn_bound_full / kn_bound_null from numeric.stability.kn_bounds (None if it fails)."""
    from symbolic.errors import CombinedControlError

    problems: list[str] = []
    try:
        from numeric.stability import kn_bounds
    except ImportError as exc:
        return {}, [f"numeric.stability.kn_bounds is not available ({exc}): no K_n bounds"]
    out: dict[str, Any] = {}
    box: Any = speed
    if model.spec.kind == "spatial":  # the description's velocity limits where it has them
        from numeric.joint_limits import speed_limits

        box = speed_limits(model.spec, speed)
    # One call for every weight evaluates H, J and Ḣ at the configurations once instead of once a
    # weight (each weight's bounds are computed exactly as alone: same states, same seed). If a
    # weight fails, the weights are run one by one so that the failure is pinned on its weight.
    together: dict[str, Any] | None = None
    if len({w.name for w in weights.values()}) == len(weights):  # results are keyed by weight name
        try:
            together = kn_bounds(model, list(weights.values()), states, dq_max=box, seed=seed)
        except CombinedControlError:
            together = None
    for label, weight in weights.items():
        try:
            b = together[weight.name] if together is not None else kn_bounds(model, [weight], states, dq_max=box, seed=seed)[weight.name]
            # None where a bound does not exist (e.g. no null space of J_t when n_t = m).
            out[label] = {k: None if b.get(k) is None or not math.isfinite(b[k]) else float(b[k]) for k in ("kn_bound_full", "kn_bound_null")}
        except CombinedControlError as exc:
            out[label] = {"kn_bound_full": None, "kn_bound_null": None}
            problems.append(f"K_n bounds of the {label} weight: {exc}")
        if progress is not None:
            progress.done(f"K_n bounds, {label} weight", _WORK["kn"])
    return out, problems


def _proofs(spec: Any) -> tuple[list[Any], list[str]]:
    if spec.kind == "spatial":
        # The proofs' concrete steps evaluate SymPy's closed forms of the robot, which a spatial
        # robot of ten joints does not have in useful time; their generic steps do not depend on
        # the robot. The same claims are checked on this robot exactly and in floats.
        return [], ["the paper's proofs run on planar robots (combined-control verify --robot paper); "
                    "on this spatial robot its claims are checked symbolically (generic), exactly and in floats"]
    try:
        import proofs
    except ImportError as exc:
        return [], [f"the proofs package cannot be imported ({exc})"]
    run_all = getattr(proofs, "run_all", None)
    if run_all is None:
        return [], ["proofs.run_all() does not exist yet: no proofs were run"]
    try:
        return list(run_all(spec)), []
    except Exception as exc:  # a proof that cannot run is a failed verification, not a crash
        return [_BrokenProof(f"{type(exc).__name__}: {exc}")], [f"proofs.run_all() raised {type(exc).__name__}: {exc}"]


class _BrokenProof:
    """Stands for the proofs when ``proofs.run_all()`` raised: reported, and never ok."""

    name = "proofs.run_all"
    ok = False
    expected_verdict = "a verdict"

    def __init__(self, error: str) -> None:
        self.verdict = f"error ({error})"


def _second_core() -> bool:
    """Whether the proofs can run in a forked process beside the checks.

    Forked, not spawned: the child starts with what is already imported and sees the parent's
    modules as they are (a test that plants a broken proof in ``proofs.run_all`` plants it for
    the child too). Only on Linux (macOS's system libraries are not safe to use after a fork),
    only from a single-threaded process (a fork copies one thread; locks held by the others
    would stay held) and only with a second core to run on.
    """
    import multiprocessing
    import os
    import threading

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return (sys.platform.startswith("linux") and cores >= 2 and threading.active_count() == 1
            and "fork" in multiprocessing.get_all_start_methods())


def _derive_before_fork(spec: Any) -> None:
    """Derive a planar robot's closed forms once, for both processes (the proofs and the symbolic
    checks each use them; derived after the fork, they would be derived twice)."""
    from symbolic import derive

    try:
        derive(spec)
    except Exception:  # each process derives it again and reports the failure as it always has
        pass


def _proofs_child(conn: Any, spec: Any) -> None:
    start = time.perf_counter()
    try:
        payload: tuple[Any, ...] = ("ok", *_proofs(spec), time.perf_counter() - start)
    except BaseException as exc:  # _proofs catches what run_all raises; this is what is left
        payload = ("error", f"{type(exc).__name__}: {exc}")
    try:
        conn.send(payload)
    except Exception as exc:  # a result that does not pickle
        conn.send(("error", f"the proofs' results could not be sent back ({type(exc).__name__}: {exc})"))
    conn.close()


class _ProofsBeside:
    """``_proofs(spec)`` in a forked process, started before the checks and collected after them.

    The proofs (SymPy, one core) and the checks and K_n bounds (NumPy and compiled code) do not
    depend on each other, so on two cores verify takes the longer of the two, not their sum.
    """

    def __init__(self, spec: Any) -> None:
        import multiprocessing

        ctx = multiprocessing.get_context("fork")
        sys.stdout.flush()  # nothing buffered here is written twice, once by the child
        sys.stderr.flush()
        self._conn, send = ctx.Pipe(duplex=False)
        self._process = ctx.Process(target=_proofs_child, args=(send, spec), name="verify-proofs", daemon=True)
        self._process.start()
        send.close()

    def result(self) -> tuple[list[Any], list[str], float]:
        """What ``_proofs`` returned, and the proofs' own seconds; a process that died is a failed proof."""
        try:
            payload = self._conn.recv()
        except EOFError:
            payload = None
        self._process.join()
        if payload is not None and payload[0] == "ok":
            return payload[1], payload[2], payload[3]
        error = payload[1] if payload is not None else f"the proofs' process ended with exit code {self._process.exitcode}"
        return [_BrokenProof(error)], [f"proofs.run_all() did not finish: {error}"], 0.0

    def stop(self) -> None:
        if self._process.is_alive():
            self._process.terminate()
            self._process.join()
        self._conn.close()


# Rough shares of verify's time on the paper robot (model, checks, one weight's K_n bounds,
# proofs run here, or what is left of them beside the checks once those are done), so that the
# ETA is not thrown off by the long stages.
_WORK = {"model": 1.0, "checks": 4.0, "kn": 0.3, "proofs": 6.0, "proofs_beside": 1.5}


def run(args: argparse.Namespace) -> int:
    from symbolic import load_robot

    start = time.perf_counter()
    spec = load_robot(args.robot)  # a bad robot file is an error (exit 2) before anything starts
    beside = None
    if not args.no_proofs and spec.kind != "spatial" and _second_core():  # (a spatial robot has no proofs to run)
        _derive_before_fork(spec)
        beside = _ProofsBeside(spec)  # before the progress bar exists: no second thread at the fork
    work = {**_WORK, "proofs": _WORK["proofs_beside"] if beside is not None else _WORK["proofs"]}
    try:
        # What only the checks need (SciPy, the compiled model) is imported after the fork.
        from numeric import load_model
        from numeric.checks import DEFAULT_SAMPLES, default_weights, format_table, run_checks
        from sim.progress import Progress, wanted

        weights = default_weights()
        stages = ["model", "checks", *(["kn"] * len(weights)), *([] if args.no_proofs else ["proofs"])]
        with Progress(len(stages), "verify", unit="stages", enabled=wanted(asked=args.progress, json=args.json),
                      work=sum(work[s] for s in stages)) as progress:
            model = load_model(spec)
            progress.done("model", work["model"])
            results = run_checks(model, weights, samples=args.samples or DEFAULT_SAMPLES, seed=args.seed, speed=args.speed)
            progress.done("identity, consistency and stability checks", work["checks"])
            t_checks = time.perf_counter() - start
            lyap, problems = _lyapunov(model, weights, args.lyapunov_states or LYAPUNOV_STATES, args.speed, args.seed, progress)
            t_lyap = time.perf_counter() - start - t_checks
            t_proofs_start, t_proofs_own = time.perf_counter(), 0.0
            proof_results: list[Any]
            more: list[str]
            if args.no_proofs:
                proof_results, more = [], []
            elif beside is not None:
                proof_results, more, t_proofs_own = beside.result()
            else:
                proof_results, more = _proofs(model.spec)
            if not args.no_proofs:
                progress.done("proofs", work["proofs"])
    finally:
        if beside is not None:
            beside.stop()
    problems += more
    # Beside the checks, the proofs' own time (most of it overlapped the checks).
    t_proofs = t_proofs_own if beside is not None else time.perf_counter() - t_proofs_start
    passed = all(r.passed for r in results) and all(bool(p.ok) for p in proof_results)
    elapsed = time.perf_counter() - start

    if args.json:
        doc = {
            "robot": model.spec.name,
            "passed": passed,
            "checks": [r.to_dict(states=args.states) for r in results],
            "lyapunov": lyap,
            "proofs": [{"name": p.name, "verdict": p.verdict} for p in proof_results],
        }
        print(json.dumps(doc, indent=1, allow_nan=False))
    else:
        spec = model.spec
        print(f"robot {spec.name!r} ({spec.source}): n={spec.n} (platform {spec.nv}, arm {spec.nt}), m={spec.m}")
        print()
        print(format_table(results))
        print()
        if spec.kind == "spatial":
            print(f"K_n bounds (K_n = k_n I, joint speeds within the description's velocity limits, else {args.speed:g}): "
                  "k_n must exceed")
        else:
            print(f"K_n bounds (K_n = k_n I, joint speeds up to {args.speed:g}): k_n must exceed")
        for label, b in lyap.items():
            full = "n/a" if b["kn_bound_full"] is None else f"{b['kn_bound_full']:.4g}"
            null = "n/a" if b["kn_bound_null"] is None else f"{b['kn_bound_null']:.4g}"
            print(f"  {label:10s} full space {full:>10s}   null space {null:>10s}")
        if proof_results:
            print()
            print("proofs:")
            for p in proof_results:
                mark = "ok" if p.ok else f"UNEXPECTED (expected {getattr(p, 'expected_verdict', '?')})"
                print(f"  {p.name:40s} {p.verdict:24s} {mark}")
        print()
        failed = [r for r in results if not r.passed]
        print(f"{len(results) - len(failed)}/{len(results)} checks as expected; "
              f"{'PASSED' if passed else 'FAILED'} in {elapsed:.1f} s "
              f"(checks {t_checks:.1f} s, K_n bounds {t_lyap:.1f} s, proofs {t_proofs:.1f} s"
              f"{' in a second process, beside them' if beside is not None else ''})")
    for line in problems:
        print(f"combined-control verify: {line}", file=sys.stderr)
    return 0 if passed else 1
