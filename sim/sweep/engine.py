"""Running a sweep on Dask ``distributed``: :func:`run_sweep`.

Why Dask: its scheduler already does what a sweep needs across machines -- a task on a worker
that dies is rescheduled on another (up to ``distributed.scheduler.allowed-failures`` times, 3
by default), a task that raises is retried (``retries``), results arrive as they finish
(``as_completed``) -- and the same client code runs on a :class:`distributed.LocalCluster`
or on a user's own cluster (``dask scheduler`` / ``dask worker``, a batch-system or cloud
deployment) given its address. On a user's cluster every worker needs this package installed
(the tasks call :func:`sim.runner.run_scenario` there), and a robot given as a file's path
must be at that path on every worker; nothing is uploaded.

The local cluster has one single-threaded worker process per core: a run is one Python loop
around MuJoCo, so threads would only contend for the GIL, and a process that dies takes one
run with it, not a pool.

Order of work (each step only after the one before passed): plan the runs, check every run
(:func:`sim.sweep.space.check_runs`), check the output paths and the existing table's columns,
connect to (or start) the cluster, open the table, submit what the table lacks, append rows as
runs finish, draw the plots from the table. So every bad input is refused before a cluster
starts, and a restarted sweep runs only what its table lacks.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterator, Mapping, Sequence

from .space import Range, Run, SweepError, check_runs, plan_runs
from .table import SweepTable, columns_for, read_rows, read_table, row_of

if TYPE_CHECKING:  # pragma: no cover
    from distributed import Client, LocalCluster

__all__ = ["MAX_WORKERS", "RETRIES", "RunFailure", "SweepSummary", "connect", "execute", "local_cluster", "run_sweep"]

#: Times a run that raised is tried again before it counts as failed (a lost worker is not a
#: raise: the scheduler reschedules those runs by itself).
RETRIES = 2

#: Most local worker processes ``workers`` may ask for (each holds MuJoCo and a compiled law).
MAX_WORKERS = 512

#: How long to wait for a ``--scheduler`` to answer before calling it unreachable.
CONNECT_TIMEOUT_S = 10


@dataclass(frozen=True)
class RunFailure:
    """A run that raised on its worker (after its retries) or whose workers kept dying: it has no row."""

    run_id: str
    label: str
    error: str


@dataclass(frozen=True)
class SweepSummary:
    """What :func:`run_sweep` did.

    Attributes:
        table: the CSV file.
        plots: the figures written next to it.
        runs: runs in the sweep (duplicates removed).
        already: of them, found in the table when it started (skipped).
        ran: run now and written.
        failed: runs that have no row (a restart tries them again).
        diverged, stopped: of the sweep's rows, how many diverged / stopped early without diverging.
        workers: worker processes when the runs were submitted.
        scheduler: ``"local"`` or the address given.
        wall_s: the whole call; cluster_s: of it, starting or connecting to the cluster.
    """

    table: Path
    plots: tuple[Path, ...]
    runs: int
    already: int
    ran: int
    failed: tuple[RunFailure, ...]
    diverged: int
    stopped: int
    workers: int
    scheduler: str
    wall_s: float
    cluster_s: float

    def to_json(self) -> dict[str, Any]:
        """The ``sweep --json`` object."""
        return {
            "table": str(self.table), "plots": [str(p) for p in self.plots], "runs": self.runs,
            "already": self.already, "ran": self.ran, "failed": len(self.failed),
            "failures": [{"run_id": f.run_id, "run": f.label, "error": f.error} for f in self.failed],
            "diverged": self.diverged, "stopped": self.stopped, "workers": self.workers,
            "scheduler": self.scheduler, "wall_s": self.wall_s, "cluster_s": self.cluster_s,
        }


def execute(run: Run) -> dict[str, Any]:
    """Run one sweep run (on a worker) and return its table row."""
    from sim.runner import run_scenario

    t0 = time.perf_counter()
    result = run_scenario(run.scenario, run.controller, run.robot, **dict(run.options))
    return row_of(run, result, time.perf_counter() - t0)


def local_cluster(workers: int) -> "LocalCluster":
    """The local cluster a sweep runs on: ``workers`` single-threaded worker processes, no dashboard.

    Each worker runs under a nanny, which starts a new worker process when one dies; the
    scheduler reschedules the dead one's runs.
    """
    from distributed import LocalCluster

    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                        silence_logs=logging.ERROR)


@contextmanager
def connect(scheduler: str | None, workers: int) -> Iterator["Client"]:
    """A client of the cluster at ``scheduler``, or of a local cluster of ``workers`` processes.

    The one way the toolkit reaches Dask: ``sweep`` and ``reproduce`` both run through it.
    """
    from distributed import Client

    if scheduler is None:
        with local_cluster(workers) as cluster, Client(cluster) as client:
            yield client
        return
    try:
        client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise SweepError(f"--scheduler {scheduler}: no Dask scheduler answered within {CONNECT_TIMEOUT_S} s ({exc})") from None
    with client:
        if not client.nthreads():
            print(f"sweep: the scheduler at {scheduler} has no workers yet; the runs wait for them", file=sys.stderr)
        yield client


def _worker_count(client: "Client") -> int:
    return len(client.nthreads())


def _label(run: Run, runs: Sequence[Run]) -> str:
    shown = run.label
    if len({r.controller for r in runs}) > 1:
        shown = f"{run.controller}, {shown}"
    return shown if len(shown) <= 60 else shown[:59] + "…"


def _submit(client: "Client", todo: Sequence[Run], table: SweepTable, retries: int,
            progress: bool | None) -> list[RunFailure]:
    """Run ``todo`` on the cluster, appending each row as its run finishes; the failures."""
    from distributed import as_completed

    from sim.progress import Progress

    by_key = {f"sweep-run-{run.run_id}": run for run in todo}
    futures = client.map(execute, list(by_key.values()), key=list(by_key), retries=retries)
    failures = []
    with Progress(len(todo), "sweep", unit="runs", enabled=progress) as bar:
        for future in as_completed(futures):
            run = by_key[str(future.key)]
            if future.status == "finished":
                table.append(future.result())
            elif future.status == "error":
                exc = future.exception()
                failures.append(RunFailure(run.run_id, run.label, f"{type(exc).__name__}: {exc}"))
            else:  # cancelled: the client lost its scheduler
                failures.append(RunFailure(run.run_id, run.label, f"the run was {future.status} (the scheduler went away)"))
            bar.done(_label(run, todo))
            future.release()  # the scheduler may forget it: a 10⁴-run sweep keeps no results around
    return failures


def _ranges(ranges: Mapping[str, "Range | str"] | None) -> dict[str, Range]:
    return {k: v if isinstance(v, Range) else Range.parse(k, v) for k, v in (ranges or {}).items()}


def run_sweep(scenario: str, controller: str | None = None, robot: str | None = None, *,
              grid: Mapping[str, Sequence[Any]] | None = None, ranges: Mapping[str, "Range | str"] | None = None,
              samples: int | None = None, seed: int = 0, fixed: Mapping[str, Any] | None = None,
              out: "str | os.PathLike[str]" = "sweep.csv", scheduler: str | None = None, workers: int | None = None,
              progress: bool | None = None, plots: bool = True, retries: int = RETRIES) -> SweepSummary:
    """Run a sweep on Dask and stream its rows into a CSV table; draw its plots.

    Example (a notebook; 2 local workers, a 3 × 3 gain grid of 0.5 s runs)::

        from sim.sweep import run_sweep
        s = run_sweep("small-circle", "combined", grid={"kp": [100, 400, 1000], "kd": [20, 60, 160]},
                      fixed={"duration_s": 0.5}, out="gains.csv", workers=2)
        import pandas; pandas.read_csv(s.table)

    Args:
        scenario: the scenario every run runs (:data:`sim.scenarios.SCENARIOS`).
        controller: the controller, unless swept (``grid={"controller": [...]}``).
        robot: the robot (default ``paper``), unless swept.
        grid: option → its values; the runs are their Cartesian product.
        ranges: option → a :class:`Range` or its text (``"0.5:1.5"``, ``"log:0.5:2"``) to draw
            ``samples`` values from.
        samples: draws from ``ranges`` (each at every grid point).
        seed: seed of the draws.
        fixed: options every run gets.
        out: the CSV table; an existing one of the same sweep is continued.
        scheduler: a Dask scheduler's address (``tcp://host:8786``); default a local cluster.
        workers: local worker processes (default ``os.cpu_count()``); not with ``scheduler``.
        progress: draw progress on stderr (None: when stderr is a terminal; see :mod:`sim.progress`).
        plots: draw the plots next to the table (:func:`sim.sweep.plots.plot_paths`).
        retries: times a run that raised is tried again.

    Returns:
        A :class:`SweepSummary`.

    Raises:
        SweepError: a bad dimension, range or worker count, an unreachable scheduler, a table of
            another sweep or one being written by another sweep.
        ScenarioError, RobotFileError: a run with a bad option value or robot (before any run).
        OutputPathError: a table or plot path that cannot be written.
    """
    from sim.paths import output_file

    from .plots import plot_paths, plot_sweep

    t0 = time.perf_counter()
    planned, options = plan_runs(scenario, controller, robot, grid=grid, ranges=_ranges(ranges), samples=samples,
                                 seed=seed, fixed=fixed)
    if workers is not None and (scheduler is not None or not 1 <= workers <= MAX_WORKERS):
        raise SweepError("--workers sizes the local cluster; a --scheduler's cluster has its own workers"
                         if scheduler is not None else f"--workers must be an integer from 1 to {MAX_WORKERS}, got {workers}")
    runs = check_runs(planned)
    columns = columns_for(options)
    path = output_file(out, "--out", {".csv"})
    dims = _dimensions(grid, ranges, runs)
    figures = plot_paths(path, dims) if plots else []
    for figure in figures:
        output_file(figure.path, "--out (its plot)", {".png"})
    state = read_table(path, columns)
    ids = {run.run_id for run in runs}
    already = len(ids & state.done)
    todo = [run for run in runs if run.run_id not in state.done]

    failures: list[RunFailure] = []
    worker_count, ran, cluster_s = 0, 0, 0.0
    if todo:
        t_cluster = time.perf_counter()
        with connect(scheduler, workers or os.cpu_count() or 1) as client:
            cluster_s = time.perf_counter() - t_cluster
            worker_count = _worker_count(client)
            with SweepTable(path, columns) as table:
                todo = [run for run in todo if run.run_id not in table.done]  # under its lock
                failures = _submit(client, todo, table, retries, progress)
                ran = table.written
    rows = [r for r in read_rows(path) if r["run_id"] in ids]
    written = plot_sweep(rows, dims, figures) if figures else []
    return SweepSummary(
        table=path, plots=tuple(written), runs=len(runs), already=already, ran=ran, failed=tuple(failures),
        diverged=sum(r["diverged"] == "True" for r in rows),
        stopped=sum(r["completed"] == "False" and r["diverged"] == "False" for r in rows),
        workers=worker_count, scheduler=scheduler or "local", wall_s=time.perf_counter() - t0, cluster_s=cluster_s,
    )


def _dimensions(grid: Mapping[str, Sequence[Any]] | None, ranges: Mapping[str, Any] | None,
                runs: Sequence[Run]) -> list[str]:
    """The swept names that take more than one value, in the order given."""
    names = [*(grid or {}), *(ranges or {})]
    values: dict[str, set[Any]] = {n: set() for n in names}
    for run in runs:
        opts = dict(run.options, controller=run.controller, robot=run.robot)
        for n in names:
            values[n].add(opts[n])
    return [n for n in names if len(values[n]) > 1]
