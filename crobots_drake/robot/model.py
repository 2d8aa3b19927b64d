"""The robot as one value, and the one way it enters a plant.

A :class:`RobotModel` is built once per work cell (pinocchio's *Model*: the
constants, no scratch): a robot from its dimensions (a :class:`RobotSpec`,
the cell's tool applied, and the URDF :mod:`crobots_drake.robot.urdf` writes
for it), or a robot file (URDF/SDF) read and validated once, with its joints,
limits and TCP frame. :func:`AddRobot` adds it to any plant -- the scene, the
checker's reduced scene copies the scene's, the simulated plant and the
controller model -- placed at X_WB whatever the file does.

``RobotModel.kinematics()`` gives the kinematics of the model (a new object
with its own scratch, like pinocchio's *Data*): the closed form of the
configuration for a spec (and for a URDF written by ``crobots create``, which
carries its spec), OPW's closed form for a six-axis file detected as an OPW arm
(:mod:`crobots_drake.robot.opw_detect`), Drake's numerical IK for any other file.
"""

import dataclasses
from pathlib import Path

import numpy as np

from crobots_drake.errors import SpecError
from crobots_drake.robot.spec import ResolvedJoint, ResolvedRobot, RobotSpec, resolve

#: A robot file's missing acceleration limit is this many times its speed limit (1/s).
DEFAULT_ACCELERATION_FACTOR = 4.0
#: Name of the robot's model instance in every plant crobots builds.
ROBOT_INSTANCE = "robot"


