"""The one builder: a robot spec (any of the five configurations) -> URDF.

The URDF is generated through an :mod:`xml.etree.ElementTree` tree, never by
string concatenation. Its structure, for every configuration:

- the links of the configuration's chain (its module in
  :mod:`crobots_drake.robot.configurations` builds it), base first, each
  with visual and collision geometry drawn from primitive shapes and an
  inertia that is physically valid (a thin-walled aluminium tube, or a small
  solid sphere for short links; zero for massless links);
- the joints in plant order with position, velocity and effort limits;
- ``wrist``: a link fixed to the last moving link at the wrist point; it
  carries the payload as a point mass (zero rotational inertia);
- ``tool``: a link fixed to the wrist carrying the tool's mass at its
  ``p_com`` (default its middle) with its ``inertia`` (default none: a point
  mass) and a cylinder from the wrist to the TCP (only when a tool is given);
- ``tcp``: a massless link fixed to the wrist at ``p_WristTcp`` (rotated by
  the tool's ``rpy_deg``).

A robot with a wrist (:mod:`crobots_drake.robot.configurations.wrists`) has
its wrist joints and links after the arm's, and

- ``wrist``: fixed to the last wrist link at the wrist centre, parallel to
  the flange; it carries the payload as a point mass *at the TCP* (what the
  tool holds), so that the wrist joints feel it;
- ``flange``: a massless link fixed to the last wrist link at the flange
  (``flange_length`` along the wrist's z axis);
- ``tool``, ``tcp``: as above, fixed to the flange instead of the wrist
  (``tcp`` = flange · X_FlangeTcp);
- a ``drake:collision_filter_group`` of the forearm and the wrist links,
  which are never checked against each other.

A robot without a wrist gets exactly the URDF it got before wrists existed
(the new spec fields are left out of the embedded spec at their defaults).

Link frames double as the named frames (``plant.GetFrameByName("tcp")``).
"""

import dataclasses
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from crobots_drake.errors import SpecError
from crobots_drake.robot.configurations import TUBE_RADIUS, TUBE_WALL, Shape
from crobots_drake.robot.spec import JointLimits, RobotSpec, ToolSpec, resolve

# The spec is embedded in the URDF as a comment so that a URDF written by
# `crobots create` can be loaded back with its closed-form kinematics.
SPEC_COMMENT_PREFIX = " crobots_drake spec: "

# RGBA colours of the drawing.
_COLORS = {
    "base": (0.25, 0.25, 0.28, 1.0),
    "link": (0.95, 0.45, 0.05, 1.0),
    "tool": (0.6, 0.6, 0.65, 1.0),
}


def _fmt(values):
    return " ".join(repr(float(v)) for v in values)


def _geometry(parent, shape):
    geometry = ET.SubElement(parent, "geometry")
    if shape.kind == "box":
        ET.SubElement(geometry, "box", size=_fmt(shape.size))
    elif shape.kind == "cylinder":
        radius, length = shape.size
        ET.SubElement(geometry, "cylinder", radius=repr(float(radius)),
                      length=repr(float(length)))
    elif shape.kind == "sphere":
        ET.SubElement(geometry, "sphere", radius=repr(float(shape.size[0])))
    else:  # pragma: no cover - configurations are ours
        raise ValueError(f"unknown shape kind {shape.kind}")


def _add_shapes(link_el, link_name, shapes, color):
    for k, shape in enumerate(shapes):
        visual = ET.SubElement(link_el, "visual", name=f"{link_name}_visual{k}")
        ET.SubElement(visual, "origin", xyz=_fmt(shape.xyz), rpy=_fmt(shape.rpy))
        _geometry(visual, shape)
        material = ET.SubElement(visual, "material", name=f"{link_name}_color{k}")
        ET.SubElement(material, "color", rgba=_fmt(color))
        if shape.collision:
            collision = ET.SubElement(
                link_el, "collision", name=f"{link_name}_collision{k}")
            ET.SubElement(collision, "origin", xyz=_fmt(shape.xyz),
                          rpy=_fmt(shape.rpy))
            _geometry(collision, shape)


