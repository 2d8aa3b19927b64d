"""Robot specifications: what a user writes, and its validated resolution.

A :class:`RobotSpec` is a dataclass loadable from YAML (``robot:`` in a work
cell file) or built from CLI flags. Everything not given takes the
configuration's documented default (see its module in
:mod:`crobots_drake.robot.configurations`, whose registry :func:`resolve`
reads: dimensions, checks, chain). :func:`resolve` validates a spec
and fills in every default, returning a :class:`ResolvedRobot` that the URDF
builder and the kinematics both read, so they cannot disagree.

A robot may carry a wrist (``wrist``): a spherical wrist on the revolute,
cartesian, cylindrical and spherical configurations (joints ``wrist_roll``,
``wrist_bend``, ``flange_roll``; frames ``wrist``, ``flange``, ``tcp``) or the
SCARA's tool roll (``tool_roll``); see
:mod:`crobots_drake.robot.configurations.wrists`. Its dimensions go in
``dimensions`` with the arm's: ``flange_length`` (c4, m) and, for the
revolute arm, the offsets ``shoulder_offset`` (a1), ``elbow_offset`` (a2) and
``lateral_offset`` (b) of :mod:`crobots_drake.robot.opw` (default 0). The
tool is mounted on the flange of a robot with a wrist and on the wrist frame
of a robot without one; the "ur" configuration (UR's DH table, dimensions
d1, a2, a3, d4, d5, d6) has its wrist built in (``wrist: none`` or
``builtin``, resolved to ``builtin``). ``tool.p_WristTcp`` and ``tool.rpy_deg`` are the
TCP's pose in that frame (``X_FlangeTcp``). A robot without a wrist is
exactly the 3-joint robot it always was.

Units: lengths m, angles rad, masses kg, velocities rad/s or m/s,
accelerations rad/s² or m/s², efforts N·m or N; ``tool.rpy_deg`` in degrees
(its key says so).
"""

import collections.abc
import dataclasses
import math
import numbers

import numpy as np

from crobots_drake.errors import SpecError
from crobots_drake.robot.configurations import (
    ALUMINIUM_DENSITY, CONFIGURATIONS, TUBE_RADIUS, TUBE_WALL)
from crobots_drake.robot.configurations.wrists import add_wrist
from crobots_drake.robot.wrist import rpy_rotation


@dataclasses.dataclass
class JointLimits:
    """Overrides of one joint's limits; a None field keeps the default."""
    lower: float | None = None         # lower position limit (rad or m)
    upper: float | None = None         # upper position limit (rad or m)
    velocity: float | None = None      # |q̇| limit (rad/s or m/s)
    acceleration: float | None = None  # |q̈| limit (rad/s² or m/s²)
    effort: float | None = None        # |τ| limit (N·m or N)


@dataclasses.dataclass
class ToolSpec:
    """A tool fixed to the wrist (a robot without a wrist) or to the flange (with one)."""
    # TCP position in the frame the tool is mounted on (m): the wrist frame of
    # a robot without a wrist, the flange of one with a wrist (X_FlangeTcp's
    # translation).
    p_WristTcp: list[float] = dataclasses.field(
        default_factory=lambda: [0.0, 0.0, 0.0])
    mass: float = 0.0      # tool mass (kg); at p_com, by default the middle of the tool
    # Centre of mass (m) in the mount frame; None: the middle of the tool.
    p_com: list[float] | None = None
    # Rotational inertia about the centre of mass, mount frame axes (kg·m²):
    # [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]; None: a point mass.
    inertia: list[float] | None = None
    radius: float = 0.015  # radius of the tool's drawing and collision cylinder (m)
    # TCP orientation in that frame (deg): roll, pitch, yaw about its x, y, z,
    # R = Rz(yaw)·Ry(pitch)·Rx(roll) (URDF's and Drake's RollPitchYaw).
    rpy_deg: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclasses.dataclass
