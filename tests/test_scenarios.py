"""Scenarios, references, the runner's two loops and its reproducibility.

Oracles: finite differences for the references' derivatives, the generated law as called by
the controllers themselves (``numeric.controllers``) for the runner's fast loop, the robot's
own kinematics for the initial configuration, and a second run for determinism.
"""

from __future__ import annotations


import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from numeric.control_laws import Gains, Reference
from numeric.controllers import controller_model, make_controller
from sim.loops import GeneratedDriver
from sim.mjcf import build_model, set_state
from sim.plant import Plant
from sim.reference import reference_trajectory
from sim.runner import run_scenario
from sim.scenarios import CONTROLLERS, SCENARIOS, Circle, Hold, apply_options, get_scenario, initial_configuration
from symbolic import ScenarioError, load_robot
from tests.strategies import robot_specs

PAPER = load_robot("paper")


def test_the_fixed_scenario_names_all_exist_and_say_what_the_paper_says() -> None:
    expected = {"slow-circle", "fast-circle", "wall", "segment-force", "platform-force",
                "small-circle", "large-circle", "obstacles", "wall-contact"}
    assert set(SCENARIOS) == expected
    for sc in SCENARIOS.values():
        assert sc.paper and sc.choices and set(sc.controllers) <= set(CONTROLLERS)
        assert sc.section.startswith(("4", "5"))


def test_section_5_uses_the_papers_gains_and_scaled_weight() -> None:
    for name in ("small-circle", "large-circle", "obstacles", "wall-contact"):
        sc = get_scenario(name)
        assert (sc.kp, sc.kd, sc.kn, sc.weight, sc.k) == (1000.0, 160.0, 1.0, "scaled", 10.0)
    assert get_scenario("small-circle").reference == Circle(0.15, 20.0, 1.0, 2.0)
    assert get_scenario("large-circle").reference == Circle(0.5, 50.0, 1.0, 5.0)


def test_the_section_4_circles_are_flagged_and_the_fast_one_as_physically_implausible() -> None:
    flagged = {name for name, sc in SCENARIOS.items() if sc.plausibility()}
    assert flagged == {"fast-circle", "slow-circle"}  # 6.3 m/s and 63 m/s against the XR4000's 1.5
    (fast,) = get_scenario("fast-circle").plausibility()
    assert fast.startswith("physically implausible") and "62.8 m/s" in fast and "3948 m/s²" in fast
    (slow,) = get_scenario("slow-circle").plausibility()
    assert not slow.startswith("physically implausible") and "6.28 m/s" in slow


def test_unknown_names_list_the_known_ones() -> None:
    with pytest.raises(ScenarioError, match="known scenarios: slow-circle, fast-circle"):
        get_scenario("medium-circle")
    with pytest.raises(ScenarioError, match="known controllers: velocity, torque, combined, fixed"):
        run_scenario("wall", "impedance")


def test_options_change_the_record_and_bad_ones_are_named() -> None:
    sc = apply_options(get_scenario("slow-circle"), period=2.0, kp=400.0, servo_bandwidth_hz=5.0)
    assert sc.reference.period == 2.0 and sc.reference.ramp_s == pytest.approx(0.2)
    assert sc.duration_s == pytest.approx(3 * 2.0 + 0.1)  # laps × period + ramp / 2
    assert sc.kp == 400.0 and sc.servo.bandwidth_hz == 5.0
    with pytest.raises(ScenarioError, match="unknown option 'stifness'.*options: duration_s"):
        apply_options(sc, stifness=3.0)
    with pytest.raises(ScenarioError, match="radius must be a finite number > 0"):
        apply_options(sc, radius=-1.0)
    with pytest.raises(ScenarioError, match="offset applies to point references"):
        apply_options(sc, offset=(0.1, 0.0))
    with pytest.raises(ScenarioError, match="has no sonar"):
        apply_options(sc, sonar_noise=0.1)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=robot_specs(), reach=st.floats(0.05, 0.95))
