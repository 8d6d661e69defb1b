"""The linear analysis against MuJoCo: Eq. 19 under a step force, and v(t) against the K_n bound.

**Eq. 19.** Holding a point, the tool gets a step force f at t = STEP_AT_S. Under ideal combined
control (exact model, q̈_vc = q̈_v) the task error obeys, at the frozen configuration,

.. math:: \\ddot e + K_d\\dot e + K_p e = J_t H_t^{-1} J_t^T F_0, \\qquad F_0 = -f

(:func:`numeric.linear_analysis.force_error_system`, simulated by python-control; F_0 is the force the tool exerts on the
environment, so a force f *on* the tool is F_0 = −f). Torque control of the whole system
obeys the same equation with the whole robot's :math:`J H^{-1} J^T`. We run torque control and
combined control with a stiff platform servo and then ever softer ones, and report the
discrepancy between measured and predicted e(t).

**Eq. 17.** After a short push on arm segment 2, the null-space error ė_n = N(φ̇ − q̇) decays.
Along the measured trajectory, with b(t) = ½ λ_max(BᵀẆB) (B a W-orthonormal basis of null(J),
:func:`numeric.stability.bounds_along`), :math:`\\dot v \\le -2(k_n - b(t))\\,v`, so

.. math:: v(t) \\le v(t_1)\\,\\exp\\Big(-2\\int_{t_1}^{t}(k_n - b(s))\\,ds\\Big),

an envelope v must stay under while the assumptions hold. We report how close v comes to it
(and past it) and its fitted decay rate against the ideal 2 k_n, for several K_n and servos.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .plotting import Figure, save_figure
from .runset import RunSpec, Runs, finite

if TYPE_CHECKING:
    from .runner import SimResult

__all__ = [
    "ENVELOPE_TOL", "LYAPUNOV_KN", "LYAPUNOV_SERVO_HZ", "STEP_FORCE_N", "STEP_SERVO_HZ", "STIFF_SERVO_HZ",
    "analyse", "force_from_error", "lyapunov_check", "lyapunov_quantity", "plot_analysis", "step_check", "tasks",
]

Array = NDArray[np.float64]

#: The base scenario: a held tool point, Section 4's gains (K_n = 10), inertia weight, 100 Hz servo.
BASE_SCENARIO = "segment-force"
#: The step force on the tool (N): small enough that the arm stays near the frozen configuration
#: (the predicted static error is ~4 mm; the linearisation error grows with the force).
STEP_FORCE_N = 0.5
#: Its world direction (degrees): +y, across the arm, which starts along +x.
STEP_DIRECTION_DEG = 90.0
STEP_AT_S = 0.1
STEP_DURATION_S = 1.6
#: "Stiff" platform servo: Section 4's idealised 100 Hz.
STIFF_SERVO_HZ = 100.0
STEP_SERVO_HZ = (100.0, 30.0, 10.0, 3.0, 1.0, 0.3)
#: Other step sizes (N), stiff servo: the frozen-configuration error should scale with the force.
STEP_FORCES_N = (0.05, 2.0)
#: Other weights, stiff servo: Section 5's scaled weight and the identity of the Section 4 circles,
#: neither dynamically consistent, so the force also moves the null space (and the configuration).
STEP_WEIGHTS = ("scaled", "identity")
#: The push that starts the null-space motion: 2 N on segment 2's end, 0.1 s to 0.3 s.
PULSE_N, PULSE_ON_S, PULSE_OFF_S = 2.0, 0.1, 0.3
LYAPUNOV_DURATION_S = 3.0
LYAPUNOV_KN = (10.0, 1.0, 0.1)
LYAPUNOV_SERVO_HZ = (100.0, 5.0, 1.0)
#: v is compared with its envelope only while both are above this fraction of v(t_1): below it
#: v is at the level of the run's rounding.
V_FLOOR = 1e-6
#: The envelope's integral is a rectangle-rule sum over the samples; v may pass it by this much
#: (relative) before that counts as a violation.
ENVELOPE_TOL = 0.01
#: The fitted decay rate uses the first second after the push (or less, down to V_FLOOR).
FIT_WINDOW_S = 1.0


def tasks(quick: bool = False) -> list[RunSpec]:
    """The analysis runs: force steps (torque; combined across servo bandwidths) and null-space decays."""
    from .scenarios import ForceSpec

    step = (ForceSpec("tool", STEP_FORCE_N, STEP_DIRECTION_DEG, STEP_AT_S, math.inf),)
    pulse = (ForceSpec("seg2", PULSE_N, "normal", PULSE_ON_S, PULSE_OFF_S),)
    out = [RunSpec.make("analysis/step/torque", BASE_SCENARIO, "torque", forces=step, duration_s=STEP_DURATION_S)]
    for bw in (STEP_SERVO_HZ[0], STEP_SERVO_HZ[-2]) if quick else STEP_SERVO_HZ:
        out.append(RunSpec.make(f"analysis/step/combined/{bw:g}Hz", BASE_SCENARIO, "combined", forces=step,
                                duration_s=STEP_DURATION_S, servo_bandwidth_hz=bw))
    stiff = {"duration_s": STEP_DURATION_S, "servo_bandwidth_hz": STIFF_SERVO_HZ}
    for f in () if quick else STEP_FORCES_N:
        out.append(RunSpec.make(f"analysis/step/force/{f:g}N", BASE_SCENARIO, "combined", **stiff,
                                forces=(ForceSpec("tool", f, STEP_DIRECTION_DEG, STEP_AT_S, math.inf),)))
    for w in STEP_WEIGHTS[:1] if quick else STEP_WEIGHTS:
        out.append(RunSpec.make(f"analysis/step/weight/{w}", BASE_SCENARIO, "combined", forces=step, weight=w, **stiff))
    for kn in LYAPUNOV_KN[:2] if quick else LYAPUNOV_KN:
        for bw in (LYAPUNOV_SERVO_HZ[0], LYAPUNOV_SERVO_HZ[-1]) if quick else LYAPUNOV_SERVO_HZ:
            if kn != LYAPUNOV_KN[0] and bw != STIFF_SERVO_HZ:
                continue  # the servo sweep at the largest K_n only: the bound is far below it there
            out.append(RunSpec.make(f"analysis/lyapunov/kn{kn:g}/{bw:g}Hz", BASE_SCENARIO, "combined", forces=pulse,
                                    duration_s=LYAPUNOV_DURATION_S, kn=kn, servo_bandwidth_hz=bw))
    return [s.quick() if quick else s for s in out]


# ----------------------------------------------------------------------------- Eq. 19
def force_from_error(model: Any, t: Array, q: Array, e: Array, kp: float, kd: float, at: Any = None) -> Array:
    """Eq. 19 solved for the end-effector force from a measured error and configuration.

    .. math:: F_0 = (J_t H_t^{-1} J_t^T)^{-1}(\\ddot e + K_d\\dot e + K_p e)

    ė and ë by second-order central differences of the samples. Returns (K, 2), the force the
    tool exerts on the environment (the paper's sign); with ``at`` (sample indices) only those
    samples' rows, (len(at), 2), the same numbers (the differences still use every sample).
    """
    from numeric.linear_analysis import inverse_task_inertia

    de = np.gradient(e, t, axis=0)
    dde = np.gradient(de, t, axis=0)
    rhs = dde + kd * de + kp * e
    rows = range(len(q)) if at is None else np.asarray(at, dtype=int).tolist()
    return np.array([np.linalg.solve(inverse_task_inertia(model, q[i]), rhs[i]) for i in rows])


def _responses(model: Any, q: Array, F0: Array, kp: float, kd: float, tt: Array) -> tuple[Array, Array]:
    """Eq. 19 at q under a step F_0, and its whole-robot variant, by python-control.

    Eq. 19 is :func:`numeric.linear_analysis.force_error_system` (input matrix J_t H_t⁻¹ J_tᵀ);
    the variant for torque control of every joint has the whole robot's J H⁻¹ Jᵀ. Both are
    simulated by ``control.forced_response`` on the (equally spaced) sample times: one matrix
    exponential of the sample period, exact for a constant input.
    """
    import control

    from numeric.linear_analysis import force_error_system, task_error_system

    H, J = model.H(q), model.J(q)
    whole = task_error_system(kp, kd, model.m, J @ np.linalg.solve(H, J.T))
    U = np.repeat(F0[:, None], len(tt), axis=1)
    out = []
    for sys in (force_error_system(model, q, kp, kd), whole):
        y = control.forced_response(sys, T=tt, U=U).outputs
        out.append(np.asarray(y, dtype=float).T)
    return out[0], out[1]


def _step_series(result: "SimResult", model: Any) -> dict[str, Array]:
    from .claim_figures import index_at

    F0 = -_step_force(result)
    sc = result.scenario_record
    i0 = index_at(result, STEP_AT_S)
    tt = result.t[i0:] - result.t[i0]
    eq19, whole = _responses(model, result.q[i0], F0, sc.kp, sc.kd, tt)
    return {"t": tt, "measured": result.e[i0:] - result.e[i0], "eq19": eq19, "whole": whole}


def _step_force(result: "SimResult") -> Array:
    """The world force f on the tool (N); the paper's F_0 is −f."""
    spec = result.scenario_record.forces[0]
    a = math.radians(float(spec.direction))
    return spec.magnitude * np.array([math.cos(a), math.sin(a)])


def step_check(result: "SimResult", model: Any) -> dict[str, Any]:
    """Measured against predicted task error after the step force (numbers for the report).

    Returns:
        ``discrepancy`` max‖e_meas − e_pred‖ / max‖e_pred‖ against Eq. 19 (``_whole``: against
        the whole-robot variant), ``rms_discrepancy``, ``steady_ratio`` ‖e_meas(end)‖/‖e_pred(end)‖,
        ``period_floor`` (one control period's delay in that measure: T max‖ė_pred‖/max‖e_pred‖),
        ``steady_ratio_final_q`` (the same against Eq. 19's static error at the final
        configuration, :func:`numeric.linear_analysis.static_compliance`), ``platform_moved_mm``,
        ``arm_moved_rad``.
    """
    from numeric.linear_analysis import static_compliance

    s = _step_series(result, model)
    sc = result.scenario_record
    dt = float(np.median(np.diff(s["t"])))

    def disc(pred: Array) -> tuple[float, float]:
        scale = float(np.max(np.linalg.norm(pred, axis=1)))
        err = np.linalg.norm(s["measured"] - pred, axis=1)
        return float(err.max() / scale), float(np.sqrt(np.mean(err**2)) / scale)

    d, rms = disc(s["eq19"])
    dw, _ = disc(s["whole"])
    de = np.gradient(s["eq19"], s["t"], axis=0)
    floor = dt * float(np.max(np.linalg.norm(de, axis=1))) / float(np.max(np.linalg.norm(s["eq19"], axis=1)))
    steady = float(np.linalg.norm(s["measured"][-1]) / np.linalg.norm(s["eq19"][-1]))
    final = static_compliance(model, result.q[-1], sc.kp) @ (-_step_force(result))
    steady_final = float(np.linalg.norm(s["measured"][-1]) / np.linalg.norm(final))
    moved = float(np.max(np.hypot(*(result.q[:, :2] - result.q[0, :2]).T)))
    arm = float(np.linalg.norm(result.q[-1, 3:] - result.q[0, 3:]))
    return {"controller": result.controller, "weight": sc.weight, "servo_hz": sc.servo.bandwidth_hz,
            "force_n": float(sc.forces[0].magnitude), "static_error_mm": 1e3 * float(np.linalg.norm(s["eq19"][-1])),
            "discrepancy": d, "rms_discrepancy": rms, "discrepancy_whole": dw, "steady_ratio": steady,
            "steady_ratio_final_q": steady_final, "period_floor": floor, "platform_moved_mm": 1e3 * moved,
            "arm_moved_rad": arm, "diverged": result.diverged}


# ----------------------------------------------------------------------------- Eq. 17
def _lyapunov_series(result: "SimResult", model: Any) -> dict[str, Array]:
    from numeric.stability import bounds_along

    from .claim_figures import index_at

    sc = result.scenario_record
    i1 = index_at(result, PULSE_OFF_S + 1e-3)  # the first sample the push no longer acts on
    t, v = result.t[i1:], result.v[i1:]
    b = bounds_along(model, sc.weight, result.q[i1:], result.dq[i1:])["null"]
    lam = sc.kn - b
    integral = np.concatenate([[0.0], np.cumsum(lam[:-1] * np.diff(t))])
    return {"t": t, "v": v, "envelope": v[0] * np.exp(-2.0 * integral), "bound": b}


def lyapunov_check(result: "SimResult", model: Any) -> dict[str, Any]:
    """v(t) after the push against the envelope of the K_n bound, and its fitted decay rate."""
    s = _lyapunov_series(result, model)
    sc = result.scenario_record
    t, v, env = s["t"], s["v"], s["envelope"]
    live = (v > V_FLOOR * v[0]) & (env > V_FLOOR * v[0]) & np.isfinite(v)
    ratio = float(np.max(v[live] / env[live])) if live.any() else math.nan
    fit = live & (t <= t[0] + FIT_WINDOW_S)
    rate = float(-np.polyfit(t[fit] - t[0], np.log(v[fit]), 1)[0]) if fit.sum() >= 3 else math.nan
    sup = float(np.max(s["bound"]))
    return {"kn": sc.kn, "servo_hz": sc.servo.bandwidth_hz, "weight": sc.weight, "v_after_push": float(v[0]), "sup_null_bound": sup,
            "above_bound": bool(sc.kn > sup), "guaranteed_rate": 2.0 * (sc.kn - sup), "ideal_rate": 2.0 * sc.kn,
            "measured_rate": rate, "max_v_over_envelope": ratio,
            "within_envelope": bool(ratio <= 1.0 + ENVELOPE_TOL) if math.isfinite(ratio) else None,
            "diverged": result.diverged}


# ----------------------------------------------------------------------------- summary, figures
def analyse(runs: Runs, model: Any) -> dict[str, Any]:
    """The analysis's numbers (JSON-able) from whichever of its runs are present and finished."""
    from .runset import RunFailure

    out: dict[str, Any] = {"force_step": [], "lyapunov": [], "notes": []}
    for key in sorted(runs):
        r = runs[key]
        if not key.startswith("analysis/"):
            continue
        if isinstance(r, RunFailure) or r.stop_reason:
            out["notes"].append(f"{key}: {r.error if isinstance(r, RunFailure) else str(r.stop_reason)[:200]}")
            continue
        row = step_check(r, model) if key.startswith("analysis/step/") else lyapunov_check(r, model)
        row["run"] = key
        out["force_step" if key.startswith("analysis/step/") else "lyapunov"].append(row)
    out["force_step"].sort(key=lambda row: (row["controller"] != "torque", row["weight"] != "inertia", row["force_n"],
                                            -row["servo_hz"], row["weight"]))
    out["lyapunov"].sort(key=lambda row: (-row["kn"], -row["servo_hz"]))
    return _json_safe(out)


def _json_safe(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_json_safe(v) for v in x]
    if isinstance(x, float):
        return finite(x)
    return x


def lyapunov_quantity(weights: "set[str] | list[str]") -> str:
    """v as the report and the figure name it, with its unit: J under the inertia weight.

    With W = H, v = ½ ė_nᵀ H ė_n is the kinetic energy of the null-space motion (J); any other
    weight mixes m/s and rad/s, and v has no single unit.
    """
    unit = "J" if set(weights) == {"inertia"} else "units of W (mixed)"
    return f"v = ½ ė_nᵀ W ė_n [{unit}]"


def plot_analysis(runs: Runs, model: Any, outdir: Path, summary: "dict[str, Any] | None" = None) -> list[Figure]:
    """Figures with captions: measured vs Eq. 19; discrepancy and decay rate vs servo; v(t) vs envelope.

    ``summary``: :func:`analyse` of the same runs and model, if the caller has it (it takes seconds).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .runset import RunFailure

    ok = {k: r for k, r in runs.items() if k.startswith("analysis/") and not isinstance(r, RunFailure) and not r.stop_reason}
    figures: list[Figure] = []
    if summary is None:
        summary = analyse(runs, model)
    stiff = [k for k in ("analysis/step/torque", f"analysis/step/combined/{STIFF_SERVO_HZ:g}Hz") if k in ok]
    if stiff:
        fig, axes = plt.subplots(1, len(stiff), figsize=(6 * len(stiff), 4), squeeze=False)
        for ax, key in zip(axes[0], stiff):
            s = _step_series(ok[key], model)
            for j, axis in enumerate("xy"):
                ax.plot(s["t"], 1e3 * s["measured"][:, j], lw=2, label=f"MuJoCo e_{axis}")
                ax.plot(s["t"], 1e3 * s["eq19"][:, j], "k--", lw=1, label=f"Eq. 19 e_{axis}")
            ax.set(title=f"{key.split('/', 2)[2]}: step {STEP_FORCE_N:g} N on the tool", xlabel="t after the step [s]",
                   ylabel="task error [mm]")
            ax.legend(fontsize=7)
        fig.tight_layout()
        found = {r["run"]: r for r in summary["force_step"]}
        disc = "; ".join(f"{k.split('/', 2)[2]}: {100 * found[k]['discrepancy']:.3g} %" for k in stiff if k in found)
        figures.append(Figure(save_figure(fig, outdir / "analysis-eq19.png"),
                              f"Task error after a {STEP_FORCE_N:g} N step force on the tool at t = {STEP_AT_S:g} s, MuJoCo "
                              "(solid, x and y) against Eq. 19's prediction at the initial configuration (black dashed, "
                              f"drawn over it), for {' and '.join(k.split('/', 2)[2] for k in stiff)} control"
                              + (f"; largest discrepancy {disc}" if disc else "") + "."))
    steps = [r for r in summary["force_step"]
             if r["controller"] == "combined" and r["weight"] == "inertia" and r["force_n"] == STEP_FORCE_N]
    lyap = [r for r in summary["lyapunov"] if r["kn"] == LYAPUNOV_KN[0]]
    if steps or lyap:
        fig, ax = plt.subplots(1, 2, figsize=(11, 4))
        if steps:
            ax[0].loglog([r["servo_hz"] for r in steps], [100 * r["discrepancy"] for r in steps], "o-")
        ax[0].set(xlabel="platform servo bandwidth [Hz]", ylabel="max |e - e_Eq.19| / max |e_Eq.19| [%]",
                  title="Eq. 19 against MuJoCo, combined control")
        if lyap:
            ax[1].semilogx([r["servo_hz"] for r in lyap], [r["measured_rate"] for r in lyap], "o-", label="measured")
            ax[1].axhline(lyap[0]["ideal_rate"], color="k", ls="--", label="ideal 2 K_n")
            ax[1].axhline(lyap[0]["guaranteed_rate"], color="r", ls=":", label="guaranteed 2(K_n - b)")
            ax[1].legend(fontsize=7)
        ax[1].set(xlabel="platform servo bandwidth [Hz]", ylabel="decay rate of v [1/s]", title=f"v(t), K_n = {LYAPUNOV_KN[0]:g}")
        fig.tight_layout()
        figures.append(Figure(save_figure(fig, outdir / "analysis-servo.png"),
                              f"Left: Eq. 19's discrepancy against the platform servo's bandwidth (combined control, "
                              f"{STEP_FORCE_N:g} N step, inertia weight; log–log). Right: the fitted decay rate of v after the "
                              f"push on segment 2 against the servo's bandwidth at K_n = {LYAPUNOV_KN[0]:g}, with the ideal rate "
                              "2 K_n (dashed) and the rate the bound guarantees, 2(K_n − b) (dotted)."))
    keys = [k for k in sorted(ok) if k.startswith("analysis/lyapunov/")]
    if keys:
        quantity = lyapunov_quantity({ok[k].scenario_record.weight for k in keys})
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for key in keys:
            s = _lyapunov_series(ok[key], model)
            line, = ax.semilogy(s["t"], s["v"], lw=1.5, label=key.split("/", 2)[2])
            ax.semilogy(s["t"], s["envelope"], ls=":", color=line.get_color(), lw=1)
        ax.set(xlabel="t [s]", ylabel=quantity, title="v(t) (solid) and the K_n bound's envelope (dotted)")
        ax.set_ylim(bottom=1e-12)
        ax.legend(fontsize=7)
        fig.tight_layout()
        figures.append(Figure(save_figure(fig, outdir / "analysis-lyapunov.png"),
                              f"The null-space Lyapunov function {quantity} after the {PULSE_N:g} N push on segment 2 "
                              f"(t = {PULSE_ON_S:g}–{PULSE_OFF_S:g} s), solid, and the envelope Eq. 17 gives it along the run, "
                              "dotted in the same colour, per K_n and servo bandwidth (legend: kn<K_n>/<bandwidth>); log "
                              "scale, cut at 1e-12."))
    return figures
