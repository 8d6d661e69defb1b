"""The claims table: the comparison words as numbers, the records, and one evaluator that computes every verdict."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim import claims as cl
from sim.runset import RunFailure
from sim.scenarios import SCENARIOS


# ----------------------------------------------------------------------------- the comparisons
def test_about_the_same_is_the_stated_ratio_or_the_resolution():
    assert cl.same(1.0, cl.ABOUT_SAME_RATIO)
    assert not cl.same(1.0, cl.ABOUT_SAME_RATIO * 1.001)
    # Below the resolution any ratio is "the same": 1 um and 50 um at a 0.1 mm resolution.
    assert cl.same(1e-6, 5e-5, cl.ERROR_RESOLUTION_M)
    assert not cl.same(1e-6, 5e-5)


def test_much_larger_needs_the_stated_ratio_and_more_than_the_resolution():
    assert cl.much_larger(cl.MUCH_LARGER_RATIO, 1.0)
    assert not cl.much_larger(0.999 * cl.MUCH_LARGER_RATIO, 1.0)
    assert not cl.much_larger(9e-5, 1e-6, cl.ERROR_RESOLUTION_M)
    assert cl.much_larger(1.0, 0.0)


@given(st.floats(1e-9, 1e3), st.floats(1e-9, 1e3), st.sampled_from([0.0, cl.ERROR_RESOLUTION_M]))
def test_no_pair_of_figures_is_both_about_the_same_and_larger(a, b, res):
    assert not (cl.same(a, b, res) and (cl.larger(a, b, res) or cl.much_larger(a, b, res)))


def test_every_threshold_a_claim_names_is_stated_with_its_reason():
    stated = {t.name: t for t in cl.THRESHOLDS}
    for claim in cl.CLAIMS:
        for name in claim.thresholds:
            assert name in stated, f"{claim.id} uses {name}, which THRESHOLDS does not state"
    for t in cl.THRESHOLDS:
        assert getattr(cl, t.name) == t.value and len(t.why) > 40


# ----------------------------------------------------------------------------- the records
def test_claim_records_are_unique_and_name_runs_that_exist():
    ids = [c.id for c in cl.CLAIMS]
    assert len(ids) == len(set(ids))
    for c in cl.CLAIMS:
        assert c.section and len(c.paper) > 15
        for key in c.needs:
            scenario, controller, *_ = key.split("/")
            assert key in cl.EXTRA_RUNS or controller in SCENARIOS[scenario].controllers, f"{c.id} needs unknown run {key}"
        assert set(c.may_stop) <= set(c.needs)


def test_the_issue_claims_are_all_in_the_table():
    prefixes = {c.id.split("/")[0] for c in cl.CLAIMS}
    assert set(SCENARIOS) <= prefixes
    # The Section 4.3 dynamic-consistency claim of the issue.
    assert "wall/inertia-weight-self-motion-small" in {c.id for c in cl.CLAIMS}


def test_paper_runs_cover_every_controller_the_paper_compares():
    keys = {s.key for s in cl.paper_runs()}
    for name, sc in SCENARIOS.items():
        assert {f"{name}/{c}" for c in sc.controllers} <= keys
    assert set(cl.EXTRA_RUNS) <= keys
    only = {s.key for s in cl.paper_runs(("wall",))}
    assert only == {"wall/velocity", "wall/torque", "wall/combined", "wall/combined/selection"}


# ----------------------------------------------------------------------------- the evaluator
@pytest.fixture(scope="module")
def platform_runs():
    """platform-force with its three controllers, cut to 1.5 s (the push starts at 1 s)."""
    from sim.runner import run_scenario

    return {f"platform-force/{c}": run_scenario("platform-force", c, duration_s=1.5) for c in ("velocity", "torque", "combined")}


def _claim(cid):
    return next(c for c in cl.CLAIMS if c.id == cid)


def test_a_claim_whose_runs_are_missing_is_not_comparable_and_says_which():
    out = cl.evaluate({}, claims=(_claim("wall/velocity-stiff"),))
    assert out[0].verdict == "not comparable"
    assert "wall/velocity" in out[0].reason and "not part of this reproduce" in out[0].reason


def test_a_failed_or_stopped_run_makes_the_claim_not_comparable(platform_runs):
    claim = _claim("platform-force/torque-moves-away")
    failed = {"platform-force/torque": RunFailure("platform-force/torque", "ValueError: boom")}
    assert "boom" in cl.evaluate(failed, claims=(claim,))[0].reason
    stopped = {"platform-force/torque": dataclasses.replace(platform_runs["platform-force/torque"], stop_reason="diverged: test")}
    out = cl.evaluate(stopped, claims=(claim,))[0]
    assert out.verdict == "not comparable" and "diverged: test" in out.reason


def test_a_run_the_claim_is_about_may_stop():
    claim = _claim("large-circle/fixed-fails-at-boundary")
    assert "large-circle/fixed" in claim.may_stop


def test_verdicts_follow_the_figures_not_the_claim(platform_runs):
    """The same claim flips when the evidence is changed: nothing is decided in advance."""
    claim = _claim("platform-force/torque-larger-error")
    torque = platform_runs["platform-force/torque"]
    runs = dict(platform_runs)
    # Give torque control a 1 mm error: now larger than the others by more than the resolution.
    runs["platform-force/torque"] = dataclasses.replace(torque, metrics=dataclasses.replace(torque.metrics, max_error_m=1e-3))
    assert cl.evaluate(runs, claims=(claim,))[0].verdict == "holds"
    # And equal to velocity control's: not larger.
    v = platform_runs["platform-force/velocity"].metrics.max_error_m
    runs["platform-force/torque"] = dataclasses.replace(torque, metrics=dataclasses.replace(torque.metrics, max_error_m=v))
    assert cl.evaluate(runs, claims=(claim,))[0].verdict == "does not hold"


def test_swapping_the_controllers_results_turns_a_holding_claim_around(platform_runs):
    claim = _claim("platform-force/torque-moves-away")
    held = cl.evaluate(platform_runs, claims=(claim,))[0]
    swapped = dict(platform_runs)
    swapped["platform-force/torque"] = platform_runs["platform-force/velocity"]
    turned = cl.evaluate(swapped, claims=(claim,))[0]
    assert held.verdict == "holds", held.reason  # 0.5 s of 10 N moves the torque-driven platform > 1 mm
    assert turned.verdict == "does not hold", turned.reason
    assert held.figures["platform displacement [mm]"] > cl.NOTICEABLE_MOTION_M * 1e3 > turned.figures["platform displacement [mm]"]


def test_a_judgement_that_raises_is_reported_not_lost(platform_runs):
    def broken(ev):
        raise KeyError("no such figure")

    claim = cl.Claim("x/broken", "0", "a claim whose judgement is broken", ("platform-force/torque",), broken)
    out = cl.evaluate(platform_runs, claims=(claim,))[0]
    assert out.verdict == "not comparable" and "KeyError" in out.reason and "no such figure" in out.error


def test_quick_runs_say_so_in_every_reason(platform_runs):
    out = cl.evaluate(platform_runs, claims=(_claim("platform-force/velocity-combined-stay"),), quick=True)[0]
    assert "quick run" in out.reason
    assert out.verdict in cl.VERDICTS


def test_the_largest_error_counts_as_a_collisions_only_during_or_just_after_contact(platform_runs):
    """A synthetic run: contact from 0.1 s to 0.2 s; the error peak placed after it, then before it."""
    import numpy as np

    base = platform_runs["platform-force/combined"]
    t = base.t
    force = np.where((t >= 0.1) & (t <= 0.2), 4.0, 0.0)
    claim = _claim("obstacles/error-peaks-at-collisions")

    def verdict(peak_at):
        e = np.zeros_like(base.e)
        e[np.searchsorted(t, peak_at), 0] = 0.05
        run = dataclasses.replace(base, e=e, force=force)
        return cl.evaluate({"obstacles/combined": run, "large-circle/combined": base}, claims=(claim,))[0].verdict

    assert verdict(0.2 + 0.5 * cl.RECOVERY_WINDOW_S) == "holds"
    assert verdict(0.2 + 1.1 * cl.RECOVERY_WINDOW_S) == "does not hold"
    assert verdict(0.05) == "does not hold"  # before the contact: not caused by it


# ----------------------------------------------------------------------------- thresholds from the paper, margins
def test_about_the_same_is_the_papers_own_widest_ratio():
    # Section 5.5: AIAEs of 6.9, 8.0 and 8.6 mm are all "approximately same" as the undisturbed 7.5 mm.
    assert cl.ABOUT_SAME_RATIO == 1.25 and 8.6 / 6.9 <= cl.ABOUT_SAME_RATIO < 8.6 / 6.9 + 0.01


def _with_aiae(run, aiae):
    return dataclasses.replace(run, metrics=dataclasses.replace(run.metrics, aiae_m=aiae))


def test_every_judged_claim_gives_its_margin_and_the_margin_is_where_it_flips(platform_runs, monkeypatch):
    claim = _claim("fast-circle/torque-like-combined")
    base = platform_runs["platform-force/combined"]
    runs = {"fast-circle/torque": _with_aiae(base, 1.0e-3), "fast-circle/combined": _with_aiae(base, 1.32e-3)}
    out = cl.evaluate(runs, claims=(claim,))[0]
    doc = out.to_json()
    assert out.verdict == "does not hold"  # 1.32 > 1.25 (it held under the old 1.5)
    assert doc["threshold"] == "ABOUT_SAME_RATIO" and doc["flips_at"] == pytest.approx(1.32)
    assert doc["factor"] == pytest.approx(1.32 / 1.25)
    assert "flips at ABOUT_SAME_RATIO = 1.32" in doc["margin"] and doc["margin"] in out.reason
    # The margin is the truth: just past it the verdict turns.
    from sim import claim_rules

    monkeypatch.setattr(claim_rules, "ABOUT_SAME_RATIO", 1.33)
    assert cl.evaluate(runs, claims=(claim,))[0].verdict == "holds"
    monkeypatch.setattr(claim_rules, "ABOUT_SAME_RATIO", 1.31)
    assert cl.evaluate(runs, claims=(claim,))[0].verdict == "does not hold"


def test_a_margin_names_the_resolution_when_the_resolution_decides(platform_runs):
    claim = _claim("fast-circle/torque-like-combined")
    base = platform_runs["platform-force/combined"]
    runs = {"fast-circle/torque": _with_aiae(base, 1e-6), "fast-circle/combined": _with_aiae(base, 3e-5)}
    doc = cl.evaluate(runs, claims=(claim,))[0].to_json()
    assert doc["verdict"] == "holds" and doc["threshold"] == "ERROR_RESOLUTION_M"
    assert doc["flips_at"] == pytest.approx(2.9e-5) and "0.029 mm" in doc["margin"]


def test_every_claim_in_the_table_carries_a_margin_key(platform_runs):
    for res in cl.evaluate(platform_runs):
        doc = res.to_json()
        assert {"margin", "threshold", "flips_at", "factor", "comparisons"} <= set(doc)
        assert isinstance(doc["margin"], str) and doc["margin"]
        if res.verdict != "not comparable":
            assert doc["comparisons"] and doc["threshold"] is not None, res.id


def _small_circle(base, fixed, mobile, fixed_fine, mobile_fine):
    return {"small-circle/fixed": _with_aiae(base, fixed), "small-circle/combined": _with_aiae(base, mobile),
            "small-circle/fixed/fine": _with_aiae(base, fixed_fine),
            "small-circle/combined/fine": _with_aiae(base, mobile_fine)}


def test_a_difference_below_the_measured_noise_is_not_comparable_not_refuted(platform_runs):
    claim = _claim("small-circle/mobile-slightly-worse")
    base = platform_runs["platform-force/combined"]
    # mobile − fixed = −2e-8 m; the reruns at half the physics step move the AIAEs by 5e-8 m.
    out = cl.evaluate(_small_circle(base, 1.2e-6, 1.18e-6, 1.25e-6, 1.19e-6), claims=(claim,))[0]
    assert out.verdict == "not comparable" and "noise" in out.reason
    assert out.figures["noise floor (AIAE change at half the physics step) [mm]"] == pytest.approx(5e-5)
    assert "noise" in out.to_json()["margin"] or out.to_json()["margin"].startswith("none")
    # Above the noise the order counts: mobile worse by 1e-7 m holds, better by 1e-7 m does not.
    assert cl.evaluate(_small_circle(base, 1.2e-6, 1.3e-6, 1.2e-6, 1.3e-6), claims=(claim,))[0].verdict == "holds"
    assert cl.evaluate(_small_circle(base, 1.3e-6, 1.2e-6, 1.3e-6, 1.2e-6), claims=(claim,))[0].verdict == "does not hold"


def test_the_noise_floor_reruns_are_at_half_the_physics_step():
    for c in ("fixed", "combined"):
        spec = cl.EXTRA_RUNS[f"small-circle/{c}/fine"]
        assert (spec.scenario, spec.controller, dict(spec.options)) == ("small-circle", c, {"substeps": 2})
    assert {"small-circle/fixed/fine", "small-circle/combined/fine"} <= {s.key for s in cl.paper_runs(("small-circle",))}


def test_the_workspace_claim_is_judged_on_a_clean_stop_never_on_a_divergence(platform_runs):
    claim = _claim("large-circle/fixed-fails-at-boundary")
    base = platform_runs["platform-force/velocity"]
    diverged = dataclasses.replace(base, diverged=True, stop_reason="diverged: MuJoCo warned")
    out = cl.evaluate({"large-circle/fixed": diverged}, claims=(claim,))[0]
    assert out.verdict == "not comparable" and "diverged" in out.reason
    stopped = dataclasses.replace(base, stop_reason="controller stopped at t = 1.5 s: SingularityError: κ 1e4")
    out = cl.evaluate({"large-circle/fixed": stopped}, claims=(claim,))[0]
    # Stopped at the platform-force start pose, the tool at half the arm's reach: not the boundary.
    assert out.verdict == "does not hold" and out.to_json()["threshold"] == "WORKSPACE_BOUNDARY_REACH"
    assert out.to_json()["flips_at"] == pytest.approx(out.figures["arm reach there [fraction of length]"])
