"""MuJoCo's own reading of a robot's description, edited into the robot the toolkit models.

The description file is read by MuJoCo (its URDF importer or its MJCF parser), not rebuilt from
the toolkit's tree, so that MuJoCo is an independent oracle on the same file and the start of a
simulation plant. The edits make it the robot of :mod:`.reduce`:

* Every joint of ``spec.reduced.locked`` is deleted; MuJoCo then holds its body at the pose the
  file gives it, which is the joint at ``ref`` (qpos0), the toolkit's convention. Actuators,
  sensors, equalities and tendons on a deleted joint go with it, and keyframes whenever the
  joints change (their vectors no longer fit).
* A ``[base]`` becomes body :data:`~.reduce.BASE_BODY` under the world (slide base_x, slide base_y, hinge
  base_yaw; the base's mass, centre of mass and full inertia), with the tool's root body moved
  under it at ``mount``/``rpy`` (a URDF: every body, the file is one tree).
* ``spec.gravity`` goes to ``option.gravity``; each path joint gets the description's damping
  and armature (``mj_fullM`` includes armature, as the model's H does).
* Site :data:`TOOL_SITE` marks the tool point (the tool body or site moved by ``tool_offset``).

MuJoCo's URDF importer, read with care: ``<visual>``/``<collision>`` are removed (meshes are not
shipped), and ``<compiler fusestatic="false" discardvisual="true" balanceinertia="false"
strippath="false"/>`` keeps every link a body with its inertia as written. Continuous joints
become unlimited hinges, ``<dynamics damping>`` damping, ``friction`` frictionloss (kept: the
plant may have it), ``<limit effort>`` ``actuatorfrcrange``. ``<mimic>`` would become a joint
equality; the toolkit reads mimic joints as independent, so it is removed. A locked ``floating``
or ``planar`` joint is made ``fixed`` (MuJoCo refuses a free joint below the top level and splits
a planar one into ``<name>_TX``, ``_TY``, ``_RZ``). A link named ``world`` is MuJoCo's world.
MuJoCo refuses a moving body that has no mass or inertia of its own even when bodies beyond
its child joints have some; :func:`compile_model` says so. MuJoCo's compiler snaps site, geom
and inertial frames within 1e-6 of their body frame onto it; the toolkit reads a URDF exactly,
so :func:`compile_model` undoes that for a URDF (an MJCF is read snapped, as MuJoCo runs it).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..description.tree import quat_from_rpy, rotation_from_quat
from ..errors import DescriptionError
from .reduce import BASE_BODY

if TYPE_CHECKING:
    import mujoco

    from .spec import SpatialSpec

__all__ = ["TOOL_SITE", "URDF_COMPILER", "compile_model", "mujoco_model", "mujoco_spec", "qpos_index"]

#: The site added at the tool point.
TOOL_SITE = "cc_tool"
#: The ``<mujoco><compiler>`` put into a URDF: no fusing, no automatic inertia changes.
URDF_COMPILER = {"fusestatic": "false", "discardvisual": "true", "balanceinertia": "false", "strippath": "false"}
_MOVING = "cc_move/"  # a temporary name prefix while a body is moved under the base


def _urdf_xml(path: Path, locked: set[str]) -> str:
    """The URDF's text for MuJoCo's importer (see the module docstring), parsed by defusedxml first."""
    import defusedxml.ElementTree as safe_xml

    from ..description import MAX_DESCRIPTION_BYTES

    with path.open("rb") as f:
        root = safe_xml.fromstring(f.read(MAX_DESCRIPTION_BYTES), forbid_dtd=True)  # size checked when read
    for link in root.findall("link"):
        for child in link.findall("visual") + link.findall("collision"):
            link.remove(child)
    for joint in root.findall("joint"):
        for mimic in joint.findall("mimic"):
            joint.remove(mimic)
        if joint.get("name") in locked and joint.get("type") in ("floating", "planar"):
            joint.set("type", "fixed")
    for old in root.findall("mujoco"):
        root.remove(old)
    ET.SubElement(ET.SubElement(root, "mujoco"), "compiler", URDF_COMPILER)
    return ET.tostring(root, encoding="unicode")


def _name_unnamed(ms: "mujoco.MjSpec") -> None:
    """Name unnamed bodies, joints and sites as :mod:`symbolic.description.mjcf` does (``joint<id>``)."""
    ms.compile()  # fills the ids
    for elements, prefix in ((ms.bodies, "body"), (ms.joints, "joint"), (ms.sites, "site")):
        taken = {e.name for e in elements}
        for e in sorted(elements, key=lambda e: e.id):
            if not e.name:
                made = f"{prefix}{e.id}"
                while made in taken:
                    made += "_"
                e.name = made
                taken.add(made)


def _delete_joints(ms: "mujoco.MjSpec", names: set[str]) -> None:
    """Delete the joints ``names`` and every actuator, sensor, equality and tendon on them."""
    import mujoco

    m = ms.compile()
    obj, trn = mujoco.mjtObj, mujoco.mjtTrn
    ids = {mujoco.mj_name2id(m, obj.mjOBJ_JOINT, n) for n in names} - {-1}
    if not ids:
        return
    tendons = {t for t in range(m.ntendon) for w in range(m.tendon_adr[t], m.tendon_adr[t] + m.tendon_num[t])
               if m.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT and m.wrap_objid[w] in ids}
    on = {int(obj.mjOBJ_JOINT): ids, int(obj.mjOBJ_TENDON): tendons}
    actuators = [a for a in range(m.nu) if m.actuator_trnid[a, 0] in (
        ids if m.actuator_trntype[a] in (trn.mjTRN_JOINT, trn.mjTRN_JOINTINPARENT)
        else tendons if m.actuator_trntype[a] == trn.mjTRN_TENDON else ())]
    sensors = [s for s in range(m.nsensor) if m.sensor_objid[s] in on.get(int(m.sensor_objtype[s]), ())]
    eq_on = {int(mujoco.mjtEq.mjEQ_JOINT): ids, int(mujoco.mjtEq.mjEQ_TENDON): tendons}
    equalities = [e for e in range(m.neq) if {m.eq_obj1id[e], m.eq_obj2id[e]} & eq_on.get(int(m.eq_type[e]), set())]
    doomed = [ms.actuators[i] for i in actuators] + [ms.sensors[i] for i in sensors]
    doomed += [ms.equalities[i] for i in equalities] + [ms.tendons[i] for i in sorted(tendons)]
    doomed += [ms.joint(mujoco.mj_id2name(m, obj.mjOBJ_JOINT, j)) for j in sorted(ids)]
    for element in doomed:
        ms.delete(element)


def _move_under(ms: "mujoco.MjSpec", body: Any, frame: Any) -> None:
    """Move ``body``'s subtree into ``frame``. MjSpec moves by copying: copy under a temporary prefix (with
    the actuators, sensors, equalities, excludes, pairs on it), delete the original (with its), unprefix."""
    import mujoco

    lists = ("actuators", "sensors", "equalities", "excludes", "pairs", "tendons")
    before = {k: len(getattr(ms, k)) for k in lists}
    copy = frame.attach_body(body, _MOVING, "")
    added = {k: list(getattr(ms, k))[before[k]:] for k in lists}
    if added["tendons"]:
        raise DescriptionError(
            f"body {body.name!r} carries tendons; moving it under a [base] would lose them (MjSpec cannot "
            "rename a tendon's path): give the description its own base joints instead of a [base]"
        )
    ms.delete(body)
    obj = mujoco.mjtObj
    kinds = (obj.mjOBJ_BODY, obj.mjOBJ_JOINT, obj.mjOBJ_GEOM, obj.mjOBJ_SITE, obj.mjOBJ_CAMERA, obj.mjOBJ_LIGHT, obj.mjOBJ_FRAME)
    fields = ("name", "target", "refsite", "slidersite", "objname", "refname", "name1", "name2",
              "bodyname1", "bodyname2", "geomname1", "geomname2")
    for element in [copy, *(e for kind in kinds for e in copy.find_all(kind))] + [e for k in lists for e in added[k]]:
        for field in fields:
            value = getattr(element, field, None)
            if isinstance(value, str) and value.startswith(_MOVING):
                setattr(element, field, value[len(_MOVING):])


def _add_base(ms: "mujoco.MjSpec", spec: "SpatialSpec") -> None:
    """Body :data:`~.reduce.BASE_BODY` under the world with the [base]'s joints and inertia; the robot moved onto it."""
    import mujoco

    b = spec.base
    assert b is not None
    if spec.reduced.description.kind == "urdf":  # one tree: all of it
        roots = list(ms.worldbody.bodies)
    else:  # the tool's root body
        parents = {body.name: body.parent for body in spec.reduced.description.bodies}
        root = _tool_frame(spec)[0]
        while parents[root] not in (None, BASE_BODY):
            root = parents[root]  # type: ignore[assignment]
        roots = [ms.body(root)]
    I = np.asarray(b.inertia, dtype=float)
    base = ms.worldbody.add_body(name=BASE_BODY, mass=b.mass, ipos=list(b.com), explicitinertial=True,
                                 fullinertia=[I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])
    slide, hinge = mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE
    for name, kind, axis in (("base_x", slide, [1, 0, 0]), ("base_y", slide, [0, 1, 0]), ("base_yaw", hinge, [0, 0, 1])):
        base.add_joint(name=name, type=kind, axis=axis)
    frame = base.add_frame(pos=list(b.mount), quat=list(quat_from_rpy(*b.rpy)))
    for root in roots:
        _move_under(ms, root, frame)


