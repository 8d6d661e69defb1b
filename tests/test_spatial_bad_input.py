"""Bad descriptions are named errors with exit code 2, never a traceback (issue 8, item 8).

Each case of the issue, through the command line (``derive``, refused before any derivation):
the message must name what is wrong and, where the file has them, what would be valid.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from sim.cli import main

LINK = '<link name="{0}"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'


def _urdf(*joints: str, links: tuple[str, ...] = ("root", "a", "b")) -> str:
    return "<robot name='t'>" + "".join(LINK.format(n) for n in links) + "".join(joints) + "</robot>"


def _joint(name: str, parent: str, child: str, kind: str = "revolute") -> str:
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')


GOOD = _urdf(_joint("j1", "root", "a"), _joint("j2", "a", "b"))
MJCF_BALL = """<mujoco><worldbody><body name="a"><joint name="j1" type="hinge"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
  <body name="b" pos="0 0 1"><joint name="j2" type="ball"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
  <site name="tip"/></body></body></worldbody></mujoco>"""
MJCF_LOOP = """<mujoco><worldbody><body name="a"><joint name="j1" type="hinge"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
  <body name="b" pos="0 0 1"><joint name="j2" type="hinge"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></body>
  </worldbody><equality><connect body1="b" body2="world" anchor="0 0 1"/></equality></mujoco>"""
MJCF_MESH = """<mujoco><asset><mesh name="m" file="nowhere.stl"/></asset><worldbody><body name="a">
  <joint name="j1" type="hinge"/><geom type="mesh" mesh="m"/><body name="b" pos="0 0 1"><joint name="j2" type="hinge"/>
  <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></body></worldbody></mujoco>"""

CASES = {
    "malformed XML": ("x.urdf", "<robot name='t'><link name='a'></robot>", "b", ["not well-formed XML", "line 1"]),
    "tool not in the file": ("x.urdf", GOOD, "hand", ["tool 'hand' is not a body", "'root'", "'b'"]),
    "velocity joint not in the file": ("x.urdf", GOOD, "b", ["'wheel' is not a joint", "'j1'", "'j2'"], ["wheel", "j2"]),
    "velocity joint off the path": (
        "x.urdf", _urdf(_joint("j1", "root", "a"), _joint("j2", "a", "b"), _joint("side", "root", "c"), links=("root", "a", "b", "c")),
        "b", ["'side' is not on the path", "'j1'", "'j2'"], ["side"]),
    "floating joint on the path": ("x.urdf", _urdf(_joint("j1", "root", "a", "floating"), _joint("j2", "a", "b")), "b",
                                   ["'floating'", "revolute", "prismatic", "refused"]),
    "ball joint on the path": ("x.xml", MJCF_BALL, "tip", ["'ball'", "refused"], ["j1"]),
    "closed chain in a URDF": ("x.urdf", _urdf(_joint("j1", "root", "a"), _joint("j2", "a", "b"), _joint("j3", "root", "b")), "b",
                               ["closed chain", "'j2'", "'j3'"]),
    "closed chain in an MJCF": ("x.xml", MJCF_LOOP, "b", ["close a loop through the path", "open chains"], ["j1"]),
    "zero masses that make H singular": (
        "x.urdf", GOOD.replace(LINK.format("b"), '<link name="b"/>').replace(LINK.format("a"), '<link name="a"/>'), "b",
        ["'j2' moves no mass", "H is singular"]),
    "missing mesh the inertia needs": ("x.xml", MJCF_MESH, "b", ["mesh", "nowhere.stl", "missing"], ["j1"]),
    "unresolvable package URI": (None, "package://no_such_package/robot.urdf", "b", ["'no_such_package' cannot be resolved"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_description_is_a_named_error_with_exit_code_2(case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    import numeric.derive_all

    monkeypatch.setattr(numeric.derive_all, "derive_all", lambda *a, **k: pytest.fail("derive started on a bad file"))
    file_name, text, tool, expected, *rest = CASES[case]
    velocity = rest[0] if rest else ["j1"]
    if file_name is None:
        description = text
    else:
        (tmp_path / file_name).write_text(text)
        description = file_name
    listed = ", ".join(f'"{v}"' for v in velocity)
    robot = tmp_path / "robot.toml"
    robot.write_text(f'name = "t"\ndescription = "{description}"\ntool = "{tool}"\nvelocity = [{listed}]\n')
    code = main(["derive", "--robot", str(robot), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    for piece in expected:
        assert piece in err, f"{piece!r} not in: {err}"
