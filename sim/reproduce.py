"""Reproduce the paper: every scenario × controller it compares, the claims, the sweeps, the report.

:func:`reproduce` is what ``combined-control reproduce`` runs: it gathers the runs (the
paper's comparisons and the extra runs its claims need, :func:`sim.claims.paper_runs`; the
sensitivity sweeps, :mod:`sim.sensitivity`; the analysis cases, :mod:`sim.analysis`), runs them
in a pool (:func:`sim.runset.run_all`), judges the claims (:func:`sim.claims.evaluate`) and writes
the report (:func:`sim.report.write_report`). The same arguments give the same ``claims.json``
whatever the number of workers.
"""

from __future__ import annotations

import functools
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from symbolic.errors import ScenarioError

from .claims import ClaimResult, evaluate, paper_runs
from .plotting import Figure
from .report import FIGURES, ReportInputs, scenario_figures, write_report
from .runset import RunFailure, RunSpec, run_all

__all__ = ["ReproduceResult", "plan", "reproduce", "robot_scenarios"]


@dataclass
class ReproduceResult:
    """What a reproduce wrote and found."""

    report: Path
    claims_json: Path
    claims: list[ClaimResult]
    failures: list[str]
    evaluation_errors: list[str]
    runs: int
    wall_s: float


def _scenarios(names: "tuple[str, ...] | None") -> tuple[str, ...]:
    from .scenarios import SCENARIOS

    if names is None:
        return tuple(SCENARIOS)
    if not names:
        raise ScenarioError(f"no scenarios given; known scenarios: {', '.join(SCENARIOS)}")
    unknown = [n for n in names if n not in SCENARIOS]
    if unknown:
        raise ScenarioError(f"unknown scenario {unknown[0]!r}; known scenarios: {', '.join(SCENARIOS)}")
    return tuple(dict.fromkeys(names))


def robot_scenarios(names: "tuple[str, ...] | None", robot: str = "paper") -> tuple[tuple[str, ...], dict[str, str]]:
    """The scenarios a reproduce runs on ``robot``, and those it leaves out with why.

    Every scenario the robot can run (:func:`sim.scenarios.check_robot`) when none are named; the
    named ones otherwise, each of which it must be able to run.

    Raises:
        ScenarioError: an unknown scenario, or a named one the robot cannot run (saying why).
    """
    from symbolic.robot import load_robot

    from .scenarios import SCENARIOS, check_robot

    chosen = _scenarios(names)
    if robot == "paper":
        return chosen, {}
    spec = load_robot(robot)
    runs: tuple[str, ...] = ()
    left: dict[str, str] = {}
    for name in chosen:
        try:
            check_robot(SCENARIOS[name], spec)
        except ScenarioError as exc:
            if names is not None:
                raise
            left[name] = str(exc)
        else:
            runs += (name,)
    return runs, left


def plan(scenarios: "tuple[str, ...] | None" = None, quick: bool = False, sweeps: bool = True,
         robot: str = "paper") -> list[RunSpec]:
    """Every run a reproduce makes, in no particular order.

    The sensitivity sweeps and the linear analysis are the paper robot's (:mod:`sim.sensitivity`,
    :mod:`sim.analysis`): on another robot ``sweeps`` adds nothing.

    Raises:
        ScenarioError: an unknown scenario name (listing the known ones), or one the robot cannot run.
    """
    from . import analysis, sensitivity

    names, _ = robot_scenarios(scenarios, robot)
    specs = [s.quick() if quick else s for s in paper_runs(names, robot)]
    if sweeps and robot == "paper":
        specs += sensitivity.tasks(quick) + analysis.tasks(quick)
    return specs


#: The jobs :func:`_side_by_side` hands to its forked processes (set just before they fork, read by index).
_JOBS: list[Callable[[], Any]] = []


def _run_job(i: int) -> Any:
    return _JOBS[i]()


def _side_by_side(jobs: list[Callable[[], Any]], processes: int, here: Callable[[], Any]) -> list[Any]:
    """[here(), *(job() for job in jobs)]: the jobs in ``processes`` forked processes while ``here`` runs in this one.

    The figures and the sweeps' and the analysis's numbers are independent of each other and of
    the claims, and take half a minute drawn one after another: side by side they take about
    the longest. Forked (Linux), so every process has the runs without pickling them; each job's
    result (figures, numbers) comes back pickled. Where fork is unavailable, or with one process
    or no jobs, everything runs here in order. A job that raises raises here.
    """
    import multiprocessing
    import sys

    global _JOBS
    if processes < 2 or len(jobs) < 2 or sys.platform != "linux" or "fork" not in multiprocessing.get_all_start_methods():
        first = here()
        return [first] + [job() for job in jobs]
    from concurrent.futures import ProcessPoolExecutor

    _JOBS = jobs
    try:
        with ProcessPoolExecutor(max_workers=min(processes, len(jobs)), mp_context=multiprocessing.get_context("fork")) as pool:
            futures = [pool.submit(_run_job, i) for i in range(len(jobs))]
            first = here()
            return [first] + [f.result() for f in futures]
    finally:
        _JOBS = []


