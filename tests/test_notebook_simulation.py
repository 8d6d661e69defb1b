"""Notebook 05 runs headless and fails when its claims fail (each is asserted in a cell)."""

from __future__ import annotations

from notebook_runner import printed_text, run_notebook


def test_notebook_05_simulation_runs_and_checks_the_claims_it_states():
    text = printed_text(run_notebook("05_simulation.ipynb"))
    assert text.count("CLAIM CHECKED:") == 5
    assert text.count("CLAIM REFUTED HERE:") == 1
    for scenario in ("slow-circle", "fast-circle", "wall", "platform-force"):
        for controller in ("velocity", "torque", "combined"):
            assert f"{scenario}/{controller}" in text
    assert "ABOUT_SAME_RATIO = 1.25" in text
