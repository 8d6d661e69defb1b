"""Notebook 04 runs headless and fails when its claims fail (each claim is asserted in a cell)."""

from __future__ import annotations

from notebook_runner import printed_text, run_notebook


def test_notebook_04_stability_runs_and_states_its_checked_claims():
    text = printed_text(run_notebook("04_stability.ipynb"))
    # The cells assert their claims; these lines are what the reader is told they showed.
    assert "v never increases" in text
    assert "v rises on" in text
    assert "CLAIM CHECKED: at 100 Hz the paper's gains survive no delay" in text
    for w in ("identity", "inertia", "selection", "scaled"):
        assert f"\n{w}" in text