@dataclasses.dataclass(frozen=True)
class RobotModel:
    """One robot: its spec or its file, parsed once, and its joints.

    Build it with :meth:`from_spec`, :meth:`from_file` or :meth:`from_urdf`.

    Attributes
    ----------
    robot : ResolvedRobot
        Joints (plant order), limits, dimensions; ``configuration`` is
        ``"urdf"`` for a robot file without a spec.
    spec : RobotSpec or None
        The spec (with the cell's tool applied); None for a foreign file.
    urdf : str or None
        The URDF text parsed into plants (a spec's generated URDF, in-memory
        URDF text, or a file's text with its undefined materials defined);
        None when the file itself is parsed.
    path : Path or None
        The robot file, when the robot comes from one.
    tcp_frame : str
        The frame (or link) that is the TCP.
    file : robot.files.RobotFile or None
        What was read from a robot file (efforts, warnings).
    """
    robot: ResolvedRobot
    spec: RobotSpec | None = None
    urdf: str | None = None
    path: Path | None = None
    tcp_frame: str = "tcp"
    file: object = None
    opw: object = None   # robot.opw_detect.OPWDetection of a 6-joint file, or None
    # A carried payload (robot.payload.PayloadBody) welded to the TCP frame in
    # every plant AddRobot builds; None for none.
    payload: object = None

    # -- construction ------------------------------------------------------
    @classmethod
    def from_spec(cls, spec):
        """A robot from its dimensions (raises SpecError naming the key)."""
        from crobots_drake.robot.urdf import make_robot_urdf
        if not isinstance(spec, RobotSpec):
            raise TypeError(f"spec must be a RobotSpec, got {type(spec).__name__}")
        robot = resolve(spec)
        return cls(robot=robot, spec=spec, urdf=make_robot_urdf(spec))

    @classmethod
    def from_file(cls, path, *, tcp_frame=None, tool=None, packages=None, xacro_args=None,
                  cache_dir=None, ik="auto"):
        """A robot file: one written by ``crobots create`` (its embedded spec, so
        the closed form; ``tool`` replaces the spec's) or any URDF/SDF/xacro
        robot with revolute/prismatic joints, limits and a TCP frame.

        ``tcp_frame`` None: the frame or link ``tcp`` if the file has one, else
        the last link of the chain from base to tool (``file.report`` says
        which). ``packages`` (a :class:`~crobots_drake.robot.packages.PackagePath`)
        resolves ``package://`` URIs and ``$(find)``; ``xacro_args`` are the
        arguments of a ``.xacro`` file; ``cache_dir`` holds converted meshes.
        ``ik``: ``"auto"`` (OPW's closed form for a six-axis file detected as
        an OPW arm, else Drake's numerical IK) or ``"numerical"`` (always
        Drake's).

        Raises
        ------
        SpecError
            Unreadable or invalid file (naming the file, line and key), no TCP
            frame, no collision geometry, unsupported joints or missing limits;
            a chain of fewer than 3 moving joints, a closed loop, an unresolved
            package, a xacro error; a ``tool`` for a foreign file (it carries
            its own).
        """
        from crobots_drake.fileio import MAX_ROBOT_FILE_BYTES, read_capped
        from crobots_drake.robot.chain import MIN_CHAIN_JOINTS
        from crobots_drake.robot.files import read_robot_file
        from crobots_drake.robot.urdf import has_embedded_spec, spec_from_urdf
        path = Path(path)
        # Read once; refuses a device, FIFO, folder or huge file unread.
        data = read_capped(path, limit=MAX_ROBOT_FILE_BYTES, what="robot file",
                           error=SpecError, text=False)
        if has_embedded_spec(path, data):
            spec = spec_from_urdf(path, data)
            if tool is not None:
                spec = dataclasses.replace(spec, tool=tool)
            model = cls.from_spec(spec)
            return dataclasses.replace(model, path=path)
        robot_file = read_robot_file(path, data, packages=packages, cache_dir=cache_dir,
                                     xacro_args=xacro_args, tcp_frame=tcp_frame,
                                     min_joints=MIN_CHAIN_JOINTS)
        if tcp_frame is not None:
            robot_file.report.append(f"TCP frame: {tcp_frame} (robot.tcp_frame)")
        elif robot_file.chain is None or "tcp" in robot_file.frames:
            tcp_frame = "tcp"
            robot_file.report.append("TCP frame: tcp (the file's frame named tcp)")
        else:
            tcp_frame = robot_file.chain.tool
            robot_file.report.append(f"TCP frame: {tcp_frame} (the chain's last link; set "
                                     "robot.tcp_frame to choose another)")
        if robot_file.chain is not None:
            robot_file.report.insert(0, robot_file.chain.describe())
            if robot_file.chain.off_chain:
                robot_file.report.append("joints off the chain: "
                                         + ", ".join(robot_file.chain.off_chain))
        model = cls(robot=None, path=path, tcp_frame=tcp_frame, file=robot_file,
                    urdf=robot_file.text)
        model = dataclasses.replace(model, robot=_resolve_file(model))
        if tool is not None:
            raise SpecError("a robot file carries its own tool: remove robot.tool (or add "
                            "the tool to the file)")
        if ik not in ("auto", "numerical"):
            raise ValueError(f"ik must be 'auto' or 'numerical', got {ik!r}")
        if model.dof == 6:
            from crobots_drake.robot.numerical import NumericalKinematics
            from crobots_drake.robot.opw_detect import detect
            detection = detect(NumericalKinematics(model=model))
            if ik == "numerical" and detection.is_opw:
                robot_file.report.append(detection.describe().replace(
                    "closed-form IK", "robot.ik numerical: Drake's numerical IK"))
            else:
                model = dataclasses.replace(model, opw=detection)
                robot_file.report.append(detection.describe())
        else:
            robot_file.report.append(f"{model.dof} joints: Drake's numerical IK, multi-start "
                                     "branches")
        return model

    @classmethod
    def from_urdf(cls, text, *, tcp_frame="tcp"):
        """A robot from URDF text (no file): joints and limits from the text."""
        from crobots_drake.robot.files import RobotFile
        from crobots_drake.robot.urdf import urdf_efforts
        robot_file = RobotFile(path=Path("<urdf text>"), kind="urdf",
                               efforts=urdf_efforts(text), has_collision=True, text=text)
        model = cls(robot=None, urdf=text, tcp_frame=tcp_frame, file=robot_file)
        return dataclasses.replace(model, robot=_resolve_file(model, strict=False))

    # -- what the rest of the tool asks ----------------------------------
    @property
    def dof(self):
        """Number of joints."""
        return self.robot.dof

    @property
    def joint_names(self):
        """Joint names in plant order."""
        return self.robot.joint_names

    @property
    def convention(self):
        """The controller's JointConvention (robot.convention), None for the identity."""
        return self.robot.convention

    @property
    def configuration(self):
        """The configuration name, or ``"urdf"`` for a robot file without a spec."""
        return self.robot.configuration

    @property
    def name(self):
        """A name for messages: the file, or the configuration."""
        if self.path is not None:
            return str(self.path)
        return self.robot.configuration if self.robot is not None else "URDF text"

    def kinematics(self):
        """New kinematics of this robot in its base frame B (a RobotKinematics)."""
        if self.spec is not None:
            from crobots_drake.robot.kinematics import Kinematics
            return Kinematics(self.robot)
        if self.opw is not None and self.opw.is_opw:
            from crobots_drake.robot.opw_file import OPWFileKinematics
            return OPWFileKinematics(model=self, detection=self.opw)
        from crobots_drake.robot.numerical import NumericalKinematics
        return NumericalKinematics(model=self)

    def with_payload(self, mass):
        """The same robot with another point payload (kg) at its wrist (a spec's)."""
        if self.spec is None:
            raise SpecError(f"{self.name}: a robot file's payload is part of the file")
        return RobotModel.from_spec(dataclasses.replace(self.spec, payload=float(mass)))


