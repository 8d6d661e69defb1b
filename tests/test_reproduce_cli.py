"""``combined-control reproduce``: writes the report and claims.json, the same with one worker or two, rejects bad input."""

from __future__ import annotations

import json

import pytest

from sim.cli import main


def _reproduce(out, *extra):
    return main(["reproduce", "--out", str(out), "--quick", "--no-sweeps", "--scenarios", "platform-force", *extra])


def test_quick_reproduce_of_one_scenario_writes_report_and_claims(tmp_path, capsys):
    assert _reproduce(tmp_path, "--workers", "1") == 0
    printed = capsys.readouterr().out
    data = json.loads((tmp_path / "claims.json").read_text())
    assert data["quick"] is True and data["scenarios"] == ["platform-force"]
    assert set(data["runs"]) == {"platform-force/velocity", "platform-force/torque", "platform-force/combined"}
    verdicts = {c["id"]: c["verdict"] for c in data["claims"]}
    assert verdicts["platform-force/velocity-combined-stay"] in ("holds", "does not hold")
    assert verdicts["wall/velocity-stiff"] == "not comparable"  # not run: --scenarios
    for cid, verdict in verdicts.items():
        assert f"{cid}" in printed and verdict in printed
    assert "QUICK RUN" in (tmp_path / "report.md").read_text()


def test_two_workers_give_the_same_claims_as_one(tmp_path):
    assert _reproduce(tmp_path / "one", "--workers", "1") == 0
    assert _reproduce(tmp_path / "two", "--workers", "2") == 0
    assert (tmp_path / "one" / "claims.json").read_bytes() == (tmp_path / "two" / "claims.json").read_bytes()


@pytest.mark.parametrize("args, message", [
    (["--scenarios", "no-such-scenario"], "unknown scenario 'no-such-scenario'; known scenarios: slow-circle"),
    (["--scenarios", "wall", "--workers", "0"], "workers must be a positive integer, got 0"),
])
def test_bad_input_is_a_clear_error(tmp_path, capsys, args, message):
    assert main(["reproduce", "--out", str(tmp_path), "--quick", "--no-sweeps", *args]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.slow
def test_quick_reproduce_of_everything_with_the_sweeps(tmp_path):
    assert main(["reproduce", "--out", str(tmp_path), "--quick"]) == 0
    data = json.loads((tmp_path / "claims.json").read_text())
    assert data["sensitivity"]["limits"] and data["analysis"]["force_step"] and data["analysis"]["lyapunov"]
    assert (tmp_path / "figures" / "analysis-eq19.png").exists() and (tmp_path / "figures" / "sensitivity-servo.png").exists()