class RobotSpec:
    """A robot described by its configuration and dimensions."""
    # A name in robot.configurations.CONFIGURATIONS: revolute | cartesian |
    # cylindrical | spherical | scara | ur.
    configuration: str = "revolute"
    name: str = ""  # model name in the plant; default: the configuration
    # Dimensions (m), by name (see `crobots create CONFIGURATION --help`).
    dimensions: dict[str, float] = dataclasses.field(default_factory=dict)
    # Mass of each moving link (kg); None: an aluminium tube of the link's
    # length (80 mm diameter, 4 mm wall, 2.58 kg/m). 0 gives massless links.
    link_mass: float | None = None
    # Point mass (kg) at the wrist; on a robot with a wrist, at the TCP (what
    # the tool holds).
    payload: float = 0.0
    tool: ToolSpec | None = None  # optional tool; None: TCP = wrist (or flange)
    # Per-joint limit overrides, by joint name.
    joint_limits: dict[str, JointLimits] = dataclasses.field(default_factory=dict)
    # "none" (3 joints), "spherical" (revolute, cartesian, cylindrical,
    # spherical: three wrist joints) or "roll" (scara: the 4-axis tool roll);
    # the "ur" configuration has its wrist built in: "none" or "builtin",
    # both resolved to "builtin".
    wrist: str = "none"
    # Mass of each wrist link (kg); None: the rule of link_mass.
    wrist_mass: float | None = None
    # A model of crobots_drake.robot.library (e.g. abb_irb2400_10) this spec is:
    # its joints take the vendor's names and its joint values the vendor
    # controller's convention at every user-facing edge. "" for none.
    model: str = ""


@dataclasses.dataclass(frozen=True)
class ResolvedJoint:
    name: str
    type: str            # "revolute" | "prismatic"
    lower: float         # rad or m
    upper: float         # rad or m
    velocity: float      # rad/s or m/s
    acceleration: float  # rad/s² or m/s²
    effort: float        # N·m or N


def _per_joint(field, doc):
    """A read-only property: ``field`` of every joint, as a (dof,) array."""
    return property(lambda self: np.array([getattr(j, field) for j in self.joints]), doc=doc)


@dataclasses.dataclass(frozen=True)
class ResolvedRobot:
    """A validated spec with every default filled in (or a robot file's joints)."""
    configuration: str        # a name in CONFIGURATIONS, or "urdf" for a robot file
    name: str
    dimensions: dict          # name -> value (m)
    chain: object             # configurations.Chain for these dimensions; None for a file
    joints: tuple             # of ResolvedJoint, in plant order
    link_masses: dict         # moving link name -> mass (kg)
    payload: float            # kg
    p_WristTcp: np.ndarray    # (3,) m, the TCP in the wrist frame (no wrist) or the flange
    tool_mass: float          # kg
    tool_radius: float        # m
    wrist: str = "none"       # "none" | "spherical" | "roll" | "builtin" (ur)
    # (3, 3) the TCP's orientation in the wrist frame (no wrist) or the flange.
    R_FlangeTcp: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(3))
    # The controller's joint convention (robot.convention.JointConvention);
    # None: the identity (controller values are the internal ones).
    convention: object = None
    model: str = ""           # the library model, "" for none
    # The tool's centre of mass (3,) m in its mount frame (None: the middle of
    # the tool) and its rotational inertia (3, 3) kg·m² about it (None: a
    # point mass).
    tool_p_com: np.ndarray | None = None
    tool_inertia: np.ndarray | None = None

    @property
    def dof(self):
        """Number of joints."""
        return len(self.joints)

    @property
    def joint_names(self):
        """Joint names, in plant order."""
        return [j.name for j in self.joints]

    @property
    def joint_types(self):
        """"revolute" or "prismatic" per joint, in plant order."""
        return [j.type for j in self.joints]

    lower = _per_joint("lower", "(dof,) lower position limits (rad or m)")
    upper = _per_joint("upper", "(dof,) upper position limits (rad or m)")
    velocity_limits = _per_joint("velocity", "(dof,) |q̇| limits (rad/s or m/s)")
    acceleration_limits = _per_joint("acceleration", "(dof,) |q̈| limits (rad/s² or m/s²)")
    effort_limits = _per_joint("effort", "(dof,) |τ| limits (N·m or N)")


def tube_mass(length):
    """Mass (kg) of the default aluminium tube link of ``length`` (m)."""
    r_i = TUBE_RADIUS - TUBE_WALL
    return ALUMINIUM_DENSITY * math.pi * (TUBE_RADIUS**2 - r_i**2) * length


def _finite(value, what, key=()):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise SpecError(f"{what} must be a number, got {_show(value)}", key=key)
    v = float(value)
    if not math.isfinite(v):
        raise SpecError(f"{what} must be a finite number, got {value!r}", key=key)
    return v


