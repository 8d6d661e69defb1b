"""The command line starts light: ``--help`` imports none of the heavy libraries.

Speed itself is measured by ``combined-control bench`` (``cli_help_s``), not here; this checks
the cause of a slow start, which does not depend on the machine's load.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("sympy", "casadi", "mujoco", "pinocchio", "scipy", "control", "matplotlib", "numpy", "dask", "distributed")


def _modules_after(code: str) -> set[str]:
    probe = f"import sys, json\n{code}\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120).stdout
    return set(json.loads(out.strip().splitlines()[-1]))


def test_help_imports_no_heavy_library():
    loaded = _modules_after(
        "import contextlib, io, sim.cli\n"
        "with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        "    sim.cli.main(['--help'])"
    )
    assert not {m.split(".")[0] for m in loaded} & set(HEAVY), sorted(m for m in loaded if m.split(".")[0] in HEAVY)[:10]


@pytest.mark.parametrize("package", ["symbolic", "numeric", "sim"])
def test_importing_a_package_defers_its_heavy_dependencies(package):
    loaded = _modules_after(f"import {package}")
    assert not {m.split(".")[0] for m in loaded} & {"sympy", "casadi", "mujoco", "pinocchio"}


def test_every_verb_still_builds_its_options_and_help():
    from sim.cli import COMMANDS, _parser

    parser = _parser()  # every verb's options
    for verb in COMMANDS:
        with pytest.raises(SystemExit) as info:
            parser.parse_args([verb, "--help"])
        assert info.value.code == 0


def test_bench_times_help_beside_a_bare_interpreter():
    """A smoke run (the figure itself is the bench's business, not a test's)."""
    from sim.startup_bench import bench_cli_help

    out = bench_cli_help(repeats=1)
    assert out["help"] > 0 and out["python_startup"] > 0 and out["budget"] == 0.5
    assert out["over_python"] == pytest.approx(out["help"] / out["python_startup"], rel=0.02)
