"""Bad command-line input is a named error with exit code 2 before any long work (issue 7).

Each case of the issue is here: the value, the flag the message must name and what it must say
is valid. The expensive work (a simulation, a reproduce, a derivation) is replaced by a stub that
fails the test if it is reached, so a case passes only when it is refused before the work.
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sim.cli import main
from sim.run_limits import MAX_PHYSICS_STEPS, check_run, sample_floats
from sim.scenarios import apply_options, get_scenario
from symbolic.errors import ScenarioError
from symbolic.robot import load_robot

HUGE = str(2**70)
# The run_scenario names a message must not show when the value came from a flag.
INTERNAL = ("duration_s", "rate_hz", "ramp_s", "record_hz", "servo_delay_steps", "servo_bandwidth_hz",
            "servo_command_rate_hz", "mass_scale", "max_condition", "sonar_noise", "force_point")


class Reached(AssertionError):
    """The expensive work was started although the input should have been refused."""


def _never(*args: Any, **kwargs: Any) -> Any:
    raise Reached(f"the work started with {args} {kwargs}")


@pytest.fixture
def no_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every command's expensive work fails the test if it is reached."""
    import numeric.derive_all
    import sim.reproduce
    import sim.runner

    monkeypatch.setattr(sim.runner, "run_scenario", _never)
    monkeypatch.setattr(sim.reproduce, "reproduce", _never)
    monkeypatch.setattr(numeric.derive_all, "derive_all", _never)


SIMULATE_CASES = [
    # the cases
    (["--duration", "1e9"], "--duration", "at most 1e+08"),
    (["--rate", "1e9"], "--rate", "at most 1e+08"),
    (["--substeps", HUGE], "--substeps", "from 1 to 1e+08"),
    (["--servo-delay", HUGE], "--servo-delay", "from 0 to 21000"),
    (["--ramp", "nan"], "--ramp", ">= 0 s"),
    (["--ramp", "inf"], "--ramp", ">= 0 s"),
    (["--record-hz", "-1"], "--record-hz", "from 1 / --duration"),
    (["--record-hz", "nan"], "--record-hz", "to --rate = 1000 Hz"),
    # found while fixing them
    (["--duration", "nan"], "--duration", "finite number > 0 s"),
    (["--duration", "1e-6"], "--duration", "shorter than one control period"),
    (["--duration", "1e4", "--record-hz", "1000"], "--record-hz", "at most 1 GiB"),
    (["--duration", "1e5"], "--duration", "at most 1 GiB"),
    (["--period", "1e308"], "--period", "rescales the ramp"),
    (["--laps", "1e308"], "--duration", "--laps × --period"),
    (["--radius", "-1"], "--radius", "finite number > 0 m"),
    (["--kp=-inf"], "--kp", ">= 0"),
    (["--seed", "-1"], "--seed", "integer >= 0"),
    (["--weight", "heavy"], "--weight", "identity, inertia"),
    (["--servo-bandwidth", "nan"], "--servo-bandwidth", "finite number > 0"),
    (["--servo-command-rate", "7"], "--servo-command-rate", "whole number of times"),
    (["--mass-scale", "inf"], "--mass-scale", "finite number > 0"),
    (["--damping", "-1"], "--damping", ">= 0"),
    (["--max-condition", "nan"], "--max-condition", "> 1"),
]