def _tool_frame(spec: "SpatialSpec") -> tuple[str, np.ndarray, np.ndarray]:
    """The tool's body and its frame there (pos, quat) as the toolkit's tree has it (a site: as MuJoCo runs it)."""
    for body in spec.reduced.description.bodies:
        if body.name == spec.tool:
            return body.name, np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
        if spec.tool in body.frames:
            frame = body.frames[spec.tool]
            return body.name, np.array(frame.pos, dtype=float), np.array(frame.quat, dtype=float)
    raise DescriptionError(f"{spec.description_path!r} has no body or site {spec.tool!r}")


def _add_tool_site(ms: "mujoco.MjSpec", spec: "SpatialSpec") -> None:
    """Site :data:`TOOL_SITE` at the tool body's origin or the tool site, moved by ``tool_offset``."""
    body, pos, quat = _tool_frame(spec)
    pos = pos + rotation_from_quat(quat.tolist()) @ np.asarray(spec.tool_offset, dtype=float)
    ms.body(body).add_site(name=TOOL_SITE, pos=list(pos), quat=list(quat))


def mujoco_spec(spec: "SpatialSpec") -> "mujoco.MjSpec":
    """MuJoCo's reading of ``spec``'s description, edited into the robot the toolkit models.

    Args:
        spec: a robot file of the second form (:func:`symbolic.robot.load_robot`).

    Returns:
        An uncompiled, editable ``mujoco.MjSpec`` (see the module docstring for the edits).
        Compile it with :func:`compile_model` (``MjSpec.compile`` alone keeps MuJoCo's frame
        snapping where the toolkit does not snap).

    Raises:
        DescriptionError: MuJoCo cannot read the file, or it lacks the tool.
    """
    import mujoco

    path = Path(spec.description_path)
    locked = set(spec.reduced.locked)
    try:
        if spec.reduced.description.kind == "urdf":
            ms = mujoco.MjSpec.from_string(_urdf_xml(path, locked))
        else:
            from ..description.mjcf import _drop_missing_assets

            ms = mujoco.MjSpec.from_file(str(path))
            _drop_missing_assets(ms, path.resolve().parent, f"MJCF {str(path)!r}")
            _name_unnamed(ms)
    except ValueError as exc:
        raise DescriptionError(f"MuJoCo cannot read {str(path)!r}: {exc}") from None
    ms.copy_during_attach = True
    _delete_joints(ms, locked)
    if spec.base is not None:
        _add_base(ms, spec)
    if locked or spec.base is not None:
        for key in list(ms.keys):
            ms.delete(key)
    ms.option.gravity = list(spec.gravity)
    for step in spec.reduced.steps:
        joint = ms.joint(step.joint.name)
        damping = np.array(joint.damping, dtype=float)
        damping[0] = step.joint.damping
        joint.damping, joint.armature = damping, step.joint.armature
    _add_tool_site(ms, spec)
    return ms