def _show(value):
    text = repr(value)
    text = text if len(text) <= 40 else text[:37] + "..."
    return f"{text} ({type(value).__name__})"


def _check_types(spec):
    """Refuses a spec whose fields have the wrong type, naming the field.

    A spec from YAML has been type-checked with lines already; this covers
    the Python API and the spec embedded in a URDF.
    """
    for field in ("configuration", "name", "wrist", "model"):
        value = getattr(spec, field)
        if not isinstance(value, str):
            raise SpecError(f"{field} must be text, got {_show(value)}", key=(field,))
    for field, kind in (("dimensions", "a mapping of dimension names to lengths (m)"),
                        ("joint_limits", "a mapping of joint names to limits")):
        value = getattr(spec, field)
        if value is None:
            continue
        if not isinstance(value, collections.abc.Mapping):
            raise SpecError(f"{field} must be {kind}, got {_show(value)}", key=(field,))
        for name in value:
            if not isinstance(name, str):
                raise SpecError(f"{field}: the name {_show(name)} must be text",
                                key=(field,))
    for name, limits in (spec.joint_limits or {}).items():
        if not isinstance(limits, JointLimits):
            raise SpecError(f"joint_limits.{name} must be a mapping of lower, upper, "
                            f"velocity, acceleration, effort; got {_show(limits)}",
                            key=("joint_limits", name))
    if spec.tool is not None:
        if not isinstance(spec.tool, ToolSpec):
            raise SpecError(f"tool must be a mapping of p_WristTcp, mass, radius, rpy_deg; "
                            f"got {_show(spec.tool)}", key=("tool",))
        for field, unit in (("p_WristTcp", "m"), ("rpy_deg", "deg")):
            p = getattr(spec.tool, field)
            if isinstance(p, (str, bytes)) or not isinstance(
                    p, (collections.abc.Sequence, np.ndarray)):
                raise SpecError(f"tool.{field} must be 3 numbers ({unit}), got {_show(p)}",
                                key=("tool", field))


