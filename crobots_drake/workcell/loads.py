"""A scene per load case: the cell with a program's active tool and payload.

A program changes the active tool (``tool: NAME``, the cell's ``tools:``) and
picks up and drops payloads (``payload: NAME`` / ``payload: none``, the
cell's ``payloads:``). Every stage works on the scene of the instruction's
load case (:func:`scene_for_load`): the IK of its targets (the new TCP), the
timing (the torque limits with the load's mass), the certified check (the
payload's geometry against the cell) and the simulation (the plant's load).

A load case's scene is the cell's :func:`~crobots_drake.workcell.scene.MakeScene`
with another :class:`~crobots_drake.robot.model.RobotModel`:

- the tool: the robot's RobotSpec (``scene.spec``: ``robot.spec`` or a
  library ``robot.model``) with ``tools[NAME]`` as its tool (TCP pose, mass
  at ``p_com``, ``inertia``, the drawn cylinder), so its closed-form
  kinematics and its URDF both have the new TCP;
- the payload: a :class:`~crobots_drake.robot.payload.PayloadBody` welded
  to the TCP frame (mass at ``p_com`` in the TCP frame, ``inertia`` about it,
  the optional box/cylinder/sphere at ``X_TcpP``), named after the payload.

A robot file (``robot.urdf``: ``scene.spec`` is None) carries its own tool,
so ``tool: NAME`` on it is bad input naming the instruction and the cell's
tool; a payload is supported on it (a body welded to its TCP frame).

Scenes are built once per base scene and load case and cached on the base
scene (``scene.loads``): MakeScene takes seconds.
"""

import dataclasses

import numpy as np
from pydrake.geometry import Box, Cylinder, Sphere

from crobots_drake.errors import CrobotsError, ProgramError, WorkcellError
from crobots_drake.robot.model import RobotModel
from crobots_drake.robot.payload import PayloadBody
from crobots_drake.workcell.equipment import DEFAULT_TOOL, inertia_matrix


def base_scene(scene):
    """The cell's scene with the robot's own tool and no payload."""
    return scene if scene.base is None else scene.base


def payload_body(cell, name):
    """The PayloadBody of the cell's payload ``name`` (a loaded Workcell)."""
    load = cell.config.payloads[name]
    where = cell.where
    I = (np.zeros((3, 3)) if load.inertia is None
         else inertia_matrix(load.inertia, where=where("payloads", name, "inertia")))
    shape = None
    if load.box is not None:
        shape = Box(*map(float, load.box.size))
    elif load.cylinder is not None:
        shape = Cylinder(float(load.cylinder.radius), float(load.cylinder.length))
    elif load.sphere is not None:
        shape = Sphere(float(load.sphere.radius))
    return PayloadBody(name=name, mass=float(load.mass),
                       p_TcpCm=np.array(load.p_com, dtype=float), I_Cm=I, shape=shape,
                       X_TcpG=load.X_TcpP.GetDeterministicValue())


def load_model(scene, *, tool, payload, where=""):
    """The RobotModel of ``scene``'s robot with ``tool`` and ``payload``.

    Raises
    ------
    ProgramError
        A tool change on a robot file (naming ``where`` and the cell's tool).
    WorkcellError
        The tool does not fit the robot (its spec refuses it: naming the
        cell's line and key), or the payload's name is one of the robot's
        bodies or the cell's obstacles.
    """
    base = base_scene(scene)
    cell = base.workcell
    model = base.robot_model
    if tool != DEFAULT_TOOL:
        if base.spec is None:
            raise ProgramError(
                f"{where}: tool {tool!r} ({cell.where('tools', tool)}): the robot is a robot "
                f"file ({model.name}), which carries its own tool; tool changes need "
                "robot.spec or robot.model (a payload is supported on a robot file)")
        spec = dataclasses.replace(base.spec, tool=cell.config.tools[tool])
        try:
            model = dataclasses.replace(RobotModel.from_spec(spec), path=model.path)
        except CrobotsError as e:
            key = getattr(e, "key", ())
            key = key[1:] if key[:1] == ("tool",) else ()
            raise WorkcellError(f"{cell.where('tools', tool, *key)}: {e}") from None
    if payload is not None:
        robot_bodies = {base.plant.get_body(b).name()
                        for b in base.plant.GetBodyIndices(base.robot_instance)}
        if payload in robot_bodies or payload in base.obstacle_names:
            what = "a body of the robot" if payload in robot_bodies else "an obstacle"
            raise WorkcellError(f"{cell.where('payloads', payload)}: payload name {payload!r} "
                                f"is {what}'s name; give the payload another name")
        model = dataclasses.replace(model, payload=payload_body(cell, payload))
    return model


