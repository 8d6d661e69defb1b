"""Sweeps: many runs of one scenario over a grid or random samples of options, on Dask.

``combined-control sweep`` and :func:`run_sweep` (for notebooks) vary any scalar option of
:func:`sim.runner.run_scenario` (gains, weight, ``k``, mass scale, servo bandwidth and delay,
rate, seed ...) and the robot and controller; the runs go to a Dask ``distributed`` cluster
(a local one sized to the machine, or a user's given its scheduler's address), and their
rows stream into one CSV table, from which the plots are drawn.

* :mod:`sim.sweep.space` -- dimensions, runs, run ids, the checks before any run;
* :mod:`sim.sweep.table` -- the CSV table: columns, appending, restarting;
* :mod:`sim.sweep.engine` -- the cluster and :func:`run_sweep`;
* :mod:`sim.sweep.plots` -- the stability map and AIAE figures.
"""

from __future__ import annotations

from .engine import RunFailure, SweepSummary, execute, run_sweep
from .space import Range, Run, SweepError, check_runs, plan_runs, sweepable_options
from .table import RESULT_COLUMNS, SweepTable, read_rows

__all__ = [
    "RESULT_COLUMNS",
    "Range",
    "Run",
    "RunFailure",
    "SweepError",
    "SweepSummary",
    "SweepTable",
    "check_runs",
    "execute",
    "plan_runs",
    "read_rows",
    "run_sweep",
    "sweepable_options",
]
