"""``combined-control sweep`` on real Dask clusters: the table, restarts, a killed worker, --scheduler, bad input.

Every cluster here is real: worker processes (``processes=True``) running MuJoCo, a killed
worker's process killed with SIGKILL, a ``dask scheduler`` and two ``dask worker`` processes
started as a user would. Runs are 0.3 s of the small circle (about 0.5 s of wall time each,
once a worker has imported the toolkit), so the file's time goes mostly to starting workers.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import fields
from pathlib import Path
from typing import Any, Iterator

import pytest

from sim.cli import main
from sim.sweep import SweepError, plan_runs, read_rows, run_sweep
from sim.sweep.space import STRUCTURED, Range, option_kind, parse_grid, sweepable_options
from sim.sweep.table import RESULT_COLUMNS, columns_for

SHORT = {"duration_s": 0.3}
GAINS = {"kp": [100.0, 1000.0], "kd": [20.0, 160.0]}
CLI_GAINS = ["--grid", "kp=100,1000", "--grid", "kd=20,160", "--set", "duration=0.3"]
#: Bound on any wait for a cluster (a worker's first run imports the toolkit: ~20 s on a loaded machine).
WAIT_S = 180


def _ids(path: Path) -> list[str]:
    return [row["run_id"] for row in read_rows(path)]


def _planned_ids(**kwargs: Any) -> set[str]:
    from sim.sweep import check_runs

    runs, _ = plan_runs("small-circle", kwargs.pop("controller", "combined"), **kwargs)
    return {r.run_id for r in check_runs(runs)}


@pytest.fixture(scope="module")
def cluster() -> Iterator[str]:
    """The address of a 2-worker LocalCluster, started by the code a sweep without --scheduler runs."""
    from sim.sweep.engine import connect

    with connect(None, 2) as client:
        assert len(client.nthreads()) == 2 and set(client.nthreads().values()) == {1}
        yield str(client.scheduler.address)


# ----------------------------------------------------------------------------- the table
def test_a_grid_on_a_local_cluster_writes_one_row_a_run_and_its_plots(tmp_path, capsys, cluster):
    out = tmp_path / "gains.csv"
    code = main(["sweep", "--scenario", "small-circle", "--controller", "combined", *CLI_GAINS,
                 "--scheduler", cluster, "--out", str(out), "--json"])
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert code == 0, summary
    assert "runs" not in captured.err  # no progress with --json unless asked
    assert (summary["runs"], summary["ran"], summary["already"], summary["failed"]) == (4, 4, 0, 0)
    assert summary["workers"] == 2
    rows = read_rows(out)
    assert sorted(r["run_id"] for r in rows) == sorted(_planned_ids(grid=GAINS, fixed=SHORT))
    assert list(rows[0]) == list(columns_for(("kp", "kd", "duration_s")))
    assert {(float(r["kp"]), float(r["kd"])) for r in rows} == {(a, b) for a in GAINS["kp"] for b in GAINS["kd"]}
    for r in rows:
        assert r["completed"] == "True" and r["diverged"] == "False"
        assert float(r["simulated_s"]) == pytest.approx(0.3)
        assert 0 < float(r["aiae_m"]) < 1e-3  # the small circle is tracked to well under a millimetre
    # Stiffer gains track better: the oracle is the closed loop's own error dynamics.
    by_gain = {(float(r["kp"]), float(r["kd"])): float(r["aiae_m"]) for r in rows}
    assert by_gain[(1000.0, 20.0)] < by_gain[(100.0, 20.0)]
    (plot,) = summary["plots"]
    assert plot.endswith("gains-stability.png") and Path(plot).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_restarted_sweep_runs_only_what_its_table_lacks_and_drops_a_cut_last_line(tmp_path, cluster):
    out = tmp_path / "t.csv"
    first = run_sweep("small-circle", "combined", grid={"kp": [100.0, 1000.0]}, fixed=SHORT, out=out,
                      scheduler=cluster, progress=False)
    assert (first.runs, first.ran, first.already, first.failed) == (2, 2, 0, ())
    kept = out.read_bytes()
    with open(out, "ab") as f:  # a sweep killed while writing its third row
        f.write(b"0123456789abcdef,small-circle,combined,paper,400.0,0.3,0.3,1.2e-")
    again = run_sweep("small-circle", "combined", grid={"kp": [100.0, 400.0, 1000.0]}, fixed=SHORT, out=out,
                      scheduler=cluster, progress=False)
    assert (again.runs, again.ran, again.already, again.failed) == (3, 1, 2, ())
    data = out.read_bytes()
    assert data.startswith(kept), "the rows already there were rewritten"
    ids = _ids(out)
    assert len(ids) == len(set(ids)) == 3 and "0123456789abcdef" not in ids
    done = run_sweep("small-circle", "combined", grid={"kp": [100.0, 400.0, 1000.0]}, fixed=SHORT, out=out,
                     scheduler="tcp://127.0.0.1:1", progress=False)  # nothing to run: no scheduler is asked
    assert (done.ran, done.already) == (0, 3) and out.read_bytes() == data


def test_a_worker_killed_mid_sweep_loses_no_run_and_writes_none_twice(tmp_path, cluster):
    from distributed import Client

    out = tmp_path / "kill.csv"
    grid = {"kp": [100.0, 300.0, 1000.0], "kd": [20.0, 60.0, 160.0]}
    fixed = {"duration_s": 0.5}
    result: list[Any] = []
    errors: list[BaseException] = []

    def sweep() -> None:
        try:
            result.append(run_sweep("small-circle", "combined", grid=grid, fixed=fixed, out=out,
                                    scheduler=cluster, progress=False, plots=False))
        except BaseException as exc:  # noqa: BLE001 - handed to the test thread
            errors.append(exc)

    thread = threading.Thread(target=sweep, daemon=True)
    thread.start()
    with Client(cluster) as client:
        deadline = time.monotonic() + WAIT_S
        while not (out.exists() and len(_ids(out)) >= 2):  # both workers warm, runs under way
            assert time.monotonic() < deadline and thread.is_alive(), errors
            time.sleep(0.2)
        processing = {w: keys for w, keys in client.processing().items() if keys}
        assert processing, "no worker had a run to lose"
        victim, keys = next(iter(processing.items()))
        os.kill(client.run(os.getpid, workers=[victim])[victim], signal.SIGKILL)
    thread.join(WAIT_S)
    assert not thread.is_alive() and not errors, errors
    (summary,) = result
    assert summary.failed == () and summary.runs == 9
    ids = _ids(out)
    assert len(ids) == len(set(ids)), "a run was written twice"
    assert set(ids) == _planned_ids(grid=grid, fixed=fixed)
    lost = {str(k).removeprefix("sweep-run-") for k in keys}
    assert lost <= set(ids), "the killed worker's runs were not redone"


def test_a_run_that_raises_on_its_worker_is_a_failure_without_a_row(tmp_path, cluster):
    from distributed import Client

    from sim.sweep import Run, SweepTable
    from sim.sweep.engine import _submit

    good, _ = plan_runs("small-circle", "combined", grid={"kp": [100.0]}, fixed=SHORT)
    bad = Run("no-such-scenario", "combined", "paper", (("kp", 100.0),))  # never checked: raises on the worker
    out = tmp_path / "f.csv"
    with Client(cluster) as client, SweepTable(out, columns_for(("kp", "duration_s"))) as table:
        failures = _submit(client, [*good, bad], table, retries=1, progress=False)
    (failure,) = failures
    assert failure.run_id == bad.run_id and failure.error.startswith("ScenarioError: ") and "no-such-scenario" in failure.error
    assert _ids(out) == [good[0].run_id]


def test_a_table_being_written_by_one_sweep_is_refused_to_another(tmp_path):
    from sim.sweep import SweepTable

    columns = columns_for(("kp",))
    with SweepTable(tmp_path / "t.csv", columns):
        with pytest.raises(SweepError, match="being written by another sweep"):
            SweepTable(tmp_path / "t.csv", columns)
    with SweepTable(tmp_path / "t.csv", columns) as table:  # released on close
        assert table.rows_before == 0


# ----------------------------------------------------------------------------- --scheduler
def _stop(proc: subprocess.Popen[bytes]) -> None:
    """End a process this test started, and its children (its own session)."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(15)


