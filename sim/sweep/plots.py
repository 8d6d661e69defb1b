"""Figures of a sweep, drawn from its table next to it (PNG, headless).

* ``<table>-stability.png`` when both K_p and K_d are swept: a map over (K_p, K_d), each point
  coloured by its AIAE (Eq. 20; log scale), diverged runs a red ×, runs stopped early (a
  singular Jacobian) an orange ▲. Where other options are swept too, a point shows the worst
  run at its gains (the largest AIAE; diverged or stopped if any run there did).
* ``<table>-aiae-mass_scale.png`` when the mass scale is swept: AIAE against the controller
  model's mass error, one line for each combination of the other swept options (up to
  :data:`MAX_LINES`; beyond that one cloud of points).
* Otherwise ``<table>-aiae-<name>.png``: AIAE against the first swept option, drawn the same way.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

from .space import option_kind

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

__all__ = ["MAX_LINES", "Plot", "plot_paths", "plot_sweep"]

#: Most lines one AIAE figure draws before it shows one cloud of points instead.
MAX_LINES = 10

_SYMBOLS = {"kp": "K_p (1/s²)", "kd": "K_d (1/s)", "kn": "K_n (1/s)", "mass_scale": "controller model mass × (true = 1)"}


@dataclass(frozen=True)
class Plot:
    """One figure: its file, the option on its x axis and, for a stability map, on its y axis."""

    path: Path
    x: str
    y: str | None = None


def plot_paths(table: Path, dims: Sequence[str]) -> list[Plot]:
    """The figures a sweep over ``dims`` (the swept options taking more than one value) gets."""
    stem = table.with_suffix("")
    plots = []
    if "kp" in dims and "kd" in dims:
        plots.append(Plot(Path(f"{stem}-stability.png"), "kp", "kd"))
    if "mass_scale" in dims:
        plots.append(Plot(Path(f"{stem}-aiae-mass_scale.png"), "mass_scale"))
    if not plots and dims:
        plots.append(Plot(Path(f"{stem}-aiae-{dims[0]}.png"), dims[0]))
    return plots


def _value(name: str, text: str) -> Any:
    return text if option_kind(name) is str else float(text)


def _aiae_mm(row: Mapping[str, str]) -> float:
    value = float(row["aiae_m"]) if row["aiae_m"] else math.nan
    return 1e3 * value


def _state(row: Mapping[str, str]) -> str:
    if row["diverged"] == "True":
        return "diverged"
    return "stopped" if row["completed"] == "False" else "ok"


def _log_if_wide(ax: "Axes", axis: str, values: Sequence[float]) -> None:
    finite = [v for v in values if math.isfinite(v)]
    if finite and min(finite) > 0 and max(finite) / min(finite) > 20:
        (ax.set_xscale if axis == "x" else ax.set_yscale)("log")


def _stability(ax: "Axes", rows: Sequence[Mapping[str, str]], dims: Sequence[str]) -> str:
    import matplotlib.colors as mcolors

    worst: dict[tuple[float, float], tuple[float, str]] = {}
    rank = {"ok": 0, "stopped": 1, "diverged": 2}
    for row in rows:
        key = (float(row["kp"]), float(row["kd"]))
        aiae, state = _aiae_mm(row), _state(row)
        old_aiae, old_state = worst.get(key, (-math.inf, "ok"))
        worst[key] = (max(old_aiae, aiae) if math.isfinite(aiae) else old_aiae, max(old_state, state, key=rank.__getitem__))
    ok = [(kp, kd, a) for (kp, kd), (a, s) in worst.items() if s == "ok" and math.isfinite(a)]
    if ok:
        colours = [a for *_, a in ok]
        norm = mcolors.LogNorm(vmin=min(colours), vmax=max(colours)) if min(colours) > 0 else None
        points = ax.scatter([p[0] for p in ok], [p[1] for p in ok], c=colours, norm=norm, cmap="viridis", s=60, marker="s")
        ax.figure.colorbar(points, ax=ax, label="AIAE (mm)")
    for state, marker, colour in (("diverged", "x", "red"), ("stopped", "^", "orange")):
        bad = [key for key, (_, s) in worst.items() if s == state]
        if bad:
            ax.scatter([k[0] for k in bad], [k[1] for k in bad], marker=marker, color=colour, s=60, label=state)
    if any(s != "ok" for _, s in worst.values()):
        ax.legend(loc="best")
    _log_if_wide(ax, "x", [k[0] for k in worst])
    _log_if_wide(ax, "y", [k[1] for k in worst])
    ax.set_xlabel(_SYMBOLS["kp"])
    ax.set_ylabel(_SYMBOLS["kd"])
    others = [d for d in dims if d not in ("kp", "kd")]
    return "stability over (K_p, K_d)" + (f", worst over {', '.join(others)}" if others else "")


def _aiae_against(ax: "Axes", rows: Sequence[Mapping[str, str]], x: str, dims: Sequence[str]) -> str:
    others = [d for d in dims if d != x]
    groups: dict[tuple[str, ...], list[Mapping[str, str]]] = defaultdict(list)
    for row in rows:
        groups[tuple(row[d] for d in others)].append(row)
    categories = sorted({row[x] for row in rows}) if option_kind(x) is str else None

    def position(row: Mapping[str, str]) -> float:
        return float(categories.index(row[x])) if categories is not None else float(_value(x, row[x]))

    lines = len(groups) <= MAX_LINES
    for key, members in sorted(groups.items()):
        members = sorted(members, key=position)
        label = ", ".join(f"{d}={v}" for d, v in zip(others, key)) or None
        xs, ys = [position(r) for r in members], [_aiae_mm(r) for r in members]
        if lines:
            ax.plot(xs, ys, marker="o", label=label)
        else:
            ax.scatter(xs, ys, s=12, color="tab:blue")
    bad = [r for r in rows if _state(r) != "ok" and math.isfinite(_aiae_mm(r))]
    if bad:
        ax.scatter([position(r) for r in bad], [_aiae_mm(r) for r in bad], marker="x", color="red", s=60, zorder=3,
                   label="diverged or stopped")
    if (lines and others) or bad:
        ax.legend(loc="best", fontsize="small")
    if categories is not None:
        ax.set_xticks(range(len(categories)), categories)
    else:
        _log_if_wide(ax, "x", [position(r) for r in rows])
    _log_if_wide(ax, "y", [_aiae_mm(r) for r in rows])
    ax.set_xlabel(_SYMBOLS.get(x, x))
    ax.set_ylabel("AIAE (mm)")
    return f"AIAE against {x}" + ("" if lines or not others else f" ({len(groups)} combinations of {', '.join(others)})")


def plot_sweep(rows: Sequence[Mapping[str, str]], dims: Sequence[str], plots: Sequence[Plot]) -> list[Path]:
    """Draw ``plots`` from the table's ``rows`` (as read back, text); the files written.

    Args:
        rows: the sweep's rows (:func:`sim.sweep.table.read_rows`).
        dims: the swept options that take more than one value.
        plots: the figures to draw (:func:`plot_paths`).
    """
    if not rows:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sim.plotting import save_figure

    first = rows[0]
    written = []
    for plot in plots:
        fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
        if plot.y is not None:
            title = _stability(ax, rows, dims)
        else:
            title = _aiae_against(ax, rows, plot.x, dims)
        ax.set_title(f"{first['scenario']}, {len(rows)} runs: {title}", fontsize="medium")
        ax.grid(True, alpha=0.3)
        written.append(save_figure(fig, plot.path))
    return written
