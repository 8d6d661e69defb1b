"""report.md and claims.json: every claim with its figures and verdict, the thresholds, figures that exist, no NaN."""

from __future__ import annotations

import json

import pytest

from sim.claims import CLAIMS, THRESHOLDS, VERDICTS, evaluate
from sim.report import ReportInputs, write_report
from sim.runner import run_scenario
from sim.runset import RunFailure

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def runs():
    out = {f"platform-force/{c}": run_scenario("platform-force", c, duration_s=1.5) for c in ("velocity", "torque", "combined")}
    out["wall/torque"] = RunFailure("wall/torque", "RuntimeError: planted failure", "Traceback: planted")
    return out


def _write(tmp_path, runs, quick=True):
    claims = evaluate(runs, quick=quick)
    inp = ReportInputs(runs=runs, walls={k: 0.1 for k in runs}, claims=claims, sensitivity=None, analysis=None,
                       quick=quick, scenarios=("platform-force", "wall"), workers=1, total_wall_s=1.0)
    return write_report(inp, tmp_path)


def _no_nan(text):
    def refuse(name):
        raise ValueError(f"claims.json holds {name}")

    return json.loads(text, parse_constant=refuse)


def test_report_has_every_claim_its_verdict_and_the_thresholds(tmp_path, runs):
    report, cj = _write(tmp_path, runs)
    text = report.read_text()
    for c in CLAIMS:
        assert f"`{c.id}`" in text
    for t in THRESHOLDS:
        assert f"`{t.name}`" in text
    assert "QUICK RUN" in text
    data = _no_nan(cj.read_text())
    assert data["quick"] is True
    assert [c["id"] for c in data["claims"]] == [c.id for c in CLAIMS]
    assert {c["verdict"] for c in data["claims"]} <= set(VERDICTS)
    assert sum(data["summary"].values()) == len(CLAIMS)
    # The three platform-force runs make their claims judgeable; the rest were not run.
    by_id = {c["id"]: c for c in data["claims"]}
    assert by_id["platform-force/torque-moves-away"]["verdict"] != "not comparable"
    assert "planted failure" in by_id["wall/velocity-stiff"]["reason"] or "not part" in by_id["wall/velocity-stiff"]["reason"]


def test_every_figure_the_report_links_exists_and_is_a_png(tmp_path, runs):
    report, _ = _write(tmp_path, runs)
    links = [line.split("](", 1)[1].rstrip(")") for line in report.read_text().splitlines() if line.startswith("![")]
    assert links, "no figures"
    for link in links:
        assert (tmp_path / link).read_bytes()[:8] == PNG


def test_a_failed_run_is_shown_with_its_traceback(tmp_path, runs):
    report, cj = _write(tmp_path, runs)
    assert "Traceback: planted" in report.read_text()
    assert _no_nan(cj.read_text())["runs"]["wall/torque"] == {"error": "RuntimeError: planted failure"}


def test_claims_json_is_the_same_twice_and_holds_no_wall_clock(tmp_path, runs):
    _, a = _write(tmp_path / "a", runs)
    _, b = _write(tmp_path / "b", runs)
    assert a.read_bytes() == b.read_bytes()
    assert "wall_s" not in a.read_text() and "realtime_factor" not in a.read_text()


def test_a_full_run_is_not_labelled_quick(tmp_path, runs):
    report, cj = _write(tmp_path, runs, quick=False)
    assert "QUICK" not in report.read_text()
    assert all("quick run" not in c["reason"] for c in _no_nan(cj.read_text())["claims"])


def test_the_analysis_and_sensitivity_sections_are_written_from_their_runs(tmp_path, runs):
    from numeric import load_model
    from sim import analysis, sensitivity
    from sim.runset import run_all

    specs = [s for s in analysis.tasks(quick=True) if "/step/" in s.key]
    specs += [s for s in sensitivity.tasks(quick=True) if s.key.startswith("sensitivity/bandwidth/slow-circle")]
    sweep, _ = run_all(specs, workers=1)
    model = load_model("paper")
    an, sens = analysis.analyse(sweep, model), sensitivity.summarise(sweep)
    figs = analysis.plot_analysis(sweep, model, tmp_path / "figures") + sensitivity.plot_sensitivity(sens, tmp_path / "figures")
    inp = ReportInputs(runs=runs, walls={}, claims=evaluate(runs, quick=True), sensitivity=sens, analysis=an, quick=True,
                       scenarios=("platform-force",), workers=1, total_wall_s=1.0, figures=figs)
    report, cj = write_report(inp, tmp_path)
    text = report.read_text()
    assert "Eq. 19 against MuJoCo at 0.5 N" in text and "q̈_vc = q̈_v first fails" in text
    assert "figures/analysis-eq19.png" in text and "figures/sensitivity-servo.png" in text
    data = _no_nan(cj.read_text())
    assert {r["run"] for r in data["analysis"]["force_step"]} == {s.key for s in specs if s.key.startswith("analysis/")}
