"""``combined-control verify``: the JSON contract of issue 3, the table, exit codes and bad input."""

from __future__ import annotations

import json

import pytest

from numeric import check_float
from sim.cli import main

CHECK_FIELDS = {"name", "weight", "method", "expect", "max_residual", "tolerance", "samples", "passed"}
QUICK = ["--samples", "300", "--lyapunov-states", "50", "--no-proofs"]


def run_json(capsys, *args: str) -> tuple[int, dict]:
    code = main(["verify", "--json", *args])
    out = capsys.readouterr().out
    return code, json.loads(out)


def test_json_has_exactly_the_fields_of_the_issue(capsys):
    code, doc = run_json(capsys, *QUICK)
    assert code == 0
    assert set(doc) == {"robot", "passed", "checks", "lyapunov", "proofs"}
    assert doc["robot"] == "paper" and doc["passed"] is True
    for c in doc["checks"]:
        assert set(c) == CHECK_FIELDS
        assert c["weight"] in {"identity", "inertia", "selection", "scaled", "none"}
        assert c["method"] in {"symbolic", "exact", "float"}
        assert c["expect"] in {"holds", "fails"}
        assert c["passed"] is True
        assert isinstance(c["max_residual"], float) and isinstance(c["tolerance"], float)
    floats = [c for c in doc["checks"] if c["method"] == "float"]
    assert floats and all(c["samples"] > 300 for c in floats if c["weight"] != "selection")  # + near-singular
    assert set(doc["lyapunov"]) == {"identity", "inertia", "selection", "scaled"}
    for bounds in doc["lyapunov"].values():
        assert set(bounds) == {"kn_bound_full", "kn_bound_null"}
        if bounds["kn_bound_null"] is not None:
            # On null(J) the requirement can only be weaker (interlacing).
            assert bounds["kn_bound_null"] <= bounds["kn_bound_full"] + 1e-12
    assert doc["proofs"] == []


def test_states_flag_adds_where_each_check_was_decided(capsys):
    _, doc = run_json(capsys, *QUICK, "--states")
    dc = next(c for c in doc["checks"] if (c["name"], c["weight"], c["method"]) == ("dynamic_consistency", "inertia", "float"))
    assert len(dc["largest_state"]["q"]) == 7 and len(dc["worst_state"]["dq"]) == 7
    assert dc["largest_residual"] >= dc["max_residual"]


def test_speed_sets_the_sampled_joint_speeds_and_scales_the_bounds(capsys):
    _, slow = run_json(capsys, *QUICK, "--speed", "0.5")
    _, fast = run_json(capsys, *QUICK, "--speed", "2")
    # Ẇ is linear in q̇, so the supremum over |q̇_i| ≤ S is linear in S.
    for w in ("inertia", "scaled"):
        assert fast["lyapunov"][w]["kn_bound_full"] == pytest.approx(4 * slow["lyapunov"][w]["kn_bound_full"], rel=1e-9)


def test_table_without_json(capsys):
    code = main(["verify", *QUICK])
    out = capsys.readouterr().out
    assert code == 0
    for word in ("jjpinv_identity", "dynamic_consistency", "scaled_weight_spd", "fails as expected", "K_n bounds", "PASSED"):
        assert word in out


def test_an_unexpected_verdict_exits_one(capsys, monkeypatch):
    # Pretend the paper claimed J N ≠ 0: the float check then disagrees and verify must fail.
    real = check_float.expectation
    monkeypatch.setattr(check_float, "expectation", lambda name, *a: "fails" if name == "jn_zero" else real(name, *a))
    code, doc = run_json(capsys, *QUICK)
    assert code == 1 and doc["passed"] is False
    bad = [c for c in doc["checks"] if not c["passed"]]
    assert bad and {c["name"] for c in bad} == {"jn_zero"}


@pytest.mark.parametrize("args", [["--speed", "0"], ["--speed", "nan"], ["--samples", "-3"], ["--speed", "fast"]])
def test_bad_options_are_usage_errors(args, capsys):
    with pytest.raises(SystemExit) as info:
        main(["verify", *args])
    assert info.value.code == 2
    assert "must be" in capsys.readouterr().err


def test_unknown_robot_is_a_toolkit_error(capsys):
    assert main(["verify", "--robot", "no-such-robot", "--no-proofs"]) == 2
    assert "no-such-robot" in capsys.readouterr().err


def test_a_robot_file_nobody_wrote_into_the_tests_passes(tmp_path, capsys):
    from symbolic import robot_from_dict

    spec = robot_from_dict({
        "name": "three_links", "gravity": [0.4, -0.2, -9.81],
        "platform": {"mass": 42.0, "inertia": 2.5, "mount": [0.05, -0.1]},
        "arm": [{"length": 0.4, "mass": 3.0, "com": 0.2, "inertia": 0.04, "armature": 0.01},
                {"length": 0.3, "mass": 1.5, "com": 0.1, "inertia": 0.01},
                {"length": 0.2, "mass": 0.4, "com": 0.15, "inertia": 0.002}],
    })
    path = tmp_path / "three.toml"
    path.write_text(spec.to_toml())
    code, doc = run_json(capsys, "--robot", str(path), *QUICK)
    assert code == 0 and doc["robot"] == "three_links"


def test_proofs_are_listed_by_name_and_verdict_when_the_package_has_them(capsys):
    import proofs

    if not hasattr(proofs, "run_all"):
        pytest.skip("proofs.run_all() is not there yet")
    _, doc = run_json(capsys, "--samples", "300", "--lyapunov-states", "50")
    assert doc["proofs"] and all(set(p) == {"name", "verdict"} for p in doc["proofs"])


def test_a_proof_with_an_unexpected_verdict_or_a_crash_fails_verify(capsys, monkeypatch):
    import types

    import proofs

    fake = types.SimpleNamespace(name="eq20_selection", verdict="refuted", expected_verdict="proved", ok=False)
    monkeypatch.setattr(proofs, "run_all", lambda robot="paper": [fake], raising=False)
    code, doc = run_json(capsys, "--samples", "300", "--lyapunov-states", "50")
    assert code == 1 and doc["proofs"] == [{"name": "eq20_selection", "verdict": "refuted"}]

    def broken(robot="paper"):
        raise RuntimeError("step 3 did not simplify")

    monkeypatch.setattr(proofs, "run_all", broken, raising=False)
    code, doc = run_json(capsys, "--samples", "300", "--lyapunov-states", "50")
    assert code == 1 and "step 3 did not simplify" in doc["proofs"][0]["verdict"]
