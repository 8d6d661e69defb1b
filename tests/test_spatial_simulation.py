"""Spatial robots (a URDF/MJCF description) in MuJoCo: every controller, the plant against the model, the scenarios.

The plant is MuJoCo's own reading of the description (sim.spatial_plant) and the controllers'
model the toolkit's generated code, so the start-state comparison is of two independent readings
of one file, and a tracked circle is a real closed loop through MuJoCo's physics.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from numeric import load_model  # noqa: E402
from sim.cli import main  # noqa: E402
from sim.runner import run_scenario  # noqa: E402
from sim.scenarios import CONTROLLERS  # noqa: E402
from sim.spatial_plant import SpatialPlant  # noqa: E402
from sim.spatial_robot import initial_configuration, kinematics  # noqa: E402
from symbolic.errors import ScenarioError  # noqa: E402
from symbolic.robot import load_robot  # noqa: E402

ROBOTS = ("panda-on-base", "ur5-on-base")
UR5_MJCF = Path(__file__).resolve().parent.parent / "symbolic" / "robots" / "descriptions" / "ur5-mjcf" / "ur5_on_base.xml"

#: The largest tracking error allowed on the short circle (m). The paper's real robot tracked its
#: Section 5.4 circles with an AIAE of 7.5 mm (fixed) and 8.5 mm (mobile); an ideal plant with the
#: same laws must do at least as well, at every instant, not only on average.
TRACKING_BOUND_M = 7.5e-3
#: The short circle: the small circle's 15 cm radius at the spatial slow circle's 6 s period, 1.5 s of it
#: (the ramp and a quarter lap: the tool moves ~0.2 m at up to 0.16 m/s).
SHORT_CIRCLE = {"radius": 0.15, "duration_s": 1.5}
#: MuJoCo and the toolkit read the same file independently: H, the bias forces and the tool point
#: agree to this (relative to max(1, ‖·‖)); tests/test_spatial_oracles.py holds them to 1e-9 too.
MODEL_RTOL = 1e-9


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_every_controller_tracks_a_short_circle_on_a_spatial_robot(robot: str, controller: str) -> None:
    r = run_scenario("slow-circle", controller, robot, **SHORT_CIRCLE)
    m = r.metrics
    assert r.stop_reason is None and not r.diverged and r.warnings == {}, (r.stop_reason, r.warnings)
    assert m.duration_s == pytest.approx(1.5)
    assert r.x.shape[1] == 3 and r.e.shape[1] == 3  # the task is the tool's position in space
    moved = float(np.max(np.linalg.norm(r.x - r.x[0], axis=1)))
    assert moved > 0.1, f"the tool moved only {moved:.3g} m: no circle was tracked"
    assert np.ptp(r.x[:, 2]) < 1e-3  # a horizontal circle at the tool's start height
    assert m.max_error_m < TRACKING_BOUND_M, f"{robot}/{controller}: largest error {1e3 * m.max_error_m:.3g} mm"
    assert r.plausibility == [], r.plausibility  # within the description's joint and effort limits
    if controller == "fixed":
        assert m.platform_travel_m < 1e-3  # the platform is held
    # The same fields as the paper robot's run.
    assert list(r.to_json()) == list(run_scenario("slow-circle", controller, duration_s=0.01).to_json())


@pytest.mark.parametrize("weight", ("identity", "inertia", "scaled", "selection"))
def test_every_weight_runs_the_combined_and_velocity_controllers_on_a_spatial_robot(weight: str) -> None:
    for controller in ("combined", "velocity"):
        r = run_scenario("slow-circle", controller, "panda-on-base", radius=0.15, duration_s=0.8, weight=weight)
        assert r.stop_reason is None and r.scenario_record.weight == weight
        assert r.metrics.max_error_m < TRACKING_BOUND_M


@pytest.mark.parametrize("robot", ROBOTS)
def test_mujoco_plant_and_toolkit_model_agree_at_the_start_state(robot: str) -> None:
    import mujoco

    spec, model = load_robot(robot), load_model(robot)
    q0 = initial_configuration(spec)
    dq = np.random.default_rng(7).uniform(-0.5, 0.5, spec.n)
    plant = SpatialPlant(spec, q0=q0)
    plant.reset(q0, dq)
    mujoco.mj_forward(plant.model, plant.data)
    H = np.zeros((spec.n, spec.n))
    mujoco.mj_fullM(plant.model, plant.data, H)
    Hm, Cdq, g, x, _, _ = model.terms(q0, dq)

    def close(a: np.ndarray, b: np.ndarray) -> bool:
        return float(np.linalg.norm(a - b)) <= MODEL_RTOL * max(1.0, float(np.linalg.norm(b)))

    assert close(H, Hm)  # the proxies add no mass, the servo's actuators none either
    assert close(np.array(plant.data.qfrc_bias), Cdq + g)
    assert close(plant.tool, x)
    assert np.linalg.norm(g) > 1.0  # gravity is on: the arm feels it


@pytest.mark.parametrize("robot", ROBOTS)
def test_velocity_joints_follow_the_servo(robot: str) -> None:
    spec, model = load_robot(robot), load_model(robot)
    q0 = initial_configuration(spec)
    plant = SpatialPlant(spec, q0=q0)
    command = np.array([0.2, -0.1, 0.3])
    for _ in range(500):  # 0.5 s; the arm holds itself up (gravity compensation) and keeps still
        tau = model.g(plant.q)[spec.nv:] - 20.0 * model.H(plant.q)[spec.nv:, spec.nv:] @ plant.dq[spec.nv:]
        plant.step(command, tau)
    # The platform servo (20 Hz, PI) follows a constant command: within 1 % after 0.5 s.
    assert np.allclose(plant.dq[: spec.nv], command, rtol=1e-2, atol=1e-4), plant.dq[: spec.nv]


def test_a_velocity_joint_beyond_the_base_is_servoed_like_the_base(tmp_path: Path) -> None:
    """A UR5 whose shoulder pan is velocity controlled: its servo holds its own H_ii and gravity."""
    robot = tmp_path / "ur5-shoulder.toml"
    robot.write_text(f'name = "ur5-shoulder"\ndescription = "{UR5_MJCF}"\ntool = "tool"\ntask = "position"\n'
                     'velocity = ["base_x", "base_y", "base_yaw", "shoulder_pan_joint", "shoulder_lift_joint"]\n')
    spec = load_robot(str(robot))
    q0 = initial_configuration(load_robot("ur5-on-base"))  # the same joints in the same order
    plant = SpatialPlant(spec, q0=q0)
    assert plant.nv == 5
    kin = kinematics(spec)
    tool0 = kin.tool(q0)
    for _ in range(300):  # zero velocity on every servoed joint, the arm's other joints held by gravity torques
        plant.step(np.zeros(5), _gravity(plant)[5:])
    # The shoulder lift carries the arm against gravity through its servo's integral alone: it holds.
    assert abs(plant.q[4] - q0[4]) < 1e-3
    assert np.linalg.norm(kin.tool(plant.q) - tool0) < 2e-3
    command = np.array([0.0, 0.0, 0.0, 0.4, 0.0])
    for _ in range(500):
        plant.step(command, _gravity(plant)[5:])
    assert plant.dq[3] == pytest.approx(0.4, rel=2e-2)


def _gravity(plant: SpatialPlant) -> np.ndarray:
    import mujoco

    d = mujoco.MjData(plant.model)
    d.qpos[:] = plant.q
    mujoco.mj_forward(plant.model, d)
    return np.array(d.qfrc_bias)


@pytest.mark.parametrize("controller", ("velocity", "combined"))
def test_the_wall_scenario_makes_contact_on_a_spatial_robot(controller: str) -> None:
    r = run_scenario("wall", controller, "ur5-on-base", duration_s=1.0)
    assert r.stop_reason is None
    wall = r.walls[0]
    assert r.metrics.max_wall_force_n > 10.0 and r.metrics.contact_time_s == 0.0  # a spring, not an arm contact
    # The force is the wall's spring: k times how deep the tool is in it.
    depth = max(wall.penetration(p) for p in r.x)
    assert r.metrics.max_wall_force_n == pytest.approx(wall.stiffness * depth, rel=0.05)


def test_a_run_beyond_the_descriptions_effort_limits_says_so() -> None:
    """Pressing 5 cm into the wall under velocity control asks the Panda's 12 N m wrist for more than it has."""
    r = run_scenario("wall", "velocity", "panda-on-base", duration_s=1.0)
    remarks = [p for p in r.plausibility if "effort limits" in p]
    assert len(remarks) == 1 and "panda_joint6" in remarks[0], r.plausibility
    assert r.to_json()["plausibility"] == r.plausibility