def compile_model(ms: "mujoco.MjSpec", spec: "SpatialSpec") -> "mujoco.MjModel":
    """Compile a (possibly further edited) :func:`mujoco_spec`, undoing MuJoCo's frame snapping where the toolkit does not.

    MuJoCo's compiler takes a site, geom or inertial frame within 1e-6 (``kFrameEps``) of its
    body's frame to be that frame, and its kinematics then skips the offset. The toolkit reads a
    URDF's numbers as written, so there every frame is marked distinct (and the "simple body"
    shortcuts, computed from the snapped frames, are turned off); it reads an MJCF as MuJoCo runs
    it, snapped, so there only the frames added here are: the base's inertial frame, the tool site.

    Raises:
        DescriptionError: MuJoCo refuses the edited model (its message quoted).
    """
    import mujoco

    try:
        model = ms.compile()
    except ValueError as exc:
        hint = " (MuJoCo wants mass and inertia on every moving body or rigidly on it)" if "mjMINVAL" in str(exc) else ""
        raise DescriptionError(f"MuJoCo cannot compile {spec.description_path!r} as edited: {exc}{hint}") from None
    none = mujoco.mjtSameFrame.mjSAMEFRAME_NONE
    if spec.reduced.description.kind == "urdf":
        model.body_sameframe[:] = model.geom_sameframe[:] = model.site_sameframe[:] = none
    else:
        model.site_sameframe[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE)] = none
        if spec.base is not None:
            model.body_sameframe[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, BASE_BODY)] = none
    model.body_simple[:] = model.dof_simplenum[:] = 0
    return model


