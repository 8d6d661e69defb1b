"""How tracking degrades with model error and with the platform servo (issue item 7).

**Mass error.** The controller's model has every mass and inertia scaled by 0.8 … 1.2 (the
plant keeps the true ones): the AIAE of each controller against the scale.

**The platform servo.** The combined controller's derivation (Eq. 11) assumes the platform
follows its acceleration command exactly, q̈_vc = q̈_v. We sweep the servo's bandwidth and its
command delay and measure, beside the AIAE, how far that assumption is from true:

.. math:: \\mu = \\frac{\\|\\ddot q_{v,xy} - \\ddot q_{vc,xy}\\|_{rms}}{\\|\\ddot q_{vc,xy}\\|_{rms}}

over the run (platform translation; accelerations by central differences of the recorded
velocities and commands). The assumption "stops being true" where μ exceeds ASSUMPTION_TOL;
tracking "has degraded" where the AIAE exceeds DEGRADED_RATIO times the stiffest servo's.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .plotting import Figure, save_figure
from .runset import RunFailure, RunSpec, Runs, finite

if TYPE_CHECKING:
    from .runner import SimResult

__all__ = [
    "ASSUMPTION_TOL", "DEGRADED_RATIO", "MASS_SCALES", "SERVO_BANDWIDTHS_HZ", "SERVO_DELAYS_STEPS",
    "acceleration_mismatch", "plot_sensitivity", "summarise", "tasks", "velocity_mismatch",
]

MASS_SCALES = (0.8, 0.9, 1.0, 1.1, 1.2)
#: (scenario, controllers): Section 4's slow circle with all three, Section 5's small circle fixed and mobile.
MASS_CASES = (("slow-circle", ("velocity", "torque", "combined")), ("small-circle", ("fixed", "combined")))
SERVO_BANDWIDTHS_HZ = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0)
#: Command delays in control periods (ms at 1 kHz), at the scenario's own servo bandwidth.
SERVO_DELAYS_STEPS = (0, 1, 2, 5, 10, 20, 50)
#: Section 4's slow circle (the platform runs at up to 6 m/s) and Section 5's large circle (0.06 m/s).
SERVO_SCENARIOS = ("slow-circle", "large-circle")
#: q̈_vc = q̈_v "holds" while the relative mismatch μ is below this: beyond it the unmodelled
#: interaction H_tv (q̈_v − q̈_vc) is more than a tenth of the platform term the controller compensates.
ASSUMPTION_TOL = 0.1
#: Tracking "has degraded" when the AIAE is this many times the stiffest servo's (or the true model's).
DEGRADED_RATIO = 2.0


def tasks(quick: bool = False) -> list[RunSpec]:
    """The sweep's runs (quick: the ends and the middle of each sweep, shortened)."""
    scales = (0.8, 1.0, 1.2) if quick else MASS_SCALES
    bands = (1.0, 10.0, 100.0) if quick else SERVO_BANDWIDTHS_HZ
    delays = (0, 5, 20) if quick else SERVO_DELAYS_STEPS
    out = []
    for scenario, controllers in MASS_CASES:
        for c in controllers:
            for s in scales:
                out.append(RunSpec.make(f"sensitivity/mass/{scenario}/{c}/{s:g}", scenario, c, cost=2.0, mass_scale=s))
    for scenario in SERVO_SCENARIOS:
        for bw in bands:
            out.append(RunSpec.make(f"sensitivity/bandwidth/{scenario}/{bw:g}Hz", scenario, "combined", cost=1.5,
                                    servo_bandwidth_hz=bw))
        for d in delays:
            out.append(RunSpec.make(f"sensitivity/delay/{scenario}/{d}", scenario, "combined", cost=1.5, servo_delay_steps=d))
    return [s.quick() if quick else s for s in out]


def _accelerations(result: "SimResult") -> tuple[np.ndarray, np.ndarray]:
    t = result.t
    return np.gradient(result.dq[:, :2], t, axis=0), np.gradient(result.platform_command[:, :2], t, axis=0)