def resolve(spec):
    """Validates ``spec`` and fills in every default.

    Raises
    ------
    SpecError
        For a field of the wrong type (a list for the dimensions, a number
        for the name), an unknown configuration, unknown dimension or joint
        names, a zero or negative length, NaN, negative masses or reversed
        limits. The message names the value; ``key`` says where it is.
    """
    if not isinstance(spec, RobotSpec):
        raise SpecError(f"expected a RobotSpec, got {type(spec).__name__}")
    _check_types(spec)
    config = CONFIGURATIONS.get(spec.configuration)
    if config is None:
        raise SpecError(
            f"unknown robot configuration {spec.configuration!r}; choose one of "
            f"{', '.join(CONFIGURATIONS)}", key=("configuration",))
    wrist = spec.wrist
    if config.builtin_wrist and wrist == "none":
        wrist = "builtin"   # its wrist is part of its chain (the "ur" configuration)
    if wrist not in config.wrists:
        takes = ("'none' or 'builtin' (its wrist is built in)" if config.builtin_wrist
                 else " or ".join(repr(w) for w in config.wrists))
        raise SpecError(f"wrist {wrist!r}: a {config.name} robot takes wrist {takes}",
                        key=("wrist",))
    dims = config.default_dimensions(wrist)
    for key, value in (spec.dimensions or {}).items():
        if key not in dims:
            owner = [w for w in config.wrists
                     if key in {d.name for d in config.wrist_dimensions.get(w, ())}]
            if owner:
                raise SpecError(
                    f"dimension {key!r} belongs to a {config.name} robot's {owner[0]} "
                    f"wrist: set wrist: {owner[0]}", key=("dimensions", key))
            raise SpecError(
                f"unknown dimension {key!r} for a {config.name} robot; its "
                f"dimensions are {', '.join(dims)}", key=("dimensions", key))
        dims[key] = _finite(value, f"dimension {key}", ("dimensions", key))
    for d in config.all_dimensions(wrist):
        v = dims[d.name]
        key = ("dimensions", d.name)
        if not d.signed and d.positive and v <= 0.0:
            raise SpecError(f"dimension {d.name}={v:g} m must be positive", key=key)
        if not d.signed and v < 0.0:
            raise SpecError(f"dimension {d.name}={v:g} m must not be negative", key=key)
        if abs(v) > 20.0:
            raise SpecError(f"dimension {d.name}={v:g} m is over 20 m; "
                            "lengths are in metres", key=key)
    errors = config.check(dims)
    if errors:
        raise SpecError(f"{config.name} robot: {errors[0]}", key=("dimensions",))
    arm = config.build(dims)
    chain = add_wrist(arm, wrist, dims, config.forearm_rpy, config.wrist_adapter)
    convention = None
    if spec.model:
        from crobots_drake.robot.library import convention_of
        convention = convention_of(spec.model)
        chain = _renamed_joints(chain, convention.names)

    overrides = dict(spec.joint_limits or {})
    names = [j.name for j in chain.joints]
    for key in overrides:
        if key not in names:
            raise SpecError(
                f"joint_limits: unknown joint {key!r}; the {config.name} "
                f"robot's joints are {', '.join(names)}", key=("joint_limits", key))
    joints = []
    for j in chain.joints:
        o = overrides.get(j.name, JointLimits())
        jkey = ("joint_limits", j.name)
        values = {}
        for field in ("lower", "upper", "velocity", "acceleration", "effort"):
            given = getattr(o, field)
            values[field] = (getattr(j, field) if given is None
                             else _finite(given, f"joint {j.name} {field} limit",
                                          jkey + (field,)))
        if values["lower"] >= values["upper"]:
            raise SpecError(
                f"joint {j.name}: lower limit {values['lower']:g} is not below "
                f"the upper limit {values['upper']:g} (reversed or empty range)", key=jkey)
        for field in ("velocity", "acceleration", "effort"):
            if values[field] <= 0.0:
                raise SpecError(
                    f"joint {j.name}: {field} limit {values[field]:g} must be "
                    "positive", key=jkey + (field,))
        if j.type == "revolute" and (
                values["lower"] < -2 * math.pi or values["upper"] > 2 * math.pi):
            raise SpecError(
                f"joint {j.name}: limits [{values['lower']:g}, "
                f"{values['upper']:g}] rad exceed ±2π; angles are in radians", key=jkey)
        joints.append(ResolvedJoint(j.name, j.type, **values))
    # A prismatic joint's limits are also its drawn travel: the defaults come
    # from the dimensions, so a user override must stay within them.
    default_by_name = {j.name: j for j in chain.joints}
    for rj in joints:
        dj = default_by_name[rj.name]
        if rj.type == "prismatic" and (rj.lower < dj.lower - 1e-12
                                       or rj.upper > dj.upper + 1e-12):
            raise SpecError(
                f"joint {rj.name}: limits [{rj.lower:g}, {rj.upper:g}] m exceed "
                f"the travel [{dj.lower:g}, {dj.upper:g}] m set by the dimensions",
                key=("joint_limits", rj.name))

    if spec.link_mass is not None:
        m = _finite(spec.link_mass, "link_mass", ("link_mass",))
        if m < 0.0:
            raise SpecError(f"link_mass={m:g} kg must not be negative", key=("link_mass",))
    wrist_mass = None
    if spec.wrist_mass is not None:
        wrist_mass = _finite(spec.wrist_mass, "wrist_mass", ("wrist_mass",))
        if wrist_mass < 0.0:
            raise SpecError(f"wrist_mass={wrist_mass:g} kg must not be negative",
                            key=("wrist_mass",))
        if wrist == "none":
            raise SpecError("wrist_mass is the mass of a wrist's links: set wrist",
                            key=("wrist_mass",))
    arm_links = {link.name for link in arm.links}
    if wrist == "builtin":   # the wrist links: the group after the forearm
        arm_links -= set(chain.no_collision_group[1:])
    link_masses = {}
    for link in chain.links:
        if link.fixed:
            continue
        if link.name not in arm_links and wrist_mass is not None:
            link_masses[link.name] = wrist_mass
        elif spec.link_mass is not None:
            link_masses[link.name] = float(spec.link_mass)
        else:
            link_masses[link.name] = tube_mass(link.tube_length)
    payload = _finite(spec.payload, "payload", ("payload",))
    if payload < 0.0:
        raise SpecError(f"payload={payload:g} kg must not be negative", key=("payload",))
    tool = spec.tool or ToolSpec()
    if len(tool.p_WristTcp) != 3:
        raise SpecError(f"tool.p_WristTcp must have 3 values (m), got "
                        f"{list(tool.p_WristTcp)}", key=("tool", "p_WristTcp"))
    p_WristTcp = np.array([_finite(v, "tool.p_WristTcp", ("tool", "p_WristTcp"))
                           for v in tool.p_WristTcp])
    if np.linalg.norm(p_WristTcp) > 2.0:
        raise SpecError(f"tool.p_WristTcp={p_WristTcp.tolist()} m is over 2 m long",
                        key=("tool", "p_WristTcp"))
    tool_mass = _finite(tool.mass, "tool.mass", ("tool", "mass"))
    if tool_mass < 0.0:
        raise SpecError(f"tool.mass={tool_mass:g} kg must not be negative", key=("tool", "mass"))
    tool_radius = _finite(tool.radius, "tool.radius", ("tool", "radius"))
    if tool_radius <= 0.0:
        raise SpecError(f"tool.radius={tool_radius:g} m must be positive",
                        key=("tool", "radius"))
    if len(tool.rpy_deg) != 3:
        raise SpecError(f"tool.rpy_deg must have 3 values (deg), got "
                        f"{list(tool.rpy_deg)}", key=("tool", "rpy_deg"))
    rpy = np.radians([_finite(v, "tool.rpy_deg", ("tool", "rpy_deg")) for v in tool.rpy_deg])
    if np.any(np.abs(rpy) > 2.0 * math.pi + 1e-9):
        raise SpecError(f"tool.rpy_deg={list(tool.rpy_deg)} exceeds ±360 deg; the key "
                        "is in degrees", key=("tool", "rpy_deg"))
    tool_p_com = None
    if tool.p_com is not None:
        if isinstance(tool.p_com, (str, bytes)) or len(tool.p_com) != 3:
            raise SpecError(f"tool.p_com must have 3 values (m), got {tool.p_com!r}",
                            key=("tool", "p_com"))
        tool_p_com = np.array([_finite(v, "tool.p_com", ("tool", "p_com"))
                               for v in tool.p_com])
        if np.linalg.norm(tool_p_com) > 2.0:
            raise SpecError(f"tool.p_com={tool_p_com.tolist()} m is over 2 m from the mount",
                            key=("tool", "p_com"))
    tool_inertia = None
    if tool.inertia is not None:
        tool_inertia = rotational_inertia(tool.inertia, "tool.inertia", ("tool", "inertia"))
    return ResolvedRobot(
        configuration=config.name, name=spec.name or config.name,
        dimensions=dims, chain=chain, joints=tuple(joints),
        link_masses=link_masses, payload=payload, p_WristTcp=p_WristTcp,
        tool_mass=tool_mass, tool_radius=tool_radius, wrist=wrist,
        R_FlangeTcp=rpy_rotation(rpy), convention=convention, model=spec.model,
        tool_p_com=tool_p_com, tool_inertia=tool_inertia)


