"""The report's figures of each scenario, with the captions that say what they show.

Per scenario: the task error of every controller against time (and the world's force on the
robot, when there is one), and a top view per controller (:func:`sim.plotting.plot_top_view`).
Captions are written from the same data the figures are drawn from: which curves lie on top of
each other (:func:`sim.plotting.lying_under`), which runs stopped early and when, which
instants the top views show.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence, cast

import numpy as np

from .plotting import OVERLAP_FRACTION, Figure, error_axis, lying_under, plot_top_view, save_figure
from .runset import RunFailure, Runs

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from .runner import SimResult

__all__ = ["force_title", "plot_scenario", "scenario_figures", "scenario_plots"]


def force_title(result: "SimResult") -> str:
    """What a run's recorded force is (:attr:`SimResult.force`: wall force on the tool + arm contacts)."""
    if result.walls and result.obstacles:
        return "force of the wall on the tool and of the obstacles on the arm"
    if result.obstacles:
        return "contact force of the obstacles on the arm"
    return "force of the wall on the tool"


def _under_sentence(names: Sequence[str], panels: dict[str, dict[int, int]]) -> str:
    """One sentence for every curve hidden under another, per panel (``{panel: {i: j}}``)."""
    said = [f"in the {panel} panel " + "; ".join(f"{names[i]} lies under {names[j]}" for i, j in under.items())
            for panel, under in panels.items() if under]
    if not said:
        return ""
    text = "; ".join(said)
    return (f" {text[0].upper()}{text[1:]}: never more than {100 * OVERLAP_FRACTION:g} % of the axis height apart "
            "(the covering curve is dashed).")


def _panel(ax: "Axes", results: "dict[str, SimResult]", series: dict[str, np.ndarray], label: Any) -> dict[int, int]:
    """Draw ``series`` (one curve per controller) with a scale that shows all; returns who lies under whom."""
    names = list(series)
    ts = [results[c].t for c in names]
    scale, bottom, top = error_axis(list(series.values()))
    under = lying_under(ts, list(series.values()), scale, bottom, top)
    covering = set(under.values())
    for k, c in enumerate(names):
        text = label(c) + (f" — lies under {names[under[k]]}" if k in under else "")
        ax.plot(results[c].t, series[c], lw=1.2, ls="--" if k in covering else "-", label=text)
    ax.set_yscale(scale)
    ax.set_ylim(bottom, top)
    ax.legend(fontsize=7)
    return under


def scenario_plots(results: "dict[str, SimResult]", outdir: Path, name: str) -> list[Figure]:
    """A scenario's two figures (error/force against time; top views) with their captions.

    Args:
        results: ``{controller: result}`` of one scenario, in the order to draw them.
        outdir: the figure folder (created).
        name: the scenario (file names and titles).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from symbolic.robot import load_robot

    names = list(results)
    forces = any(np.nanmax(r.force, initial=0.0) > 0 for r in results.values())
    fig, axes = plt.subplots(1, 2 if forces else 1, figsize=(12 if forces else 7, 4), squeeze=False)
    from .metrics import error_norm

    error = {c: 1e3 * error_norm(r.e) for c, r in results.items()}
    under_e = _panel(axes[0, 0], results, error, lambda c: f"{c} (AIAE {1e3 * results[c].metrics.aiae_m:.3g} mm)")
    log = axes[0, 0].get_yscale() == "log"
    axes[0, 0].set(xlabel="t [s]", ylabel="task error ‖e‖ [mm]", title=f"{name}: task error")
    caption = (f"Task error ‖e‖ of {', '.join(names)} against time in `{name}`"
               + (" (log scale: the peaks differ by more than 100×)" if log else ""))
    under_f: dict[int, int] = {}
    if forces:
        title = force_title(next(iter(results.values())))
        under_f = _panel(axes[0, 1], results, {c: np.asarray(r.force, dtype=float) for c, r in results.items()}, str)
        axes[0, 1].set(xlabel="t [s]", ylabel="force [N]", title=title)
        caption += f"; right: the {title}"
    caption += "."
    caption += _under_sentence(names, {"error": under_e, "force": under_f})
    stopped = [f"{c} at {r.metrics.duration_s:.4g} s" for c, r in results.items() if r.stop_reason]
    if stopped:
        caption += f" Runs that stopped early end there: {', '.join(stopped)} (why: the scenario's table)."
    fig.tight_layout()
    error_fig = Figure(save_figure(fig, outdir / f"{name}-error.png"), caption)

    spec = load_robot(next(iter(results.values())).robot)  # the robot the runs used
    fig, axes = plt.subplots(1, len(results), figsize=(5 * len(results), 5), squeeze=False)
    for ax, (ctrl, r) in zip(axes[0], results.items()):
        plot_top_view(ax, r, spec)
        ax.set_title(f"{name} / {ctrl}", fontsize=9)
    fig.tight_layout()
    first = next(iter(results.values()))
    world = []
    if first.obstacles:
        world.append("obstacles green where the sonar sees them, red where they hit the arm")
    if first.walls:
        world.append("the wall black, its inside hatched")
    if first.forces:
        world.append("the applied force as a red arrow at the last instant")
    top_caption = (f"Top view of `{name}`, one panel per controller ({', '.join(names)}): the reference dashed grey, the "
                   "tool's path blue, the platform centre's path dotted purple; the robot (platform circle, arm segments) "
                   "at four evenly spaced instants, light to dark, labelled with their times (instants whose tool points "
                   "nearly coincide share a label)" + "".join(f"; {w}" for w in world) + ".")
    return [error_fig, Figure(save_figure(fig, outdir / f"{name}-top.png", dpi=90), top_caption)]


def plot_scenario(results: "dict[str, SimResult]", outdir: Path, name: str) -> list[Path]:
    """Per scenario: task error (and force) against time, all controllers; a top view per controller.

    The files of :func:`scenario_plots` (which also gives their captions).
    """
    return [f.path for f in scenario_plots(results, outdir, name)]


def scenario_figures(runs: Runs, scenarios: Sequence[str], outdir: Path) -> dict[str, list[Figure]]:
    """The figures of every scenario in ``scenarios`` that has a finished paper run in ``runs``.

    Only the paper's own comparisons (keys ``scenario/controller``) are drawn, in the scenario's
    order of controllers; extra runs (``wall/combined/selection``) and failed runs are not.
    """
    from .scenarios import SCENARIOS

    out: dict[str, list[Figure]] = {}
    for name in scenarios:
        res = {k.split("/", 1)[1]: cast("SimResult", r) for k, r in runs.items()
               if k.split("/")[0] == name and not isinstance(r, RunFailure) and k.count("/") == 1}
        ordered = {c: res[c] for c in SCENARIOS[name].controllers if c in res}
        if ordered:
            out[name] = scenario_plots(ordered, outdir, name)
    return out
