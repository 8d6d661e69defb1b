"""Progress on stderr: counts as tasks finish, in the order they finish, silent off a terminal; reproduce's totals agree."""

from __future__ import annotations

import io
import os
import re

import pytest

from sim.cli import main
from sim.progress import Progress, wanted
from sim.runset import RunSpec, run_all


class FakeTerminal(io.StringIO):
    """A stream that says it is a terminal (what tqdm draws on is kept for the test to read)."""

    def isatty(self) -> bool:
        return True


def _counts(text: str) -> list[tuple[int, str]]:
    """(done, last label) of every redraw, in the order drawn."""
    return [(int(n), label) for n, label in re.findall(r"(\d+)/\d+ runs, last: ([\w/.-]+)", text)]


def test_every_finished_task_is_drawn_with_its_count_in_the_order_it_finished():
    stream = FakeTerminal()
    with Progress(3, "reproduce", unit="runs", stream=stream) as bar:
        for label in ("wall/torque", "slow-circle/velocity", "wall/combined"):
            bar.done(label)
    drawn = list(dict.fromkeys(_counts(stream.getvalue())))
    assert drawn == [(1, "wall/torque"), (2, "slow-circle/velocity"), (3, "wall/combined")]
    assert "100%" in stream.getvalue() and "<00:00" in stream.getvalue()  # the share done and the ETA


def test_a_real_terminal_that_reports_no_size_still_gets_the_bar():
    # A fresh pseudo-terminal is 0 × 0, as under script(1) or some CI runners: tqdm alone draws nothing there.
    master, slave = os.openpty()
    with open(slave, "w", encoding="utf-8", closefd=True) as stream:
        assert stream.isatty()
        with Progress(2, "reproduce", unit="runs", stream=stream) as bar:
            bar.done("wall/torque")
            bar.done("wall/combined")
        stream.flush()
        # A pty hands written bytes to its master side from a kernel work queue: on a loaded
        # machine one read can come before the last line, so read until it is there (or 10 s pass).
        import select
        import time

        drawn, deadline = "", time.monotonic() + 10.0
        while "2/2 runs, last: wall/combined" not in drawn and time.monotonic() < deadline:
            if select.select([master], [], [], 0.2)[0]:
                drawn += os.read(master, 65536).decode("utf-8", "replace")
    os.close(master)
    assert "2/2 runs, last: wall/combined" in drawn


def test_the_bar_follows_the_work_done_when_tasks_have_costs():
    stream = FakeTerminal()
    with Progress(2, "reproduce", unit="runs", stream=stream, work=4.0) as bar:
        bar.done("long", 3.0)
        assert re.findall(r"(\d+)%", stream.getvalue())[-1] == "75"
        bar.done("short", 1.0)
    assert "2/2 runs" in stream.getvalue()


def test_nothing_is_drawn_off_a_terminal_or_with_json_unless_asked():
    plain = io.StringIO()
    with Progress(2, "reproduce", stream=plain) as bar:
        bar.done("a")
        bar.done("b")
    assert plain.getvalue() == "" and bar.count == 2
    assert wanted(FakeTerminal()) and not wanted(io.StringIO())
    assert not wanted(FakeTerminal(), json=True)
    assert wanted(io.StringIO(), asked=True) and wanted(FakeTerminal(), json=True, asked=True)
    assert not wanted(FakeTerminal(), asked=False)


def test_a_pool_reports_runs_as_they_finish_not_as_they_were_submitted():
    # The long run is submitted first (largest cost); the short one, on the other worker, ends long before it.
    long = RunSpec.make("platform-force/velocity", "platform-force", "velocity", cost=10.0, duration_s=21.0)
    short = RunSpec.make("platform-force/torque", "platform-force", "torque", cost=1.0, duration_s=0.01)
    order: list[tuple[str, int, int]] = []
    results, _ = run_all([long, short], workers=2, progress=lambda key, wall, done, total: order.append((key, done, total)))
    assert order == [("platform-force/torque", 1, 2), ("platform-force/velocity", 2, 2)]
    assert list(results) == ["platform-force/torque", "platform-force/velocity"]  # still by key


def _reproduce(out, *extra):
    return main(["reproduce", "--out", str(out), "--quick", "--no-sweeps", "--scenarios", "platform-force", "--workers", "1",
                 *extra])


def test_reproduce_prints_the_total_its_report_states(tmp_path, capsys):
    assert _reproduce(tmp_path) == 0
    printed = re.search(r"\((\d+) runs, ([\d.]+) s\)", capsys.readouterr().out)
    assert printed, "no total printed"
    text = (tmp_path / "report.md").read_text()
    in_head = re.search(r"(\d+) runs in ([\d.]+) s on", text)
    in_runs = re.search(r"(\d+) runs on \d+ worker process\(es\); wall time of the whole reproduce ([\d.]+) s", text)
    assert in_head and in_runs
    assert printed.groups() == in_head.groups() == in_runs.groups()


def test_reproduce_draws_progress_on_a_terminal_and_is_silent_on_a_pipe(tmp_path, monkeypatch, capsys):
    terminal = FakeTerminal()
    monkeypatch.setattr("sys.stderr", terminal)
    assert _reproduce(tmp_path / "tty") == 0
    assert "3/3 runs" in terminal.getvalue()
    monkeypatch.undo()
    capsys.readouterr()
    assert _reproduce(tmp_path / "pipe") == 0
    assert "runs, last:" not in capsys.readouterr().err


@pytest.mark.parametrize("enabled", [True, False])
def test_an_empty_set_draws_nothing(enabled):
    stream = FakeTerminal()
    with Progress(0, "reproduce", stream=stream, enabled=enabled):
        pass
    assert stream.getvalue() == ""


def test_verify_and_derive_draw_their_stages_when_asked_and_stay_quiet_on_a_pipe(capsys, tmp_path):
    from sim.cli import main

    quick = ["verify", "--no-proofs", "--samples", "100", "--lyapunov-states", "20"]
    assert main([*quick, "--progress"]) == 0
    err = capsys.readouterr().err
    assert "verify" in err and "6/6 stages" in err and "K_n bounds, scaled weight" in err
    assert main(quick) == 0  # capsys is not a terminal: no progress
    assert "stages" not in capsys.readouterr().err
    assert main(["derive", "--out", str(tmp_path / "d"), "--progress"]) == 0
    err = capsys.readouterr().err
    assert "3/3 stages" in err and "last: library" in err