def test_the_initial_tool_lies_straight_ahead_at_the_asked_reach(spec, reach: float) -> None:
    # Oracle: MuJoCo's tool site on the MJCF of the same robot file, not the bisection that chose q.
    try:
        q0 = initial_configuration(spec, reach)
    except ScenarioError as exc:  # an unreachable distance or joint limits: named, never clipped
        assert "no even arc" in str(exc) or "outside its limits" in str(exc)
        return
    model = build_model(spec)
    data = mujoco.MjData(model)
    set_state(model, data, q0, np.zeros(spec.n))
    tool = data.site_xpos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tool"), :2]
    base = np.array(spec.platform.mount)
    lengths = [link.length for link in spec.arm]
    total = sum(lengths)
    d_min = max(0.0, 2 * max(lengths) - total)
    expected = total if spec.nt == 1 else d_min + reach * (total - d_min)
    assert np.hypot(*(tool - base)) == pytest.approx(expected, rel=1e-9, abs=1e-12)
    assert tool[1] == pytest.approx(base[1], abs=1e-9 * total)  # on the heading line through the base
    assert tool[0] > base[0]
    for i, link in enumerate(spec.arm):
        if link.limits is not None:
            assert link.limits[0] <= q0[3 + i] <= link.limits[1]


def test_the_paper_robot_starts_with_its_tool_at_half_its_reach() -> None:
    q0 = initial_configuration(PAPER)
    assert np.allclose(q0[:3], 0.0) and np.allclose(q0[4:], q0[4])  # an even arc
    assert 0.3 < q0[4] < 1.5  # bent, far from stretched and from folded


@pytest.mark.parametrize("name", ["slow-circle", "large-circle", "wall"])
def test_reference_derivatives_match_finite_differences(name: str) -> None:
    sc = get_scenario(name)
    tool0 = np.array([0.65, 0.0])
    h = 1e-6
    t = np.linspace(0, sc.duration_s, 97)
    r, dr, ddr = reference_trajectory(sc, tool0, t)
    rp, drp, _ = reference_trajectory(sc, tool0, t + h)
    rm, drm, _ = reference_trajectory(sc, tool0, t - h)
    scale = max(1.0, float(np.abs(ddr).max()))
    assert np.allclose((rp - rm) / (2 * h), dr, atol=1e-6 * scale)
    assert np.allclose((drp - drm) / (2 * h), ddr, atol=1e-4 * scale)
    assert np.allclose(r[0], tool0) and np.allclose(dr[0], 0.0)  # starts at the tool, at rest
    if isinstance(sc.reference, Circle):
        centre = tool0 + np.array([sc.reference.radius, 0.0])
        assert np.allclose(np.hypot(*(r - centre).T), sc.reference.radius)
    else:
        assert isinstance(sc.reference, Hold)
        assert np.allclose(r[-1], tool0 + np.array(sc.reference.offset))


def test_a_circle_is_completed_in_its_duration() -> None:
    # The ramp loses half its length of angle: laps × period + ramp / 2 closes the circle.
    for name in ("slow-circle", "small-circle", "large-circle"):
        sc = get_scenario(name)
        tool0 = np.array([0.65, 0.0])
        r, _, _ = reference_trajectory(sc, tool0, np.array([sc.duration_s]))
        assert np.allclose(r[0], tool0, atol=1e-9), name


