"""Notebook 06 (a real robot from its URDF to the verdicts) runs headless and fails when its claims fail."""

from __future__ import annotations

from notebook_runner import printed_text, run_notebook


def test_notebook_06_real_robot_runs_and_its_claims_hold():
    text = printed_text(run_notebook("06_real_robot.ipynb"))
    assert "locked: ('panda_finger_joint1', 'panda_finger_joint2')" in text
    assert "largest relative difference over 200 states" in text
    assert "k_n >" in text
    assert "slow circle, errors about the same" in text and "fast circle, velocity much worse" in text