def tube_inertia(mass, length, axis):
    """Rotational inertia (kg·m², 3x3, about the centre of mass) of the tube.

    A thin-walled tube of outer radius TUBE_RADIUS and wall TUBE_WALL:
    I_axial = m (r_o² + r_i²) / 2, I_transverse = m (3 (r_o² + r_i²) + L²) / 12.
    For a link with no length, a solid sphere of radius 0.05 m.
    """
    if length <= 0.0:
        i = 0.4 * mass * 0.05**2
        return np.diag([i, i, i])
    r2 = TUBE_RADIUS**2 + (TUBE_RADIUS - TUBE_WALL)**2
    axial = 0.5 * mass * r2
    transverse = mass * (3.0 * r2 + length**2) / 12.0
    index = "xyz".index(axis)
    diagonal = [transverse] * 3
    diagonal[index] = axial
    return np.diag(diagonal)


def _inertial(link_el, mass, p_LCm, I_Cm):
    inertial = ET.SubElement(link_el, "inertial")
    ET.SubElement(inertial, "origin", xyz=_fmt(p_LCm), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=repr(float(mass)))
    ET.SubElement(inertial, "inertia",
                  ixx=repr(float(I_Cm[0, 0])), ixy=repr(float(I_Cm[0, 1])),
                  ixz=repr(float(I_Cm[0, 2])), iyy=repr(float(I_Cm[1, 1])),
                  iyz=repr(float(I_Cm[1, 2])), izz=repr(float(I_Cm[2, 2])))


def _rpy_text(rpy):
    """URDF rpy text; "0 0 0" (as every URDF of a robot without a wrist has) for zero."""
    return "0 0 0" if not any(rpy) else _fmt(rpy)


def _fixed_joint(robot_el, name, parent, child, xyz, rpy=(0.0, 0.0, 0.0)):
    joint = ET.SubElement(robot_el, "joint", name=name, type="fixed")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=_fmt(xyz), rpy=_rpy_text(rpy))


def _spec_json(spec):
    """The spec as JSON, without the wrist fields at their defaults (so the URDF
    of a robot without a wrist is what it was before they existed)."""
    data = dataclasses.asdict(spec)
    if data.get("wrist") == "none":
        del data["wrist"]
    if data.get("wrist_mass") is None:
        data.pop("wrist_mass", None)
    if not data.get("model"):
        data.pop("model", None)
    tool = data.get("tool")
    if tool is not None and not any(tool.get("rpy_deg") or ()):
        tool.pop("rpy_deg", None)
    if tool is not None:
        for key in ("p_com", "inertia"):   # absent at their defaults, as before they existed
            if tool.get(key) is None:
                tool.pop(key, None)
    return json.dumps(data)


def _tool_rpy(spec):
    """The tool's orientation on its mount (rad): roll, pitch, yaw."""
    rpy_deg = spec.tool.rpy_deg if spec.tool is not None else (0.0, 0.0, 0.0)
    return tuple(math.radians(float(v)) for v in rpy_deg)


