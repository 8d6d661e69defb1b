"""A Menagerie robot nobody here wrote (Stanford TidyBot, tests/data/menagerie) works without code changes.

Its base's and two gripper pads' inertias come from meshes that are not shipped: the toolkit
names all three. With the inertials a user would add for them, the file works as it is: the
base's own joints are the velocity joints, the tool is a site, the gripper's joints are locked
and its four-bar equality constraints, among locked bodies only, are accepted; the toolkit,
Pinocchio and MuJoCo agree on it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from numeric import load_model
from numeric.spatial_oracles import MujocoSpatialOracle, PinocchioSpatialOracle
from symbolic import DescriptionError, load_robot

TIDYBOT = Path(__file__).resolve().parent / "data" / "menagerie" / "stanford_tidybot" / "tidybot.xml"
ROBOT = 'name = "tidybot"\ndescription = "{0}"\ntool = "pinch_site"\ntask = "position"\nvelocity = ["joint_x", "joint_y", "joint_th"]\n'
BASE_INERTIAL = '<inertial pos="0 0 0.15" mass="60" diaginertia="2.4 2.4 1.3"/>\n      <joint name="joint_x"'


def _robot(tmp_path: Path, xml: str) -> Path:
    (tmp_path / "tidybot.xml").write_text(xml)
    path = tmp_path / "tidybot.toml"
    path.write_text(ROBOT.format("tidybot.xml"))
    return path


def test_tidybot_as_shipped_names_the_missing_mesh_its_base_inertia_needs(tmp_path: Path) -> None:
    with pytest.raises(DescriptionError) as info:
        load_robot(_robot(tmp_path, TIDYBOT.read_text()))
    message = str(info.value)
    assert "3 bodies' inertia is computed from files that are missing" in message
    for body in ("body 'base_link' from", "mesh 'body'", "'right_silicone_pad'", "'left_silicone_pad'"):
        assert body in message, message


def test_tidybot_with_a_base_inertial_works_and_three_readings_agree(tmp_path: Path) -> None:
    xml = TIDYBOT.read_text().replace('<joint name="joint_x"', BASE_INERTIAL, 1)
    for side in ("right", "left"):  # the pads' visual meshes set their inertia too
        xml = xml.replace(f'<body name="{side}_silicone_pad">',
                          f'<body name="{side}_silicone_pad"><inertial pos="0 0 0.02" mass="0.002" diaginertia="1e-7 1e-7 1e-7"/>')
    spec = load_robot(_robot(tmp_path, xml))
    assert (spec.n, spec.nv, spec.nt, spec.m) == (10, 3, 7, 3)
    assert spec.joint_names[:3] == ("joint_x", "joint_y", "joint_th")
    assert len(spec.reduced.locked) == 8 and "right_driver_joint" in spec.reduced.locked  # 4 per finger
    model = load_model(spec)
    oracles = [PinocchioSpatialOracle(spec), MujocoSpatialOracle(spec)]
    rng = np.random.default_rng(4)
    for _ in range(50):
        q, dq = rng.uniform(-2.0, 2.0, spec.n), rng.uniform(-2.0, 2.0, spec.n)
        ours = model.terms(q, dq)
        for oracle in oracles:
            for name, a, b in zip(("H", "Cdq", "g", "x", "J", "Jdotdq"), ours, oracle.terms(q, dq)):
                scale = max(1.0, float(np.abs(b).max()))
                assert np.abs(a - b).max() <= 1e-9 * scale, f"{name} vs {type(oracle).__name__} at q = {q}"
