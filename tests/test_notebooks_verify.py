"""Notebooks 02 (null space) and 03 (dynamic consistency) run headless; their asserts are the claims."""

from __future__ import annotations

from notebook_runner import printed_text, run_notebook


def test_notebook_02_null_space_runs_and_its_identities_hold():
    text = printed_text(run_notebook("02_null_space.ipynb"))
    assert "every identity holds: symbolically, exactly (residual 0) and within its float tolerance" in text
    assert "Ṅ matches the numerical derivative of N for every weight" in text
    assert "SingularityError raised" in text


def test_notebook_03_dynamic_consistency_runs_and_shows_each_verdict():
    text = printed_text(run_notebook("03_dynamic_consistency.ipynb"))
    assert "Eq. 20 (dynamic consistency) under the selection weight: exact residual 0 (holds)" in text
    assert "Eq. 20 (dynamic consistency) under the inertia   weight: exact residual" in text and "(fails)" in text
    assert "so k = 10 is safe" in text