def test_sweep_on_a_separately_started_dask_scheduler_and_two_workers(tmp_path, capsys):
    from distributed import Client

    dask = str(Path(sys.executable).parent / "dask")
    file = tmp_path / "scheduler.json"
    procs = []
    try:
        procs.append(subprocess.Popen([dask, "scheduler", "--port", "0", "--no-dashboard", "--scheduler-file", str(file)],
                                      cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      start_new_session=True))
        deadline = time.monotonic() + WAIT_S
        while not file.exists():
            assert time.monotonic() < deadline and procs[0].poll() is None, "the scheduler did not start"
            time.sleep(0.2)
        for _ in range(2):
            procs.append(subprocess.Popen([dask, "worker", "--scheduler-file", str(file), "--nthreads", "1",
                                           "--no-dashboard"], cwd=tmp_path, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL, start_new_session=True))
        with Client(scheduler_file=str(file), timeout="60s") as client:
            client.wait_for_workers(2, timeout=WAIT_S)
            address = client.scheduler.address
        out = tmp_path / "remote.csv"
        code = main(["sweep", "--scenario", "small-circle", "--controller", "combined", "--grid", "kp=100,1000",
                     "--set", "duration=0.3", "--scheduler", address, "--out", str(out), "--json"])
        summary = json.loads(capsys.readouterr().out)
        assert code == 0, summary
        assert (summary["ran"], summary["workers"], summary["scheduler"]) == (2, 2, address)
        assert sorted(_ids(out)) == sorted(_planned_ids(grid={"kp": [100.0, 1000.0]}, fixed=SHORT))
    finally:
        for proc in reversed(procs):
            _stop(proc)


