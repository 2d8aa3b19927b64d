"""A cell's equipment: its tools, the loads the robot carries, and its I/O signals.

The work cell names them and a program uses them by name (``tool: NAME``,
``payload: NAME``, ``set_output: {name, value}``, ``wait_input: {name,
value, timeout}``)::

    tools:
      gripper:                       # a ToolSpec: on the flange (wrist) frame
        p_WristTcp: [0, 0, 0.16]     # TCP (m)
        rpy_deg: [0, 0, 0]
        mass: 1.2                    # kg
        p_com: [0, 0, 0.07]          # centre of mass (m), mount frame
        inertia: [0.004, 0.004, 0.002, 0, 0, 0]   # Ixx Iyy Izz Ixy Ixz Iyz (kg·m²)
    payloads:
      part:
        mass: 2.5                    # kg
        p_com: [0, 0, 0.04]          # in the TCP frame (m)
        inertia: [0.003, 0.003, 0.004, 0, 0, 0]   # about the CoM, TCP axes; omitted: a point mass
        box: {size: [0.12, 0.08, 0.08]}           # optional collision geometry ...
        X_TcpP: {translation: [0, 0, 0.04]}       # ... posed in the TCP frame
    outputs:
      gripper_close: {number: 1}     # the controller's digital output ($OUT[1], DO 1)
    inputs:
      part_present: {number: 3}

The program starts with the robot's own tool (``robot.tool`` or the spec's:
the tool named :data:`DEFAULT_TOOL`) and no payload; ``payload: none``
(:data:`NO_PAYLOAD`) drops the carried one. Names are identifiers
(letters, digits, ``_``; a letter first) so that every controller language
can spell them.
"""

import dataclasses
import math
import re

import numpy as np
from pydrake.common.schema import Transform

from crobots_drake.errors import WorkcellError
from crobots_drake.robot.spec import ToolSpec
from crobots_drake.workcell.shapes import BoxGeometry, CylinderGeometry, SphereGeometry

#: The tool a program starts with: the cell's robot tool (``robot.tool``, or
#: the spec's). ``tool: default`` returns to it.
DEFAULT_TOOL = "default"
#: ``payload: none`` drops the carried payload.
NO_PAYLOAD = "none"
#: Largest controller signal number accepted (KRL's $OUT has 4096).
MAX_SIGNAL = 4096
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


@dataclasses.dataclass
class PayloadConfig:
    """A load the robot picks up (``payload: NAME``) and drops (``payload: none``)."""
    mass: float = 0.0   # kg
    p_com: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])  # TCP frame (m)
    # About the centre of mass, in the TCP frame's axes (kg·m²):
    # [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]; None: a point mass.
    inertia: list[float] | None = None
    # Optional collision geometry (at most one), carried by the TCP and
    # checked like the tool; X_TcpP poses it in the TCP frame.
    box: BoxGeometry | None = None
    cylinder: CylinderGeometry | None = None
    sphere: SphereGeometry | None = None
    X_TcpP: Transform = dataclasses.field(default_factory=Transform)


@dataclasses.dataclass
class SignalConfig:
    """A digital I/O signal of the controller."""
    number: int = 0   # the controller's signal number ($OUT[n], set_digital_out(n), ...)
    # The controller's signal name where a language names signals (RAPID's
    # SetDO doGripper); "" uses the cell's name of the signal.
    controller_name: str = ""


