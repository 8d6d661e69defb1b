"""``load_model``: the generated model of a robot file, imported and ready to call.

Two interchangeable implementations stand behind one :class:`NumericModel`:

* ``"c"``: CasADi-generated C compiled into a shared library, called through a thin ctypes
  binding with preallocated buffers. ``casadi.external`` costs ~36 µs a call on this model;
  a ctypes call of the ``cc_*`` entry points costs ~1.5–2 µs, so the binding decides the
  speed.
* ``"numpy"``: the readable module SymPy writes, used where no compiler is present.

Inputs are 1-D arrays (or sequences) of n finite floats; anything else raises
:class:`StateError`, never a broadcast. A model object keeps its buffers, so one object must
not be called from several threads at once (load one per thread).
"""

from __future__ import annotations

import ctypes
import warnings
from pathlib import Path
from types import ModuleType
from typing import Any, Callable

import numpy as np

from symbolic.codegen import MODEL_FUNCTIONS, FunctionSpec, has_rotation, model_layout
from symbolic.errors import GeneratedCodeMismatchError, StateError
from symbolic.robot import RobotSpec, load_robot

from . import build
from .state import as_state as _as_state

__all__ = ["NumericModel", "load_model", "BACKENDS"]

BACKENDS = ("auto", "c", "numpy")
Array = np.ndarray
_F64 = np.dtype(np.float64)


def _nonfinite(names: tuple[str, ...], values: tuple[Array, ...], n: int, index: int) -> StateError:
    which, i = divmod(index, n)
    return StateError(
        f"{names[which]}[{i}] is {values[which][i]!r}; every entry of {', '.join(names)} must be finite"
    )


def _overflow(spec: FunctionSpec, states: tuple[Array, ...]) -> StateError:
    """The one error both backends raise when finite inputs take the model beyond float range."""
    size = max((float(np.max(np.abs(s))) for s in states), default=0.0)
    return StateError(
        f"{spec.name}({', '.join(spec.inputs)}) is not finite at these inputs (largest |entry| {size:.3g}): "
        f"{', '.join(spec.inputs)} are beyond the range the model can be evaluated in"
    )


def _c_function(lib: ctypes.CDLL, spec: FunctionSpec, n: int) -> Callable[..., tuple[Array, ...]]:
    """A caller of the ``cc_<name>`` entry point with preallocated input and output buffers.

    Written as a closure over locals, not a method: at ~2 µs a call the attribute look-ups
    of a method are a measurable share of the cost.
    """
    fn = getattr(lib, f"cc_{spec.name}")
    fn.argtypes = (ctypes.c_void_p, ctypes.c_void_p)
    fn.restype = ctypes.c_int
    inbuf = np.zeros(n * len(spec.inputs))
    outbuf = np.zeros(sum(r * c for _, r, c in spec.outputs))
    in_ptr, out_ptr = inbuf.ctypes.data, outbuf.ctypes.data
    views = [inbuf[k * n : (k + 1) * n] for k in range(len(spec.inputs))]
    cuts = []
    pos = 0
    for _, r, c in spec.outputs:
        cuts.append((pos, pos + r * c, None if c == 1 else (r, c)))
        pos += r * c

    def fail(rc: int, states: tuple[Array, ...]) -> Exception:
        if rc <= -2:
            return _overflow(spec, states)
        if rc < 0:
            return RuntimeError(f"generated function cc_{spec.name} failed ({rc})")
        return _nonfinite(spec.inputs, states, n, rc - 1)

    if len(spec.inputs) == 1 and len(cuts) == 1:
        (v0,) = views
        a0, b0, shape0 = cuts[0]

        def call1(q: Array) -> tuple[Array, ...]:
            v0[...] = q
            rc = fn(in_ptr, out_ptr)
            if rc:
                raise fail(rc, (q,))
            out = outbuf.copy()
            return (out if shape0 is None else out.reshape(shape0),)

        return call1
    if len(spec.inputs) == 2 and len(cuts) == 1:
        v0, v1 = views
        a0, b0, shape0 = cuts[0]

        def call2(q: Array, dq: Array) -> tuple[Array, ...]:
            v0[...] = q
            v1[...] = dq
            rc = fn(in_ptr, out_ptr)
            if rc:
                raise fail(rc, (q, dq))
            out = outbuf.copy()
            return (out if shape0 is None else out.reshape(shape0),)

        return call2

    if len(spec.inputs) == 2 and len(cuts) == 6 and [c[2] is None for c in cuts] == [False, True, True, True, False, True]:
        # The controller's call (H, C q̇, g, x, J, J̇ q̇), unrolled.
        v0, v1 = views
        (a0, b0, s0), (a1, b1, _), (a2, b2, _), (a3, b3, _), (a4, b4, s4), (a5, b5, _) = cuts

        def call_terms(q: Array, dq: Array) -> tuple[Array, ...]:
            v0[...] = q
            v1[...] = dq
            rc = fn(in_ptr, out_ptr)
            if rc:
                raise fail(rc, (q, dq))
            o = outbuf.copy()
            return o[a0:b0].reshape(s0), o[a1:b1], o[a2:b2], o[a3:b3], o[a4:b4].reshape(s4), o[a5:b5]

        return call_terms

    def call(*states: Array) -> tuple[Array, ...]:
        for v, s in zip(views, states):
            v[...] = s
        rc = fn(in_ptr, out_ptr)
        if rc:
            raise fail(rc, states)
        out = outbuf.copy()
        return tuple(out[a:b] if shape is None else out[a:b].reshape(shape) for a, b, shape in cuts)

    return call