def test_a_force_on_a_named_body_of_the_description_acts() -> None:
    still = run_scenario("segment-force", "torque", "panda-on-base", duration_s=2.0, force=1e-6)
    pushed = run_scenario("segment-force", "torque", "panda-on-base", duration_s=2.0, force=20.0, force_point="panda_link5")
    assert pushed.forces[0].point == "panda_link5"
    assert pushed.metrics.arm_displacement_rad > 10 * still.metrics.arm_displacement_rad
    with pytest.raises(ScenarioError, match="seg1 ... seg7"):
        run_scenario("segment-force", "torque", "panda-on-base", duration_s=0.1, force_point="no_such_link")


def test_scenarios_that_make_no_sense_on_a_spatial_robot_are_refused_naming_what_runs(tmp_path: Path) -> None:
    from spatial_helpers import panda_on_base

    with pytest.raises(ScenarioError, match="obstacles.*runs slow-circle, fast-circle"):
        run_scenario("obstacles", "combined", "panda-on-base")
    # A pose task's orientation error is the NumPy controllers' only: no generated law, said before any compile.
    pose = tmp_path / "panda-pose.toml"
    pose.write_text(panda_on_base("panda-pose", task="pose"))
    with pytest.raises(ScenarioError, match=r"m = 2 or 3 \(a tool point\).*m = 6"):
        run_scenario("slow-circle", "combined", str(pose), backend="generated", duration_s=0.1)


