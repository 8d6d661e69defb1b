"""The MuJoCo plant, the paper's scenarios, metrics, the report and the command line.

The names below are imported on first use, so ``import sim`` (and the command line's start)
does not pay for MuJoCo.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "SCENARIOS": "sim.scenarios",
    "CONTROLLERS": "sim.scenarios",
    "Scenario": "sim.scenarios",
    "get_scenario": "sim.scenarios",
    "run_scenario": "sim.runner",
    "SimResult": "sim.runner",
    "Plant": "sim.plant",
    "Metrics": "sim.metrics",
    "aiae": "sim.metrics",
    "mjcf_xml": "sim.mjcf",
    "build_model": "sim.mjcf",
    "MjcfExtras": "sim.mjcf",
    "set_state": "sim.mjcf",
    "get_state": "sim.mjcf",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'sim' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return __all__
