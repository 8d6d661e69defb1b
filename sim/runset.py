"""A set of simulation runs: what to run (:class:`RunSpec`), running them in parallel, the results.

``reproduce`` gathers every run it needs -- the paper's scenario × controller comparisons,
the extra runs some claims need, the sensitivity sweeps and the analysis cases -- into one
list of :class:`RunSpec` and hands it to :func:`run_all`, which runs them on Dask -- the same
engine as ``combined-control sweep``: a local cluster of worker processes, or a user's cluster
at ``scheduler`` -- longest first, so two workers finish together, and returns ``{key: result}``.

Determinism: a run depends only on its spec (scenario, controller, options, the scenario's
seed), never on the worker it lands on or the order runs finish in, so the same specs give
bit-identical results with one worker or two.
"""

from __future__ import annotations

import math
import os
import time
import traceback
import uuid
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Iterable, Mapping, Union

from symbolic.errors import ScenarioError

if TYPE_CHECKING:
    from .runner import SimResult

__all__ = ["QUICK_DURATION_S", "RunFailure", "RunSpec", "Runs", "run_all", "run_one"]

#: ``--quick`` caps every run's simulated time at this (s): long enough for the references'
#: start-up ramps and the forces' onsets (the Section 4 forces start at 1 s), short enough for tests.
QUICK_DURATION_S = 2.0


@dataclass(frozen=True)
class RunSpec:
    """One run: a scenario, a controller and options of :func:`sim.runner.run_scenario`.

    Attributes:
        key: a unique name (``"wall/combined"``, ``"sensitivity/mass/slow-circle/torque/0.8"``).
        scenario, controller: as :func:`sim.runner.run_scenario` takes them.
        options: ``run_scenario`` keyword options, as sorted (name, value) pairs (hashable).
        cost: a rough guess of the run's wall time (s), used only to start long runs first.
        robot: the robot it runs on (a shipped robot's name or a robot file's path).
    """

    key: str
    scenario: str
    controller: str
    options: tuple[tuple[str, Any], ...] = ()
    cost: float = 1.0
    robot: str = "paper"

    @staticmethod
    def make(key: str, scenario: str, controller: str, cost: float = 1.0, **options: Any) -> "RunSpec":
        """A spec with ``options`` given as keywords."""
        return RunSpec(key, scenario, controller, tuple(sorted(options.items())), cost)

    def on(self, robot: str) -> "RunSpec":
        """The same run on another robot."""
        from dataclasses import replace

        return replace(self, robot=robot)

    def quick(self) -> "RunSpec":
        """The spec with its simulated time capped at :data:`QUICK_DURATION_S`."""
        from .scenarios import get_scenario

        opts = dict(self.options)
        full = float(opts.get("duration_s", get_scenario(self.scenario).duration_s))
        opts["duration_s"] = min(full, QUICK_DURATION_S)
        return RunSpec(self.key, self.scenario, self.controller, tuple(sorted(opts.items())), min(self.cost, 1.0), self.robot)


@dataclass(frozen=True)
class RunFailure:
    """A run that raised instead of returning a result (a bug or a bad spec, not a divergence).

    Divergence and a singular Jacobian are results (:attr:`SimResult.stop_reason`); this is
    everything else, with the traceback so the report can show it.
    """

    key: str
    error: str
    traceback: str = field(repr=False, default="")


Runs = Mapping[str, Union["SimResult", RunFailure]]


def run_one(spec: RunSpec) -> "tuple[str, SimResult | RunFailure, float]":
    """Run one spec; returns (key, result or failure, wall seconds)."""
    from .runner import run_scenario

    start = time.perf_counter()
    try:
        result: "SimResult | RunFailure" = run_scenario(spec.scenario, spec.controller, spec.robot, **dict(spec.options))
    except Exception as exc:  # noqa: BLE001 -- reported per run; one broken run must not lose the rest
        result = RunFailure(spec.key, f"{type(exc).__name__}: {exc}", traceback.format_exc())
    return spec.key, result, time.perf_counter() - start


def _check_unique(specs: list[RunSpec]) -> None:
    seen: dict[str, RunSpec] = {}
    for s in specs:
        if s.key in seen and seen[s.key] != s:
            raise ScenarioError(f"two different runs share the key {s.key!r}: {seen[s.key]} and {s}")
        seen[s.key] = s