def check_name(name, where, what):
    """``name`` is an identifier every controller language can spell."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise WorkcellError(f"{where}: {what} name {name!r} must be an identifier (letters, "
                            "digits and _, a letter first)")


def inertia_matrix(values, *, where):
    """``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]`` (kg·m²) -> the (3, 3) rotational inertia.

    Raises
    ------
    WorkcellError
        Not six finite numbers, or not a physically valid inertia: negative
        principal moments or a triangle inequality (I1 + I2 >= I3) broken
        (tolerance 1e-12 kg·m² and 1e-9 relative).
    """
    try:
        v = np.array(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        v = np.full(0, np.nan)
    if v.size != 6 or not np.all(np.isfinite(v)):
        raise WorkcellError(f"{where}: inertia {values!r} must be six numbers Ixx, Iyy, Izz, "
                            "Ixy, Ixz, Iyz (kg·m²)")
    ixx, iyy, izz, ixy, ixz, iyz = v
    I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    moments = np.linalg.eigvalsh(I)
    tol = 1e-12 + 1e-9 * float(np.max(np.abs(moments)))
    if moments[0] < -tol or moments[0] + moments[1] < moments[2] - tol:
        raise WorkcellError(
            f"{where}: inertia {list(map(float, v))} kg·m² is not a rigid body's: its principal "
            f"moments {[float(f'{m:.6g}') for m in moments]} must be >= 0 and satisfy "
            "I1 + I2 >= I3")
    return I


def _vector3(values, where, what):
    try:
        v = np.array(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        v = np.full(0, np.nan)
    if v.size != 3 or not np.all(np.isfinite(v)) or np.max(np.abs(v)) > 10.0:
        raise WorkcellError(f"{where}: {what} {values!r} must be three finite numbers (m) "
                            "within 10 m")
    return v


def _positive(value, where, what, unit):
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise WorkcellError(f"{where}: {what} {value!r} must be a positive number ({unit})")


def validate_equipment(cell):
    """Checks ``tools``, ``payloads``, ``outputs`` and ``inputs`` of a loaded cell."""
    c, w = cell.config, cell.where
    for name, tool in c.tools.items():
        check_name(name, w("tools", name), "tool")
        if name == DEFAULT_TOOL:
            raise WorkcellError(f"{w('tools', name)}: {DEFAULT_TOOL!r} is the robot's own "
                                "tool (robot.tool); give this tool another name")
        if not isinstance(tool, ToolSpec):
            raise WorkcellError(f"{w('tools', name)}: a tool is a mapping of p_WristTcp, "
                                "rpy_deg, mass, p_com, inertia, radius")
        validate_tool_mass(tool, where=lambda *key, n=name: w("tools", n, *key))
    for name, load in c.payloads.items():
        key = ("payloads", name)
        check_name(name, w(*key), "payload")
        if name == NO_PAYLOAD:
            raise WorkcellError(f"{w(*key)}: {NO_PAYLOAD!r} means no payload "
                                "(payload: none drops it); give this payload another name")
        if not (math.isfinite(load.mass) and load.mass > 0):
            raise WorkcellError(f"{w(*key, 'mass')}: payload mass {load.mass!r} must be a "
                                "positive number (kg)")
        _vector3(load.p_com, w(*key, "p_com"), "centre of mass")
        if load.inertia is not None:
            inertia_matrix(load.inertia, where=w(*key, "inertia"))
        shapes = [s for s in ("box", "cylinder", "sphere") if getattr(load, s) is not None]
        if len(shapes) > 1:
            raise WorkcellError(f"{w(*key)}: payload {name!r} has {' and '.join(shapes)}; "
                                "give at most one collision geometry")
        if load.box is not None:
            if len(load.box.size) != 3 or not all(
                    isinstance(s, (int, float)) and math.isfinite(s) and 0 < s <= 10
                    for s in load.box.size):
                raise WorkcellError(f"{w(*key, 'box', 'size')}: box size {load.box.size} "
                                    "must be three positive lengths (m) of at most 10 m")
        if load.cylinder is not None:
            _positive(load.cylinder.radius, w(*key, "cylinder", "radius"), "radius", "m")
            _positive(load.cylinder.length, w(*key, "cylinder", "length"), "length", "m")
        if load.sphere is not None:
            _positive(load.sphere.radius, w(*key, "sphere", "radius"), "radius", "m")
        if load.X_TcpP.base_frame:
            raise WorkcellError(f"{w(*key, 'X_TcpP', 'base_frame')}: base_frame is not "
                                "supported; X_TcpP is in the TCP frame")
        _vector3(load.X_TcpP.translation, w(*key, "X_TcpP", "translation"), "translation")
    for group in ("outputs", "inputs"):
        numbers = {}
        for name, signal in getattr(c, group).items():
            key = (group, name)
            check_name(name, w(*key), group[:-1])
            if not (isinstance(signal.number, int) and 0 <= signal.number <= MAX_SIGNAL):
                raise WorkcellError(f"{w(*key, 'number')}: signal number {signal.number!r} "
                                    f"must be an integer in 0..{MAX_SIGNAL}")
            if signal.number in numbers:
                raise WorkcellError(f"{w(*key, 'number')}: {group[:-1]} {name!r} has number "
                                    f"{signal.number}, as {numbers[signal.number]!r} has")
            numbers[signal.number] = name
            if signal.controller_name:
                check_name(signal.controller_name, w(*key, "controller_name"), "signal")


def validate_tool_mass(tool, *, where):
    """A tool's mass, centre of mass and inertia (``where(*key)`` for messages)."""
    if not (math.isfinite(tool.mass) and tool.mass >= 0):
        raise WorkcellError(f"{where('mass')}: tool mass {tool.mass!r} must be >= 0 (kg)")
    if tool.p_com is not None:
        _vector3(tool.p_com, where("p_com"), "centre of mass")
    if tool.inertia is not None:
        inertia_matrix(tool.inertia, where=where("inertia"))


__all__ = ["DEFAULT_TOOL", "NO_PAYLOAD", "PayloadConfig", "SignalConfig", "check_name",
           "inertia_matrix", "validate_equipment", "validate_tool_mass"]