@pytest.mark.parametrize("controller, weight", [("combined", "scaled"), ("combined", "inertia"), ("torque", "identity")])
def test_the_fast_loop_commands_what_the_controllers_command_bit_for_bit(controller: str, weight: str) -> None:
    # Two identical plants: one driven through numeric.controllers (its generated backend), one
    # through sim.loops.GeneratedDriver; same references, so the states must stay identical.
    q0 = initial_configuration(PAPER)
    model = controller_model(PAPER)
    gains = Gains(1000.0, 160.0, 1.0)
    opts = {"k": 10.0} if weight == "scaled" else {}
    if controller == "combined":
        opts.update(period=1e-3, coriolis_velocity="commanded_platform")
    ctrl = make_controller(controller, model, weight=weight, gains=gains, backend="generated", **opts)
    drv = GeneratedDriver(PAPER, controller, weight, gains, 1e-3, 10.0, "commanded_platform")
    mode = "torque" if controller == "torque" else "velocity"
    a, b = Plant(PAPER, platform=mode, q0=q0), Plant(PAPER, platform=mode, q0=q0)
    ctrl.reset(a.q.copy(), a.dq.copy())
    drv.reset(b.dq)
    sc = apply_options(get_scenario("large-circle"), period=5.0)  # brisk, but no weight whips the arm on it
    t = np.arange(301) * 1e-3
    R, dR, ddR = reference_trajectory(sc, model.x(q0), t)
    for k in range(300):
        cmd = ctrl.step(a.q, a.dq, Reference(R[k], dR[k], ddR[k], None, None))
        a.step(cmd.tau[:3] if controller == "torque" else cmd.platform_velocity, cmd.tau[3:])
        drv.q_in[:], drv.dq_in[:], drv.ref_in[:] = b.q, b.dq, np.concatenate([R[k], dR[k], ddR[k]])
        assert drv.fn(*drv.ptrs) == 0
        if controller == "combined":
            drv.dqc_in[:] = drv.dqc_next
        b.step(drv.tau[:3] if controller == "torque" else drv.dqc_next[:3], drv.tau[3:])
        assert np.array_equal(a.q, b.q) and np.array_equal(a.dq, b.dq), f"step {k}"


def test_the_fast_loop_and_the_numpy_law_agree_on_a_run() -> None:
    fast = run_scenario("slow-circle", "combined", duration_s=0.5)
    slow = run_scenario("slow-circle", "combined", duration_s=0.5, backend="numpy")
    assert (fast.backend, slow.backend) == ("generated", "numpy")
    # Two implementations of one law (generated C and NumPy, each with its own closed form for Ṅ):
    # they differ by rounding, which the closed loop does not amplify over half a second.
    assert np.allclose(fast.q, slow.q, atol=1e-9)
    assert fast.metrics.aiae_m == pytest.approx(slow.metrics.aiae_m, rel=1e-6)


def test_the_same_seed_gives_a_bit_identical_run_and_another_seed_does_not() -> None:
    # The obstacles scenario draws sonar noise from the seeded generator.
    a = run_scenario("obstacles", "combined", duration_s=3.0, seed=7)
    b = run_scenario("obstacles", "combined", duration_s=3.0, seed=7)
    c = run_scenario("obstacles", "combined", duration_s=3.0, seed=8)
    for key in ("q", "dq", "e", "dphi", "actuation"):
        assert np.array_equal(getattr(a, key), getattr(b, key)), key
    assert not np.array_equal(a.dphi, c.dphi)


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_every_scenario_runs_briefly_with_each_of_its_controllers_without_warnings(name: str) -> None:
    for controller in get_scenario(name).controllers:
        result = run_scenario(name, controller, duration_s=0.3)
        assert not result.diverged and result.stop_reason is None, (controller, result.stop_reason)
        assert result.warnings == {}
        assert result.metrics.duration_s == pytest.approx(0.3)


def _runs_or_reports_why_not(spec) -> None:
    try:
        result = run_scenario("large-circle", "combined", spec, duration_s=0.2)
    except ScenarioError as exc:
        assert str(exc)
        return
    assert result.metrics.duration_s > 0
    if result.diverged:
        assert "diverged" in (result.stop_reason or "")


# Each new robot file costs a derivation and a compile of its model and its combined law
# (~3 s for 2 links, ~20 s for 8), so the default run draws a few small robots.
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=robot_specs(max_links=3))
def test_any_robot_file_runs_or_reports_why_not(spec) -> None:
    # A robot nobody wrote into the tests: a short combined run either completes or ends with
    # a toolkit error or a divergence report, never a crash of another kind.
    _runs_or_reports_why_not(spec)


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=robot_specs())
def test_any_robot_file_of_up_to_eight_links_runs_or_reports_why_not(spec) -> None:
    _runs_or_reports_why_not(spec)