class _PyFunction:
    """One function of the generated NumPy module, with the finiteness check it lacks."""

    def __init__(self, module: ModuleType, spec: FunctionSpec, n: int) -> None:
        self.spec = spec
        self.n = n
        self._fn: Callable[..., Any] = getattr(module, spec.name)

    def __call__(self, *states: Array) -> tuple[Array, ...]:
        for k, s in enumerate(states):
            if not np.isfinite(s).all():
                bad = int(np.flatnonzero(~np.isfinite(s))[0])
                raise _nonfinite(self.spec.inputs, states, self.n, k * self.n + bad)
        try:
            with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported below, once
                result = self._fn(*states)
        except (ValueError, OverflowError, ZeroDivisionError):  # math.sin(inf) and its kin
            raise _overflow(self.spec, states) from None
        out = result if isinstance(result, tuple) else (result,)
        for value in out:
            if not np.isfinite(value).all():
                raise _overflow(self.spec, states)
        return out


def _module_from_text(text: str, where: str, name: str) -> ModuleType:
    """A module executed from ``text``, the verified source itself (never re-read from disk)."""
    module = ModuleType(name)
    module.__file__ = where
    exec(compile(text, where, "exec"), module.__dict__)  # noqa: S102 - our generator's verified output
    return module


class NumericModel:
    """The generated model of one robot (see :func:`load_model`).

    Attributes:
        spec: the robot file.
        backend: ``"c"`` or ``"numpy"``.
        n, nv, nt, m: joints, platform joints, arm joints, task dimension.
    """

    def __init__(self, spec: RobotSpec, backend: str, functions: dict[str, Any]) -> None:
        self.spec = spec
        self.backend = backend
        self.n, self.nv, self.nt, self.m = spec.n, spec.nv, spec.nt, spec.m
        self._f = functions
        self._terms = functions["terms"]

    def __repr__(self) -> str:
        return f"NumericModel({self.spec.name!r}, backend={self.backend!r}, n={self.n}, m={self.m})"

    def _q(self, q: Any) -> Array:
        return _as_state(q, self.n, "q")

    def H(self, q: Any) -> Array:
        """(n, n) inertia matrix H(q), armature included."""
        return self._f["H"](self._q(q))[0]

    def C(self, q: Any, dq: Any) -> Array:
        """(n, n) Coriolis/centrifugal matrix, Christoffel form (Ḣ − 2C skew-symmetric)."""
        return self._f["C"](self._q(q), _as_state(dq, self.n, "dq"))[0]

    def g(self, q: Any) -> Array:
        """(n,) gravity torques g(q) = ∂V/∂q."""
        return self._f["g"](self._q(q))[0]

    def x(self, q: Any) -> Array:
        """(m,) the task: the tool point (x, y in the world plane, or x, y, z), or the tool's pose.

        For ``task = "pose"`` (m = 6), x = [p; φ]: p the tool point and φ = log(R) the rotation
        vector of the tool's orientation R in the world, |φ| ≤ π (at exactly π, φ or −φ). Feed
        back orientation errors with :func:`numeric.orientation.orientation_error`, not φ_d − φ.
        """
        return self._f["x"](self._q(q))[0]

    def J(self, q: Any) -> Array:
        """(m, n) task Jacobian: J = ∂x/∂q, or for ``task = "pose"`` the geometric Jacobian.

        For a pose (m = 6), J = [J_p; J_ω] with J_ω's column i the world axis of revolute joint i
        (0 for prismatic): J q̇ = [ṗ; ω], ω the tool's angular velocity in the world, which is
        **not** the time derivative of x's φ (φ̇ = J_l(φ)⁻¹ ω, J_l the left Jacobian of SO(3)).
        """
        return self._f["J"](self._q(q))[0]

    def Jdot(self, q: Any, dq: Any) -> Array:
        """(m, n) time derivative of J along dq (for a pose, of the geometric J: J̇ q̇ = [p̈; ω̇] at q̈ = 0)."""
        return self._f["Jdot"](self._q(q), _as_state(dq, self.n, "dq"))[0]

    def Hdot(self, q: Any, dq: Any) -> Array:
        """(n, n) time derivative of H along dq."""
        return self._f["Hdot"](self._q(q), _as_state(dq, self.n, "dq"))[0]

    def R(self, q: Any) -> Array:
        """(3, 3) the tool's orientation in the world, for a robot file of the second form (any task).

        Raises:
            NotImplementedError: the robot is of the first form (the paper's planar robot file),
                whose generated code has no R.
        """
        fn = self._f.get("R")
        if fn is None:
            raise NotImplementedError(
                f"robot {self.spec.name!r} is a planar robot file of the first form: its generated code has no tool "
                "rotation R(q); R is generated for robot files with a URDF/MJCF description"
            )
        return fn(self._q(q))[0]  # type: ignore[no-any-return]

    def terms(self, q: Any, dq: Any) -> tuple[Array, Array, Array, Array, Array, Array]:
        """H, C q̇, g, x, J, J̇ q̇ in one call (what a controller step needs)."""
        n = self.n
        # The checks of _as_state, inlined for the common case: this is the controller's hot path.
        if not (type(q) is np.ndarray and q.dtype == _F64 and q.shape == (n,)):
            q = _as_state(q, n, "q")
        if not (type(dq) is np.ndarray and dq.dtype == _F64 and dq.shape == (n,)):
            dq = _as_state(dq, n, "dq")
        return self._terms(q, dq)  # type: ignore[no-any-return]