def check_tools(cell, robot_model):
    """Every tool of ``cell`` fits the robot (its spec resolves with it): bad
    input naming the tool's key, before any scene is built. A robot file's
    tools are refused where a program makes one active (:func:`load_model`)."""
    from crobots_drake.robot.spec import resolve
    if robot_model.spec is None:
        return
    for name, tool in cell.config.tools.items():
        try:
            resolve(dataclasses.replace(robot_model.spec, tool=tool))
        except CrobotsError as e:
            key = getattr(e, "key", ())
            key = key[1:] if key[:1] == ("tool",) else ()
            raise WorkcellError(f"{cell.where('tools', name, *key)}: {e}") from None


def scene_for_load(scene, *, tool, payload, where=""):
    """The scene of ``scene``'s cell with ``tool`` (a name of the cell's tools
    or DEFAULT_TOOL) and ``payload`` (a name of its payloads, or None) active.

    The base scene (the robot's own tool, no payload) is the base scene
    itself; the others are built once (MakeScene) and cached on it.
    ``where`` (file:line) names the instruction in messages.
    """
    from crobots_drake.workcell.scene import MakeScene
    base = base_scene(scene)
    key = (tool, payload)
    if key == (DEFAULT_TOOL, None):
        return base
    cached = base.loads.get(key)
    if cached is not None:
        return cached
    cell = base.workcell
    if tool != DEFAULT_TOOL and tool not in cell.config.tools:
        raise ProgramError(f"{where}: unknown tool {tool!r}; the cell's tools: "
                           f"{', '.join([DEFAULT_TOOL, *cell.config.tools])}")
    if payload is not None and payload not in cell.config.payloads:
        raise ProgramError(f"{where}: unknown payload {payload!r}; the cell's payloads: "
                           f"{', '.join(cell.config.payloads) or 'none'}")
    model = load_model(base, tool=tool, payload=payload, where=where)
    built = MakeScene(workcell=cell, robot_model=model)
    built = dataclasses.replace(built, load=key, base=base, loads={})
    base.loads[key] = built
    return built


def instruction_scene(scene, instruction):
    """The load scene of a resolved instruction (its tool and payload)."""
    return scene_for_load(scene, tool=instruction.tool, payload=instruction.payload,
                          where=instruction.where)


def cycle_p_WTcp(scene, cycle, ts, qs):
    """The TCP in the world (N, 3) m at times ``ts`` (N,) s of ``cycle`` with
    joints ``qs`` (N, dof): each sample through the TCP of the tool active in
    its instruction (a path sampled across a tool change stays the TCP's)."""
    ts = np.asarray(ts, float).reshape(-1)
    qs = np.asarray(qs, float).reshape(len(ts), -1)
    out = np.empty((len(ts), 3))
    if not cycle.segments:
        return scene.p_WTcp(qs)
    idx = cycle.segment_index(ts)
    for k in np.unique(idx):
        mask = idx == k
        out[mask] = instruction_scene(scene, cycle.segments[k].instruction).p_WTcp(qs[mask])
    return out


__all__ = ["base_scene", "check_tools", "cycle_p_WTcp", "instruction_scene", "load_model", "payload_body", "scene_for_load"]
