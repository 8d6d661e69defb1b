"""The MuJoCo plant, the paper's scenarios, metrics, the report and the command line.

The names below are imported on first use, so ``import sim`` (and the command line's start)
does not pay for MuJoCo.
"""

from __future__ import annotations

from symbolic.lazy import lazy_exports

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


__getattr__, __dir__ = lazy_exports("sim", _EXPORTS, globals())
