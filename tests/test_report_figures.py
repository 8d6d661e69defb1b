"""The report's figures: every curve inside its axis, overlaps said, one time label per spot, panels titled for what they show."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim import scenario_figures as sf
from sim.plotting import OVERLAP_FRACTION, error_axis, lying_under, plot_top_view
from sim.runner import run_scenario


@pytest.fixture(scope="module")
def held():
    """platform-force holds the tool point: its top view's instants all have the tool at one spot."""
    return {c: run_scenario("platform-force", c, duration_s=1.5) for c in ("velocity", "torque")}


@pytest.fixture
def drawn(monkeypatch):
    """The matplotlib figures scenario_plots saves, kept open for the test to read."""
    figs = []

    def keep(fig, path, dpi=100):
        figs.append(fig)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=dpi)
        return path

    monkeypatch.setattr(sf, "save_figure", keep)
    return figs


def test_a_log_axis_keeps_a_small_curve_in_view_beside_a_diverged_one():
    t = np.linspace(0.0, 13.0, 1301)
    fixed = np.where(t < 12.9, 1e-2, 1e11)  # mm: tracks, then MuJoCo blows up (q ~ 1e8)
    combined = 2e-3 + 1e-3 * np.sin(t) ** 2  # the large circle's combined control, a few µm
    scale, bottom, top = error_axis([fixed, combined])
    assert scale == "log"
    for curve in (fixed, combined):
        assert bottom <= np.median(curve) <= top
        assert np.mean((curve >= bottom) & (curve <= top)) >= 0.95


def test_curves_within_a_hair_of_each_other_are_found_lying_under_and_distinct_ones_are_not():
    t = np.linspace(0.0, 1.0, 101)
    a = 1.0 + t
    near = a + 0.5 * OVERLAP_FRACTION * 2.0  # half the allowed gap on an axis 2 high
    far = a + 0.1
    assert lying_under([t, t, t], [a, far, near], "linear", 0.0, 2.0) == {0: 2}
    assert lying_under([t, t], [a, far], "linear", 0.0, 2.0) == {}


def test_the_scenario_figure_shows_every_curve_on_its_log_axis(tmp_path, held, drawn):
    blown = dataclasses.replace(held["torque"], e=held["torque"].e * 1e9 + 1e-3)
    sf.scenario_plots({"velocity": held["velocity"], "torque": blown}, tmp_path, "platform-force")
    ax = drawn[0].axes[0]
    bottom, top = ax.get_ylim()
    assert ax.get_yscale() == "log"
    for line in ax.get_lines():
        y = np.asarray(line.get_ydata(), dtype=float)
        assert bottom <= np.median(y[y > 0]) <= top, line.get_label()


def test_a_curve_lying_under_another_is_said_in_legend_and_caption(tmp_path, held, drawn):
    same = {"torque": held["torque"], "combined": dataclasses.replace(held["torque"], controller="combined")}
    error, _ = sf.scenario_plots(same, tmp_path, "platform-force")
    assert "torque lies under combined" in error.caption
    labels = [line.get_label() for line in drawn[0].axes[0].get_lines()]
    assert any("lies under combined" in label for label in labels)
    apart = {"torque": held["torque"], "combined": dataclasses.replace(held["torque"], e=held["torque"].e * 3 + 1e-3)}
    error, _ = sf.scenario_plots(apart, tmp_path, "platform-force")
    assert "lies under" not in error.caption


def test_a_held_tool_point_gets_one_time_label_not_a_stack(held):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from symbolic.robot import load_robot

    r = held["velocity"]
    fig, ax = plt.subplots()
    plot_top_view(ax, r, load_robot("paper"))
    labels = [t for t in ax.texts if t.get_text().endswith(" s")]
    plt.close(fig)
    assert len(labels) == 1
    times = np.linspace(0.0, r.t[-1], 4)  # the four evenly spaced instants the top view draws
    assert labels[0].get_text() == ", ".join(f"{t:.3g}" for t in times) + " s"


def test_the_force_panel_of_the_obstacles_is_titled_for_the_obstacles(tmp_path, held, drawn):
    from sim.environment import Obstacle

    r = held["velocity"]
    shelf = Obstacle("shelf", (0.3, 0.4), 0.03, (-0.04, 0.5), collides_with_arm=True)
    touching = dataclasses.replace(r, obstacles=(shelf,), walls=(), force=np.linspace(0.0, 3.0, len(r.t)))
    error, _ = sf.scenario_plots({"combined": touching}, tmp_path, "obstacles")
    title = drawn[0].axes[1].get_title()
    assert "obstacles" in title and "wall" not in title
    assert title in error.caption