def run_all(
    specs: Iterable[RunSpec],
    workers: int = 2,
    progress: Callable[[str, float, int, int], None] | None = None,
    scheduler: str | None = None,
) -> tuple[dict[str, "SimResult | RunFailure"], dict[str, float]]:
    """Run every spec (duplicates of a key once) and return ({key: result}, {key: wall s}).

    Specs of the same run under different keys (the same scenario with its options applied, the
    same controller and run options; a mass scale of 1 is the true model) are made once, and each
    key gets the result with its own options (and the run's wall time).

    Args:
        specs: the runs.
        workers: worker processes of the local Dask cluster (1: run in this process, no cluster).
        progress: called as ``progress(key, wall_s, done, total)`` as each run finishes (in the
            order they finish; the returned dicts are ordered by key whatever that order).
        scheduler: the address of a running Dask scheduler to run on instead of a local cluster
            (``workers`` is then ignored). A run lost with a worker is rescheduled by Dask.

    Raises:
        ScenarioError: ``workers`` is not a positive integer, or two different specs share a key.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ScenarioError(f"workers must be a positive integer, got {workers!r}")
    todo = list(specs)
    _check_unique(todo)
    todo = list({s.key: s for s in todo}.values())
    keys = len(todo)
    # A run asked for twice under two keys (a sweep's middle point is a paper run) is made once.
    copies = _same_runs(todo)
    todo = [s for s in todo if s.key not in {c.key for cs in copies.values() for c in cs}]
    # Longest first: the pool then ends with short runs and both workers finish together.
    todo.sort(key=lambda s: (-s.cost, s.key))
    results: dict[str, "SimResult | RunFailure"] = {}
    walls: dict[str, float] = {}

    def collect(key: str, result: "SimResult | RunFailure", wall: float) -> None:
        for spec, res in [(key, result)] + [(c.key, _as_copy(result, c)) for c in copies.get(key, ())]:
            results[spec] = res
            walls[spec] = wall
            if progress is not None:
                progress(spec, wall, len(results), keys)

    if scheduler is None and (workers == 1 or len(todo) <= 1):
        for s in todo:
            collect(*run_one(s))
    else:
        from distributed import as_completed

        from .sweep.engine import connect

        # One thread of BLAS per worker, as two workers on two cores want; the local cluster's
        # worker processes are spawned with this environment.
        env = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
        os.environ.update({k: "1" for k in env})
        try:
            with connect(scheduler, workers) as client:
                tag = uuid.uuid4().hex[:8]  # keys of their own on a shared scheduler
                # Longest first (todo is sorted so): Dask runs the highest priority first.
                futures = [client.submit(run_one, s, key=f"reproduce-{tag}-{s.key}", pure=False, retries=2,
                                         priority=len(todo) - i) for i, s in enumerate(todo)]
                # As they finish, not in submission order: progress then moves whenever a run
                # ends, instead of waiting on the longest (submitted first) and then jumping.
                for future in as_completed(futures):
                    collect(*future.result())
        finally:
            for k, v in env.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    ordered = {k: results[k] for k in sorted(results)}
    return ordered, {k: walls[k] for k in ordered}


def _identity(spec: RunSpec) -> Any:
    """What a run's result depends on (the scenario with its options applied, the controller, the
    other options but a true-model mass scale), or None where that is not known before running it:
    options it refuses, a robot other than the paper's (a spatial robot's scenario is adjusted
    under the options as given, :func:`sim.scenarios.spatial_scenario`)."""
    from .scenarios import apply_options, get_scenario, option_names

    if spec.robot != "paper":
        return None
    names = set(option_names())
    own = {k: v for k, v in spec.options if k in names}
    run = tuple((k, v) for k, v in spec.options if k not in names and not (k == "mass_scale" and v == 1.0))
    try:
        return (spec.controller, apply_options(get_scenario(spec.scenario), **own), run)
    except Exception:  # noqa: BLE001 -- a bad option: the run itself reports it
        return None


def _same_runs(specs: list[RunSpec]) -> dict[str, list[RunSpec]]:
    """{key of the run made: the other specs that are the same run}, the run made being the first by key."""
    seen: list[tuple[Any, RunSpec]] = []
    copies: dict[str, list[RunSpec]] = {}
    for s in sorted(specs, key=lambda s: s.key):
        ident = _identity(s)
        if ident is None:
            continue
        first = next((f for i, f in seen if i == ident), None)
        if first is None:
            seen.append((ident, s))
        else:
            copies.setdefault(first.key, []).append(s)
    return copies


def _as_copy(result: "SimResult | RunFailure", spec: RunSpec) -> "SimResult | RunFailure":
    """The result of a run made under another key, as ``spec``'s (its own key, its own options)."""
    from dataclasses import replace

    if isinstance(result, RunFailure):
        return replace(result, key=spec.key)
    return replace(result, options=dict(spec.options))


def finite(value: Any) -> float | None:
    """A float for JSON: NaN and ±inf become None."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None
