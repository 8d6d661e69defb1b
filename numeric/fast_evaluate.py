"""``GeneratedCombinedLaw.evaluate`` as a C function of CPython, where Python's headers are here.

The Python closure of :func:`numeric.controller_codegen._evaluator` spends ~3 µs a call around
~1 µs of generated C, most of it NumPy exporting each input's buffer to a memoryview copy. A C
function (``numeric/fast_evaluate.c``, ``METH_FASTCALL``) reads the same inputs through NumPy's C
API in nanoseconds and calls the law through its function pointer, with no ctypes crossing.

It takes the fast path only for exact, aligned, C-contiguous float64 ndarrays of the right
lengths and an exact :class:`~numeric.control_laws.Reference`; anything else is handed, as it
is, to the Python closure, which checks it with its named errors (or accepts it, as it would
have), so the two paths have one contract and ``tests/test_controller_codegen.py`` runs both.
Failures are raised through the closure's own exception builders: the messages are the same.

Built once per Python ABI and NumPy release into the verified cache (:func:`numeric.build.helper_library`).
Without a C compiler or Python's development headers (``Python.h``), :func:`evaluator` returns
None and the closure is used.
"""

from __future__ import annotations

import ctypes
import functools
import sys
import sysconfig
from pathlib import Path
from typing import Any, Callable

__all__ = ["SOURCE", "available", "evaluator"]

SOURCE = Path(__file__).with_name("fast_evaluate.c")
_CFLAGS = ("-O2", "-shared", "-fPIC", "-std=c11")


def _includes() -> tuple[Path, Path] | None:
    import numpy as np

    python = Path(sysconfig.get_paths()["include"])
    numpy_include = Path(np.get_include())
    if not (python / "Python.h").is_file() or not (numpy_include / "numpy" / "arrayobject.h").is_file():
        return None
    return python, numpy_include


@functools.lru_cache(maxsize=1)
def _maker() -> Any:
    """``cc_make_evaluator`` of the compiled helper, or None where it cannot be built."""
    import numpy as np

    from . import build

    includes = _includes()
    if includes is None or build.find_compiler() is None:
        return None
    lib = build.helper_library("fast-evaluate", SOURCE.read_bytes(), includes, _CFLAGS, (),
                               (sys.version, str(sysconfig.get_config_var("EXT_SUFFIX")), np.__version__))
    p = ctypes.py_object
    return build.gil_function(lib, "cc_make_evaluator", p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, p, p,
                              ctypes.c_double, p, p, p, p, p)


def available() -> bool:
    """True when the C evaluate can be built here (a C compiler, Python's and NumPy's headers)."""
    return _maker() is not None


def evaluator(law: Any, offsets: tuple[int, ...], slow: Callable[..., Any], fail: Callable[[int], Exception],
              singular: Callable[[float], Exception]) -> Callable[..., Any] | None:
    """The C ``evaluate`` of ``law`` (a GeneratedCombinedLaw), or None where it cannot be built.

    Args:
        law: its ``_in``/``_out`` buffers, ``_lib`` (the code) and ``max_condition`` are used.
        offsets: where q, q̇, q̇_c, r, ṙ, r̈, φ̇, φ̈ start in the input buffer.
        slow: the Python evaluate, for the inputs the fast path does not take as they are.
        fail, singular: build the exception for a law's return code and for a κ out of bounds.
    """
    from .control_laws import Reference

    make = _maker()
    if make is None:
        return None
    address = ctypes.cast(law._lib.cc_step, ctypes.c_void_p).value
    keep = (law._in, law._out, law._lib)  # alive as long as the function
    sizes = (law.n, law.m, law._out.size, law._out.size - 1)
    fn: Callable[..., Any] = make(address, law._in.ctypes.data, law._out.ctypes.data, sizes, tuple(offsets),
                                  float(law.max_condition), Reference, slow, fail, singular, keep)
    return fn
