"""Derive, generate and compile a robot from nothing, with the compiler overlapping SymPy."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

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
    c_file = build.generate(spec, out, numpy=False, cache=False).c_file
    if so_file is None:
        so_file = build.library_path(c_file)
    compilation = build.compile_shared(c_file, so_file)
    try:
        py_file = build.generate(spec, out, c=False, cache=False).py_file
    finally:
        compilation.wait()
    return Derived(c_file, py_file, so_file)