def acceleration_mismatch(result: "SimResult") -> float:
    """μ of the module docstring: relative RMS of q̈_v − q̈_vc over the platform's translation."""
    a, ac = _accelerations(result)
    ok = np.isfinite(a).all(axis=1) & np.isfinite(ac).all(axis=1)
    den = float(np.mean(np.sum(ac[ok] ** 2, axis=1)))
    return math.nan if den == 0 or not ok.any() else float(np.sqrt(np.mean(np.sum((a[ok] - ac[ok]) ** 2, axis=1)) / den))


def velocity_mismatch(result: "SimResult") -> float:
    """The same for velocities: relative RMS of q̇_v − q̇_vc."""
    v, vc = result.dq[:, :2], result.platform_command[:, :2]
    ok = np.isfinite(v).all(axis=1) & np.isfinite(vc).all(axis=1)
    den = float(np.mean(np.sum(vc[ok] ** 2, axis=1)))
    return math.nan if den == 0 or not ok.any() else float(np.sqrt(np.mean(np.sum((v[ok] - vc[ok]) ** 2, axis=1)) / den))


def _row(key: str, r: "SimResult | RunFailure") -> dict[str, Any]:
    if isinstance(r, RunFailure):
        return {"run": key, "error": r.error}
    m = r.metrics
    row = {"run": key, "aiae_mm": finite(1e3 * m.aiae_m), "max_error_mm": finite(1e3 * m.max_error_m),
           "diverged": r.diverged, "stopped_at_s": finite(m.duration_s) if r.stop_reason else None}
    if r.controller == "combined" and key.startswith(("sensitivity/bandwidth", "sensitivity/delay")):
        row["acceleration_mismatch"] = finite(acceleration_mismatch(r)) if not r.diverged else None
        row["velocity_mismatch"] = finite(velocity_mismatch(r)) if not r.diverged else None
    return row


def _first(rows: list[dict[str, Any]], test: Any) -> Any:
    return next((r for r in rows if test(r)), None)


def _bad(row: dict[str, Any], field: str, limit: float) -> bool:
    v = row.get(field)
    return bool(row.get("diverged") or row.get("stopped_at_s") is not None or v is None or v > limit)


def summarise(runs: Runs) -> dict[str, Any]:
    """The sweeps' numbers and, per servo scenario, where the assumption and the tracking give way."""
    out: dict[str, Any] = {"mass": {}, "bandwidth": {}, "delay": {}, "limits": {},
                           "assumption_tol": ASSUMPTION_TOL, "degraded_ratio": DEGRADED_RATIO}
    for key in sorted(runs):
        parts = key.split("/")
        if parts[0] != "sensitivity":
            continue
        row = _row(key, runs[key])
        if parts[1] == "mass":
            row["mass_scale"] = float(parts[4])
            out["mass"].setdefault(f"{parts[2]}/{parts[3]}", []).append(row)
        elif parts[1] == "bandwidth":
            row["servo_hz"] = float(parts[3].removesuffix("Hz"))
            out["bandwidth"].setdefault(parts[2], []).append(row)
        else:
            row["delay_steps"] = int(parts[3])
            out["delay"].setdefault(parts[2], []).append(row)
    for group, field in (("mass", "mass_scale"), ("bandwidth", "servo_hz"), ("delay", "delay_steps")):
        for rows in out[group].values():
            rows.sort(key=lambda r: r[field])
    for rows in out["mass"].values():
        true = next((r.get("aiae_mm") for r in rows if r["mass_scale"] == 1.0), None)
        for r in rows:
            r["aiae_vs_true_model"] = finite(r["aiae_mm"] / true) if true and r.get("aiae_mm") is not None else None
    for scenario in out["bandwidth"]:
        bw = sorted(out["bandwidth"][scenario], key=lambda r: -r["servo_hz"])  # stiffest first
        dl = out["delay"].get(scenario, [])
        base_bw = bw[0].get("aiae_mm") if bw else None
        base_dl = dl[0].get("aiae_mm") if dl else None
        lim = {}
        if base_bw:
            a = _first(bw, lambda r: _bad(r, "acceleration_mismatch", ASSUMPTION_TOL))
            d = _first(bw, lambda r: _bad(r, "aiae_mm", DEGRADED_RATIO * base_bw))
            lim["assumption_first_fails_hz"] = a["servo_hz"] if a else None
            lim["tracking_first_degrades_hz"] = d["servo_hz"] if d else None
        if base_dl:
            a = _first(dl, lambda r: _bad(r, "acceleration_mismatch", ASSUMPTION_TOL))
            d = _first(dl, lambda r: _bad(r, "aiae_mm", DEGRADED_RATIO * base_dl))
            lim["assumption_first_fails_delay_steps"] = a["delay_steps"] if a else None
            lim["tracking_first_degrades_delay_steps"] = d["delay_steps"] if d else None
        out["limits"][scenario] = lim
    return out