def make_robot_tree(spec):
    """Builds the URDF of ``spec`` as an ElementTree (see module docstring)."""
    robot = resolve(spec)
    chain = robot.chain
    has_wrist = robot.wrist != "none"
    root = ET.Element("robot", name=robot.name)
    root.set("xmlns:drake", "http://drake.mit.edu")
    frames = ("wrist (the wrist centre), flange, tcp; the payload is a point mass at the "
              "TCP, carried by the wrist link" if has_wrist
              else "wrist (payload point mass), tcp")
    root.append(ET.Comment(
        f" crobots_drake {robot.configuration} robot. Joints in plant order: "
        f"{', '.join(robot.joint_names)}. Dimensions (m): "
        + ", ".join(f"{k}={v:g}" for k, v in robot.dimensions.items())
        + f". Frames: {frames}. "))
    root.append(ET.Comment(SPEC_COMMENT_PREFIX + _spec_json(spec) + " "))
    for link in chain.links:
        link_el = ET.SubElement(root, "link", name=link.name)
        color = _COLORS["base"] if link.fixed else _COLORS["link"]
        _add_shapes(link_el, link.name, link.shapes, color)
        if not link.fixed:
            mass = robot.link_masses[link.name]
            _inertial(link_el, mass, link.tube_center,
                      tube_inertia(mass, link.tube_length, link.tube_axis))
    for j, rj in zip(chain.joints, robot.joints):
        joint = ET.SubElement(root, "joint", name=j.name, type=j.type)
        ET.SubElement(joint, "parent", link=j.parent)
        ET.SubElement(joint, "child", link=j.child)
        ET.SubElement(joint, "origin", xyz=_fmt(j.xyz), rpy=_rpy_text(j.rpy))
        ET.SubElement(joint, "axis", xyz=_fmt(j.axis))
        limit = ET.SubElement(joint, "limit", lower=repr(rj.lower), upper=repr(rj.upper),
                              effort=repr(rj.effort), velocity=repr(rj.velocity))
        limit.set("drake:acceleration", repr(rj.acceleration))
        # An actuator per joint, so the plant knows the effort limit.
        transmission = ET.SubElement(root, "transmission", type="SimpleTransmission",
                                     name=f"{j.name}_transmission")
        ET.SubElement(transmission, "actuator", name=j.name)
        ET.SubElement(transmission, "joint", name=j.name)
        ET.SubElement(transmission, "mechanicalReduction").text = "1"
    p = robot.p_WristTcp
    rpy = _tool_rpy(spec)
    mount = "wrist"
    # The wrist, with the payload as a point mass (at the TCP on a wrist).
    wrist = ET.SubElement(root, "link", name="wrist")
    p_WristPayload = (0, 0, 0)
    if has_wrist:
        p_WristPayload = np.subtract(chain.p_LinkFlange, chain.p_LinkWrist) + p
    _inertial(wrist, robot.payload, p_WristPayload, np.zeros((3, 3)))
    _fixed_joint(root, "wrist_weld", chain.wrist_link, "wrist", chain.p_LinkWrist)
    if has_wrist:
        mount = "flange"
        flange = ET.SubElement(root, "link", name="flange")
        _inertial(flange, 0.0, (0, 0, 0), np.zeros((3, 3)))
        _fixed_joint(root, "flange_weld", chain.flange_link, "flange", chain.p_LinkFlange)
    # The tool, from its mount (the wrist or the flange) to the TCP.
    length = float(np.linalg.norm(p))
    has_tool = length > 1e-6 or robot.tool_mass > 0.0
    if has_tool:
        tool = ET.SubElement(root, "link", name="tool")
        if length > 1e-6:
            # A cylinder's axis is its z: rotate z onto p.
            u = p / length
            pitch = math.atan2(math.hypot(u[0], u[1]), u[2])
            yaw = math.atan2(u[1], u[0])
            shape = Shape("cylinder", (robot.tool_radius, length),
                          xyz=tuple(0.5 * p), rpy=(0.0, pitch, yaw))
            _add_shapes(tool, "tool", (shape,), _COLORS["tool"])
        _inertial(tool, robot.tool_mass,
                  0.5 * p if robot.tool_p_com is None else robot.tool_p_com,
                  np.zeros((3, 3)) if robot.tool_inertia is None else robot.tool_inertia)
        _fixed_joint(root, "tool_weld", mount, "tool", (0, 0, 0))
    tcp = ET.SubElement(root, "link", name="tcp")
    _inertial(tcp, 0.0, (0, 0, 0), np.zeros((3, 3)))
    _fixed_joint(root, "tcp_weld", mount, "tcp", p, rpy)
    if chain.no_collision_group:
        members = list(chain.no_collision_group)
        if robot.wrist == "roll" and has_tool:
            # The SCARA's tool turns about the quill's axis at the quill's
            # end, where it is mounted: it touches the quill by construction,
            # as a 3-axis SCARA's tool welded to its quill does (which Drake
            # never checks against it either).
            members.append("tool")
        group = ET.SubElement(root, "drake:collision_filter_group", name="wrist_group")
        for name in members:
            ET.SubElement(group, "drake:member", link=name)
        ET.SubElement(group, "drake:ignored_collision_filter_group", name="wrist_group")
    return ET.ElementTree(root)


