"""The robot-file reader: the contract of DESIGN.md, and nothing but toolkit errors on bad input."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import hypothesis.strategies as st
import pytest
from hypothesis import HealthCheck, given, settings

from symbolic import MAX_LINKS, RobotFileError, load_robot, robot_from_dict, shipped_robots
from symbolic.errors import CombinedControlError

PAPER = load_robot("paper")


def paper_dict() -> dict:
    return copy.deepcopy(PAPER.to_dict())


def test_paper_robot_has_the_papers_dimensions_and_masses():
    assert (PAPER.n, PAPER.nv, PAPER.nt, PAPER.m) == (7, 3, 4, 2)
    assert PAPER.platform.mass == 150.0
    assert [k.mass for k in PAPER.arm] == [0.9, 0.6, 0.3, 0.05]
    for link in PAPER.arm:
        assert link.inertia == pytest.approx(link.mass * link.length**2 / 12, rel=1e-15)
    # 7.2 kg m² is a solid disc of 150 kg and radius 0.31 m (7.2075), rounded.
    assert PAPER.platform.inertia == 7.2
    assert PAPER.platform.inertia == pytest.approx(150 * 0.31**2 / 2, rel=2e-3)


def test_every_value_the_paper_does_not_give_is_marked_assumed():
    assumed = set(PAPER.assumptions)
    for i in range(1, 5):
        for key in ("length", "mass", "com", "inertia"):
            assert f"arm.{i}.{key}" in assumed
    assert {"platform.inertia", "platform.mount"} <= assumed
    assert "platform.mass" not in assumed  # 150 kg is the paper's own figure


def test_shipped_robots_are_listed_and_loadable_by_name():
    assert "paper" in shipped_robots()
    assert load_robot("paper") == load_robot(Path(PAPER.source))


def test_toml_round_trip_keeps_the_robot_and_its_hash(tmp_path):
    path = tmp_path / "copy.toml"
    path.write_text(PAPER.to_toml())
    again = load_robot(path)
    assert again == PAPER
    assert again.content_hash == PAPER.content_hash


def test_content_hash_ignores_comments_but_not_physics(tmp_path):
    text = Path(PAPER.source).read_text()
    (tmp_path / "a.toml").write_text("# a new comment\n" + text)
    assert load_robot(tmp_path / "a.toml").content_hash == PAPER.content_hash
    d = paper_dict()
    d["arm"][0]["mass"] = 0.91
    assert robot_from_dict(d).content_hash != PAPER.content_hash


@pytest.mark.parametrize(
    "mutate, words",
    [
        (lambda d: d.pop("name"), ["top level", "'name'", "required"]),
        (lambda d: d.update(colour="red"), ["unknown key 'colour'", "allowed keys"]),
        (lambda d: d["platform"].update(mass=0.0), ["[platform]", "'mass'", "> 0"]),
        (lambda d: d["platform"].update(mass=-3.0), ["[platform]", "'mass'", "> 0"]),
        (lambda d: d["platform"].update(inertia=float("nan")), ["'inertia'", "finite"]),
        (lambda d: d["platform"].update(mount=[0.1]), ["'mount'", "2 finite numbers"]),
        (lambda d: d["platform"].pop("mount"), ["'mount'", "required"]),
        (lambda d: d["arm"][1].update(inertia=0.0), ["[[arm]] #2", "'inertia'", "> 0"]),
        (lambda d: d["arm"][2].update(length="long"), ["[[arm]] #3", "'length'", "str"]),
        (lambda d: d["arm"][0].update(mass=True), ["[[arm]] #1", "'mass'", "bool"]),
        (lambda d: d["arm"][0].update(armature=-1.0), ["'armature'", ">= 0"]),
        (lambda d: d["arm"][0].update(limits=[1.0, -1.0]), ["'limits'", "lo < hi"]),
        (lambda d: d["arm"][0].update(stiffness=3.0), ["[[arm]] #1", "unknown key 'stiffness'"]),
        (lambda d: d.update(arm=[]), ["0 links", f"1 to {MAX_LINKS}"]),
        (lambda d: d.update(arm=[d["arm"][0]] * (MAX_LINKS + 1)), [f"{MAX_LINKS + 1} links"]),
        (lambda d: d.update(gravity=[0.0, float("inf"), -9.81]), ["'gravity'", "3 finite numbers"]),
        (lambda d: d.update(assumptions={"arm.9.mass": "why"}), ["[assumptions]", "'arm.9.mass'"]),
    ],
)
def test_bad_robot_files_name_the_table_key_and_rule(mutate, words):
    d = paper_dict()
    mutate(d)
    with pytest.raises(RobotFileError) as info:
        robot_from_dict(d, source="bad.toml")
    message = str(info.value)
    assert message.startswith("bad.toml: ")
    for w in words:
        assert w in message, message


def test_files_that_are_not_toml_or_not_there_name_the_file(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("name = 'x'\n[platform\n")
    with pytest.raises(RobotFileError, match="broken.toml: not valid TOML"):
        load_robot(bad)
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(RobotFileError, match="not UTF-8"):
        load_robot(binary)
    with pytest.raises(RobotFileError, match="does not exist"):
        load_robot(tmp_path / "absent.toml")
    with pytest.raises(RobotFileError, match="no shipped robot named 'nosuch'.*paper"):
        load_robot("nosuch")


def test_any_number_of_links_from_one_to_eight_loads():
    for k in range(1, MAX_LINKS + 1):
        d = paper_dict()
        d["arm"] = [dict(d["arm"][0]) for _ in range(k)]
        d.pop("assumptions")
        spec = robot_from_dict(d)
        assert spec.nt == k and spec.n == 3 + k


# --- fuzzing: whatever the text, only the toolkit's own errors may escape -------------------

toml_scalars = st.one_of(
    st.integers(-10, 10),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    st.booleans(),
    st.lists(st.floats(-2, 2), max_size=4),
)


@st.composite
def mangled_robot_dicts(draw: st.DrawFn) -> dict:
    d = paper_dict()
    for _ in range(draw(st.integers(1, 4))):
        table = draw(st.sampled_from(["top", "platform", "arm"]))
        node = d
        if table == "platform" and isinstance(d.get("platform"), dict):
            node = d["platform"]
        elif table == "arm" and isinstance(d.get("arm"), list) and d["arm"] and isinstance(d["arm"][0], dict):
            node = d["arm"][draw(st.integers(0, len(d["arm"]) - 1))]
        key = draw(st.sampled_from(sorted(node) + ["bogus", "mass", "arm", "platform"]))
        action = draw(st.sampled_from(["set", "drop"]))
        if action == "drop":
            node.pop(key, None)
        else:
            node[key] = draw(st.one_of(toml_scalars, st.dictionaries(st.text(max_size=3), toml_scalars, max_size=2)))
    return d


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mangled_robot_dicts())
def test_mangled_robot_dicts_raise_only_robot_file_errors(d):
    try:
        spec = robot_from_dict(d, source="fuzz.toml")
    except RobotFileError as exc:
        assert str(exc).startswith("fuzz.toml: ")
        return
    # Accepted: then it must be a fully valid robot.
    assert 1 <= spec.nt <= MAX_LINKS
    assert spec.platform.mass > 0 and all(k.mass > 0 and k.inertia > 0 for k in spec.arm)
    assert all(math.isfinite(v) for v in spec.gravity)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300) | st.text(max_size=300).map(str.encode))
def test_arbitrary_file_bytes_raise_only_toolkit_errors(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("fuzz") / "robot.toml"
    path.write_bytes(data)
    try:
        load_robot(path)
    except CombinedControlError:
        pass


@settings(max_examples=200, deadline=None)
@given(st.text(alphabet="[]=\"'.,#\n abcdefghijklmnopqrstuvwxyz0123456789-+e", max_size=200))
def test_toml_like_text_appended_to_a_valid_file_raises_only_toolkit_errors(tmp_path_factory, tail):
    path = tmp_path_factory.mktemp("fuzz") / "robot.toml"
    path.write_text(PAPER.to_toml() + tail)
    try:
        load_robot(path)
    except CombinedControlError:
        pass
