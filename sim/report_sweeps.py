"""The report's sections on the sweeps: sensitivity to model and servo, and the linear analysis.

Both are written from the numbers :func:`sim.sensitivity.summarise` and :func:`sim.analysis.analyse`
return (the same that ``claims.json`` holds), with sentences that read the tables out.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .markdown import Numbering, cell, table
from .plotting import Figure

__all__ = ["analysis_findings", "analysis_section", "sensitivity_section"]


def sensitivity_section(s: dict[str, Any], root: Path, figs: list[Figure], numbering: Numbering) -> list[str]:
    """The sweeps of mass error, servo bandwidth and delay: tables, findings, figures (``s``: the summary)."""
    lines = ["## Sensitivity: model mass error, platform servo bandwidth and delay", "",
             "The controller's model has every mass scaled (the plant keeps the true ones); the platform servo's bandwidth "
             "and command delay are swept for combined control. μ = rms‖q̈_v − q̈_vc‖ / rms‖q̈_vc‖ measures how far the "
             f"paper's assumption q̈_vc = q̈_v (Eq. 11) is from true; it counts as failed above μ = {s['assumption_tol']:g}, "
             f"tracking as degraded above {s['degraded_ratio']:g}× the stiffest servo's AIAE.", ""]
    rows = []
    for name, rs in s["mass"].items():
        rows += [[name, r["mass_scale"], r.get("aiae_mm"), r.get("aiae_vs_true_model"), r.get("max_error_mm"), r.get("diverged")] for r in rs]
    if rows:
        lines += table(["scenario/controller", "mass scale", "AIAE [mm]", "AIAE / true model's", "max error [mm]", "diverged"], rows)
    for group, field, unit in (("bandwidth", "servo_hz", "servo bandwidth [Hz]"), ("delay", "delay_steps", "delay [ms]")):
        rows = []
        for name, rs in s[group].items():
            rows += [[name, r[field], r.get("aiae_mm"), r.get("max_error_mm"), r.get("acceleration_mismatch"),
                      r.get("velocity_mismatch"), r.get("diverged")] for r in rs]
        if rows:
            lines += table(["scenario", unit, "AIAE [mm]", "max error [mm]", "μ (acceleration)", "velocity mismatch", "diverged"], rows)
    for name, rs in s["mass"].items():
        good = [r for r in rs if r.get("aiae_mm") is not None and not r.get("diverged")]
        if good:
            best = min(good, key=lambda r: r["aiae_mm"])
            worst = max(good, key=lambda r: r["aiae_mm"])
            if worst["aiae_mm"] == best["aiae_mm"]:
                lines += [f"- **{name}**: the AIAE ({best['aiae_mm']:.4g} mm) does not change with the model's masses."]
                continue
            lines += [f"- **{name}**: the smallest AIAE is at mass scale {best['mass_scale']:g} ({best['aiae_mm']:.3g} mm), the "
                      f"largest at {worst['mass_scale']:g} ({worst['aiae_mm']:.3g} mm, {cell(worst.get('aiae_vs_true_model'))}× "
                      "the true model's)."]
    for name, lim in s["limits"].items():
        lines += [f"- **{name}**: q̈_vc = q̈_v first fails (μ > {s['assumption_tol']:g}) at "
                  f"{cell(lim.get('assumption_first_fails_hz'))} Hz going down from the stiffest servo and at "
                  f"{cell(lim.get('assumption_first_fails_delay_steps'))} ms of delay; tracking first degrades at "
                  f"{cell(lim.get('tracking_first_degrades_hz'))} Hz and {cell(lim.get('tracking_first_degrades_delay_steps'))} ms "
                  "(– : not within the sweep)."]
    return lines + [""] + numbering.show(figs, root, "sensitivity")


def analysis_section(a: dict[str, Any], root: Path, figs: list[Figure], numbering: Numbering) -> list[str]:
    """Eq. 19 under a step force and v(t) against the K_n bound: tables, findings, figures (``a``: the analysis)."""
    lines = ["## The linear analysis against MuJoCo", "",
             "**Eq. 19 under a step force.** The tool holds a point and gets a step force on it; the measured task error is "
             "compared with the response Eq. 19 predicts at the initial configuration (python-control model of "
             "`numeric.linear_analysis`, F_0 = −f: the paper's F_0 is the tool's force on the environment). The "
             "discrepancy is max‖e − e_pred‖ / max‖e_pred‖; 'whole robot' uses J H⁻¹ Jᵀ instead of J_t H_t⁻¹ J_tᵀ (the "
             "form that fits torque control of every joint); 'one-period floor' is what one control period's delay alone "
             "would give.", ""]
    rows = [[r["run"], r["controller"], r["weight"], r["force_n"], r["servo_hz"] if r["controller"] == "combined" else "torque-driven",
             r["static_error_mm"], 100 * r["discrepancy"], 100 * r["discrepancy_whole"], 100 * r["rms_discrepancy"],
             r["steady_ratio"], r["steady_ratio_final_q"], 100 * r["period_floor"], r["platform_moved_mm"],
             r["arm_moved_rad"]] for r in a["force_step"]]
    lines += table(["run", "controller", "weight", "force [N]", "platform servo [Hz]", "predicted static error [mm]",
                     "discrepancy [%]", "vs whole robot [%]", "rms [%]", "steady measured / predicted at q(0)",
                     "… at q(end)", "one-period floor [%]", "platform moved [mm]", "arm moved [rad]"], rows)
    from .analysis import BASE_SCENARIO, lyapunov_quantity
    from .scenarios import SCENARIOS

    weights = {r["weight"] for r in a["lyapunov"]} or {SCENARIOS[BASE_SCENARIO].weight}
    energy = " (W = H, the inertia weight: v is the null-space motion's kinetic energy)" if weights == {"inertia"} else ""
    lines += ["**v(t) against the K_n bound.** After a 0.2 s push on segment 2, the null-space Lyapunov function "
              f"{lyapunov_quantity(weights)} decays{energy}; Eq. 17 along the measured trajectory bounds it by "
              "v(t₁) exp(−2∫(k_n − b)dt), b the null-space bound at each sample. 'within' means v never passes that envelope "
              "(by more than the rectangle rule's 1 %); the fitted rate is over the first second.", ""]
    rows = [[r["run"], r["kn"], r["servo_hz"], r["sup_null_bound"], r["above_bound"], r["ideal_rate"], r["guaranteed_rate"],
             r["measured_rate"], r["max_v_over_envelope"], r["within_envelope"]] for r in a["lyapunov"]]
    lines += table(["run", "K_n", "servo [Hz]", "largest bound b", "K_n > bound", "ideal rate 2K_n", "guaranteed rate",
                     "measured rate", "max v / envelope", "within"], rows)
    lines += [f"- {n}" for n in a.get("notes", [])]
    lines += analysis_findings(a)
    return lines + [""] + numbering.show(figs, root, "analysis")


def analysis_findings(a: dict[str, Any]) -> list[str]:
    """The analysis tables read out: what grows with what (sentences built from the rows present)."""
    out = ["", "**What the tables show.**", ""]
    base = [r for r in a["force_step"] if r["weight"] == "inertia" and r["force_n"] == 0.5]
    servo = sorted((r for r in base if r["controller"] == "combined"), key=lambda r: -r["servo_hz"])
    torque = next((r for r in base if r["controller"] == "torque"), None)
    if servo:
        first, last = servo[0], servo[-1]
        out.append(f"- Eq. 19 against MuJoCo at 0.5 N, inertia weight: {100 * first['discrepancy']:.3g} % for combined control "
                   f"with a {first['servo_hz']:g} Hz servo" + (f", {100 * torque['discrepancy']:.3g} % for torque control" if torque else "")
                   + f"; with the servo softened to {last['servo_hz']:g} Hz it is {100 * last['discrepancy']:.3g} % "
                   f"(the platform moved {first['platform_moved_mm']:.3g} → {last['platform_moved_mm']:.3g} mm).")
    sizes = sorted((r for r in a["force_step"] if r["weight"] == "inertia" and r["controller"] == "combined"
                    and r["servo_hz"] == (servo[0]["servo_hz"] if servo else None)), key=lambda r: r["force_n"])
    if len(sizes) > 1:
        out.append("- Against the force: " + ", ".join(f"{100 * r['discrepancy']:.3g} % at {r['force_n']:g} N" for r in sizes)
                   + f" (one-period floor {100 * sizes[0]['period_floor']:.3g} %); against Eq. 19's static error at the "
                   "configuration the arm ends in, the steady error agrees to "
                   + ", ".join(f"{100 * abs(r['steady_ratio_final_q'] - 1):.2g} %" for r in sizes) + ".")
    for r in a["force_step"]:
        if r["weight"] != "inertia":
            out.append(f"- With the {r['weight']} weight (not dynamically consistent) the force also drives the null space: the "
                       f"platform moves {r['platform_moved_mm']:.3g} mm, the arm {r['arm_moved_rad']:.3g} rad, and the frozen-q "
                       f"prediction is {100 * r['discrepancy']:.3g} % off.")
    lyap = sorted((r for r in a["lyapunov"] if r["above_bound"]), key=lambda r: -r["servo_hz"])
    if lyap:
        out.append("- v(t) with K_n above the bound: " + "; ".join(
            f"{r['servo_hz']:g} Hz servo: max v/envelope {r['max_v_over_envelope']:.4g}, rate {r['measured_rate']:.3g} 1/s "
            f"(ideal {r['ideal_rate']:.3g}, guaranteed {r['guaranteed_rate']:.3g})" for r in lyap) + ".")
    below = [r for r in a["lyapunov"] if not r["above_bound"]]
    if below:
        out.append("- K_n below the bound (no guarantee, since the bound is sufficient, not necessary): " + "; ".join(
            f"K_n = {r['kn']:g}: v decays at {r['measured_rate']:.3g} 1/s" for r in below) + ".")
    return out