def AddRobot(plant, model, *, X_WB=None, name=ROBOT_INSTANCE):
    """Adds ``model`` to ``plant`` (not finalized), its base at X_WB.

    The one way a robot enters a plant. A model whose root body floats is
    welded to the world at X_WB; a file that welds itself to a ``world`` link
    has that weld moved to X_WB (its world frame is the robot's base frame
    B). Every joint of a file gets an actuator with its ``<limit effort>``
    (Drake makes actuators only from ``<transmission>``).

    Parameters
    ----------
    plant : MultibodyPlant
    model : RobotModel
    X_WB : RigidTransform, optional
        Pose of the robot's base frame B in the world W; identity by default.
    name : str or None
        Name of the model instance of a robot from its spec ("robot"); a
        robot file keeps its own model name.

    Returns
    -------
    ModelInstanceIndex
    """
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from crobots_drake.robot.files import add_missing_actuators, parse_robot_file, weld_root
    if not isinstance(model, RobotModel):
        raise TypeError(f"model must be a RobotModel, got {type(model).__name__}")
    X_WB = RigidTransform() if X_WB is None else X_WB
    parser = Parser(plant)
    if model.file is None:
        text = model.urdf
        if name is not None:
            text = _renamed(text, name)
        try:
            instances = parser.AddModelsFromString(text, "urdf")
        except RuntimeError as e:  # our own URDF: a bug, but name it
            raise SpecError(f"{model.name}: cannot parse the generated URDF: "
                            f"{str(e).strip().splitlines()[0]}") from None
    else:
        instances = parse_robot_file(parser, model.file)
    if len(instances) != 1:
        raise SpecError(f"{model.name}: the file holds {len(instances)} models; a robot "
                        "file holds one")
    (instance,) = instances
    if model.file is not None:
        add_missing_actuators(plant, instances, model.file.efforts)
    try:
        weld_root(plant, instance, X_WB)
    except SpecError as e:
        raise SpecError(f"{model.name}: {e}") from None
    if model.payload is not None:
        from crobots_drake.robot.payload import add_payload_body
        add_payload_body(plant, instance, model.tcp_frame, model.payload)
    return instance