def _load_c(spec: RobotSpec) -> dict[str, Any]:
    text, where = build.generated_source(spec, "c")
    rotation = has_rotation(spec)
    expected = model_layout(spec.n, spec.m, rotation=rotation)
    lib = build.load_library(text, expected, where, f"model-{spec.content_hash[:12]}")
    functions = {f.name: _c_function(lib, f, spec.n) for f in MODEL_FUNCTIONS(spec.n, spec.m, rotation=rotation)}
    functions["_lib"] = lib  # keeps the library mapped while its functions live
    return functions


def _load_numpy(spec: RobotSpec) -> dict[str, Any]:
    text, where = build.generated_source(spec, "numpy")
    module = _module_from_text(text, where, f"combined_control_generated_{spec.content_hash[:16]}")
    if (getattr(module, "N", None), getattr(module, "M", None)) != (spec.n, spec.m):
        raise GeneratedCodeMismatchError(
            f"{where} is for n = {getattr(module, 'N', None)}, m = {getattr(module, 'M', None)}; "
            f"robot {spec.source} has n = {spec.n}, m = {spec.m}"
        )
    return {f.name: _PyFunction(module, f, spec.n) for f in MODEL_FUNCTIONS(spec.n, spec.m, rotation=has_rotation(spec))}


def load_model(robot: "str | Path | RobotSpec", backend: str = "auto") -> NumericModel:
    """The generated model of a robot, compiled once and cached.

    Args:
        robot: a shipped robot's name (``"paper"``), a robot file's path, or a RobotSpec.
        backend: ``"c"`` (compiled CasADi code), ``"numpy"`` (the SymPy-generated module), or
            ``"auto"``: C where a compiler is found, else NumPy with a warning.

    Raises:
        RobotFileError: the robot file is invalid.
        GeneratedCodeMismatchError: committed generated code does not match the robot file.
        CompilerError: ``backend="c"`` and no compiler, or the compiler failed.
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {BACKENDS}")
    spec = load_robot(robot)
    if backend == "auto":
        if build.find_compiler() is None:
            warnings.warn("no C compiler found: using the generated NumPy module (slower)", stacklevel=2)
            backend = "numpy"
        else:
            backend = "c"
    functions = _load_c(spec) if backend == "c" else _load_numpy(spec)
    return NumericModel(spec, backend, functions)
