"""The robot-file reader: the contract of DESIGN.md, and nothing but toolkit errors on bad input."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import hypothesis.strategies as st
import pytest
from hypothesis import HealthCheck, given, settings

from symbolic import MAX_LINKS, RobotFileError, load_robot, robot_from_dict, shipped_robots
from symbolic.robot import MAX_FILE_BYTES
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
        (lambda d: d["platform"].update(mass=0.0), ["[platform]", "'mass'", "[0.001, 1e+06] kg"]),
        (lambda d: d["platform"].update(mass=-3.0), ["[platform]", "'mass'", "[0.001, 1e+06] kg"]),
        (lambda d: d["platform"].update(inertia=float("nan")), ["'inertia'", "finite"]),
        (lambda d: d["platform"].update(mount=[0.1]), ["'mount'", "2 finite numbers"]),
        (lambda d: d["platform"].pop("mount"), ["'mount'", "required"]),
        (lambda d: d["arm"][1].update(inertia=0.0), ["[[arm]] #2", "'inertia'", "[1e-09, 1e+08] kg m²"]),
        (lambda d: d["arm"][2].update(length="long"), ["[[arm]] #3", "'length'", "str"]),
        (lambda d: d["arm"][0].update(mass=True), ["[[arm]] #1", "'mass'", "bool"]),
        (lambda d: d["arm"][0].update(armature=-1.0), ["'armature'", "[0, 1000] kg m²"]),
        (lambda d: d["arm"][0].update(limits=[1.0, -1.0]), ["'limits'", "lo < hi"]),
        (lambda d: d["arm"][0].update(stiffness=3.0), ["[[arm]] #1", "unknown key 'stiffness'"]),
        (lambda d: d.update(arm=[]), ["0 links", f"1 to {MAX_LINKS}"]),
        (lambda d: d.update(arm=[d["arm"][0]] * (MAX_LINKS + 1)), [f"{MAX_LINKS + 1} links"]),
        (lambda d: d.update(gravity=[0.0, float("inf"), -9.81]), ["'gravity'", "3 finite numbers"]),
        (lambda d: d.update(assumptions={"arm.9.mass": "why"}), ["[assumptions]", "'arm.9.mass'"]),
        # Issue 7: numbers that parse but overflow H (inf in H, then OverflowError in verify).
        (lambda d: d["arm"][0].update(length=1e300), ["[[arm]] #1", "'length'", "[0.001, 100] m", "1e+300"]),
        (lambda d: d["arm"][3].update(mass=1e300), ["[[arm]] #4", "'mass'", "[0.001, 1e+06] kg"]),
        (lambda d: d["arm"][2].update(inertia=1e300), ["[[arm]] #3", "'inertia'", "[1e-09, 1e+08]"]),
        (lambda d: d["arm"][0].update(com=1e300), ["[[arm]] #1", "'com'", "[-100, 100] m"]),
        (lambda d: d["arm"][0].update(com=-101.0), ["[[arm]] #1", "'com'", "[-100, 100] m"]),
        (lambda d: d["platform"].update(mass=1e300), ["[platform]", "'mass'", "1e+06"]),
        (lambda d: d["platform"].update(inertia=1e300), ["[platform]", "'inertia'", "1e+08"]),
        (lambda d: d["platform"].update(mount=[1e300, 0.0]), ["'mount'", "each in [-100, 100] m"]),
        (lambda d: d["platform"].update(radius=1e300), ["'radius'", "[0.001, 100] m"]),
        (lambda d: d["platform"].update(max_speed=1e300), ["'max_speed'", "(0, 1000] m/s"]),
        (lambda d: d["arm"][0].update(max_torque=1e300), ["'max_torque'", "(0, 1e+06] N m"]),
        (lambda d: d["arm"][0].update(damping=1e300), ["'damping'", "[0, 1e+06]"]),
        (lambda d: d["arm"][0].update(limits=[-1e300, 1.0]), ["'limits'", "[-1000, 1000] rad"]),
        (lambda d: d.update(gravity=[0.0, 0.0, -1e300]), ["'gravity'", "magnitude at most 1000 m/s²"]),
        (lambda d: d.update(gravity=[800.0, 0.0, -800.0]), ["'gravity'", "magnitude at most 1000"]),
        (lambda d: d.update(gravity=[1e308, 1e308, 0.0]), ["'gravity'", "magnitude at most 1000"]),
        # Denormal-small values: positive on paper, singular H in floating point.
        (lambda d: d["arm"][3].update(inertia=1e-300), ["[[arm]] #4", "'inertia'", "[1e-09"]),
        (lambda d: d["arm"][3].update(mass=5e-324), ["[[arm]] #4", "'mass'", "[0.001"]),
        (lambda d: d["arm"][1].update(length=1e-300), ["[[arm]] #2", "'length'", "[0.001"]),
        (lambda d: d.update(name="x" * 101), ["'name'", "at most 100 characters"]),
        (lambda d: d.update(name="evil\n#include"), ["'name'", "without control characters"]),
        (lambda d: d.update(name="a\u202eb"), ["'name'", "control characters"]),  # bidi override
        (lambda d: d.update(name="   "), ["'name'", "non-empty"]),
        (lambda d: d.update(description="d" * 1001), ["'description'", "at most 1000"]),
        (lambda d: d.update(description="*/\x00"), ["'description'", "control characters"]),
        (lambda d: d.update(colour="red", size=2), ["unknown keys 'colour', 'size'"]),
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


def test_a_centre_of_mass_outside_the_link_is_legal_a_counterweight_or_a_loaded_tip():
    d = paper_dict()
    d["arm"][0]["com"] = -0.1  # counterweight behind joint 1
    d["arm"][3]["com"] = 0.4  # beyond the 0.25 m link's end
    spec = robot_from_dict(d)
    assert (spec.arm[0].com, spec.arm[3].com) == (-0.1, 0.4)


def test_every_physical_range_admits_its_bounds_and_the_papers_robot(tmp_path):
    # The extremes of every range load (bounds inclusive): no real robot is refused.
    top = {"length": 100.0, "mass": 1e6, "com": -100.0, "inertia": 1e8, "armature": 1e3, "damping": 1e6,
           "limits": [-1e3, 1e3], "max_torque": 1e6}
    bottom = {"length": 1e-3, "mass": 1e-3, "com": 100.0, "inertia": 1e-9, "armature": 0.0, "damping": 0.0}
    d = {"name": "n" * 100, "description": "d" * 1000, "gravity": [0.0, 600.0, -800.0],
         "platform": {"mass": 1e6, "inertia": 1e8, "mount": [100.0, -100.0], "radius": 100.0, "max_speed": 1e3,
                      "max_yaw_rate": 1e3, "max_accel": 1e3, "max_yaw_accel": 1e4},
         "arm": [top, bottom] * 4}
    spec = robot_from_dict(d)
    assert spec.nt == MAX_LINKS
    path = tmp_path / "extremes.toml"
    path.write_text(spec.to_toml())
    assert load_robot(path) == spec


def test_every_stale_assumption_is_named_in_one_error():
    # Removing the paper robot's last link leaves four [assumptions] keys behind: name them all.
    d = paper_dict()
    d["arm"].pop()
    with pytest.raises(RobotFileError) as info:
        robot_from_dict(d, source="three.toml")
    message = str(info.value)
    for key in ("length", "mass", "com", "inertia"):
        assert f"'arm.4.{key}'" in message, message
    assert "name no field" in message


def test_a_file_above_the_size_limit_is_refused_before_it_is_parsed(tmp_path, monkeypatch):
    import symbolic.robot as robot_module

    path = tmp_path / "huge.toml"
    path.write_bytes(b'name = "' + b"a" * MAX_FILE_BYTES + b'"\n')
    monkeypatch.setattr(robot_module.tomllib, "loads", lambda *_: pytest.fail("parsed a file above the limit"))
    with pytest.raises(RobotFileError, match=r"huge.toml: larger than 1048576 bytes \(1 MiB\)"):
        load_robot(path)
    # At the limit it is parsed (and fails on its content, not its size).
    monkeypatch.undo()
    path.write_bytes(b'name = "' + b"a" * (MAX_FILE_BYTES - 10) + b'"\n')
    with pytest.raises(RobotFileError, match="'name' must be a non-empty string of at most 100"):
        load_robot(path)


@pytest.mark.parametrize(
    "text",
    [
        'name = "x"\nmass = ' + "[" * 5000 + "]" * 5000 + "\n",
        'name = "x"\nmass = ' + "{a = " * 5000 + "1" + "}" * 5000 + "\n",
    ],
    ids=["arrays", "inline-tables"],
)
def test_deeply_nested_toml_is_a_robot_file_error_not_a_recursion_error(tmp_path, text):
    path = tmp_path / "deep.toml"
    path.write_text(text)
    with pytest.raises(RobotFileError, match="deep.toml: arrays or inline tables nested too deeply"):
        load_robot(path)


def test_deep_values_and_dotted_tables_give_short_messages_not_recursion_errors(tmp_path):
    deep: list = []
    node = deep
    for _ in range(100_000):
        node.append([])
        node = node[0]
    d = paper_dict()
    d["arm"][0]["mass"] = deep
    with pytest.raises(RobotFileError, match=r"'mass' must be a finite number") as info:
        robot_from_dict(d)
    assert len(str(info.value)) < 300
    path = tmp_path / "dotted.toml"
    text = PAPER.to_toml().replace("[platform]\nmass = 150.0\n", "[platform]\n")
    path.write_text(text + "[platform.mass." + ".".join(["a"] * 3000) + "]\n")
    with pytest.raises(RobotFileError, match=r"\[platform\] key 'mass' must be a finite number"):
        load_robot(path)


def test_huge_numbers_and_hostile_names_in_toml_text_are_refused(tmp_path):
    path = tmp_path / "r.toml"
    text = PAPER.to_toml()
    for old, new, words in [
        ("length = 0.25", "length = 1e300", "'length' must be a finite number in [0.001, 100] m"),
        ("com = 0.125", "com = 1e300", "'com' must be a finite number in [-100, 100] m"),
        ("mass = 0.9", "mass = 99999999999999999999", "'mass' must be a finite number in [0.001, 1e+06] kg"),
        ('name = "paper"', 'name = "*\\\\\\n/ system(\\"id\\"); /*"', "'name' must be a non-empty string"),
    ]:
        path.write_text(text.replace(old, new, 1))
        with pytest.raises(RobotFileError) as info:
            load_robot(path)
        assert words in str(info.value), str(info.value)


@pytest.mark.parametrize("robot", [5, None, b"paper", "x" * 5000 + ".toml", "a\0b.toml", "\0"])
def test_what_is_not_a_robot_name_or_path_is_a_robot_file_error(robot):
    with pytest.raises(RobotFileError):
        load_robot(robot)


def test_scaling_masses_of_a_long_named_robot_keeps_the_name_within_the_limit():
    d = paper_dict()
    d["name"] = "n" * 100
    scaled = robot_from_dict(d).with_scaled_masses(1.23456789)
    assert len(scaled.name) <= 100 and scaled.name.endswith("-mass-x1.23457")
    with pytest.raises(RobotFileError, match="mass"):
        PAPER.with_scaled_masses(1e300)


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
    st.integers(),  # beyond float range too
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e300, -1e300, 1e-300, 5e-324, 1e6, 1e8, 100.0, 1e-3, 1e-9]),  # overflow, underflow, bounds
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
    # Accepted: then it must be a fully valid robot, every number in its documented range.
    assert 1 <= spec.nt <= MAX_LINKS
    p = spec.platform
    assert 1e-3 <= p.mass <= 1e6 and 1e-9 <= p.inertia <= 1e8 and 1e-3 <= p.radius <= 100
    assert all(abs(x) <= 100 for x in p.mount) and math.hypot(*spec.gravity) <= 1e3
    for k in spec.arm:
        assert 1e-3 <= k.length <= 100 and 1e-3 <= k.mass <= 1e6 and 1e-9 <= k.inertia <= 1e8 and abs(k.com) <= 100
        assert 0 <= k.armature <= 1e3 and 0 <= k.damping <= 1e6
    assert len(spec.name) <= 100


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