# ----------------------------------------------------------------------------- planning
def test_sweepable_option_kinds_match_the_records_that_hold_them():
    from sim.scenarios import Circle, Scenario
    from sim.scenario_options import ARM_SERVO_OPTIONS, SERVO_OPTIONS
    from sim.servo import PlatformServo, VelocityServo

    declared = {f.name: str(f.type) for f in fields(Scenario)} | {f.name: str(f.type) for f in fields(Circle)}
    declared |= {opt: {f.name: str(f.type) for f in fields(PlatformServo)}[name] for opt, name in SERVO_OPTIONS.items()}
    declared |= {opt: {f.name: str(f.type) for f in fields(VelocityServo)}[name] for opt, name in ARM_SERVO_OPTIONS.items()}
    checked = 0
    for name in sweepable_options():
        if name in declared:
            assert declared[name].split(" | ")[0] == option_kind(name).__name__, name
            checked += 1
    assert checked > 30
    assert not set(sweepable_options()) & STRUCTURED


def test_a_run_id_depends_on_the_values_not_their_spelling():
    (a,), _ = plan_runs("small-circle", "combined", grid={"kp": [100]})
    (b,), _ = plan_runs("small-circle", "combined", grid={"kp": ["100.0"]})
    (c,), _ = plan_runs("small-circle", "combined", grid={"kp": [100.5]})
    (d,), _ = plan_runs("small-circle", "torque", grid={"kp": [100]})
    assert a.run_id == b.run_id and len({a.run_id, c.run_id, d.run_id}) == 3
    runs, columns = plan_runs("small-circle", "combined", grid={"kp": [1, 2, 1], "kd": [3, 4]}, fixed={"seed": 2})
    assert len(runs) == 4 and columns == ("kp", "kd", "seed")