def make_robot_urdf(spec):
    """The URDF text of ``spec`` (see :func:`make_robot_tree`)."""
    tree = make_robot_tree(spec)
    ET.indent(tree, space="  ")
    return ET.tostring(tree.getroot(), encoding="unicode",
                       xml_declaration=True) + "\n"


def urdf_efforts(text):
    """{joint name: effort limit} from URDF text's ``<limit effort="...">`` (N·m
    or N); a missing or non-positive value means no limit (inf)."""
    try:
        root = ET.fromstring(text.encode("utf-8"))
    except ET.ParseError as e:
        raise SpecError(f"not a valid URDF: {e}") from None
    efforts = {}
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        try:
            value = float(limit.get("effort")) if limit is not None else 0.0
        except (TypeError, ValueError):
            value = 0.0
        efforts[joint.get("name")] = value if value > 0 else math.inf
    return efforts


def has_embedded_spec(path, data=None):
    """True when ``path`` (or its bytes ``data``) is a URDF written by
    :func:`make_robot_urdf`."""
    from crobots_drake.fileio import MAX_ROBOT_FILE_BYTES, read_capped
    if data is None:
        data = read_capped(path, limit=MAX_ROBOT_FILE_BYTES, what="robot file",
                           error=SpecError, text=False)
    return SPEC_COMMENT_PREFIX.strip().encode("utf-8") in data


def spec_from_urdf(path, data=None):
    """The RobotSpec embedded in a URDF written by :func:`make_robot_urdf`.

    ``data``: the file's bytes, if already read.

    Raises
    ------
    SpecError
        The file is missing, not XML, or has no crobots_drake spec (a URDF
        from elsewhere: closed-form kinematics need the robot's dimensions).
    """
    from crobots_drake.fileio import MAX_ROBOT_FILE_BYTES, read_capped
    path = Path(path)
    text = data if data is not None else read_capped(
        path, limit=MAX_ROBOT_FILE_BYTES, what="URDF", error=SpecError, text=False)
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    try:
        root = ET.fromstring(text, parser=parser)
    except ET.ParseError as e:
        raise SpecError(f"{path}: not a valid URDF: {e}") from None
    for node in root:
        if node.tag is ET.Comment and node.text.startswith(SPEC_COMMENT_PREFIX):
            try:
                data = json.loads(node.text[len(SPEC_COMMENT_PREFIX):])
                tool = data.pop("tool", None)
                limits = data.pop("joint_limits", {}) or {}
                spec = RobotSpec(**data)
                spec.tool = ToolSpec(**tool) if tool else None
                spec.joint_limits = {k: JointLimits(**v) for k, v in limits.items()}
            except (ValueError, TypeError) as e:
                raise SpecError(f"{path}: corrupt crobots_drake spec comment: {e}") from None
            try:
                resolve(spec)
            except SpecError as e:
                raise SpecError(f"{path}: crobots_drake spec comment: {e}", key=e.key) from None
            return spec
    raise SpecError(
        f"{path}: this URDF was not written by `crobots create`: the closed-form "
        "kinematics need the robot's configuration and dimensions (give robot.spec "
        "instead, or create the URDF with `crobots create`)")
