"""``combined-control simulate``: its JSON contract, plots, exit codes and foreign robot files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from sim.cli import main
from sim.runner import run_scenario
from symbolic import load_robot

FIELDS = ("scenario", "controller", "robot", "duration_s", "aiae_m", "max_error_m", "final_error_m", "max_force_n",
          "platform_travel_m", "platform_displacement_m", "arm_displacement_rad", "diverged", "wall_s", "realtime_factor")


def simulate(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, dict | None, str]:
    code = main(["simulate", *args])
    out, err = capsys.readouterr()
    return code, (json.loads(out) if "--json" in args and out else None), err


def test_json_has_the_contract_fields_and_matches_the_python_api(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = simulate(capsys, "--scenario", "small-circle", "--controller", "fixed", "--duration", "1", "--json")
    assert code == 0 and out is not None
    assert tuple(out)[: len(FIELDS)] == FIELDS
    api = run_scenario("small-circle", "fixed", duration_s=1.0).to_json()
    for key in FIELDS:
        if key not in ("wall_s", "realtime_factor"):
            assert out[key] == api[key], key
    assert out["diverged"] is False and out["duration_s"] == 1.0


def test_stdout_holds_only_the_json_object_in_a_fresh_process() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "sim.cli", "simulate", "--scenario", "wall", "--controller", "torque", "--duration", "0.5", "--json"],
        capture_output=True, text=True, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)  # the whole of stdout parses as one object
    assert out["scenario"] == "wall" and out["max_force_n"] > 0


def test_options_reach_the_run(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = simulate(capsys, "--scenario", "slow-circle", "--controller", "combined", "--json", "--duration", "0.4",
                            "--radius", "0.5", "--period", "2", "--kp", "400", "--kd", "40", "--kn", "5", "--weight", "scaled",
                            "--k", "5", "--rate", "500", "--seed", "3")
    assert code == 0 and out is not None
    assert (out["kp"], out["kd"], out["kn"], out["weight"], out["k"], out["rate_hz"], out["seed"]) == (400.0, 40.0, 5.0, "scaled", 5.0, 500.0, 3)
    assert out["duration_s"] == pytest.approx(0.4)


def test_plot_writes_a_png(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    png = tmp_path / "obstacles.png"
    code, _, _ = simulate(capsys, "--scenario", "obstacles", "--controller", "combined", "--duration", "1", "--plot", str(png))
    assert code == 0
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_unknown_scenario_and_controller_exit_2_listing_the_known_ones(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = simulate(capsys, "--scenario", "circle", "--controller", "combined")
    assert code == 2 and "known scenarios: slow-circle" in err
    code, _, err = simulate(capsys, "--scenario", "wall", "--controller", "pid")
    assert code == 2 and "known controllers: velocity, torque, combined, fixed" in err


def test_divergence_exits_3_with_the_state_and_the_json(capsys: pytest.CaptureFixture[str]) -> None:
    # K_p T² = 1000 > 2 (1 + K_d T): the sampled task loop is unstable (numeric.sampled_loop).
    code, out, err = simulate(capsys, "--scenario", "large-circle", "--controller", "torque", "--kp", "1e9", "--json")
    assert code == 3
    assert out is not None and out["diverged"] is True and out["duration_s"] < 1.0
    assert "diverged" in err and "q = [" in err


def test_a_robot_file_nobody_wrote_into_the_tests_runs(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    d = load_robot("paper").to_dict()
    d.pop("assumptions")
    d["name"] = "three-links"
    d["platform"].update(mass=80.0, inertia=3.0, mount=[0.1, 0.05])
    d["arm"] = [{"length": 0.4, "mass": 2.0, "com": 0.2, "inertia": 0.03},
                {"length": 0.3, "mass": 1.0, "com": 0.15, "inertia": 0.008},
                {"length": 0.2, "mass": 0.4, "com": 0.1, "inertia": 0.0015}]
    from symbolic import robot_from_dict

    path = tmp_path / "three.toml"
    path.write_text(robot_from_dict(d).to_toml())
    for scenario, controller in (("large-circle", "combined"), ("wall", "velocity"), ("segment-force", "torque")):
        code, out, err = simulate(capsys, "--scenario", scenario, "--controller", controller, "--robot", str(path),
                                  "--duration", "0.5", "--json")
        assert code == 0, err
        assert out is not None and out["robot"] == str(path) and not out["diverged"]


def test_a_condition_limit_stops_the_fixed_arm_at_its_workspace_boundary_with_exit_4(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # Without the limit the fixed arm follows the circle past full stretch until MuJoCo diverges
    # (13.0 s); with it the controller stops first, as the paper's manipulator does (Fig. 17).
    code = main(["simulate", "--scenario", "large-circle", "--controller", "fixed", "--json",
                 "--duration", "14", "--max-condition", "1e5"])
    out = json.loads(capsys.readouterr().out)
    assert code == 4
    assert not out["diverged"]
    assert 12.0 < out["duration_s"] < 13.005
    assert "SingularityError" in out["stop_reason"]


def test_a_condition_limit_of_one_or_less_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "--scenario", "small-circle", "--controller", "fixed", "--max-condition", "1"]) == 2
    assert "option --max-condition must be a finite number > 1" in capsys.readouterr().err
