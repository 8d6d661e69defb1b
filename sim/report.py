"""``report.md`` and ``claims.json``: the claims table, the thresholds, every run, the figures.

The report is written from computed results only (claims from :mod:`sim.claims`, sweeps from
:mod:`sim.sensitivity`, the linear analysis from :mod:`sim.analysis`). ``claims.json`` holds
the same numbers without wall-clock times, so two runs of the same reproduce give the same
file; the times are in the report.
"""

from __future__ import annotations

import json
import math
import platform
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .claims import THRESHOLDS, VERDICTS, ClaimResult
from .runset import QUICK_DURATION_S, RunFailure, Runs

if TYPE_CHECKING:
    from .runner import SimResult

__all__ = ["ReportInputs", "claims_json", "plot_scenario", "write_report"]

FIGURES = "figures"


@dataclass
class ReportInputs:
    """Everything a report is written from."""

    runs: Runs
    walls: dict[str, float]
    claims: list[ClaimResult]
    sensitivity: dict[str, Any] | None
    analysis: dict[str, Any] | None
    quick: bool
    scenarios: tuple[str, ...]
    workers: int
    total_wall_s: float
    figures: list[Path] = field(default_factory=list)


def _clean(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _run_json(r: "SimResult | RunFailure") -> dict[str, Any]:
    if isinstance(r, RunFailure):
        return {"error": r.error}
    out = r.to_json()
    for k in ("wall_s", "realtime_factor"):  # wall-clock: in the report, not here (determinism)
        out.pop(k, None)
    return out


def claims_json(inp: ReportInputs) -> dict[str, Any]:
    """The ``claims.json`` object."""
    counts = {v: sum(c.verdict == v for c in inp.claims) for v in VERDICTS}
    paper_runs = {k: _run_json(r) for k, r in inp.runs.items() if not k.startswith(("sensitivity/", "analysis/"))}
    return _clean({
        "quick": inp.quick,
        "robot": "paper",
        "scenarios": list(inp.scenarios),
        "summary": counts,
        "thresholds": [{"name": t.name, "value": t.value, "unit": t.unit, "why": t.why} for t in THRESHOLDS],
        "claims": [c.to_json() for c in inp.claims],
        "runs": paper_runs,
        "sensitivity": inp.sensitivity,
        "analysis": inp.analysis,
    })


# ----------------------------------------------------------------------------- figures
def plot_scenario(results: "dict[str, SimResult]", outdir: Path, name: str) -> list[Path]:
    """Per scenario: task error (and force) against time, all controllers; a top view per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from symbolic.robot import load_robot

    from .plotting import plot_top_view

    spec = load_robot("paper")
    outdir.mkdir(parents=True, exist_ok=True)
    forces = any(np.nanmax(r.force, initial=0.0) > 0 for r in results.values())
    fig, axes = plt.subplots(1, 2 if forces else 1, figsize=(12 if forces else 7, 4), squeeze=False)
    peaks = []
    for ctrl, r in results.items():
        en = 1e3 * np.hypot(*r.e.T)
        peaks.append(float(np.nanmax(en, initial=0.0)))
        axes[0, 0].plot(r.t, en, lw=1.2, label=f"{ctrl} (AIAE {1e3 * r.metrics.aiae_m:.3g} mm)")
        if forces:
            axes[0, 1].plot(r.t, r.force, lw=1.2, label=ctrl)
    positive = [p for p in peaks if p > 0]
    if positive and max(positive) > 100 * min(positive):
        axes[0, 0].set_yscale("log")
        axes[0, 0].set_ylim(bottom=1e-5 * max(positive))
    axes[0, 0].set(xlabel="t [s]", ylabel="task error |e| [mm]", title=f"{name}: task error")
    axes[0, 0].legend(fontsize=7)
    if forces:
        axes[0, 1].set(xlabel="t [s]", ylabel="force on the robot [N]", title="wall / contact force")
        axes[0, 1].legend(fontsize=7)
    fig.tight_layout()
    p1 = outdir / f"{name}-error.png"
    fig.savefig(p1, dpi=100)
    plt.close(fig)
    fig, axes = plt.subplots(1, len(results), figsize=(5 * len(results), 5), squeeze=False)
    for ax, (ctrl, r) in zip(axes[0], results.items()):
        plot_top_view(ax, r, spec)
        ax.set_title(f"{name} / {ctrl}", fontsize=9)
    fig.tight_layout()
    p2 = outdir / f"{name}-top.png"
    fig.savefig(p2, dpi=90)
    plt.close(fig)
    return [p1, p2]


# ----------------------------------------------------------------------------- markdown
def _cell(x: Any) -> str:
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return "–" if not math.isfinite(x) else f"{x:.4g}"
    return str(x).replace("|", "\\|").replace("\n", " ")


def _figures(figs: dict[str, Any]) -> str:
    return "; ".join(f"{k}: {_cell(v)}" for k, v in figs.items())


def _table(head: list[str], rows: list[list[Any]]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return out + [""]


def _img(path: Path, root: Path, alt: str) -> str:
    return f"![{alt}]({path.relative_to(root).as_posix()})"


def _claims_section(inp: ReportInputs) -> list[str]:
    counts = {v: sum(c.verdict == v for c in inp.claims) for v in VERDICTS}
    lines = ["## The claims", "", ", ".join(f"**{n}** {v}" for v, n in counts.items()) + f" (of {len(inp.claims)}).", ""]
    rows = [[f"`{c.id}`", c.section, f"“{c.paper}”", _figures(c.figures), f"**{c.verdict}**", c.reason] for c in inp.claims]
    lines += _table(["claim", "§", "the paper says", "our figures", "verdict", "why"], rows)
    lines += ["### Thresholds", "", "Every comparison word of the table is one of these numbers:", ""]
    lines += _table(["name", "value", "why"], [[f"`{t.name}`", f"{t.value:g} {t.unit}".strip(), t.why] for t in THRESHOLDS])
    lines += ["`same(a, b)`: |a − b| ≤ resolution or max/min ≤ `ABOUT_SAME_RATIO`; `larger(a, b)`: a > b and not same; "
              "`much_larger(a, b)`: a − b > resolution and a ≥ `MUCH_LARGER_RATIO` · b. Task errors use "
              "`ERROR_RESOLUTION_M` as the resolution; forces and travel none.", ""]
    return lines


def _scenario_section(inp: ReportInputs, root: Path, figs: dict[str, list[Path]]) -> list[str]:
    from .scenarios import SCENARIOS

    lines = ["## The scenarios", ""]
    for name in inp.scenarios:
        sc = SCENARIOS[name]
        lines += [f"### `{name}` (Section {sc.section})", "", f"The paper: {sc.paper}.", ""]
        keys = [k for k in inp.runs if k.split("/")[0] == name]
        results = {k: inp.runs[k] for k in keys}
        some = next((r for r in results.values() if not isinstance(r, RunFailure)), None)
        notes = list(some.plausibility) if some is not None else []
        if notes:
            lines += ["**Physically implausible as written; run as written anyway:** " + " ".join(notes), ""]
        if sc.choices:
            lines += ["<details><summary>What the paper leaves open and we chose</summary>", ""]
            lines += _table(["value", "choice"], [[k, v] for k, v in sc.choices.items()])
            lines += ["</details>", ""]
        rows: list[list[Any]] = []
        for k, r in results.items():
            if isinstance(r, RunFailure):
                rows.append([k, "failed: " + r.error] + [None] * 7)
                continue
            m = r.metrics
            rows.append([k, f"{m.duration_s:.4g}", 1e3 * m.aiae_m, 1e3 * m.max_error_m, 1e3 * m.final_error_m, m.max_force_n,
                         m.platform_travel_m, m.arm_displacement_rad, r.stop_reason or ""])
        lines += _table(["run", "simulated [s]", "AIAE [mm]", "max error [mm]", "final error [mm]", "max force [N]",
                         "platform travel [m]", "arm displacement [rad]", "stopped"], rows)
        lines += [_img(p, root, name) for p in figs.get(name, [])] + [""]
    return lines


def _sensitivity_section(s: dict[str, Any], root: Path, figs: list[Path]) -> list[str]:
    lines = ["## Sensitivity: model mass error, platform servo bandwidth and delay", "",
             "The controller's model has every mass scaled (the plant keeps the true ones); the platform servo's bandwidth "
             "and command delay are swept for combined control. μ = rms‖q̈_v − q̈_vc‖ / rms‖q̈_vc‖ measures how far the "
             f"paper's assumption q̈_vc = q̈_v (Eq. 11) is from true; it counts as failed above μ = {s['assumption_tol']:g}, "
             f"tracking as degraded above {s['degraded_ratio']:g}× the stiffest servo's AIAE.", ""]
    rows = []
    for name, rs in s["mass"].items():
        rows += [[name, r["mass_scale"], r.get("aiae_mm"), r.get("aiae_vs_true_model"), r.get("max_error_mm"), r.get("diverged")] for r in rs]
    if rows:
        lines += _table(["scenario/controller", "mass scale", "AIAE [mm]", "AIAE / true model's", "max error [mm]", "diverged"], rows)
    for group, field, unit in (("bandwidth", "servo_hz", "servo bandwidth [Hz]"), ("delay", "delay_steps", "delay [ms]")):
        rows = []
        for name, rs in s[group].items():
            rows += [[name, r[field], r.get("aiae_mm"), r.get("max_error_mm"), r.get("acceleration_mismatch"),
                      r.get("velocity_mismatch"), r.get("diverged")] for r in rs]
        if rows:
            lines += _table(["scenario", unit, "AIAE [mm]", "max error [mm]", "μ (acceleration)", "velocity mismatch", "diverged"], rows)
    for name, rs in s["mass"].items():
        good = [r for r in rs if r.get("aiae_mm") is not None and not r.get("diverged")]
        if good:
            best = min(good, key=lambda r: r["aiae_mm"])
            worst = max(good, key=lambda r: r["aiae_mm"])
            if worst["aiae_mm"] == best["aiae_mm"]:
                lines += [f"- **{name}**: the AIAE ({best['aiae_mm']:.4g} mm) does not change with the model's masses."]
                continue
            lines += [f"- **{name}**: the smallest AIAE is at mass scale {best['mass_scale']:g} ({best['aiae_mm']:.3g} mm), the "
                      f"largest at {worst['mass_scale']:g} ({worst['aiae_mm']:.3g} mm, {_cell(worst.get('aiae_vs_true_model'))}× "
                      "the true model's)."]
    for name, lim in s["limits"].items():
        lines += [f"- **{name}**: q̈_vc = q̈_v first fails (μ > {s['assumption_tol']:g}) at "
                  f"{_cell(lim.get('assumption_first_fails_hz'))} Hz going down from the stiffest servo and at "
                  f"{_cell(lim.get('assumption_first_fails_delay_steps'))} ms of delay; tracking first degrades at "
                  f"{_cell(lim.get('tracking_first_degrades_hz'))} Hz and {_cell(lim.get('tracking_first_degrades_delay_steps'))} ms "
                  "(– : not within the sweep)."]
    return lines + [""] + [_img(p, root, "sensitivity") for p in figs] + [""]


def _analysis_section(a: dict[str, Any], root: Path, figs: list[Path]) -> list[str]:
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
    lines += _table(["run", "controller", "weight", "force [N]", "platform servo [Hz]", "predicted static error [mm]",
                     "discrepancy [%]", "vs whole robot [%]", "rms [%]", "steady measured / predicted at q(0)",
                     "… at q(end)", "one-period floor [%]", "platform moved [mm]", "arm moved [rad]"], rows)
    lines += ["**v(t) against the K_n bound.** After a 0.2 s push on segment 2, the null-space Lyapunov function "
              "v = ½ ė_nᵀ W ė_n decays; Eq. 17 along the measured trajectory bounds it by "
              "v(t₁) exp(−2∫(k_n − b)dt), b the null-space bound at each sample. 'within' means v never passes that envelope "
              "(by more than the rectangle rule's 1 %); the fitted rate is over the first second.", ""]
    rows = [[r["run"], r["kn"], r["servo_hz"], r["sup_null_bound"], r["above_bound"], r["ideal_rate"], r["guaranteed_rate"],
             r["measured_rate"], r["max_v_over_envelope"], r["within_envelope"]] for r in a["lyapunov"]]
    lines += _table(["run", "K_n", "servo [Hz]", "largest bound b", "K_n > bound", "ideal rate 2K_n", "guaranteed rate",
                     "measured rate", "max v / envelope", "within"], rows)
    lines += [f"- {n}" for n in a.get("notes", [])]
    lines += _analysis_findings(a)
    return lines + [""] + [_img(p, root, "analysis") for p in figs] + [""]


def _analysis_findings(a: dict[str, Any]) -> list[str]:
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


def _runs_section(inp: ReportInputs) -> list[str]:
    rows = []
    for k, r in inp.runs.items():
        if isinstance(r, RunFailure):
            rows.append([k, None, inp.walls.get(k), None, None, "failed: " + r.error])
        else:
            rows.append([k, r.metrics.duration_s, inp.walls.get(k), r.realtime_factor, r.backend, r.stop_reason or ""])
    lines = ["## Every run", "", f"{len(inp.runs)} runs on {inp.workers} worker process(es); wall time of the whole "
             f"reproduce {inp.total_wall_s:.1f} s.", ""]
    failures = [r for r in inp.runs.values() if isinstance(r, RunFailure)]
    for f in failures:
        lines += [f"<details><summary>{f.key} failed</summary>", "", "```", f.traceback, "```", "</details>", ""]
    return lines + _table(["run", "simulated [s]", "wall [s]", "realtime factor", "law", "stopped / diverged (with the state)"], rows)


def write_report(inp: ReportInputs, out: Path) -> tuple[Path, Path]:
    """Write ``out/report.md``, ``out/claims.json`` and ``out/figures/*.png``; returns the two files."""
    from .scenarios import SCENARIOS

    out.mkdir(parents=True, exist_ok=True)
    figdir = out / FIGURES
    scen_figs: dict[str, list[Path]] = {}
    for name in inp.scenarios:
        res = {k.split("/", 1)[1]: r for k, r in inp.runs.items()
               if k.split("/")[0] == name and not isinstance(r, RunFailure) and k.count("/") == 1}
        res = {c: res[c] for c in SCENARIOS[name].controllers if c in res}
        if res:
            scen_figs[name] = plot_scenario(res, figdir, name)  # type: ignore[arg-type]
    sens_figs = [p for p in inp.figures if p.name.startswith("sensitivity")]
    an_figs = [p for p in inp.figures if p.name.startswith("analysis")]
    import mujoco

    head = ["# combined-control reproduce: the paper's claims against MuJoCo", ""]
    if inp.quick:
        head += [f"> **QUICK RUN** (`--quick`): every run is capped at {QUICK_DURATION_S:g} s of simulated time and the sweeps "
                 "are thinned. The verdicts below are of these shortened runs, **not** of the paper's scenarios; run "
                 "`combined-control reproduce` without `--quick` for those.", ""]
    head += [f"Robot `paper` (symbolic/robots/paper.toml); scenarios {', '.join(f'`{s}`' for s in inp.scenarios)}; "
             f"Python {platform.python_version()}, MuJoCo {mujoco.__version__}; {len(inp.runs)} runs in "
             f"{inp.total_wall_s:.1f} s on {inp.workers} worker(s). Each scenario runs every controller the paper compares "
             "in it; the extra runs some claims need (`segment-force/fixed`: the same force with the platform held; "
             "`wall/combined/selection`: Eq. 21's weight) are named in those claims. Verdicts are computed from the runs; "
             "`claims.json` holds the same numbers.", ""]
    body = head + _claims_section(inp) + _scenario_section(inp, out, scen_figs)
    if inp.sensitivity is not None:
        body += _sensitivity_section(inp.sensitivity, out, sens_figs)
    if inp.analysis is not None:
        body += _analysis_section(inp.analysis, out, an_figs)
    body += _runs_section(inp)
    report = out / "report.md"
    report.write_text("\n".join(body) + "\n", encoding="utf-8")
    cj = out / "claims.json"
    cj.write_text(json.dumps(claims_json(inp), indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    return report, cj
