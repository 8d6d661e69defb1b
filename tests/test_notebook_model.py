"""Notebook 01 runs headless and fails when its claims fail."""

from __future__ import annotations

import nbformat

from notebook_runner import NOTEBOOKS, printed_text, run_notebook


def test_notebook_01_model_runs_and_its_checks_pass():
    text = printed_text(run_notebook("01_model.ipynb"))
    assert "S + Sᵀ = 0 exactly" in text


def test_committed_notebooks_have_no_outputs():
    for path in NOTEBOOKS.glob("*.ipynb"):
        nb = nbformat.read(path, as_version=4)
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert not cell.outputs and cell.execution_count is None, f"{path.name} is committed with outputs"