def test_simulate_json_on_a_spatial_robot_has_the_paper_robot_fields(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["simulate", "--robot", "ur5-on-base", "--scenario", "slow-circle", "--controller", "combined",
                 "--duration", "0.3", "--json"])
    out, _ = capsys.readouterr()
    assert code == 0
    got = json.loads(out)
    code = main(["simulate", "--scenario", "slow-circle", "--controller", "combined", "--duration", "0.01", "--json"])
    paper = json.loads(capsys.readouterr()[0])
    assert list(got) == list(paper)
    assert got["robot"] == "ur5-on-base" and got["completed"] and not got["diverged"]
    assert (got["backend"], got["loop"]) == ("generated", "native") and got["requested_duration_s"] == 0.3
    assert got["max_error_m"] < TRACKING_BOUND_M


def test_reproduce_on_a_spatial_robot_judges_its_claims(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "rep"
    code = main(["reproduce", "--robot", "ur5-on-base", "--out", str(out), "--quick", "--no-sweeps", "--workers", "1",
                 "--scenarios", "platform-force", "--no-progress"])
    capsys.readouterr()
    assert code == 0
    claims = json.loads((out / "claims.json").read_text())
    assert claims["robot"] == "ur5-on-base"
    judged = {c["id"]: c for c in claims["claims"] if c["id"].startswith("platform-force/")}
    assert len(judged) == 3 and all(c["verdict"] != "not comparable" for c in judged.values()), judged
    assert all(r["robot"] == "ur5-on-base" for r in claims["runs"].values())
    report = (out / "report.md").read_text()
    assert "Robot `ur5-on-base`" in report and (out / "figures" / "platform-force-top.png").is_file()


def test_reproduce_refuses_a_scenario_the_robot_cannot_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["reproduce", "--robot", "panda-on-base", "--out", str(tmp_path / "rep"), "--scenarios", "obstacles"])
    assert code == 2 and "does not run on the spatial robot" in capsys.readouterr().err


def test_the_initial_configuration_is_inside_the_limits_and_puts_the_tool_ahead_of_the_arm() -> None:
    for robot in ("panda-on-base", "kinova-on-base", "ur5-on-base"):
        spec = load_robot(robot)
        kin = kinematics(spec)
        q0 = initial_configuration(spec)
        inside = (q0 >= kin.lower) & (q0 <= kin.upper)
        assert inside.all(), robot
        tool, root = kin.tool(q0), kin.root(q0)
        assert tool - root == pytest.approx([0.5 * kin.reach, 0.0, 0.0], abs=1e-6)
        sv = np.linalg.svd(load_model(robot).J(q0)[:, spec.nv:], compute_uv=False)
        assert sv[-1] / sv[0] > 0.2, f"{robot}: the arm starts near a singularity ({sv})"
        assert math.isfinite(kin.reach) and 0.5 < kin.reach < 1.5


#: A pose task's orientation error bound (rad): the tracking bound at the arm's ~1 m reach.
ORIENTATION_BOUND_RAD = TRACKING_BOUND_M / 1.0


def test_a_pose_tasks_error_is_the_rotation_from_the_tool_to_the_reference() -> None:
    from numeric.control_laws import task_error
    from numeric.orientation import orientation_error, rotation_from_vector

    rng = np.random.default_rng(3)
    for i in range(2000):
        a, b = (v * rng.uniform(0, 3.0) / np.linalg.norm(v) for v in rng.normal(size=(2, 3)))
        if i % 3 == 0:
            b = a + 1e-9 * rng.normal(size=3)  # next to the reference
        if i % 3 == 1:
            a = 1e-10 * a  # near the identity
        r, x = np.r_[1.0, 2.0, 3.0, a], np.r_[0.5, 2.5, 3.0, b]
        e = task_error(r, x)
        assert e[:3] == pytest.approx([0.5, -0.5, 0.0])
        oracle = orientation_error(rotation_from_vector(a), rotation_from_vector(b))
        assert np.linalg.norm(e[3:] - oracle) < 1e-13, (a, b)


@pytest.mark.parametrize("controller", ("velocity", "combined"))
def test_a_pose_task_holds_the_start_orientation_while_tracking_the_circle(tmp_path: Path, controller: str) -> None:
    robot = tmp_path / "ur5-pose.toml"
    robot.write_text(f'name = "ur5-pose"\ndescription = "{UR5_MJCF}"\ntool = "tool"\ntask = "pose"\n'
                     'velocity = ["base_x", "base_y", "base_yaw"]\n')
    r = run_scenario("slow-circle", controller, str(robot), **SHORT_CIRCLE)
    out = r.to_json()
    assert r.stop_reason is None and r.e.shape[1] == 6
    assert float(np.max(np.linalg.norm(r.x[:, :3] - r.x[0, :3], axis=1))) > 0.1
    assert np.ptp(r.x[:, 3:], axis=0).max() < ORIENTATION_BOUND_RAD  # the orientation is held
    assert out["max_error_m"] < TRACKING_BOUND_M  # of the position
    assert out["max_orientation_error_rad"] < ORIENTATION_BOUND_RAD
