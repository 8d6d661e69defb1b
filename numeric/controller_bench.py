"""``controller_step_us``: one combined-controller step, generated C against Pinocchio + NumPy.

Both sides compute the same thing from (q, q̇, q̇_c) and a reference: the model, the scaled
weight of Section 5.1.1, J# (Eq. 5), N (Eq. 6), Ṅ, the laws of Eqs. 7–8, q̈_c (Eq. 4) and Eq. 10's
τ_t with the commanded velocity in the C term. The generated side is one call of
:class:`numeric.controller_codegen.GeneratedCombinedLaw` from Python (its input checks
included, through :attr:`~numeric.controller_codegen.GeneratedCombinedLaw.evaluate`); the
baseline evaluates the model with Pinocchio (``crba``, ``nonLinearEffects``,
``computeCoriolisMatrix`` with Ḣ = C + Cᵀ, the frame Jacobian, its time variation and the
frame's classical acceleration for J̇ q̇) and the rest with NumPy, written here independently
of :mod:`numeric.projectors`. The bench checks that the two agree before it times them.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from symbolic.robot import RobotSpec, load_robot

from .control_laws import Gains, Reference
from .controller_codegen import GeneratedCombinedLaw

__all__ = ["bench_controller_step", "pinocchio_combined_step"]

Array = NDArray[np.float64]
# The generated law and the baseline compute the same doubles up to rounding; a relative
# difference above this would mean they are not timing the same law.
_AGREEMENT_RTOL = 1e-9


def pinocchio_combined_step(robot: "RobotSpec | str", gains: Gains, period: float, k: float = 10.0) -> Callable[..., tuple[Array, Array]]:
    """The combined law (scaled weight, commanded C velocity) on Pinocchio + NumPy.

    Returns:
        ``step(q, dq, dq_c, ref) -> (ddq_c, tau_t)``.
    """
    import pinocchio as pin

    from .oracles import pinocchio_model

    spec = load_robot(robot)
    model = pinocchio_model(spec)
    data = model.createData()
    tool = model.getFrameId("tool")
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    n, nv, m = spec.n, spec.nv, spec.m
    Kp, Kd, Kn = gains.matrices(m, n)
    eye, zeros = np.eye(n), np.zeros(n)
    solve = np.linalg.solve

    def step(q: Array, dq: Array, dq_c: Array, ref: Reference) -> tuple[Array, Array]:
        Hu = pin.crba(model, data, q)
        H = np.triu(Hu) + np.triu(Hu, 1).T
        nle = pin.nonLinearEffects(model, data, q, dq)
        C = pin.computeCoriolisMatrix(model, data, q, dq).copy()
        g = nle - C @ dq  # C q̇ + g from one RNEA pass, C from the Coriolis matrix
        Hdot = C + C.T
        pin.forwardKinematics(model, data, q, dq, zeros)
        pin.updateFramePlacements(model, data)
        x = data.oMf[tool].translation[:2]
        J = pin.computeFrameJacobian(model, data, q, tool, lwa)[:2]
        Jdotdq = pin.getFrameClassicalAcceleration(model, data, tool, lwa).linear[:2]
        pin.computeJointJacobiansTimeVariation(model, data, q, dq)
        Jdot = pin.getFrameJacobianTimeVariation(model, data, tool, lwa)[:2]
        # Scaled weight and its rate: W = [[H_v, H_vt], [H_tv, k H_t]].
        W, Wdot = H.copy(), Hdot.copy()
        W[nv:, nv:] *= k
        Wdot[nv:, nv:] *= k
        B = solve(W, J.T)
        Minv = np.linalg.inv(J @ B)
        Jpinv = B @ Minv
        N = eye - Jpinv @ J
        Bdot = solve(W, Jdot.T - Wdot @ B)
        Jpinv_dot = (Bdot - Jpinv @ (Jdot @ B + J @ Bdot)) @ Minv
        Ndot = -(Jpinv_dot @ J + Jpinv @ Jdot)
        dphi = zeros if ref.dphi is None else ref.dphi
        ddphi = zeros if ref.ddphi is None else ref.ddphi
        ddx_c = ref.ddr + Kd @ (ref.dr - J @ dq) + Kp @ (ref.r - x)
        Phi = N @ ddphi + Ndot @ dphi + Kn @ (N @ (dphi - dq))
        ddq_c = Jpinv @ (ddx_c - Jdotdq) + N @ (Phi - Ndot @ dq)
        tau_t = H[nv:] @ ddq_c + C[nv:] @ dq_c + g[nv:]
        return ddq_c, tau_t

    return step


def _interleaved_us(fns: dict[str, Callable[[], Any]], calls: dict[str, int], repeats: int) -> dict[str, float]:
    """Median µs a call of each function, their batches interleaved so that a load change on a
    shared machine falls on all of them alike (the ratio is what the bench reports)."""
    import timeit

    for name, fn in fns.items():  # warm caches and branch predictors
        for _ in range(min(calls[name], 200)):
            fn()
    samples: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            samples[name].append(timeit.timeit(fn, number=calls[name]) / calls[name] * 1e6)
    return {name: float(np.median(v)) for name, v in samples.items()}


def bench_controller_step(robot: "RobotSpec | str" = "paper", calls: int = 2000, repeats: int = 15) -> dict[str, Any]:
    """Median µs of one combined-controller step: generated C vs Pinocchio + NumPy.

    Returns:
        ``{"generated": µs, "pinocchio_numpy": µs, "ratio": pinocchio_numpy / generated,
        "target_ratio": 8.0, "generated_c_only": µs of the bare ctypes call of the generated
        function as the Python closure calls it (no input copies or checks), "noop_ctypes": µs of a
        no-op ctypes call (libc's ``abs`` through ``ctypes.CDLL``), "evaluate_over_noop": generated /
        noop_ctypes (issue 9's target ≤ 3), "c_call_over_noop": generated_c_only / noop_ctypes,
        "evaluate_overhead_us": generated − generated_c_only (negative when evaluate() is the C
        function of numeric.fast_evaluate, which calls the law without ctypes), "evaluate_path":
        ``c`` or ``python`` (the closure, where Python.h is missing), "python_evaluate" and
        "python_evaluate_over_noop": the closure's figures beside it, "max_rel_difference": between
        the law and the baseline at the benchmarked state}``. Batches of the calls are interleaved
        (see :func:`_interleaved_us`).
    """
    import ctypes

    spec = load_robot(robot)
    gains, period = Gains(), 1e-3
    rng = np.random.default_rng(20040623)
    q = np.concatenate([[0.2, -0.1, 0.3], rng.uniform(0.3, 1.2, spec.nt)])
    dq = rng.normal(scale=0.3, size=spec.n)
    dq_c = dq + rng.normal(scale=0.01, size=spec.n)
    ref = Reference(np.array([0.9, 0.4]), np.array([0.1, -0.2]), np.array([0.3, 0.1]), rng.normal(scale=0.1, size=spec.n), np.zeros(spec.n))
    from . import controller_codegen

    law = GeneratedCombinedLaw(spec, "scaled", gains, period, k=10.0, coriolis_velocity="commanded")
    path = "c" if type(law.evaluate).__name__ == "builtin_function_or_method" else "python"
    fast, controller_codegen._FAST_EVALUATE = controller_codegen._FAST_EVALUATE, False
    try:  # the same law with the Python closure, its reference path
        closure = GeneratedCombinedLaw(spec, "scaled", gains, period, k=10.0, coriolis_velocity="commanded")
    finally:
        controller_codegen._FAST_EVALUATE = fast
    baseline = pinocchio_combined_step(spec, gains, period, k=10.0)

    ours = law.step(q, dq, dq_c, ref)
    ddq_c, tau_t = baseline(q, dq, dq_c, ref)
    diff = max(
        float(np.abs(ours.ddq_c - ddq_c).max() / np.abs(ddq_c).max()),
        float(np.abs(ours.tau[spec.nv :] - tau_t).max() / np.abs(tau_t).max()),
    )
    if not diff <= _AGREEMENT_RTOL:
        raise RuntimeError(f"generated law and Pinocchio baseline disagree (relative {diff:.3g}): not the same law")

    noop = ctypes.CDLL(None).abs  # libc's abs: the cost of crossing into C and back
    noop.argtypes, noop.restype = (ctypes.c_int,), ctypes.c_int
    raw, ptrs = law._call, law._ptrs  # the call the Python closure makes, without its copies and checks
    times = _interleaved_us(
        {
            # evaluate(): the flat-array call the simulation uses (step() only adds named slices).
            "generated": lambda: law.evaluate(q, dq, dq_c, ref),
            "python_evaluate": lambda: closure.evaluate(q, dq, dq_c, ref),
            "pinocchio_numpy": lambda: baseline(q, dq, dq_c, ref),
            "generated_c_only": lambda: raw(*ptrs),
            "noop_ctypes": lambda: noop(1),
        },
        {"generated": calls, "python_evaluate": calls, "pinocchio_numpy": max(calls // 10, 20), "generated_c_only": calls, "noop_ctypes": calls},
        repeats,
    )
    return {
        "generated": times["generated"],
        "pinocchio_numpy": times["pinocchio_numpy"],
        "ratio": times["pinocchio_numpy"] / times["generated"],
        "target_ratio": 8.0,
        "generated_c_only": times["generated_c_only"],
        "noop_ctypes": times["noop_ctypes"],
        # issue 9's figure (target ≤ 3): evaluate() in units of the bare crossing into C and back.
        "evaluate_over_noop": times["generated"] / times["noop_ctypes"],
        # Its floor: the generated C alone, in the same units (evaluate() cannot go below it).
        "c_call_over_noop": times["generated_c_only"] / times["noop_ctypes"],
        "evaluate_overhead_us": times["generated"] - times["generated_c_only"],
        "evaluate_path": path,
        # The Python closure (the path where Python.h is missing), in the same units.
        "python_evaluate": times["python_evaluate"],
        "python_evaluate_over_noop": times["python_evaluate"] / times["noop_ctypes"],
        "max_rel_difference": diff,
    }
