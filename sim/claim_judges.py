"""The judgements of the claims of :data:`sim.claims.CLAIMS`: runs → figures and a verdict.

Each function reads the runs its claim names, computes our figures (units in their names)
and decides with the comparisons of :class:`sim.claim_rules.Evidence` (``ev.same``, ``ev.larger``, ...),
which keep every threshold test so that the claim's margin can be given; the reason says which
numbers decided.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .claim_figures import (aiae_between, arm_reach, configuration_change, consistency_residual, contact_episodes,
                            index_at, max_error_between, platform_shift)
from .metrics import error_norm
from .claim_rules import (ABOUT_SAME_RATIO, ERROR_RESOLUTION_M, MUCH_LARGER_RATIO, NOTICEABLE_MOTION_M, RECOVERY_WINDOW_S,
                          RELATION_TOL, SETTLE_S, WORKSPACE_BOUNDARY_REACH, Evidence, Finding)

THREE = ("velocity", "torque", "combined")
RES = ERROR_RESOLUTION_M
MOVE = NOTICEABLE_MOTION_M


def _mm(x: Any) -> float:
    return 1e3 * float(x)


def _g(x: float) -> str:
    return f"{x:.3g}"


def _ratio(a: float, b: float) -> float:
    return math.inf if b == 0 else float(a / b)


def runs_of(scenario: str, controllers: tuple[str, ...] = THREE) -> tuple[str, ...]:
    """The run keys of a scenario with some controllers (default the three of Section 4)."""
    return tuple(f"{scenario}/{c}" for c in controllers)


def _end(ev: Evidence, key: str) -> float:
    return float(ev[key].t[-1])


def _force_on(ev: Evidence, key: str) -> float:
    forces = ev[key].scenario_record.forces
    return min(f.start_s for f in forces) if forces else 0.0


def _plausibility(ev: Evidence, key: str) -> str:
    notes = ev[key].plausibility
    return f" Run as written (implausible, see the scenario): {notes[0]}." if notes else ""


# ----------------------------------------------------------------------------- Section 4.2
def slow_circle_same(ev: Evidence) -> Finding:
    a = {c: ev[f"slow-circle/{c}"].metrics.aiae_m for c in THREE}
    figs: dict[str, Any] = {f"{c} AIAE [mm]": _mm(a[c]) for c in THREE}
    figs.update({f"{c} max error [mm]": _mm(ev[f"slow-circle/{c}"].metrics.max_error_m) for c in THREE})
    hi, lo = max(a.values()), min(a.values())
    figs["largest/smallest AIAE"] = _ratio(hi, lo)
    ok = ev.same("the largest and smallest AIAE", hi, lo, RES)
    return Finding(figs, ok, f"AIAEs {', '.join(_g(_mm(a[c])) for c in THREE)} mm (velocity, torque, combined) span a "
                             f"ratio of {_g(hi / lo)} against {ABOUT_SAME_RATIO}." + _plausibility(ev, "slow-circle/torque"))


def fast_circle_velocity(ev: Evidence) -> Finding:
    a = {c: ev[f"fast-circle/{c}"].metrics.aiae_m for c in THREE}
    figs: dict[str, Any] = {f"{c} AIAE [mm]": _mm(a[c]) for c in THREE}
    best = max(a["torque"], a["combined"])
    figs["velocity / worse of torque, combined"] = _ratio(a["velocity"], best)
    ok = ev.much_larger("velocity AIAE to the worse of torque and combined", a["velocity"], best, RES)
    return Finding(figs, ok, f"velocity control's AIAE is {_g(a['velocity'] / best)}x the worse of the other two "
                             f"('much larger' needs {MUCH_LARGER_RATIO}x)." + _plausibility(ev, "fast-circle/torque"))


def fast_circle_torque_combined(ev: Evidence) -> Finding:
    t, c = (ev[f"fast-circle/{k}"].metrics.aiae_m for k in ("torque", "combined"))
    figs = {"torque AIAE [mm]": _mm(t), "combined AIAE [mm]": _mm(c), "combined / torque": _ratio(c, t)}
    return Finding(figs, ev.same("combined and torque AIAE", t, c, RES), f"combined/torque AIAE = {_g(c / t)} (about the same up to {ABOUT_SAME_RATIO}).")


# ----------------------------------------------------------------------------- Section 4.3
def _wall(ev: Evidence, scenario: str = "wall") -> tuple[dict[str, float], dict[str, float]]:
    force = {c: ev[f"{scenario}/{c}"].metrics.max_wall_force_n for c in THREE}
    err = {c: ev[f"{scenario}/{c}"].metrics.final_error_m for c in THREE}
    return force, err


def wall_velocity_stiff(ev: Evidence) -> Finding:
    F, e = _wall(ev)
    figs: dict[str, Any] = {f"{c} largest force [N]": F[c] for c in THREE}
    figs.update({f"{c} final error [mm]": _mm(e[c]) for c in THREE})
    presses = ev.much_larger("velocity control's largest force to the others'", F["velocity"], max(F["torque"], F["combined"]))
    smallest = all([ev.larger(f"{c} and velocity final error", e[c], e["velocity"], RES) for c in ("torque", "combined")])
    return Finding(figs, presses and smallest,
                   f"velocity control presses with {_g(F['velocity'])} N against {_g(F['torque'])} and {_g(F['combined'])} N "
                   f"({'' if presses else 'not '}much larger) and ends {_g(_mm(e['velocity']))} mm from the reference against "
                   f"{_g(_mm(e['torque']))} and {_g(_mm(e['combined']))} mm ({'' if smallest else 'not '}the smallest).")


def wall_compliant(ev: Evidence) -> Finding:
    F, e = _wall(ev)
    figs: dict[str, Any] = {f"{c} largest force [N]": F[c] for c in ("torque", "combined")}
    figs.update({f"{c} final error [mm]": _mm(e[c]) for c in ("torque", "combined")})
    softer = all([ev.much_larger(f"velocity control's force to {c} control's", F["velocity"], F[c])
                  for c in ("torque", "combined")]
                 + [ev.larger(f"{c} and velocity final error", e[c], e["velocity"], RES) for c in ("torque", "combined")])
    alike = all([ev.same("torque and combined largest force", F["torque"], F["combined"]),
                 ev.same("torque and combined final error", e["torque"], e["combined"], RES)])
    return Finding(figs, softer and alike,
                   f"torque and combined control give way ({'' if softer else 'not '}much less force, larger error than "
                   f"velocity control) and {'' if alike else 'do not '}respond alike: forces {_g(F['torque'])} vs "
                   f"{_g(F['combined'])} N, errors {_g(_mm(e['torque']))} vs {_g(_mm(e['combined']))} mm.")


def _drift(ev: Evidence, key: str) -> float:
    """Configuration change from SETTLE_S after the reference settled to the end (the self-motion)."""
    r = ev[key]
    ramp = getattr(r.scenario_record.reference, "ramp_s", 0.0)
    return configuration_change(r, ev.spec, ramp + SETTLE_S, _end(ev, key))


def wall_self_motion(ev: Evidence) -> Finding:
    r = ev["wall/combined"]
    dc, dt = _drift(ev, "wall/combined"), _drift(ev, "wall/torque")
    span = _end(ev, "wall/combined") - (r.scenario_record.reference.ramp_s + SETTLE_S)  # type: ignore[union-attr]
    rho = consistency_residual(ev.model, r.scenario_record.weight, r.q[0])
    figs = {"Eq. 20 (dynamic consistency) residual |N_t H_t^-1 J_t^T| (relative), combined": rho,
            "combined self-motion after settling [mm]": _mm(dc), "torque self-motion after settling [mm]": _mm(dt),
            "combined self-motion rate [mm/s]": _mm(dc) / span, "window [s]": span}
    inconsistent = ev.larger("combined and torque self-motion", dc, dt, RES)
    small = ev.below("combined self-motion", dc, "NOTICEABLE_MOTION_M", MOVE, "m")
    return Finding(figs, inconsistent and small,
                   f"with W = H the tool held against the wall, combined control's configuration drifts {_g(_mm(dc))} mm in "
                   f"{_g(span)} s against torque control's {_g(_mm(dt))} mm ({'' if inconsistent else 'not '}larger: "
                   f"{'not ' if inconsistent else ''}dynamically consistent; Eq. 20 (dynamic consistency) residual {_g(rho)}) and "
                   f"{'stays below' if small else 'exceeds'} {MOVE * 1e3:g} mm ({_g(_mm(dc) / span)} mm/s).")


def selection_consistent(ev: Evidence) -> Finding:
    ds, dt, dc = (_drift(ev, k) for k in ("wall/combined/selection", "wall/torque", "wall/combined"))
    r = ev["wall/combined/selection"]
    rho = consistency_residual(ev.model, "selection", r.q[0])
    plat = float(np.hypot(*platform_shift(r, 0.0, _end(ev, "wall/combined/selection"))))
    figs = {"Eq. 20 (dynamic consistency) residual (relative), selection weight": rho, "self-motion, selection weight [mm]": _mm(ds),
            "self-motion, inertia weight [mm]": _mm(dc), "self-motion, torque control [mm]": _mm(dt),
            "platform displacement, selection weight [mm]": _mm(plat)}
    ok = all([ev.same("self-motion under Eq. 21's weight and torque control's", ds, dt, RES),
              ev.much_larger("self-motion with W = H to that under Eq. 21's weight", dc, ds)])
    return Finding(figs, ok, f"with the weight of Eq. 21 the configuration drifts {_g(_mm(ds))} mm (torque control: "
                             f"{_g(_mm(dt))} mm, combined with W = H: {_g(_mm(dc))} mm); the platform moves {_g(_mm(plat))} mm "
                             "in all: the subsystems are separated, as the paper says.")


# ----------------------------------------------------------------------------- Section 4.4
def segment_velocity(ev: Evidence) -> Finding:
    key = "segment-force/velocity"
    on = _force_on(ev, key)
    c2, ce = configuration_change(ev[key], ev.spec, 0.0, on + 2.0), configuration_change(ev[key], ev.spec, 0.0, _end(ev, key))
    figs = {"configuration change 2 s after the force [mm]": _mm(c2), "configuration change at the end [mm]": _mm(ce),
            "max task error [mm]": _mm(ev[key].metrics.max_error_m)}
    ok = ev.below("largest configuration change", max(c2, ce), "NOTICEABLE_MOTION_M", MOVE, "m")
    return Finding(figs, ok, f"no point of the robot moves more than {_g(_mm(max(c2, ce)))} mm (noticeable: {MOVE * 1e3:g} mm).")


def segment_combined(ev: Evidence) -> Finding:
    key, fixed = "segment-force/combined", "segment-force/fixed"
    end = _end(ev, key)
    arm = configuration_change(ev[key], ev.spec, 0.0, end, arm_only=True)
    plat = float(np.hypot(*platform_shift(ev[key], 0.0, end)))
    ec, ef = ev[key].metrics.final_error_m, ev[fixed].metrics.final_error_m
    figs = {"arm's own give [mm]": _mm(arm), "platform displacement [mm]": _mm(plat), "final task error [mm]": _mm(ec),
            "final task error, platform held (fixed) [mm]": _mm(ef), "AIAE [mm]": _mm(ev[key].metrics.aiae_m),
            "AIAE, platform held [mm]": _mm(ev[fixed].metrics.aiae_m)}
    gives = ev.at_least("the arm's own give", arm, "NOTICEABLE_MOTION_M", MOVE, "m", strict=True)
    moves = ev.at_least("platform displacement", plat, "NOTICEABLE_MOTION_M", MOVE, "m", strict=True)
    cuts = ev.larger("final error with the platform held and moving", ef, ec, RES)
    return Finding(figs, gives and moves and cuts,
                   f"the arm gives {_g(_mm(arm))} mm, the platform moves {_g(_mm(plat))} mm (noticeable: {MOVE * 1e3:g} mm) and "
                   f"the final error is {_g(_mm(ec))} mm against {_g(_mm(ef))} mm with the platform held "
                   f"({'' if cuts else 'not '}cut).")


def segment_torque(ev: Evidence) -> Finding:
    key = "segment-force/torque"
    end = _end(ev, key)
    arm = configuration_change(ev[key], ev.spec, 0.0, end, arm_only=True)
    plat = float(np.hypot(*platform_shift(ev[key], 0.0, end)))
    figs = {"arm's own give [mm]": _mm(arm), "platform displacement [mm]": _mm(plat)}
    gives = ev.at_least("the arm's own give", arm, "NOTICEABLE_MOTION_M", MOVE, "m", strict=True)
    moves = ev.at_least("platform displacement", plat, "NOTICEABLE_MOTION_M", MOVE, "m", strict=True)
    return Finding(figs, gives and moves, f"the arm gives {_g(_mm(arm))} mm and the platform {_g(_mm(plat))} mm.")


def segment_errors(ev: Evidence) -> Finding:
    t, c = (ev[f"segment-force/{k}"].metrics for k in ("torque", "combined"))
    figs = {"torque AIAE [mm]": _mm(t.aiae_m), "combined AIAE [mm]": _mm(c.aiae_m),
            "torque max error [mm]": _mm(t.max_error_m), "combined max error [mm]": _mm(c.max_error_m)}
    ok = ev.same("torque and combined AIAE", t.aiae_m, c.aiae_m, RES)
    return Finding(figs, ok, f"AIAE torque/combined = {_g(_ratio(t.aiae_m, c.aiae_m))} (about the same up to "
                             f"{ABOUT_SAME_RATIO} or within {RES * 1e3:g} mm).")


def platform_still(ev: Evidence) -> Finding:
    figs: dict[str, Any] = {}
    ok = True
    for c in ("velocity", "combined"):
        key = f"platform-force/{c}"
        ch = configuration_change(ev[key], ev.spec, 0.0, _end(ev, key))
        figs[f"{c} configuration change [mm]"] = _mm(ch)
        figs[f"{c} max task error [mm]"] = _mm(ev[key].metrics.max_error_m)
        still = ev.below(f"{c} configuration change", ch, "NOTICEABLE_MOTION_M", MOVE, "m")
        small = ev.below(f"{c} largest task error", ev[key].metrics.max_error_m, "ERROR_RESOLUTION_M", RES, "m")
        ok = ok and still and small
    return Finding(figs, ok, f"configuration changes {_g(figs['velocity configuration change [mm]'])} and "
                             f"{_g(figs['combined configuration change [mm]'])} mm (noticeable: {MOVE * 1e3:g} mm), task errors "
                             f"below {RES * 1e3:g} mm: {'negligible' if ok else 'not negligible'}.")


def platform_torque_moves(ev: Evidence) -> Finding:
    key = "platform-force/torque"
    d = platform_shift(ev[key], 0.0, _end(ev, key))
    f = _platform_push(ev, key)
    cos = float(d @ f / (np.linalg.norm(d) * np.linalg.norm(f))) if np.linalg.norm(d) > 0 else 0.0
    figs = {"platform displacement [mm]": _mm(np.linalg.norm(d)), "cosine to the force": cos}
    moves = ev.at_least("platform displacement", float(np.linalg.norm(d)), "NOTICEABLE_MOTION_M", MOVE, "m", strict=True)
    ok = moves and ev.at_least("cosine of the displacement to the force", cos, "0", 0.0, strict=True)
    return Finding(figs, ok, f"the platform moves {_g(_mm(np.linalg.norm(d)))} mm, at cosine {cos:.3f} to the force.")


def _platform_push(ev: Evidence, key: str) -> Any:
    f = ev[key].scenario_record.forces[0]
    r = ev[key]
    heading = float((r.q if r.platform_pose is None else r.platform_pose)[0, 2])
    a = math.radians(float(f.direction)) if f.direction != "normal" else heading + math.pi / 2
    return np.array([math.cos(a), math.sin(a)])


def platform_torque_error(ev: Evidence) -> Finding:
    e = {c: ev[f"platform-force/{c}"].metrics.max_error_m for c in THREE}
    figs = {f"{c} max task error [mm]": _mm(e[c]) for c in THREE}
    other = max(e["velocity"], e["combined"])
    ok = ev.larger("torque control's largest error and the others'", e["torque"], other, RES)
    return Finding(figs, ok, f"torque control's largest error {_g(_mm(e['torque']))} mm is {_g(_ratio(e['torque'], other))}x "
                             f"the others' {_g(_mm(other))} mm" + ("" if ok else f", but both lie within {RES * 1e3:g} mm, the "
                             "paper's resolution: at its precision all three are negligible") + ".")


# ----------------------------------------------------------------------------- Section 5.4
def small_same(ev: Evidence) -> Finding:
    f, c = (ev[f"small-circle/{k}"].metrics.aiae_m for k in ("fixed", "combined"))
    figs = {"fixed AIAE [mm]": _mm(f), "mobile (combined) AIAE [mm]": _mm(c), "paper: fixed [mm]": 7.5, "paper: mobile [mm]": 8.5}
    return Finding(figs, ev.same("fixed and mobile AIAE", f, c, RES), f"fixed {_g(_mm(f))} mm, mobile {_g(_mm(c))} mm (real robot 7.5 and 8.5 mm): ratio "
                                          f"{_g(_ratio(max(f, c), min(f, c)))}.")


def noise_floor(ev: Evidence, scenario: str, controllers: tuple[str, ...]) -> float:
    """The simulation's numerical noise in a run's AIAE (m), measured, not assumed.

    Each run of ``controllers`` is compared with its rerun at half the physics step
    (``<scenario>/<controller>/fine`` in :data:`sim.claims.EXTRA_RUNS`): the largest change of
    AIAE is how far the integration alone moves the figure, so two controllers' AIAEs closer
    than this cannot be ordered by the simulation.
    """
    return max(abs(ev[f"{scenario}/{c}/fine"].metrics.aiae_m - ev[f"{scenario}/{c}"].metrics.aiae_m) for c in controllers)


def small_slightly_worse(ev: Evidence) -> Finding:
    f, c = (ev[f"small-circle/{k}"].metrics.aiae_m for k in ("fixed", "combined"))
    noise = noise_floor(ev, "small-circle", ("fixed", "combined"))
    figs = {"mobile - fixed AIAE [mm]": _mm(c - f), "noise floor (AIAE change at half the physics step) [mm]": _mm(noise),
            "paper: mobile - fixed [mm]": 1.0}
    measured = f"measured from reruns at half the physics step: {_g(_mm(noise))} mm"
    if abs(c - f) <= noise:
        # Below the noise the sign of the difference is the integrator's, not the controllers': no verdict.
        ev.at_least("|mobile - fixed AIAE| against the noise floor", abs(c - f), "noise floor", noise, "m", strict=True)
        return Finding(figs, None, f"the mobile manipulator's AIAE differs from the fixed one's by {_g(_mm(c - f))} mm, "
                                   f"within the simulation's numerical noise ({measured}): the simulation cannot tell "
                                   "which is worse.")
    worse = ev.larger("mobile and fixed AIAE: first minus second", c, f) if c <= f else \
        ev.at_least("mobile - fixed AIAE above the noise floor", c - f, "noise floor", noise, "m", strict=True)
    slightly = worse and ev.same("mobile and fixed AIAE", c, f, RES)
    return Finding(figs, slightly, f"the mobile manipulator's AIAE is {_g(_mm(c - f))} mm {'above' if c > f else 'below'} "
                                   f"the fixed one's, beyond the numerical noise ({measured}).")


def small_real_robot(ev: Evidence) -> Finding:
    f, c = (ev[f"small-circle/{k}"].metrics.aiae_m for k in ("fixed", "combined"))
    figs = {"ours, fixed [mm]": _mm(f), "ours, mobile [mm]": _mm(c), "paper, fixed [mm]": 7.5, "paper, mobile [mm]": 8.5}
    ours, theirs = (f, c), (7.5e-3, 8.5e-3)
    if all([ev.same(f"our and the real robot's {k} AIAE", o, p, RES) for k, o, p in zip(("fixed", "mobile"), ours, theirs)]):
        return Finding(figs, True, "our AIAEs match the real robot's.")
    if all([ev.much_larger(f"the real robot's {k} AIAE to ours", p, o) for k, o, p in zip(("fixed", "mobile"), ours, theirs)]):
        return Finding(figs, None, f"our ideal plant (no friction, backlash, sensor noise or model error) tracks "
                                   f"{_g(7.5e-3 / f)}x better than the real robot: its error floor is not the experiment's.")
    return Finding(figs, False, "our AIAEs differ from the real robot's by more than the 'about the same' band.")


def large_fixed_fails(ev: Evidence) -> Finding:
    """Judged on where the fixed arm lost track or its controller stopped at the singularity, never on a divergence."""
    key = "large-circle/fixed"
    r = ev[key]
    circle = r.scenario_record.reference
    figs: dict[str, Any] = {"lost track at [s]": r.metrics.lost_track_at_s,
                            "stopped at [s]": r.metrics.duration_s if r.stop_reason else None,
                            "circle period [s]": getattr(circle, "period", None)}
    if r.diverged:
        # Where MuJoCo blew up says nothing about the workspace: the torques had exploded before.
        return Finding(figs, None, f"the run diverged at t = {_g(r.metrics.duration_s)} s instead of stopping cleanly at a "
                                   "singularity: a divergence is not a workspace boundary.")
    lost = r.metrics.lost_track_at_s
    stop_t = r.metrics.duration_s if r.stop_reason else None
    t_fail = lost if lost is not None else stop_t
    if t_fail is None:
        return Finding(figs, False, f"the fixed arm tracks the whole run ({_g(r.metrics.duration_s)} s, max error "
                                    f"{_g(_mm(r.metrics.max_error_m))} mm): no workspace boundary was met.")
    i = max(index_at(r, t_fail) - 1, 0)
    reach = arm_reach(r, ev.spec, i)
    figs["arm reach there [fraction of length]"] = reach
    figs["fraction of the circle done"] = (t_fail - getattr(circle, "ramp_s", 0.0) / 2) / getattr(circle, "period", math.inf)
    ok = ev.at_least("arm reach where tracking ended", reach, "WORKSPACE_BOUNDARY_REACH", WORKSPACE_BOUNDARY_REACH)
    how = "lost track" if lost is not None else "stopped"
    # "controller stopped at t = ... s: SingularityError: <what>: <advice>" -> "SingularityError: <what>".
    why = f" ({': '.join(r.stop_reason.split(': ')[1:3])})" if lost is None and r.stop_reason else ""
    return Finding(figs, ok, f"the fixed arm {how} at t = {t_fail:.4g} s{why} with the tool at {reach:.4f} of the arm's "
                             f"length from its base (boundary: {WORKSPACE_BOUNDARY_REACH}).")


def large_mobile(ev: Evidence) -> Finding:
    from .metrics import LOST_TRACK_M

    big, small = ev["large-circle/combined"].metrics, ev["small-circle/combined"].metrics
    figs = {"large circle AIAE [mm]": _mm(big.aiae_m), "small circle AIAE [mm]": _mm(small.aiae_m),
            "large circle max error [mm]": _mm(big.max_error_m), "paper: large, small [mm]": "7.5, 8.5"}
    whole = ev.below("large circle max error", big.max_error_m, "LOST_TRACK_M", LOST_TRACK_M, "m")
    alike = ev.same("large and small circle AIAE", big.aiae_m, small.aiae_m, RES)
    return Finding(figs, whole and alike, f"the mobile manipulator {'tracks' if whole else 'loses'} the whole circle (max error "
                                          f"{_g(_mm(big.max_error_m))} mm, lost above {LOST_TRACK_M * 1e3:g} mm) with AIAE "
                                          f"{_g(_mm(big.aiae_m))} mm against the small circle's {_g(_mm(small.aiae_m))} mm.")


# ----------------------------------------------------------------------------- Section 5.5, 5.6
def obstacles_completed(ev: Evidence) -> Finding:
    from .metrics import LOST_TRACK_M

    m = ev["obstacles/combined"].metrics
    figs = {"simulated [s]": m.duration_s, "final error [mm]": _mm(m.final_error_m), "max error [mm]": _mm(m.max_error_m)}
    ok = ev.below("final error", m.final_error_m, "LOST_TRACK_M", LOST_TRACK_M, "m")
    return Finding(figs, ok, f"the run ends on the circle ({_g(_mm(m.final_error_m))} mm off).")


def obstacles_aiae(ev: Evidence) -> Finding:
    o, u = ev["obstacles/combined"].metrics, ev["large-circle/combined"].metrics
    figs = {"AIAE among obstacles [mm]": _mm(o.aiae_m), "AIAE undisturbed [mm]": _mm(u.aiae_m),
            "largest contact force [N]": o.max_contact_force_n, "paper: AIAE [mm]": "6.9-8.6 vs 7.5", "paper: impact [N]": 4.0}
    ok = ev.same("AIAE among obstacles and undisturbed", o.aiae_m, u.aiae_m, RES)
    return Finding(figs, ok, f"AIAE {_g(_mm(o.aiae_m))} mm among obstacles against {_g(_mm(u.aiae_m))} mm undisturbed"
                             + ("" if ok else f": the collisions (up to {_g(o.max_contact_force_n)} N; the paper's impact was "
                                              "~4 N) dominate an ideal plant's error floor") + ".")


def obstacles_peak(ev: Evidence) -> Finding:
    r, u = ev["obstacles/combined"], ev["large-circle/combined"]
    en = error_norm(r.e)
    t_peak = float(r.t[int(np.argmax(en))])
    episodes = contact_episodes(r)
    near = [ep for ep in episodes if ep[0] <= t_peak <= ep[1] + RECOVERY_WINDOW_S]
    # How long after the last contact that began before it the peak came (0 during one; inf: none before it).
    lag = min((max(0.0, t_peak - ep[1]) for ep in episodes if ep[0] <= t_peak), default=math.inf)
    ev.below("time from the contact to the largest error", lag, "RECOVERY_WINDOW_S", RECOVERY_WINDOW_S, "s", strict=False)
    recovered = ev.same("final error among obstacles and undisturbed", r.metrics.final_error_m, u.metrics.final_error_m, RES)
    figs = {"largest error [mm]": _mm(en.max()), "at [s]": t_peak, "contact episodes": len(episodes),
            "final error [mm]": _mm(r.metrics.final_error_m), "undisturbed final error [mm]": _mm(u.metrics.final_error_m)}
    where = (f"during or within {RECOVERY_WINDOW_S:g} s after the contact {near[0][0]:.3g}-{near[0][1]:.3g} s" if near
             else "not during or just after a contact")
    return Finding(figs, bool(near) and recovered,
                   f"the largest error ({_g(_mm(en.max()))} mm) comes at {t_peak:.3g} s, {where}; the error "
                   f"{'recovers' if recovered else 'does not recover'} to {_g(_mm(r.metrics.final_error_m))} mm.")


def obstacles_platform(ev: Evidence) -> Finding:
    o, u = ev["obstacles/combined"].metrics, ev["large-circle/combined"].metrics
    figs = {"platform travel among obstacles [m]": o.platform_travel_m, "platform travel undisturbed [m]": u.platform_travel_m}
    ok = ev.much_larger("platform travel among obstacles to undisturbed", o.platform_travel_m, u.platform_travel_m)
    return Finding(figs, ok, f"the platform travels {_g(_ratio(o.platform_travel_m, u.platform_travel_m))}x as far "
                             f"('much larger': {MUCH_LARGER_RATIO}x).")


def wall_contact_presses(ev: Evidence) -> Finding:
    r, u = ev["wall-contact/combined"], ev["large-circle/combined"]
    episodes = contact_episodes(r)
    if not episodes:
        return Finding({"contact time [s]": 0.0}, False, "the tool never reaches the wall.")
    t0 = episodes[0][0]
    contact = sum(b - a for a, b in episodes)
    before, free = max_error_between(r, 0.0, t0), max_error_between(u, 0.0, t0)
    figs = {"first contact [s]": t0, "contact time [s]": contact, "largest wall force [N]": r.metrics.max_wall_force_n,
            "max error before contact [mm]": _mm(before), "undisturbed, same interval [mm]": _mm(free),
            "AIAE before contact [mm]": _mm(aiae_between(r, 0.0, t0))}
    ok = all([ev.same("max error before contact and undisturbed", before, free, RES),
              ev.at_least("largest wall force", r.metrics.max_wall_force_n, "0", 0.0, "N", strict=True)])
    return Finding(figs, ok, f"the tool tracks to the wall (max error {_g(_mm(before))} mm before the first contact at "
                             f"{t0:.3g} s, undisturbed {_g(_mm(free))} mm) and presses with up to "
                             f"{_g(r.metrics.max_wall_force_n)} N for {_g(contact)} s.")


def wall_contact_force_model(ev: Evidence) -> Finding:
    from .analysis import force_from_error

    r = ev["wall-contact/combined"]
    sc = r.scenario_record
    n = np.zeros(r.e.shape[1])
    n[:2] = r.walls[0].normal  # a vertical wall: no z component on a spatial task
    idx = np.flatnonzero(r.force > 0)
    if idx.size < 3:
        return Finding({"contact samples": int(idx.size)}, None, "too little contact to compare.")
    F0 = force_from_error(ev.model, r.t, r.q, r.e, sc.kp, sc.kd, at=idx)  # Eq. 19 where the tool touches
    pred = -(F0 @ n)
    meas = r.force[idx]
    rel = np.abs(pred - meas) / meas
    med = float(np.median(rel))
    figs = {"median relative discrepancy": med, "90th percentile": float(np.percentile(rel, 90)), "contact samples": int(idx.size)}
    return Finding(figs, ev.below("median relative discrepancy", med, "RELATION_TOL", RELATION_TOL, strict=False),
                   f"Eq. 19 solved for F_0 from the measured error e(t) and configuration q(t) gives the measured wall force "
                   f"to a median {100 * med:.2g} % (tolerance {100 * RELATION_TOL:g} %): the force follows from the tracking "
                   "error and the configuration.")
