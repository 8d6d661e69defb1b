"""report.md and claims.json: every claim with its figures and verdict, the thresholds, figures that exist, no NaN."""

from __future__ import annotations

import dataclasses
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


def test_the_analysis_and_sensitivity_sections_are_written_from_their_runs(tmp_path, runs, monkeypatch):
    from numeric import load_model
    from sim import analysis, sensitivity
    from sim.plotting import save_figure
    from sim.runset import run_all

    specs = [s for s in analysis.tasks(quick=True) if "/step/" in s.key or s.key == "analysis/lyapunov/kn10/100Hz"]
    specs += [s for s in sensitivity.tasks(quick=True) if s.key.startswith("sensitivity/bandwidth/slow-circle")]
    sweep, _ = run_all(specs, workers=1)
    model = load_model("paper")
    an, sens = analysis.analyse(sweep, model), sensitivity.summarise(sweep)
    drawn = []

    def keep(fig, path, dpi=100):
        drawn.append((path.name, [ax.get_ylabel() for ax in fig.axes]))
        return save_figure(fig, path, dpi)

    monkeypatch.setattr(analysis, "save_figure", keep)
    figs = analysis.plot_analysis(sweep, model, tmp_path / "figures") + sensitivity.plot_sensitivity(sens, tmp_path / "figures")
    inp = ReportInputs(runs=runs, walls={}, claims=evaluate(runs, quick=True), sensitivity=sens, analysis=an, quick=True,
                       scenarios=("platform-force",), workers=1, total_wall_s=1.0, figures=figs)
    report, cj = write_report(inp, tmp_path)
    text = report.read_text()
    assert "Eq. 19 against MuJoCo at 0.5 N" in text and "q̈_vc = q̈_v first fails" in text
    assert "figures/analysis-eq19.png" in text and "figures/sensitivity-servo.png" in text
    # The Lyapunov figure names v as the report does, with its unit (W = H: an energy).
    (label,) = dict(drawn)["analysis-lyapunov.png"]
    assert label == "v = ½ ė_nᵀ W ė_n [J]" and label in text
    data = _no_nan(cj.read_text())
    assert {r["run"] for r in data["analysis"]["force_step"]} == {s.key for s in specs if s.key.startswith("analysis/step/")}
    assert [r["run"] for r in data["analysis"]["lyapunov"]] == ["analysis/lyapunov/kn10/100Hz"]


def _lines_after(text, prefix):
    lines = text.splitlines()
    return [(line, lines[i + 2] if i + 2 < len(lines) else "") for i, line in enumerate(lines) if line.startswith(prefix)]


def test_every_figure_has_a_numbered_caption_saying_what_it_shows(tmp_path, runs):
    report, _ = _write(tmp_path, runs)
    shown = _lines_after(report.read_text(), "![")
    assert shown
    for n, (image, caption) in enumerate(shown, 1):
        assert caption.startswith(f"**Figure {n}.** "), (image, caption)
        assert len(caption.split()) > 12, caption  # a sentence, not a file name
    assert any("Task error ‖e‖ of velocity, torque, combined" in c for _, c in shown)
    assert any(c.startswith("**Figure") and "Top view" in c for _, c in shown)


def test_a_diverged_runs_state_vector_stays_out_of_the_tables(tmp_path, runs):
    reason = ("diverged: simulation diverged in the step from t = 1.234000 s (Nan, Inf or huge value in QACC); state after "
              "it: q = [ 1.000000e+08 -2.5e+07  3.1  0.2 -0.4  0.9  1.2], dq = [ 4.0e+09  1.0  2.0  3.0  4.0  5.0  6.0]")
    broken = dict(runs)
    broken["platform-force/torque"] = dataclasses.replace(runs["platform-force/torque"], stop_reason=reason, diverged=True)
    report, _ = _write(tmp_path, broken)
    text = report.read_text()
    cells = [line for line in text.splitlines() if line.startswith("|")]
    assert not [line for line in cells if "q = [" in line or "e+08" in line]
    assert [line for line in cells if "simulation diverged in the step from t = 1.234000 s" in line]
    stops = text[text.index('<a id="stops"></a>'):]
    assert reason in stops and "platform-force/torque" in stops


@pytest.fixture(scope="module")
def circle_runs(runs):
    """The slow circle's runs as well: its claims and its section both carry its plausibility caveat."""
    out = dict(runs)
    out.update({f"slow-circle/{c}": run_scenario("slow-circle", c, duration_s=0.3) for c in ("velocity", "torque", "combined")})
    return out


def test_the_caveat_and_what_the_paper_leaves_open_are_written_once_and_referenced(tmp_path, circle_runs):
    from sim.scenarios import SCENARIOS

    claims = evaluate(circle_runs, quick=True)
    names = ("platform-force", "wall", "slow-circle")
    inp = ReportInputs(runs=circle_runs, walls={}, claims=claims, sensitivity=None, analysis=None, quick=True,
                       scenarios=names, workers=1, total_wall_s=1.0)
    report, _ = write_report(inp, tmp_path)
    text = report.read_text()
    notes = circle_runs["slow-circle/torque"].plausibility
    assert notes and any(notes[0] in c.reason for c in claims)  # the claim's reason quotes it ...
    for note in notes:
        assert text.count(note) == 1  # ... the report says it once
    assert text.count("(#caveat-1)") >= 2  # the scenario and the claim point to it
    for name in names:
        for choice in SCENARIOS[name].choices.values():
            assert text.count(choice) == 1, choice
    assert text.count("What the paper leaves open, and what we chose") == 1
    assert text.count("What the paper leaves open here and we chose: [") == len(names)


def test_the_claims_table_shows_each_claims_margin_when_claims_give_one(tmp_path, runs, monkeypatch):
    from sim.claims import ClaimResult

    plain = ClaimResult.to_json
    monkeypatch.setattr(ClaimResult, "to_json", lambda self: {k: v for k, v in plain(self).items() if k != "margin"})
    report, _ = _write(tmp_path / "without", runs)
    head = next(line for line in report.read_text().splitlines() if line.startswith("| claim |"))
    assert "margin" not in head
    monkeypatch.setattr(ClaimResult, "to_json", lambda self: {**plain(self), "margin": f"flips at ratio 1.{len(self.id)}"})
    claims = evaluate(runs, quick=True)
    for c in claims:  # claims.json's reason ends with the margin: the table says it once, in its column
        c.reason += f" Margin: flips at ratio 1.{len(c.id)}."
    inp = ReportInputs(runs=runs, walls={}, claims=claims, sensitivity=None, analysis=None, quick=True,
                       scenarios=("platform-force", "wall"), workers=1, total_wall_s=1.0)
    report, _ = write_report(inp, tmp_path / "with")
    lines = report.read_text().splitlines()
    head = next(line for line in lines if line.startswith("| claim |"))
    assert head.split(" | ")[5] == "margin"
    for c in CLAIMS:
        row = next(line for line in lines if line.startswith(f"| `{c.id}` |"))
        assert row.split(" | ")[5] == f"flips at ratio 1.{len(c.id)}" and row.count("flips at ratio") == 1
