"""Figures in the spirit of the paper's: task error against time, and a top view of the robot.

The top view draws, as the paper's Figs. 7–13 and 19–22 do, the platform as a circle, the arm
as straight segments, the reference circle (or point), the tool's path, the obstacles (green:
seen by the sonar; red: hit by the arm) and walls, at a few chosen instants (light to dark).
Matplotlib runs headless (Agg); nothing here is needed by a simulation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from numpy.typing import NDArray

from symbolic.robot import RobotSpec, load_robot

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from .runner import SimResult

__all__ = [
    "OVERLAP_FRACTION", "Figure", "arm_points", "error_axis", "lying_under", "plot_result", "plot_top_view", "save_figure",
]

Array = NDArray[np.float64]

#: Two curves "lie on top of each other" when, wherever both are drawn, they are never further apart
#: than this fraction of the axis height (about 3 pixels of a 300-pixel axis): the one drawn first
#: cannot be told from the one drawn over it, so the legend and the caption say so.
OVERLAP_FRACTION = 0.01
#: An error axis turns logarithmic when the largest curve's peak is this many times the smallest's.
LOG_RATIO = 100.0
#: On a log axis, each curve's lowest this-fraction of positive samples may fall below the axis
#: (start-up zeros, rounding-level dips); the rest of every curve is inside it.
LOG_TAIL = 0.05


@dataclass(frozen=True)
class Figure:
    """A written figure and the caption the report prints under it (what it shows, in words)."""

    path: Path
    caption: str


def error_axis(curves: Sequence[Array]) -> tuple[str, float, float]:
    """The y scale and limits that show every curve: ``("linear" | "log", bottom, top)``.

    Linear from 0 unless the peaks differ by more than :data:`LOG_RATIO`; then logarithmic,
    with the bottom below all but the lowest :data:`LOG_TAIL` of *every* curve's positive
    samples (a bottom tied to the largest peak alone hides a small curve under a diverged one).
    """
    finite = [c[np.isfinite(c)] for c in curves]
    peaks = [float(c.max()) for c in finite if c.size and c.max() > 0]
    if not peaks:
        return "linear", 0.0, 1.0
    top = max(peaks)
    if top <= LOG_RATIO * min(peaks):
        return "linear", 0.0, 1.05 * top
    lows = [float(np.quantile(c[c > 0], LOG_TAIL)) for c in finite if (c > 0).any()]
    return "log", 0.5 * min(lows), 2.0 * top


def lying_under(ts: Sequence[Array], curves: Sequence[Array], scale: str, bottom: float, top: float) -> dict[int, int]:
    """Which curves are hidden under a later one: ``{i: j}``, curve i lies under curve j > i.

    Curves are drawn in order, each over the ones before; i lies under j when, on their common
    times, they never differ by more than :data:`OVERLAP_FRACTION` of the axis height (measured
    in log10 on a log axis, with values clipped to the axis).
    """

    def shown(y: Array) -> Array:
        y = np.clip(y, bottom, top)
        return np.log10(y) if scale == "log" else y

    height = math.log10(top / bottom) if scale == "log" else top - bottom
    out: dict[int, int] = {}
    for i in range(len(curves)):
        for j in range(i + 1, len(curves)):  # the last one that covers i is the one seen
            n = min(len(ts[i]), len(ts[j]))
            if n < 2 or not np.allclose(ts[i][:n], ts[j][:n]):
                continue
            a, b = curves[i][:n], curves[j][:n]
            both = np.isfinite(a) & np.isfinite(b)
            if both.sum() >= 2 and float(np.max(np.abs(shown(a[both]) - shown(b[both])))) <= OVERLAP_FRACTION * height:
                out[i] = j
    return out


def save_figure(fig: "Any", path: Path, dpi: int = 100) -> Path:
    """Write ``fig`` as a PNG at ``path`` (making its folder) and close it; returns the path."""
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def arm_points(spec: RobotSpec, q: Array) -> Array:
    """World (x, y) of the platform centre, the arm base and every segment end (k + 2, 2)."""
    x, y, yaw = q[0], q[1], q[2]
    mx, my = spec.platform.mount
    pts = [(x, y), (x + math.cos(yaw) * mx - math.sin(yaw) * my, y + math.sin(yaw) * mx + math.cos(yaw) * my)]
    phi = yaw
    for i, link in enumerate(spec.arm):
        phi += q[3 + i]
        px, py = pts[-1]
        pts.append((px + link.length * math.cos(phi), py + link.length * math.sin(phi)))
    return np.array(pts)


class _Drawing:
    """How a robot is drawn from above: its points, the platform's radius, path and heading.

    A planar robot by :func:`arm_points` and q = [x, y, yaw, …]; a spatial one by MuJoCo's
    kinematics of its description (:class:`sim.spatial_robot.SpatialKinematics`): the platform
    body, every torque joint's anchor and the tool, seen from above.
    """

    def __init__(self, spec: Any, result: "SimResult") -> None:
        self.spec = spec
        self.spatial = getattr(spec, "kind", None) == "spatial"
        if self.spatial:
            from .spatial_robot import kinematics

            self.kin = kin = kinematics(spec)
            self.radius = kin.platform_radius
            self.pose = kin.platform_series(result.q)
        else:
            self.radius = spec.platform.radius
            self.pose = result.q[:, :3]

    def points(self, q: Array) -> Array:
        return self.kin.points(q)[:, :2] if self.spatial else arm_points(self.spec, q)

    def force_point(self, point: str, q: Array) -> Any:
        pts = self.points(q)
        if point == "platform":
            return pts[0]
        if point == "tool":
            return pts[-1]
        if point.startswith("seg") and point[3:].isdigit():
            return pts[1 + int(point[3:])]
        return self.kin.body_position(point, q)[:2]


def _instants(result: "SimResult", count: int) -> list[int]:
    return sorted({int(round(i)) for i in np.linspace(0, len(result.t) - 1, count)})


#: Instants whose tool points are closer than this fraction of the view share one time label
#: (a held tool point would otherwise stack "0 s", "33.7 s", … into one unreadable blot).
TIME_LABEL_SPACING = 0.06


def _time_labels(tips: Sequence[tuple[Array, float, float]], spacing: float) -> list[tuple[Array, list[float], float]]:
    """Group (tool point, time, shade) by nearness: one (point, times, darkest shade) per group."""
    groups: list[tuple[Array, list[float], list[float]]] = []
    for at, t, shade in tips:
        for g in groups:
            if float(np.linalg.norm(g[0] - at)) < spacing:
                g[1].append(t)
                g[2].append(shade)
                break
        else:
            groups.append((at, [t], [shade]))
    return [(at, times, max(shades)) for at, times, shades in groups]


def plot_top_view(ax: "Axes", result: "SimResult", spec: RobotSpec, instants: Sequence[int] | None = None) -> None:
    """Draw the top view of a run on ``ax`` (sample indices ``instants``, default four evenly spaced).

    ``spec`` is the robot the run used: a planar :class:`RobotSpec` or a spatial robot (drawn from above).
    """
    from matplotlib.patches import Circle as CirclePatch

    drawing = _Drawing(spec, result)
    idx = list(instants) if instants is not None else _instants(result, 4)
    ax.plot(result.r[:, 0], result.r[:, 1], color="0.6", lw=1.0, ls="--", label="reference")
    ax.plot(result.x[:, 0], result.x[:, 1], color="tab:blue", lw=1.0, label="tool")
    ax.plot(drawing.pose[:, 0], drawing.pose[:, 1], color="tab:purple", lw=0.8, ls=":", label="platform centre")
    for ob in result.obstacles:
        colour = "tab:red" if ob.collides_with_arm else "tab:green"
        ax.add_patch(CirclePatch(ob.center, ob.radius, color=colour, alpha=0.6))
    span = np.concatenate([result.r[:, :2], result.x[:, :2], drawing.pose[:, :2]]
                          + [np.array([ob.center]) for ob in result.obstacles])
    lo, hi = np.nanmin(span, axis=0) - 0.5, np.nanmax(span, axis=0) + 0.5
    for w in result.walls:
        nx, ny = w.normal
        tx, ty = -ny, nx
        ext = float(np.max(hi - lo))
        p0 = np.array(w.point) - ext * np.array([tx, ty])
        p1 = np.array(w.point) + ext * np.array([tx, ty])
        ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color="k", lw=2)
        inside = [p0, p1, p1 - 0.08 * np.array([nx, ny]), p0 - 0.08 * np.array([nx, ny])]
        ax.fill(*zip(*inside), color="0.5", alpha=0.4, hatch="//")
    last = result.q[idx[-1]]
    if result.forces and np.isfinite(last).all():
        scale = 0.25 / max(math.hypot(*f.force) for f in result.forces)  # the largest force drawn 25 cm long
        for f in result.forces:
            at = drawing.force_point(f.point, last)
            ax.annotate("", xy=at, xytext=at - scale * np.asarray(f.force),
                        arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 2})
            ax.annotate(f"F = {math.hypot(*f.force):.3g} N", at - scale * np.asarray(f.force), color="tab:red", fontsize=8)
    shades = np.linspace(0.3, 1.0, len(idx))
    radius = drawing.radius
    tips: list[tuple[Array, float, float]] = []
    for shade, i in zip(shades, idx):
        q = result.q[i]
        if not np.isfinite(q).all():
            continue
        pts = drawing.points(q)
        yaw = drawing.pose[i, 2]
        ax.add_patch(CirclePatch(pts[0], radius, fill=False, color="tab:purple", alpha=shade, lw=1.2))
        ax.plot([pts[0, 0], pts[0, 0] + radius * math.cos(yaw)], [pts[0, 1], pts[0, 1] + radius * math.sin(yaw)],
                color="tab:purple", alpha=shade, lw=0.8)
        ax.plot(pts[1:, 0], pts[1:, 1], "-o", color="tab:orange", alpha=shade, lw=2, ms=3)
        tips.append((pts[-1], float(result.t[i]), float(shade)))
    for at, times, shade in _time_labels(tips, TIME_LABEL_SPACING * float(np.max(hi - lo))):
        ax.annotate(", ".join(f"{t:.3g}" for t in times) + " s", (float(at[0]), float(at[1])), fontsize=7, alpha=shade,
                    xytext=(3, 3), textcoords="offset points")
    ax.set_aspect("equal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7, loc="best")


def plot_result(result: "SimResult", path: str | Path, robot: "RobotSpec | str | None" = None) -> Path:
    """Write a PNG: task error ‖e‖ (and any contact force) against time, and the top view.

    Args:
        result: a :class:`sim.runner.SimResult`.
        path: the PNG to write.
        robot: the robot the result was run on (default: ``result.robot``).

    Returns:
        The path written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spec = load_robot(robot if robot is not None else result.robot)
    fig, (ax_e, ax_top) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [1.2, 1]})
    from .metrics import error_norm

    err_mm = 1e3 * error_norm(result.e)
    ax_e.plot(result.t, err_mm, color="tab:blue", label="‖e‖")
    ax_e.set_xlabel("t [s]")
    ax_e.set_ylabel("task error ‖e‖ [mm]")
    m = result.metrics
    ax_e.set_title(f"{result.scenario} / {result.controller}: AIAE {1e3 * m.aiae_m:.3g} mm, max {1e3 * m.max_error_m:.3g} mm",
                   fontsize=10)
    if np.nanmax(result.force, initial=0.0) > 0:
        ax_f = ax_e.twinx()
        ax_f.plot(result.t, result.force, color="tab:red", lw=0.8, label="contact force")
        ax_f.set_ylabel("force [N]", color="tab:red")
    if result.stop_reason:
        ax_e.text(0.02, 0.95, result.stop_reason[:90], transform=ax_e.transAxes, fontsize=7, color="tab:red", va="top")
    plot_top_view(ax_top, result, spec)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