def test_samples_are_seeded_and_inside_their_ranges():
    ranges = {"mass_scale": Range.parse("mass_scale", "log:0.5:2"), "kp": Range.parse("kp", "100:1000"),
              "servo_delay_steps": Range.parse("servo_delay_steps", "0:2")}
    runs, _ = plan_runs("small-circle", None, grid={"controller": ["torque", "combined"]}, ranges=ranges,
                        samples=200, seed=7)
    again, _ = plan_runs("small-circle", None, grid={"controller": ["torque", "combined"]}, ranges=ranges,
                         samples=200, seed=7)
    other, _ = plan_runs("small-circle", None, grid={"controller": ["torque", "combined"]}, ranges=ranges,
                         samples=200, seed=8)
    assert [r.run_id for r in runs] == [r.run_id for r in again] != [r.run_id for r in other]
    assert len(runs) == 400
    draws = [dict(r.options) for r in runs if r.controller == "torque"]
    assert draws == [dict(r.options) for r in runs if r.controller == "combined"]  # the same draws at each point
    mass = [d["mass_scale"] for d in draws]
    assert all(0.5 <= m <= 2 for m in mass)
    # Log-uniform: as many draws below 1 as above (log 0.5 .. log 2 is symmetric about 0).
    assert abs(sum(m < 1 for m in mass) - 100) < 30
    assert {d["servo_delay_steps"] for d in draws} == {0, 1, 2}
    assert all(100 <= d["kp"] <= 1000 for d in draws)


def test_spaced_grid_values():
    assert parse_grid("kp", "100:1000:4") == [100.0, 400.0, 700.0, 1000.0]
    assert parse_grid("mass_scale", "log:0.5:2:3") == pytest.approx([0.5, 1.0, 2.0])
    assert parse_grid("seed", "0:4:3") == [0, 2, 4]
    assert parse_grid("weight", "inertia,scaled") == ["inertia", "scaled"]
    with pytest.raises(SweepError, match="integers"):
        parse_grid("seed", "0:1:3")


# ----------------------------------------------------------------------------- bad input
class Reached(AssertionError):
    """A cluster was asked for although the input should have been refused."""


@pytest.fixture
def no_cluster(monkeypatch: pytest.MonkeyPatch) -> None:
    import sim.sweep.engine

    def never(*args: Any, **kwargs: Any) -> Any:
        raise Reached(f"a cluster was started with {args} {kwargs}")

    monkeypatch.setattr(sim.sweep.engine, "connect", never)


