"""Derive, generate and compile a robot from nothing, with the compiler overlapping SymPy."""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from symbolic.codegen import has_rotation, model_c_source, model_layout, model_numpy_source
from symbolic.model import derive
from symbolic.robot import RobotSpec

from . import build, cache

__all__ = ["Derived", "derive_all"]


@dataclass(frozen=True)
class Derived:
    c_file: Path
    py_file: Path
    so_file: Path


def derive_all(
    spec: RobotSpec, out: Path | None = None, *, so_file: Path | None = None, on_stage: Callable[[str], None] | None = None
) -> Derived:
    """Both paths from scratch (no derivation cache): CasADi → C → gcc, and SymPy → NumPy.

    gcc runs in its own process while SymPy derives, so the wall time is about the larger
    of the two rather than their sum.

    Args:
        spec: the robot.
        out: a folder for ``model.c``, ``model_numpy.py`` and ``model.so`` (written atomically
            with the user's usual permissions). None: publish them into the private cache
            (:mod:`numeric.cache`), where :func:`numeric.load_model` finds them; never into
            the installed package.
        so_file: where the library goes when ``out`` is given (default ``out/model.so``).
        on_stage: called with the name of each stage as it ends ("C source", "NumPy module",
            "library"), for progress.
    """
    stage = on_stage or (lambda name: None)
    c_text = model_c_source(derive(spec, "casadi", cache=False))
    stage("C source")
    if out is not None:
        out = Path(out)
        c_file = out / build.C_FILE
        build._write_user_file(c_file, c_text)
        compilation = build.compile_shared(c_file, so_file or out / build.SO_FILE)
        try:
            py_file = build.generate(spec, out, c=False, cache=False).py_file
            stage("NumPy module")
        finally:
            so = compilation.wait()
        stage("library")
        return Derived(c_file, py_file, so)
    folder = cache.private_tempdir("derive")
    try:
        (folder / build.C_FILE).write_text(c_text, encoding="utf-8")
        compilation = build.compile_shared(folder / build.C_FILE, folder / build.SO_FILE)
        try:
            py_text = model_numpy_source(derive(spec, build.numpy_backend(spec), cache=False))
            stage("NumPy module")
        finally:
            so_bytes = compilation.wait().read_bytes()
        stage("library")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    meta = {"n": spec.n, "m": spec.m}
    c_entry = cache.publish(build.cache_key("c-source", spec.content_hash), {build.C_FILE: c_text.encode()}, {"kind": "c-source", **meta})
    py_entry = cache.publish(
        build.cache_key("numpy-module", spec.content_hash), {build.PY_FILE: py_text.encode()}, {"kind": "numpy-module", **meta}
    )
    lib_meta = {"kind": "library", "layout": model_layout(spec.n, spec.m, rotation=has_rotation(spec))}
    lib_entry = cache.publish(build.library_key(c_text), {build.SO_FILE: so_bytes}, lib_meta)
    return Derived(c_entry.file(build.C_FILE), py_entry.file(build.PY_FILE), lib_entry.file(build.SO_FILE))