def reproduce(
    out: "str | Path",
    *,
    quick: bool = False,
    scenarios: "tuple[str, ...] | None" = None,
    workers: int = 2,
    sweeps: bool = True,
    progress: bool | None = None,
    scheduler: str | None = None,
    robot: str = "paper",
) -> ReproduceResult:
    """Run everything and write ``out/report.md``, ``out/claims.json`` and ``out/figures/``.

    Args:
        out: the output folder (created).
        quick: cap every run at :data:`sim.runset.QUICK_DURATION_S` and thin the sweeps (for tests);
            the report says so on top and in every verdict's reason.
        scenarios: the scenarios to run (default all); claims needing others are ``not comparable``.
        workers: worker processes of the local Dask cluster (1: everything in this process).
        sweeps: also run the sensitivity sweeps and the linear analysis.
        progress: draw the runs' progress on stderr as they finish (:class:`sim.progress.Progress`);
            ``None``: only when stderr is a terminal.
        scheduler: run on the Dask cluster of this scheduler instead of a local one.
        robot: the robot every run uses (a shipped robot's name or a robot file's path). On a
            spatial robot the scenarios it cannot run are left out (the report says why) and the
            sweeps, which are the paper robot's, are not run.

    Returns:
        What was written; its ``wall_s`` is the total the report states (everything but writing
        the two text files, which the report cannot time).

    Raises:
        ScenarioError: an unknown scenario, or a bad ``workers``.
    """
    from numeric import load_model

    from . import analysis, sensitivity
    from .progress import Progress

    from symbolic.robot import load_robot

    start = time.perf_counter()
    names, left_out = robot_scenarios(scenarios, robot)
    spec = load_robot(robot)
    specs = plan(names, quick, sweeps, robot)
    sweeps = sweeps and robot == "paper"
    cost = {s.key: s.cost for s in specs}
    with Progress(len(cost), "reproduce", unit="runs", enabled=progress, work=sum(cost.values())) as bar:
        runs, walls = run_all(specs, workers=workers, progress=lambda key, *_: bar.done(key, cost[key]), scheduler=scheduler)
    main = {k: r for k, r in runs.items() if not k.startswith(("sensitivity/", "analysis/"))}
    outdir = Path(out)
    figdir = outdir / FIGURES

    def sweep_figures() -> tuple[Any, list[Figure]]:
        sens = sensitivity.summarise(runs)
        return sens, sensitivity.plot_sensitivity(sens, figdir)

    def analysis_figures() -> tuple[Any, list[Figure]]:
        model = load_model("paper")
        an = analysis.analyse(runs, model)
        return an, analysis.plot_analysis(runs, model, figdir, an)

    # The analysis first: the longest job (its Eq. 19 responses and K_n bounds take seconds).
    jobs: list[Callable[[], Any]] = [analysis_figures, sweep_figures] if sweeps else []
    jobs += [functools.partial(scenario_figures, runs, (name,), figdir) for name in names]
    done = _side_by_side(jobs, workers if scheduler is None else min(2, os.cpu_count() or 1),
                         lambda: evaluate(main, quick=quick, spec=spec, left_out=left_out))
    claims, outputs = done[0], done[1:]
    sens = an = None
    figures: list[Figure] = []
    if sweeps:
        (an, analysis_figs), (sens, sweep_figs) = outputs[:2]
        figures = sweep_figs + analysis_figs
        outputs = outputs[2:]
    scen_figs = {name: figs for out_ in outputs for name, figs in out_.items()}
    # One clock for both totals: the command line prints the number the report states.
    total = time.perf_counter() - start
    inputs = ReportInputs(runs=runs, walls=walls, claims=claims, sensitivity=sens, analysis=an, quick=quick, scenarios=names,
                          workers=workers, total_wall_s=total, figures=figures, scenario_figures=scen_figs, robot=robot,
                          left_out=left_out)
    report, cj = write_report(inputs, outdir)
    return ReproduceResult(report, cj, claims, [k for k, r in runs.items() if isinstance(r, RunFailure)],
                           [c.id for c in claims if c.error], len(runs), total)