def test_segment_force_needs_a_second_segment_and_says_so() -> None:
    one_link = load_robot("paper").to_dict()
    one_link["arm"] = one_link["arm"][:1]
    one_link.pop("assumptions")
    from symbolic import robot_from_dict

    spec = robot_from_dict(one_link)
    with pytest.raises(ScenarioError, match="force_point.*seg2.*1 arm links"):
        run_scenario("segment-force", "combined", spec, duration_s=0.1)
    assert run_scenario("segment-force", "combined", spec, duration_s=0.1, force_point="seg1").metrics.duration_s > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_every_scenario_runs_to_its_end_with_each_of_its_controllers(name: str) -> None:
    for controller in get_scenario(name).controllers:
        result = run_scenario(name, controller)
        if (name, controller) == ("large-circle", "fixed"):
            assert result.metrics.lost_track_at_s is not None  # the fixed arm meets its workspace boundary
            continue
        assert not result.diverged, (controller, result.stop_reason)
        assert result.metrics.duration_s == pytest.approx(get_scenario(name).duration_s)


@pytest.fixture(scope="module")
def large_circle_fixed():
    """The fixed arm on the large circle, run a little past where it meets its workspace boundary (~13 s)."""
    return run_scenario("large-circle", "fixed", duration_s=13.2)


def test_by_default_the_fixed_arm_stops_cleanly_at_its_workspace_boundary(large_circle_fixed) -> None:
    from sim.claim_figures import arm_reach
    from sim.runner import RUN_MAX_CONDITION

    r = large_circle_fixed
    # Before: MuJoCo diverged at 13.02 s with q ~ 1e8 and printed its warnings.
    assert not r.diverged and r.warnings == {} and r.warning_messages == []
    assert "SingularityError" in r.stop_reason and f"{RUN_MAX_CONDITION:.3g}" in r.stop_reason
    assert 12.9 < r.metrics.duration_s < 13.0
    # The series end where it stopped, finite, with the tool at full stretch and on the circle.
    assert np.isfinite(r.q).all() and r.t[-1] == pytest.approx(r.metrics.duration_s)
    assert arm_reach(r, PAPER, len(r.t) - 1) > 0.999
    assert r.metrics.max_error_m < 1e-3
    assert r.to_json()["completed"] is False and r.to_json()["warning_messages"] == []


def test_the_generated_law_is_used_with_a_condition_limit_and_stops_at_it() -> None:
    # The paper robot's J W⁻¹ Jᵀ has κ ~ 3 on the small circle: a limit of 1.5 stops the first step.
    r = run_scenario("small-circle", "combined", duration_s=0.1, max_condition=1.5)
    assert r.backend == "generated"
    assert not r.diverged and "SingularityError" in r.stop_reason and "above the limit 1.5" in r.stop_reason
    free = run_scenario("small-circle", "combined", duration_s=0.1)
    assert free.backend == "generated" and free.stop_reason is None


def test_a_diverging_run_keeps_mujocos_warnings_in_the_result_not_on_the_terminal(
    capfd: pytest.CaptureFixture[str],
) -> None:
    # Absurd gains make the torque law command ~1e16 N m: MuJoCo warns of a huge control in the first step.
    sc = get_scenario("small-circle")
    r = run_scenario(apply_options(sc, duration_s=0.05, kp=1e30, kd=1e30), "torque", backend="numpy")
    out, err = capfd.readouterr()
    assert r.diverged, r.stop_reason
    assert "Nan, Inf or huge value" not in out + err
    assert r.warning_messages and "Nan, Inf or huge value" in r.warning_messages[0]
    assert r.to_json()["warning_messages"] == r.warning_messages