def plot_sensitivity(summary: dict[str, Any], outdir: Path) -> list[Figure]:
    """Figures with captions: AIAE against mass scale; AIAE and μ against servo bandwidth and delay."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figures = []
    if summary["mass"]:
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for name, rows in summary["mass"].items():
            good = [r for r in rows if r.get("aiae_mm") is not None and not r.get("diverged")]
            ax.semilogy([r["mass_scale"] for r in good], [r["aiae_mm"] for r in good], "o-", label=name)
        ax.set(xlabel="controller's mass / true mass", ylabel="AIAE [mm]", title="Tracking against model mass error")
        ax.legend(fontsize=7)
        fig.tight_layout()
        dropped = sorted({name for name, rows in summary["mass"].items() for r in rows
                          if r.get("diverged") or r.get("aiae_mm") is None})
        figures.append(Figure(save_figure(fig, outdir / "sensitivity-mass.png"),
                              "AIAE of each scenario/controller against the controller model's mass scale (every mass and "
                              "inertia of its model times the scale; the plant keeps the true ones), log scale"
                              + (f"; runs that diverged or failed are left out ({', '.join(dropped)})" if dropped else "")
                              + "."))
    if summary["bandwidth"] or summary["delay"]:
        fig, axes = plt.subplots(2, 2, figsize=(11, 7))
        for col, (group, field, label) in enumerate((("bandwidth", "servo_hz", "platform servo bandwidth [Hz]"),
                                                     ("delay", "delay_steps", "platform command delay [ms]"))):
            for name, rows in summary[group].items():
                good = [r for r in rows if not r.get("diverged") and r.get("aiae_mm") is not None]
                xs = [max(r[field], 0.5) if group == "delay" else r[field] for r in good]
                axes[0, col].loglog(xs, [r["aiae_mm"] for r in good], "o-", label=name)
                mu = [(x, r["acceleration_mismatch"]) for x, r in zip(xs, good) if r.get("acceleration_mismatch") is not None]
                if mu:
                    axes[1, col].loglog(*zip(*mu), "o-", label=name)
                for r in rows:
                    if r.get("diverged"):
                        axes[0, col].axvline(max(r[field], 0.5), color="r", alpha=0.3, lw=4)
            axes[1, col].axhline(ASSUMPTION_TOL, color="k", ls="--", lw=1, label=f"μ = {ASSUMPTION_TOL:g}")
            axes[0, col].set(xlabel=label, ylabel="AIAE [mm]", title="combined control (red band: diverged)")
            axes[1, col].set(xlabel=label + (" (0 drawn at 0.5)" if group == "delay" else ""),
                             ylabel="μ: rms |q̈_v - q̈_vc| / rms |q̈_vc|")
            for ax in axes[:, col]:
                if ax.get_legend_handles_labels()[0]:
                    ax.legend(fontsize=7)
        fig.tight_layout()
        diverged = [f"{name} at {r[field]:g} {unit}" for group, field, unit in (("bandwidth", "servo_hz", "Hz"),
                                                                           ("delay", "delay_steps", "ms"))
                    for name, rows in summary[group].items() for r in rows if r.get("diverged")]
        figures.append(Figure(save_figure(fig, outdir / "sensitivity-servo.png"),
                              "Combined control against the platform servo: AIAE (top) and the mismatch μ of q̈_vc = q̈_v "
                              f"(bottom, dashed: the limit μ = {ASSUMPTION_TOL:g}) against the servo's bandwidth (left) and "
                              "its command delay (right, 0 ms drawn at 0.5), log–log"
                              + (f"; red bands mark runs that diverged ({', '.join(diverged)})" if diverged else "")
                              + "."))
    return figures