def mujoco_model(spec: "SpatialSpec") -> "mujoco.MjModel":
    """The compiled :func:`mujoco_spec`: nq = nv = n, one joint per toolkit joint (see :func:`qpos_index`).

    Raises:
        DescriptionError: MuJoCo cannot read or compile it.
    """
    model = compile_model(mujoco_spec(spec), spec)
    if model.nv != spec.n or model.nq != spec.n:
        raise DescriptionError(f"MuJoCo's model of {spec.description_path!r} has nq={model.nq}, nv={model.nv}; expected {spec.n}")
    return model


def qpos_index(model: "mujoco.MjModel", spec: "SpatialSpec") -> tuple[np.ndarray, np.ndarray]:
    """The qpos and dof addresses of ``spec.joint_names``: ``qpos[qadr] = q``, ``qvel[dadr] = dq``.

    Returns:
        (qadr, dadr), integer arrays of length n in the toolkit's q order.
    """
    import mujoco

    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in spec.joint_names]
    missing = [n for n, i in zip(spec.joint_names, ids) if i < 0]
    if missing:
        raise DescriptionError(f"MuJoCo's model has no joints {missing}")
    return np.asarray(model.jnt_qposadr[ids], dtype=int), np.asarray(model.jnt_dofadr[ids], dtype=int)
