"""Derive, generate and compile a robot from nothing, with the compiler overlapping SymPy."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from symbolic.codegen import model_c_source, model_numpy_source
from symbolic.model import _assemble
from symbolic.robot import RobotSpec

from . import build

__all__ = ["Derived", "derive_all"]


@dataclass(frozen=True)
class Derived:
    c_file: Path
    py_file: Path
    so_file: Path


def derive_all(spec: RobotSpec, out: Path, *, so_file: Path | None = None) -> Derived:
    """Both paths from scratch (no derivation cache): CasADi → C → gcc, and SymPy → NumPy.

    gcc runs in its own process while SymPy derives, so the wall time is about the larger
    of the two rather than their sum.
    """
    out = Path(out)
    c_file, py_file = out / build.C_FILE, out / build.PY_FILE
    build._atomic_write(c_file, model_c_source(_assemble(spec, "casadi")))
    if so_file is None:
        so_file = build.library_path(c_file)
    proc = build.compile_shared(c_file, so_file)
    try:
        build._atomic_write(py_file, model_numpy_source(_assemble(spec, "sympy")))
    finally:
        build.wait_compiled(proc)
    return Derived(c_file, py_file, so_file)
