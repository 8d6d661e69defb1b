"""Shared test setup: an isolated generated-code cache and the headless MuJoCo renderer."""

from __future__ import annotations

import os

import pytest

# Offscreen CPU rendering for anything that draws with MuJoCo; no display on CI.
os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="session", autouse=True)
def _isolated_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Generated code for test robots goes to a fresh cache, never the user's.

    One folder per test session (shared by xdist workers through the environment) so the
    paper robot's library is compiled once per run.
    """
    if "COMBINED_CONTROL_CACHE" not in os.environ:
        root = tmp_path_factory.getbasetemp().parent
        os.environ["COMBINED_CONTROL_CACHE"] = str(root / "cc-cache")