def _renamed(urdf, name):
    """URDF text with its ``<robot name="...">`` replaced (textually: a
    re-serialised tree would rename the ``drake:`` attribute prefix)."""
    import re
    out, count = re.subn(r'(<robot\b[^>]*?\bname\s*=\s*)(["\'])[^"\']*\2',
                         lambda m: f"{m.group(1)}{m.group(2)}{name}{m.group(2)}", urdf, count=1)
    if count != 1:
        raise SpecError("the URDF has no <robot name=...>")
    return out


def _resolve_file(model, *, strict=True):
    """The ResolvedRobot of a robot file: its joints and limits (plant order).

    ``strict`` (a robot file for a work cell): a TCP frame, collision
    geometry, at least one joint and finite limits are required; URDF text
    for a bare plant (a controller test) may have none of them. Any number
    of revolute/prismatic joints is accepted: a 3-joint positioner, a
    4-axis SCARA, a 6-axis arm with a wrist.

    Raises
    ------
    SpecError
        No TCP frame, no collision geometry, no moving joint, a joint that
        is not revolute or prismatic, missing or reversed limits.
    """
    from pydrake.multibody.plant import MultibodyPlant
    where = model.name
    plant = MultibodyPlant(0.0)
    instance = AddRobot(plant, model)
    if strict:
        try:
            plant.GetFrameByName(model.tcp_frame, instance)
        except RuntimeError:
            raise SpecError(f"{where}: the robot has no frame or link named "
                            f"{model.tcp_frame!r} for the TCP (set robot.tcp_frame)") from None
        if not model.file.has_collision:
            raise SpecError(f"{where}: the robot has no collision geometry, so nothing can "
                            "be checked: add <collision> elements to its links")
    plant.Finalize()
    efforts = {plant.get_joint_actuator(a).joint().name(): plant.get_joint_actuator(a)
               .effort_limit() for a in plant.GetJointActuatorIndices(instance)}
    joints = []
    for j in plant.GetJointIndices(instance):
        joint = plant.get_joint(j)
        if joint.num_positions() == 0:
            continue
        kind = type(joint).__name__
        if kind not in ("RevoluteJoint", "PrismaticJoint"):
            raise SpecError(f"{where}: joint {joint.name()!r} is a {kind}; only revolute "
                            "and prismatic joints are supported")
        lower, upper = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        velocity = joint.velocity_upper_limits()[0]
        acceleration = joint.acceleration_upper_limits()[0]
        effort = efforts.get(joint.name(), np.inf)
        for what, value in (("position", lower), ("position", upper), ("velocity", velocity),
                            ("effort", effort)):
            if strict and not np.isfinite(value):
                raise SpecError(f"{where}: joint {joint.name()!r} needs a finite {what} "
                                "limit (<limit lower upper velocity effort>)")
        if not lower < upper:
            raise SpecError(f"{where}: joint {joint.name()!r}: lower limit {lower:g} is not "
                            f"below the upper limit {upper:g}")
        if not np.isfinite(acceleration) and np.isfinite(velocity):
            acceleration = DEFAULT_ACCELERATION_FACTOR * velocity
        joints.append(ResolvedJoint(
            name=joint.name(), type="revolute" if kind == "RevoluteJoint" else "prismatic",
            lower=float(lower), upper=float(upper), velocity=float(velocity),
            acceleration=float(acceleration), effort=float(effort)))
    if strict and not joints:
        raise SpecError(f"{where}: the robot has no moving joint (revolute or prismatic): "
                        "nothing to program")
    return ResolvedRobot(
        configuration="urdf", name=plant.GetModelInstanceName(instance), dimensions={},
        chain=None, joints=tuple(joints), link_masses={}, payload=0.0,
        p_WristTcp=np.zeros(3), tool_mass=0.0, tool_radius=0.0)


__all__ = ["AddRobot", "RobotModel", "DEFAULT_ACCELERATION_FACTOR", "ROBOT_INSTANCE"]