def rotational_inertia(values, what, key=()):
    """``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` (kg·m²) -> the (3, 3) rotational inertia.

    Raises
    ------
    SpecError
        Not six finite numbers, or not a rigid body's: a negative principal
        moment or I1 + I2 < I3 (tolerance 1e-12 kg·m² and 1e-9 relative).
    """
    if isinstance(values, (str, bytes)) or not isinstance(
            values, (collections.abc.Sequence, np.ndarray)) or len(values) != 6:
        raise SpecError(f"{what} must be six numbers Ixx, Iyy, Izz, Ixy, Ixz, Iyz (kg·m²), "
                        f"got {_show(values)}", key=key)
    ixx, iyy, izz, ixy, ixz, iyz = (_finite(v, what, key) for v in values)
    I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    moments = np.linalg.eigvalsh(I)
    tol = 1e-12 + 1e-9 * float(np.max(np.abs(moments)))
    if moments[0] < -tol or moments[0] + moments[1] < moments[2] - tol:
        raise SpecError(f"{what}={[float(v) for v in values]} kg·m² is not a rigid body's: "
                        f"its principal moments {[float(f'{m:.6g}') for m in moments]} must "
                        "be >= 0 and satisfy I1 + I2 >= I3", key=key)
    return I


def _renamed_joints(chain, names):
    """The chain with its joints named ``names`` (a vendor's), in plant order."""
    if len(names) != len(chain.joints):
        raise SpecError(f"the model's convention names {len(names)} joints, the robot "
                        f"has {len(chain.joints)}", key=("model",))
    joints = tuple(dataclasses.replace(j, name=n) for j, n in zip(chain.joints, names))
    return dataclasses.replace(chain, joints=joints)
