"""A controller program's tool, load and signal values matched to the cell's names.

A controller program gives a tool by its TCP frame (URScript's
``set_tcp(p[...])``, RAPID's ``tooldata`` tframe), a load by its mass (and
centre of gravity) and a signal by its number or controller name; the
crobots program names the cell's ``tools:``, ``payloads:``, ``outputs:`` and
``inputs:``. Each match is exact within :data:`POSE_TOL_M` /
:data:`POSE_TOL_RAD` / :data:`MASS_TOL_KG`; a value that matches nothing is
refused, naming the value and the cell's candidates.
"""

import dataclasses

import numpy as np

from crobots_drake.errors import ProgramError
from crobots_drake.workcell.equipment import DEFAULT_TOOL, NO_PAYLOAD

POSE_TOL_M = 1e-6      # a TCP frame's translation (m)
POSE_TOL_RAD = 1e-6    # and rotation angle (rad)
MASS_TOL_KG = 1e-6     # a load's mass (kg)
COG_TOL_M = 1e-6       # a load's centre of gravity (m)


@dataclasses.dataclass
class CellEquipment:
    """The cell's tools (X_FlangeTcp), payloads and signals, for matching."""
    tools: dict        # name -> (R_FT (3, 3), p_FT (3,) m, mass kg, p_com_F (3,) m or None)
    payloads: dict     # name -> PayloadConfig
    outputs: dict      # name -> SignalConfig
    inputs: dict
    cell_name: str


def _tool_entry(spec):
    from pydrake.math import RollPitchYaw
    if spec is None:
        return np.eye(3), np.zeros(3), 0.0, None
    R = RollPitchYaw(np.radians(np.asarray(spec.rpy_deg, float))).ToRotationMatrix().matrix()
    p = np.asarray(spec.p_WristTcp, float)
    com = None if spec.p_com is None else np.asarray(spec.p_com, float)
    return R, p, float(spec.mass), com


def cell_equipment(cell, robot_model):
    """The :class:`CellEquipment` of a loaded cell and its robot model.

    The default tool (:data:`DEFAULT_TOOL`) is the robot's own (``robot.tool``
    or the spec's; the bare flange when it has none); a robot file's
    (no spec) default tool is not known here and matches nothing.
    """
    tools = {}
    spec = getattr(robot_model, "spec", None)
    if spec is not None:
        tools[DEFAULT_TOOL] = _tool_entry(spec.tool)
    for name, tool in cell.config.tools.items():
        tools[name] = _tool_entry(tool)
    return CellEquipment(tools=tools, payloads=dict(cell.config.payloads),
                         outputs=dict(cell.config.outputs), inputs=dict(cell.config.inputs),
                         cell_name=cell.config.name or cell.folder.name)


def _angle(R_a, R_b):
    c = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def match_tool(equipment, R_FT, p_FT, *, where, what):
    """The name of the cell's tool whose TCP frame is (R_FT, p_FT) in the flange frame.

    Raises
    ------
    ProgramError
        ``where: what ...`` when no tool matches (within 1e-6 m / 1e-6 rad).
    """
    found = [name for name, (R, p, _, _) in equipment.tools.items()
             if np.max(np.abs(p - p_FT)) <= POSE_TOL_M and _angle(R, R_FT) <= POSE_TOL_RAD]
    if found:
        return found[0]
    known = ", ".join(f"{n} (p {_mm(p)} mm)" for n, (_, p, _, _) in equipment.tools.items())
    raise ProgramError(
        f"{where}: {what}: no tool of the cell has this TCP frame (p {_mm(p_FT)} mm in the "
        f"flange frame; within {POSE_TOL_M:g} m and {POSE_TOL_RAD:g} rad); the cell's tools: "
        f"{known or 'none (declare tools: in the work cell)'}")


def _mm(p):
    return "[" + ", ".join(f"{v * 1e3:.6g}" for v in p) + "]"


def payload_cog_F(equipment, name, tool):
    """A payload's centre of mass (3,) in the flange frame with ``tool`` active."""
    R, p, _, _ = equipment.tools.get(tool, (np.eye(3), np.zeros(3), 0.0, None))
    return R @ np.asarray(equipment.payloads[name].p_com, float) + p


def match_payload_mass(equipment, mass, *, where, what, cog_T=None):
    """The cell payload of mass ``mass`` (kg) (and centre of gravity ``cog_T``,
    TCP frame, m, when given: the payload's ``p_com``), or :data:`NO_PAYLOAD`
    for 0 kg.

    Returns
    -------
    str
        A payload name or ``"none"``.

    Raises
    ------
    ProgramError
        No payload of that mass (within 1e-6 kg), more than one, or a centre
        of gravity off the payload's by more than 1e-6 m.
    """
    if abs(mass) <= MASS_TOL_KG:
        return NO_PAYLOAD
    found = [n for n, load in equipment.payloads.items()
             if abs(load.mass - mass) <= MASS_TOL_KG]
    if not found:
        known = ", ".join(f"{n} ({load.mass:g} kg)" for n, load in equipment.payloads.items())
        raise ProgramError(f"{where}: {what}: no payload of the cell has mass {mass:g} kg "
                           f"(within {MASS_TOL_KG:g} kg); the cell's payloads: "
                           f"{known or 'none (declare payloads: in the work cell)'}")
    if cog_T is not None:
        cog_T = np.asarray(cog_T, float)
        fits = [n for n in found if np.max(np.abs(
            np.asarray(equipment.payloads[n].p_com, float) - cog_T)) <= COG_TOL_M]
        if not fits:
            theirs = ", ".join(f"{n} {_mm(equipment.payloads[n].p_com)} mm" for n in found)
            raise ProgramError(f"{where}: {what}: centre of gravity {_mm(cog_T)} mm (TCP "
                               f"frame) is not the payload's (within {COG_TOL_M:g} m): "
                               f"{theirs}")
        found = fits
    if len(found) > 1:
        raise ProgramError(f"{where}: {what}: payloads {', '.join(found)} all have mass "
                           f"{mass:g} kg; give them different masses or centres of gravity")
    return found[0]


def output_by_number(equipment, number, *, where, what):
    """The cell's output of controller number ``number``."""
    for name, signal in equipment.outputs.items():
        if signal.number == number:
            return name
    return _unknown_signal(equipment.outputs, "output", f"number {number}", where, what)


def input_by_number(equipment, number, *, where, what):
    """The cell's input of controller number ``number``."""
    for name, signal in equipment.inputs.items():
        if signal.number == number:
            return name
    return _unknown_signal(equipment.inputs, "input", f"number {number}", where, what)


def signal_by_name(signals, ident, *, group, where, what):
    """The cell signal whose ``controller_name`` (else its name) is ``ident`` (case
    ignored, as RAPID names are)."""
    for name, signal in signals.items():
        if (signal.controller_name or name).lower() == ident.lower():
            return name
    return _unknown_signal(signals, group, f"{ident!r}", where, what)


def _unknown_signal(signals, group, value, where, what):
    known = ", ".join(f"{n} (number {s.number}"
                      + (f", {s.controller_name}" if s.controller_name else "") + ")"
                      for n, s in signals.items())
    raise ProgramError(f"{where}: {what}: no {group} of the cell is {value}; the cell's "
                       f"{group}s: {known or f'none (declare {group}s: in the work cell)'}")


__all__ = ["CellEquipment", "cell_equipment", "input_by_number", "match_payload_mass",
           "match_tool", "output_by_number", "payload_cog_F", "signal_by_name"]
