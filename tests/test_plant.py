"""The MuJoCo plant against closed forms, statics and MuJoCo's own independent routines.

Each test states the oracle: the servo's step response against its transfer function, the
deflection under a push against F / k_i, the wall force against k · penetration, applied
forces against ``mj_applyFT``, contact forces against a moment balance, the sonar against
``mj_ray``, and divergence detection against states built to diverge.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy import signal

from sim.environment import ExternalForce, Obstacle, Wall
from sim.plant import Plant
from sim.scenarios import initial_configuration
from sim.servo import VelocityServo
from sim.sonar import SonarRing
from symbolic import DivergenceError, ScenarioError, load_robot

PAPER = load_robot("paper")
Q0 = initial_configuration(PAPER)
ZERO3, ZERO4 = np.zeros(3), np.zeros(4)


def run(plant: Plant, steps: int, platform=ZERO3, arm=ZERO4) -> np.ndarray:
    """Step with constant commands; returns q after every step (steps, n)."""
    out = np.empty((steps, plant.n))
    for k in range(steps):
        plant.step(platform, arm)
        out[k] = plant.q
    return out


def test_platform_servo_step_response_follows_its_pi_transfer_function() -> None:
    # With the arm's joints servoed too, the platform moves as one rigid mass M = H_xx, and the
    # PI loop gives v/u = (k_v s + k_i) / (M s² + k_v s + k_i). The arm's servos are not ideal,
    # so the arm's 1.8 % of the mass may lag a little: the tolerance is that share of the step.
    servo = VelocityServo(bandwidth_hz=10.0)
    plant = Plant(PAPER, platform="velocity", arm="velocity", servo=servo, q0=Q0)
    M = plant.servo_mass[0]
    kv, ki = servo.gains(M)
    u = 0.2
    steps = 400
    vx = np.empty(steps)
    for k in range(steps):
        plant.step(np.array([u, 0.0, 0.0]), ZERO4)
        vx[k] = plant.dq[0]
    t = plant.dt * np.arange(steps + 1)  # scipy starts the response at T[0]
    _, expected = signal.step(signal.lti([kv, ki], [M, kv, ki]), T=t)
    expected = expected[1:]
    arm_share = 1 - PAPER.platform.mass / M
    assert np.max(np.abs(vx - u * expected)) < 2 * arm_share * u + 0.01 * u


def test_ten_newton_push_moves_the_platform_by_f_over_k_i() -> None:
    # The integral part is a spring of stiffness k_i = ρ M ω_b² against a constant push.
    servo = VelocityServo(bandwidth_hz=20.0)
    push = ExternalForce("platform", (10.0, 0.0))
    plant = Plant(PAPER, platform="velocity", arm="velocity", servo=servo, forces=(push,), q0=Q0)
    q = run(plant, 3000)
    _, ki = servo.gains(plant.servo_mass[0])
    expected = 10.0 / ki
    assert expected < 5e-5  # "barely moves": tens of micrometres
    assert q[-1, 0] == pytest.approx(expected, rel=0.02)
    assert plant.warnings() == {}


def test_torque_platform_gives_way_to_the_same_push() -> None:
    push = ExternalForce("platform", (10.0, 0.0))
    plant = Plant(PAPER, platform="torque", forces=(push,), q0=Q0)
    q = run(plant, 1000)
    # Free body: x = F t² / (2 M) with M the whole robot (the free arm only makes it lighter).
    total = PAPER.platform.mass + sum(link.mass for link in PAPER.arm)
    assert q[-1, 0] >= 10.0 * 1.0**2 / (2 * total) * 0.999


def test_wall_force_is_stiffness_times_penetration_along_the_normal() -> None:
    k = 5000.0
    plant0 = Plant(PAPER, q0=Q0)
    tool0 = plant0.tool
    wall = Wall((float(tool0[0]) + 0.02, float(tool0[1])), (-1.0, 0.0), k)
    plant = Plant(PAPER, platform="velocity", arm="velocity", walls=(wall,), q0=Q0)
    touched = 0
    for _ in range(600):
        depth = wall.penetration(plant.tool)
        plant.step(np.array([0.1, 0.0, 0.0]), ZERO4)  # drive the platform, arm held, into the wall
        if depth > 0:
            touched += 1
            assert plant.wall_force == pytest.approx([-k * depth, 0.0], rel=1e-12, abs=1e-12)
        else:
            assert plant.wall_force_magnitude == 0.0
    assert touched > 100


def test_force_at_a_segment_end_acts_as_mj_applyFT_at_that_point() -> None:
    # Oracle: MuJoCo's mj_applyFT maps a force at a point of a body to generalized forces.
    force = (3.0, -7.0)
    plant = Plant(PAPER, platform="torque", forces=(ExternalForce("seg2", force),), q0=Q0)
    plant._apply_world()
    mujoco.mj_forward(plant.model, plant.data)
    ours = plant.data.qacc.copy()
    ref = Plant(PAPER, platform="torque", q0=Q0)
    qfrc = np.zeros(ref.model.nv)
    body = int(ref.model.site_bodyid[ref._site_id("seg2_end")])
    mujoco.mj_applyFT(ref.model, ref.data, np.array([*force, 0.0]), np.zeros(3), ref.data.site_xpos[ref._site_id("seg2_end")].copy(),
                      body, qfrc)
    ref.data.qfrc_applied[:] = qfrc
    mujoco.mj_forward(ref.model, ref.data)
    assert np.allclose(ours, ref.data.qacc, rtol=1e-10, atol=1e-10)


def test_contact_force_with_an_obstacle_balances_the_joint_torque() -> None:
    # A stretched arm (q1 = 0, along +x) pushed by τ on q1 against a post beside link 1 at
    # distance d from the joint: statics gives a normal force τ / d (frictionless contact arm d).
    q0 = np.zeros(PAPER.n)
    base = np.array(PAPER.platform.mount)
    d, radius = 0.15, 0.03
    post = Obstacle("post", (float(base[0] + d), 0.02 + radius + 0.001), radius, (-0.04, 0.5), collides_with_arm=True)
    plant = Plant(PAPER, platform="velocity", obstacles=(post,), q0=q0)
    tau = np.array([0.6, 0.0, 0.0, 0.0])  # turns the arm towards +y, into the post
    forces = []
    for _ in range(3000):
        plant.step(ZERO3, tau)
        forces.append(plant.contact_force)
    # The rest of the arm hangs on as free links; their reaction torques vanish once at rest.
    assert np.mean(forces[-200:]) == pytest.approx(0.6 / d, rel=0.05)


def test_sonar_ranges_equal_mujoco_rays_against_the_same_cylinders() -> None:
    obstacles = (
        Obstacle("a", (1.2, 0.3), 0.2, (-0.24, -0.04)),
        Obstacle("b", (-0.4, -0.9), 0.15, (-0.24, -0.04)),
        Obstacle("c", (0.1, 0.8), 0.1, (-0.12, -0.04)),  # only the upper ring (z = −0.07) sees it
        Obstacle("shelf", (0.5, -0.5), 0.05, (-0.04, 0.5), collides_with_arm=True),  # no ring sees it
    )
    ring = SonarRing(max_range=3.0, min_range=0.0)
    pose = np.array([0.1, -0.05, 0.4])
    q0 = np.concatenate([pose, Q0[3:]])
    plant = Plant(PAPER, obstacles=obstacles, sonar=ring, q0=q0)
    ours = plant.sonar_ranges()
    origins, dirs = ring.beams(pose)
    platform_body = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_BODY, "platform")
    geomid = np.zeros(1, dtype=np.int32)
    for i, (o, u, z) in enumerate(zip(origins, dirs, ring.beam_heights())):
        dist = mujoco.mj_ray(plant.model, plant.data, np.array([o[0], o[1], z]), np.array([u[0], u[1], 0.0]),
                             None, 1, platform_body, geomid)
        expected = ring.max_range if dist < 0 or dist > ring.max_range else dist
        assert ours[i] == pytest.approx(expected, abs=1e-9), f"beam {i}"
    assert (ours < ring.max_range).sum() >= 6  # the test saw echoes at all


def test_a_nan_command_raises_divergence_within_the_period_with_the_state() -> None:
    plant = Plant(PAPER, platform="torque", q0=Q0)
    run(plant, 10)
    with pytest.raises(DivergenceError, match=r"t = 0\.010000 s.*q = "):
        plant.step(ZERO3, np.array([np.nan, 0.0, 0.0, 0.0]))


def test_an_exploding_state_raises_divergence_in_the_step_it_explodes() -> None:
    plant = Plant(PAPER, platform="torque", q0=Q0)
    with pytest.raises(DivergenceError, match="MuJoCo warned"):
        for _ in range(50):
            plant.step(ZERO3, np.array([1e12, -1e12, 1e12, -1e12]))
    assert plant.t < 50 * plant.dt


def test_time_that_stops_advancing_is_divergence() -> None:
    plant = Plant(PAPER, q0=Q0)
    plant.model.opt.timestep = 0.0
    with pytest.raises(DivergenceError, match="time did not advance"):
        plant.step(ZERO3, ZERO4)


def test_command_delay_shifts_the_platform_trajectory_by_whole_samples() -> None:
    # Same plant, same commands: with d samples of delay the motion is the undelayed motion d periods later.
    d, steps = 7, 200
    u = np.array([0.3, -0.1, 0.2])
    plain = run(Plant(PAPER, arm="velocity", q0=Q0), steps, u)
    late = run(Plant(PAPER, arm="velocity", servo=VelocityServo(delay_steps=d), q0=Q0), steps, u)
    assert np.array_equal(late[: d], np.tile(Q0, (d, 1)))
    assert np.array_equal(late[d:], plain[: steps - d])


def test_speed_and_acceleration_limits_bound_the_platform_motion() -> None:
    servo = VelocityServo(limits=True)  # the robot file's XR4000 limits
    plant = Plant(PAPER, arm="velocity", servo=servo, q0=Q0)
    speeds = []
    for _ in range(3000):
        plant.step(np.array([4.0, 3.0, 2.0]), ZERO4)
        speeds.append((math.hypot(plant.dq[0], plant.dq[1]), abs(plant.dq[2])))
    speeds_arr = np.array(speeds)
    p = PAPER.platform
    # The servo tracks the limited command. A PI loop follows a ramp without lag in steady state
    # but overshoots where the ramp stops, by about the ramp's acceleration over ω_b: 1.5 m/s² over
    # 126 rad/s is 0.8 % of 1.5 m/s; 5 rad/s² over 126 rad/s is 8 % of 0.5 rad/s.
    assert speeds_arr[:, 0].max() <= 1.02 * p.max_speed and speeds_arr[-1, 0] == pytest.approx(p.max_speed, rel=1e-3)
    assert speeds_arr[:, 1].max() <= 1.1 * p.max_yaw_rate and speeds_arr[-1, 1] == pytest.approx(p.max_yaw_rate, rel=1e-3)
    # Accelerating at 1.5 m/s² takes 1 s to reach 1.5 m/s: at 0.5 s the speed is about half of it.
    assert speeds_arr[499, 0] == pytest.approx(0.75, rel=0.05)
    assert plant.servo_limited_steps > 0


def test_a_command_rate_below_the_control_rate_holds_each_command() -> None:
    plant = Plant(PAPER, arm="velocity", servo=VelocityServo(command_rate_hz=100.0), q0=Q0)
    seen = []
    for k in range(30):
        plant.step(np.array([0.01 * k, 0.0, 0.0]), ZERO4)
        seen.append(plant.data.ctrl[0])
    assert seen == [0.01 * (k - k % 10) for k in range(30)]


def test_a_normal_run_raises_no_mujoco_warning() -> None:
    plant = Plant(PAPER, arm="velocity", q0=Q0)
    run(plant, 2000, np.array([0.2, 0.1, 0.1]), np.array([0.3, -0.2, 0.1, 0.4]))
    assert plant.warnings() == {}


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"control_rate_hz": 0.0}, "control rate"),
        ({"substeps": 0}, "substeps"),
        ({"platform": "wheels"}, "platform mode"),
        ({"arm": "position"}, "arm mode"),
        ({"platform": "torque", "arm": "velocity"}, "velocity-servoed platform"),
        ({"forces": (ExternalForce("seg9", (1.0, 0.0)),)}, "seg1.*seg4"),
        ({"servo": VelocityServo(bandwidth_hz=2000.0)}, "too fast"),
        ({"servo": VelocityServo(command_rate_hz=300.0)}, "divide"),
    ],
)
def test_bad_plant_arguments_name_the_value_and_what_is_valid(kwargs: dict, match: str) -> None:
    with pytest.raises(ScenarioError, match=match):
        Plant(PAPER, q0=Q0, **kwargs)


@pytest.mark.parametrize("field, value", [("bandwidth_hz", -1.0), ("integral_ratio", math.nan), ("delay_steps", 1.5), ("max_speed", 0.0)])
def test_bad_servo_values_are_refused(field: str, value: float) -> None:
    with pytest.raises(ScenarioError, match=field):
        VelocityServo(**{field: value})


def test_mujoco_warnings_are_kept_by_the_plant_not_printed(capfd: pytest.CaptureFixture[str]) -> None:
    plant = Plant(PAPER, platform="torque", q0=Q0)
    before = mujoco.get_mju_user_warning()
    with plant.capturing_warnings() as messages:
        with pytest.raises(DivergenceError, match="MuJoCo warned"):
            plant.step(ZERO3, np.array([np.nan, 0.0, 0.0, 0.0]))
    out, err = capfd.readouterr()
    assert "Nan, Inf or huge value" not in out + err
    assert messages and all("Nan, Inf or huge value" in m for m in messages)
    assert mujoco.get_mju_user_warning() is before  # the process-wide handler is restored
    plant.reset(Q0)
    assert plant.messages == []