def _other_sweeps_table(path: Path) -> str:
    with open(path, "w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerow(columns_for(("kd",)))
    return str(path)


BAD = [
    (["--grid", "bogus=1,2"], "'bogus' is not an option a sweep can vary"),
    (["--grid", "kp=-1,100"], "option kp must be a finite number >= 0"),
    (["--grid", "kp=fast"], "kp takes a number, got 'fast'"),
    (["--grid", "seed=1.5"], "seed takes an integer"),
    (["--grid", "weight=inertia,heavy"], "option weight must be one of"),
    (["--grid", "kp=1", "--set", "duration=1e9"], "at most 1e+08"),
    (["--grid", "mass_scale=0,1"], "option mass_scale must be a finite number > 0"),
    (["--grid", "servo-delay=2,100000"], "option servo_delay_steps must be an integer from 0 to"),
    (["--grid", "robot=paper,nosuchrobot"], "no shipped robot named 'nosuchrobot'"),
    (["--grid", "robot=paper", "--robot", "paper"], "the robot is both given"),
    (["--samples", "4", "--range", "kp=10:1"], "finite LO < HI"),
    (["--samples", "4", "--range", "mass_scale=log:0:2"], "needs LO > 0"),
    (["--samples", "4", "--range", "weight=1:2"], "has no range"),
    (["--samples", "4"], "go together"),
    (["--grid", "kp"], "give NAME="),
    (["--grid", "kp=1", "--grid", "kp=2"], "given twice"),
    (["--grid", "controller=torque,combined"], "both given"),
    (["--grid", "kp=1", "--workers", "0"], "--workers must be an integer from 1"),
    (["--grid", "kp=1", "--out", "/nonexistent-folder/t.csv"], "--out /nonexistent-folder/t.csv: its folder"),
    (["--grid", "kp=1", "--out", "{tmp}/t.txt"], "cannot write a .txt file"),
    (["--grid", "kp=1", "--out", "{tmp}"], "is a folder"),
    (["--grid", "kp=1", "--out", "{other}"], "is the table of another sweep"),
]


@pytest.mark.parametrize("extra, message", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_is_a_named_error_with_exit_2_before_any_run(extra, message, tmp_path, capsys, no_cluster):
    other = _other_sweeps_table(tmp_path / "other.csv")
    extra = [a.format(tmp=tmp_path, other=other) for a in extra]
    argv = ["sweep", "--scenario", "small-circle", "--controller", "combined",
            "--out", str(tmp_path / "s.csv"), *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("combined-control sweep: error: ") and message in err, err
    assert not (tmp_path / "s.csv").exists() or "--out" in extra
    assert Path(other).read_text().count("\n") == 1  # another sweep's table is left as it was


def test_a_bad_robot_file_and_an_unknown_scenario_are_refused_before_any_run(tmp_path, capsys, no_cluster):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 3\n")
    assert main(["sweep", "--scenario", "small-circle", "--controller", "combined", "--robot", str(bad),
                 "--grid", "kp=1,2", "--out", str(tmp_path / "s.csv")]) == 2
    assert "bad.toml" in capsys.readouterr().err
    assert main(["sweep", "--scenario", "no-such", "--controller", "combined", "--grid", "kp=1,2",
                 "--out", str(tmp_path / "s.csv")]) == 2
    assert "no-such" in capsys.readouterr().err


def test_an_unreachable_scheduler_is_a_named_error_and_writes_no_table(tmp_path, capsys, monkeypatch):
    import sim.sweep.engine

    monkeypatch.setattr(sim.sweep.engine, "CONNECT_TIMEOUT_S", 2)
    out = tmp_path / "s.csv"
    assert main(["sweep", "--scenario", "small-circle", "--controller", "combined", "--grid", "kp=1,2",
                 "--scheduler", "tcp://127.0.0.1:1", "--out", str(out)]) == 2
    assert "--scheduler tcp://127.0.0.1:1: no Dask scheduler answered" in capsys.readouterr().err
    assert not out.exists()


def test_result_columns_are_the_simulate_figures_that_a_row_can_hold():
    from sim.metrics import Metrics

    assert {f.name for f in fields(Metrics)} - {"duration_s"} <= set(RESULT_COLUMNS)
    assert {"simulated_s", "aiae_m", "diverged", "stop_reason", "wall_s", "run_wall_s"} <= set(RESULT_COLUMNS)


@pytest.mark.slow
def test_a_thousand_run_grid_on_the_paper_robot_on_a_default_local_cluster(tmp_path, capsys):
    out = tmp_path / "grid.csv"
    code = main(["sweep", "--scenario", "small-circle", "--controller", "combined", "--robot", "paper",
                 "--grid", "kp=log:10:1000:10", "--grid", "kd=log:2:200:10", "--grid", "mass_scale=0.6:1.5:10",
                 "--set", "duration=0.2", "--out", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0, summary
    assert (summary["runs"], summary["ran"], summary["scheduler"]) == (1000, 1000, "local")
    ids = _ids(out)
    assert len(ids) == len(set(ids)) == 1000
    assert sorted(Path(p).name for p in summary["plots"]) == ["grid-aiae-mass_scale.png", "grid-stability.png"]


def test_reproduce_runs_on_the_same_engine_and_a_given_scheduler(cluster):
    """reproduce's run set goes through sim.sweep.engine.connect: on a scheduler it gives what one process gives."""
    from sim.runset import RunSpec, run_all

    specs = [RunSpec.make(f"slow-circle/{c}", "slow-circle", c, duration_s=0.2) for c in ("torque", "combined", "velocity")]
    here, _ = run_all(specs, workers=1)
    there, walls = run_all(specs, scheduler=cluster)
    assert list(there) == list(here) and set(walls) == set(here)
    for key in here:
        assert there[key].metrics.aiae_m == here[key].metrics.aiae_m, key