@pytest.mark.parametrize("args, flag, valid", SIMULATE_CASES, ids=[" ".join(c[0]) for c in SIMULATE_CASES])
def test_a_bad_simulate_option_exits_2_naming_its_flag_before_the_run(
    no_work: None, capsys: pytest.CaptureFixture[str], args: list[str], flag: str, valid: str
) -> None:
    assert main(["simulate", "--scenario", "small-circle", "--controller", "combined", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("combined-control simulate: error: ")
    assert flag in err and valid in err, err
    assert not [name for name in INTERNAL if name in err], err


@pytest.mark.parametrize("scenario, args, flag, valid", [
    ("segment-force", ["--force-point", "seg99"], "--force-point", "seg1, seg2"),
    ("segment-force", ["--force-point", "seg" + "9" * 5000], "--force-point", "seg1, seg2"),
    ("segment-force", ["--force", "1e999"], "--force", "finite number > 0 N"),
    ("wall", ["--wall-stiffness", "nan"], "--wall-stiffness", "finite number > 0 N/m"),
    ("obstacles", ["--sonar-noise", "-1"], "--sonar-noise", ">= 0 m"),
    ("obstacles", ["--sonar-noise", "nan"], "--sonar-noise", ">= 0 m"),
    ("slow-circle", ["--force", "5"], "--force", "has no external force"),
    ("slow-circle", ["--wall-stiffness", "1000"], "--wall-stiffness", "has no wall"),
])
def test_bad_environment_options_exit_2_naming_their_flag(
    no_work: None, capsys: pytest.CaptureFixture[str], scenario: str, args: list[str], flag: str, valid: str
) -> None:
    assert main(["simulate", "--scenario", scenario, "--controller", "combined", *args]) == 2
    err = capsys.readouterr().err
    assert flag in err and valid in err and len(err) < 1000, err[:1000]


def test_the_python_api_names_its_own_options(no_work: None) -> None:
    with pytest.raises(ScenarioError, match=r"options duration_s 1e\+09 s × rate_hz"):
        apply_options(get_scenario("small-circle"), duration_s=1e9)
    with pytest.raises(ScenarioError, match="option ramp_s must be a finite number >= 0"):
        apply_options(get_scenario("small-circle"), ramp_s=math.nan)
    with pytest.raises(ScenarioError, match="option servo_delay_steps must be an integer from 0 to"):
        apply_options(get_scenario("small-circle"), servo_delay_steps=2**70)
    sc = get_scenario("small-circle")
    with pytest.raises(ScenarioError, match="option record_hz must be a number from 1 / duration_s"):
        check_run(sc, load_robot("paper"), {"record_hz": math.nan})
    with pytest.raises(ScenarioError, match="option q0 must be 7 finite numbers"):
        check_run(sc, load_robot("paper"), {"q0": [0.0, 1.0]})


def test_the_limits_admit_every_paper_scenario() -> None:
    from sim.scenarios import SCENARIOS

    spec = load_robot("paper")
    for name, scenario in SCENARIOS.items():
        sc = apply_options(scenario)
        assert sc.duration_s * sc.rate_hz * sc.substeps < MAX_PHYSICS_STEPS / 100, name
        check_run(sc, spec, {})


def test_the_memory_model_counts_what_the_recorder_allocates() -> None:
    from sim.loops import Recorder

    for n, steps, every in ((4, 100, 1), (7, 1000, 3), (11, 57, 10)):
        rec = Recorder(steps, every, n)
        allocated = sum(a.nbytes for a in rec.data.values())
        assert allocated == (steps // every + 2) * 8 * sample_floats(n)


def test_values_at_the_limits_still_run(capsys: pytest.CaptureFixture[str]) -> None:
    # 50 control steps: a delay of all 50 samples and a sample every step are what the run can use.
    code = main(["simulate", "--scenario", "small-circle", "--controller", "combined", "--duration", "0.05",
                 "--servo-delay", "50", "--record-hz", "1000", "--ramp", "0", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["duration_s"] == pytest.approx(0.05)


# ----------------------------------------------------------------------------- paths
def test_reproduce_into_a_path_below_a_file_exits_2_before_any_run(
    no_work: None, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    (tmp_path / "passwd").write_text("root:x:0:0\n")
    assert main(["reproduce", "--out", str(tmp_path / "passwd" / "x"), "--quick", "--scenarios", "wall"]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "passwd is a file, not a folder" in err


@pytest.mark.parametrize("make", ["file", "figures-file", "report-dir"])
def test_reproduce_into_an_existing_file_or_a_blocked_folder_exits_2(
    no_work: None, capsys: pytest.CaptureFixture[str], tmp_path: Path, make: str
) -> None:
    out = tmp_path / "out"
    if make == "file":
        out.write_text("")
    else:
        out.mkdir()
        (out / "figures").write_text("") if make == "figures-file" else (out / "report.md").mkdir()
    assert main(["reproduce", "--out", str(out), "--quick", "--scenarios", "wall"]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and ("not a folder" in err or "is a folder" in err), err


@pytest.mark.parametrize("workers", ["0", "-1", HUGE])
def test_reproduce_refuses_a_worker_count_beyond_the_machine(
    no_work: None, capsys: pytest.CaptureFixture[str], tmp_path: Path, workers: str
) -> None:
    assert main(["reproduce", "--out", str(tmp_path), "--workers", workers]) == 2
    assert "--workers must be a positive integer" in capsys.readouterr().err


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc is Linux's")
def test_an_output_folder_that_cannot_be_written_in_exits_2(no_work: None, capsys: pytest.CaptureFixture[str]) -> None:
    # /proc refuses new files even to root, for whom permission bits are no test.
    assert main(["reproduce", "--out", "/proc/combined-control-out"]) == 2
    assert "cannot write in /proc" in capsys.readouterr().err


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes into any folder")
def test_a_read_only_folder_exits_2(no_work: None, capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    assert main(["simulate", "--scenario", "wall", "--controller", "combined", "--plot", str(locked / "p.png")]) == 2
    assert "cannot write in" in capsys.readouterr().err


@pytest.mark.parametrize("plot, message", [
    ("/nonexistent-folder/p.png", "its folder /nonexistent-folder does not exist"),
    ("{tmp}", "is a folder; give a file's path"),
    ("{tmp}/p.txt", "cannot write a .txt file"),
    ("{tmp}/file/p.png", "is not a folder"),
    ("", "an empty path"),
])
def test_simulate_checks_its_plot_path_before_the_run(
    no_work: None, capsys: pytest.CaptureFixture[str], tmp_path: Path, plot: str, message: str
) -> None:
    (tmp_path / "file").write_text("")
    args = ["simulate", "--scenario", "wall", "--controller", "combined", "--plot", plot.format(tmp=tmp_path)]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "--plot" in err and message in err, err


def test_derive_checks_its_out_folder_before_deriving(no_work: None, capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    (tmp_path / "model").write_text("")
    assert main(["derive", "--out", str(tmp_path / "model")]) == 2
    assert "--out" in capsys.readouterr().err


@pytest.mark.parametrize("args", [["--seed", "-1"], ["--speed", "1e308"], ["--speed", "inf"], ["--samples", HUGE],
                                  ["--lyapunov-states", HUGE], ["--seed", "9" * 5000]])
def test_bad_verify_options_are_usage_errors_naming_the_flag(capsys: pytest.CaptureFixture[str], args: list[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["verify", *args])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {args[0]}: must be" in err and len(err) < 2000


# ----------------------------------------------------------------------------- the report a person reads
def test_simulate_prints_mm_and_n_and_where_the_plot_went(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    png = tmp_path / "wall.png"
    assert main(["simulate", "--scenario", "wall", "--controller", "combined", "--duration", "0.3", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    rows = dict(line.split(None, 1) for line in out.splitlines() if not line.startswith("wrote"))
    assert rows["aiae"].endswith(" mm") and rows["max_error"].endswith(" mm") and rows["max_force"].endswith(" N")
    assert rows["platform_travel"].endswith(" m") and rows["rate"] == "1000 Hz"
    assert float(rows["max_error"].split()[0]) > 1.0  # the wall stops a 5 cm move: millimetres, not metres
    assert f"wrote the plot {png}" in out and png.read_bytes()[:4] == b"\x89PNG"


def test_with_json_the_plot_path_goes_to_stderr_and_stdout_stays_one_object(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    png = tmp_path / "wall.png"
    assert main(["simulate", "--scenario", "wall", "--controller", "combined", "--duration", "0.1", "--plot", str(png),
                 "--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert "aiae_m" in out and "max_force_n" in out  # the JSON keeps its field names and SI units
    assert f"wrote the plot {png}" in captured.err


def test_a_plot_that_fails_after_the_run_keeps_the_metrics(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sim.plotting

    def disk_full(*args: Any, **kwargs: Any) -> Path:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(sim.plotting, "plot_result", disk_full)
    code = main(["simulate", "--scenario", "wall", "--controller", "combined", "--duration", "0.05", "--json",
                 "--plot", str(tmp_path / "p.png")])
    captured = capsys.readouterr()
    assert code == 1
    assert np.isfinite(json.loads(captured.out)["aiae_m"])
    assert "could not write the plot" in captured.err and "No space left" in captured.err


def test_the_longest_admitted_command_delay_costs_no_more_per_step_than_a_short_one() -> None:
    import time

    from sim.servo import CommandPath, VelocityServo

    spec = load_robot("paper")
    walls: list[float] = []
    for delay in (1, 10**6):  # 10⁶ samples: within the limits (a 1000 s run at 1 kHz)
        path = CommandPath(VelocityServo(delay_steps=delay), spec, 1000.0)
        u = np.ones(3)
        start = time.perf_counter()
        for _ in range(20_000):
            path(u)
        walls.append(time.perf_counter() - start)
    # A list's pop(0) moved the whole line every sample: ~100 times slower at 10⁶.
    assert walls[1] < 10 * walls[0] + 0.5, walls
