"""Maintainer tool: make ``ur5_on_base.xml`` (a UR5 on a three-joint mobile base) with MuJoCo.

Not run by the tests. Usage::

    python make_ur5_on_base.py /path/to/example_robot_data-6.0.0-0-py3-none-any.whl

Steps (MuJoCo does every conversion; nothing here parses URDF or MJCF numbers itself):

1. Read ``ur_description/urdf/ur5_robot.urdf`` straight from the example-robot-data wheel,
   strip its ``<visual>`` and ``<collision>`` elements (their meshes are not shipped) and add
   ``<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>`` so that MuJoCo
   keeps the massless frames (``ee_link``, ``tool0``, ``base``) as bodies.
2. ``mujoco.MjModel.from_xml_string`` and ``mujoco.mj_saveLastXML``: MuJoCo's URDF importer
   writes the MJCF (numbers with MuJoCo's 6 significant digits).
3. Move the arm's root ``base_link`` under a new body at 0.4 m height (an XML-tree move), then
   with ``MjSpec``: rename the UR's ``base`` frame body ``ur_base`` (the mobile base takes the
   name ``base``), set damping 0.5 and armature 0.01 on the six arm joints, add the site
   ``tool`` on ``tool0``, give the new body ``base`` slide ``base_x``, slide ``base_y``, hinge
   ``base_yaw`` (three joints in one body, as MuJoCo Menagerie's TidyBot has it), 60 kg and a
   cylinder footprint of radius 0.3 m, add motors on the base joints, and write
   ``spec.to_xml()`` with a header comment and ``<option gravity>``.
4. Check that the arm's kinematics below ``base_link`` did not change, and copy the UR
   README and the wheel's top-level LICENSE next to the output.
"""

from __future__ import annotations

import argparse
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import mujoco
import numpy as np

ROBOTS = "cmeel.prefix/share/example-robot-data/robots/"
URDF = ROBOTS + "ur_description/urdf/ur5_robot.urdf"
README = ROBOTS + "ur_description/README.md"
LICENSE = "example_robot_data-6.0.0.dist-info/licenses/LICENSE"
ARM_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
              "wrist_1_joint", "wrist_2_joint", "wrist_3_joint")
HERE = Path(__file__).resolve().parent

HEADER = """
  ur5_on_base.xml: a UR5 arm on a planar mobile base (x, y, yaw in one body).

  Made by make_ur5_on_base.py (next to this file) with MuJoCo {version} from
  example-robot-data 6.0.0's ur_description/urdf/ur5_robot.urdf (BSD; see README.md and
  LICENSE here):
  * by script: the URDF's <visual>/<collision> removed (meshes not shipped),
    <compiler fusestatic="false" discardvisual="true"/> added, converted by MuJoCo's URDF
    importer (MjModel.from_xml_string + mj_saveLastXML, 6 significant digits);
  * added by hand (the arm moved under "base" in the XML tree, the rest through MjSpec):
    the UR's massless frame body "base" renamed "ur_base"; damping 0.5 and armature 0.01
    on the arm joints; site "tool" 2 cm out of tool0's flange; body "base" with slide
    base_x, slide base_y, hinge base_yaw (as Menagerie's TidyBot), 60 kg inertial,
    cylinder footprint r = 0.3 m, arm root base_link at 0 0 0.4;
    gravity 0 0 -9.81; motors on the base joints.
"""


def urdf_to_mjcf(urdf: bytes, scratch: Path) -> str:
    """The URDF without visuals and collisions, as MuJoCo's importer saves it in MJCF."""
    root = ET.fromstring(urdf)
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    extension = ET.SubElement(root, "mujoco")
    ET.SubElement(extension, "compiler", fusestatic="false", discardvisual="true")
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    mujoco.mj_saveLastXML(str(scratch), model)
    return scratch.read_text()


