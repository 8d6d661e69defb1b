"""Every name a package lists in ``__all__`` exists (mink once exported names that did not)."""

from __future__ import annotations

import importlib

import pytest


@pytest.mark.parametrize("package", ["symbolic", "numeric", "sim", "proofs"])
def test_every_name_in_all_exists(package):
    module = importlib.import_module(package)
    names = getattr(module, "__all__", None)
    assert names, f"{package} has no __all__"
    missing = [n for n in names if not hasattr(module, n)]
    assert not missing, f"{package}.__all__ lists missing names {missing}"


def test_importing_numeric_does_not_import_mujoco_or_pinocchio():
    import subprocess
    import sys

    code = "import sys, numeric, symbolic; print(sorted(m for m in ('mujoco', 'pinocchio') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_the_command_line_lists_every_verb():
    from sim.cli import COMMANDS, _parser

    help_text = _parser().format_help()
    for verb in COMMANDS:
        assert verb in help_text