def build(arm_mjcf: str) -> mujoco.MjSpec:
    """The arm on its mobile base.

    The arm's root is moved under a new ``base`` body in the XML tree (a move of elements, no
    number touched: MjSpec has no re-parenting, and attaching a spec without a name prefix
    makes MuJoCo warn); everything else is set through MjSpec.
    """
    tree = ET.fromstring(arm_mjcf)
    world = tree.find("worldbody")
    assert world is not None and [b.get("name") for b in world] == ["base_link"]
    arm_root = world[0]
    arm_root.set("pos", "0 0 0.4")
    world.remove(arm_root)
    ET.SubElement(world, "body", name="mobile_base").append(arm_root)
    spec = mujoco.MjSpec.from_string(ET.tostring(tree, encoding="unicode"))
    spec.modelname = "ur5_on_base"
    spec.body("base").name = "ur_base"
    for name in ARM_JOINTS:
        spec.joint(name).damping = [0.5, 0.0, 0.0]  # MuJoCo 4: the linear term, then polynomial ones
        spec.joint(name).armature = 0.01
    spec.body("tool0").add_site(name="tool", pos=[0.0, 0.0, 0.02], size=[0.005, 0, 0])

    base = spec.body("mobile_base")
    base.name = "base"
    base.add_joint(name="base_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    base.add_joint(name="base_y", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0])
    base.add_joint(name="base_yaw", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    base.explicitinertial = True
    base.mass = 60.0
    base.ipos = [0.0, 0.0, 0.2]
    base.inertia = [2.5, 2.5, 1.35]
    base.add_geom(name="footprint", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                  size=[0.3, 0.15, 0], pos=[0, 0, 0.15])
    for joint, gear in (("base_x", 400.0), ("base_y", 400.0), ("base_yaw", 150.0)):
        spec.add_actuator(name=f"{joint}_motor", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          gear=[gear, 0, 0, 0, 0, 0], ctrllimited=True, ctrlrange=[-1.0, 1.0])
    return spec


def check_arm_unchanged(arm_mjcf: str, xml: str) -> None:
    """tool0 relative to base_link is the same in the converted arm and in the output."""
    a = mujoco.MjModel.from_xml_string(arm_mjcf)
    b = mujoco.MjModel.from_xml_string(xml)
    da, db = mujoco.MjData(a), mujoco.MjData(b)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-3, 3, 6)
        for name, value in zip(ARM_JOINTS, q):
            da.qpos[a.joint(name).qposadr[0]] = value
            db.qpos[b.joint(name).qposadr[0]] = value
        mujoco.mj_kinematics(a, da)
        mujoco.mj_kinematics(b, db)

        def rel(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
            i, t = m.body("base_link").id, m.body("tool0").id
            R = d.xmat[i].reshape(3, 3)
            return np.concatenate([R.T @ (d.xpos[t] - d.xpos[i]), (R.T @ d.xmat[t].reshape(3, 3)).ravel()])

        assert np.allclose(rel(a, da), rel(b, db), atol=1e-12), "the arm changed"


def main() -> None:
    """Write ur5_on_base.xml, README.md and LICENSE next to this script."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("wheel", type=Path, help="example_robot_data-6.0.0-0-py3-none-any.whl")
    parser.add_argument("--out", type=Path, default=HERE)
    args = parser.parse_args()
    with zipfile.ZipFile(args.wheel) as wheel:
        urdf, readme, licence = (wheel.read(n) for n in (URDF, README, LICENSE))
    arm_mjcf = urdf_to_mjcf(urdf, args.out / "_ur5_from_urdf.xml")
    (args.out / "_ur5_from_urdf.xml").unlink()
    spec = build(arm_mjcf)
    spec.compile()
    body = spec.to_xml()
    # to_xml leaves out options at their default; the file states its gravity all the same.
    compiler = '  <compiler angle="radian"/>\n'
    assert body.startswith("<mujoco") and compiler in body and "<option" not in body
    body = body.replace(compiler, compiler + '\n  <option gravity="0 0 -9.81"/>\n', 1)
    xml = f"<!--{HEADER.format(version=mujoco.__version__)}-->\n{body}"
    check_arm_unchanged(arm_mjcf, xml)
    (args.out / "ur5_on_base.xml").write_text(xml)
    (args.out / "README.md").write_bytes(readme)
    (args.out / "LICENSE").write_bytes(licence)
    print(f"wrote {args.out / 'ur5_on_base.xml'}")


if __name__ == "__main__":
    main()
