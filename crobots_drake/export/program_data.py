"""From a checked, timed program to :class:`ExportData` (the writers' input).

One row per move (home, movej, movel) of the program, in program order, and
one :class:`ExportInstruction` per instruction (waits included) with the
label and the verified duration the check report gives it. The speeds come
from the timed trajectory: each move's peak joint speeds, joint
accelerations and TCP speed. A ``movel`` carries via points: the joint
configurations of its verified straight line, every :data:`VIA_STEP` m (at
least one for any line that moves), so the robot-language exports (which
write joint moves) follow the line the check verified; a ``movel`` of zero
length is a move to where the robot already is. For a robot of more than
three joints each target also carries its TCP orientation in W
(:func:`tcp_orientations`, from Drake's frames of the scene).

:func:`make_export_data` is all the writers need from a checked cycle; the
pipeline's export stage (:func:`crobots_drake.pipeline.export_checked`) calls
it and the writers, and never plans or checks again.
"""

import numpy as np

from crobots_drake.export.data import ExportData, ExportInstruction, SampledTrajectory

VIA_STEP = 0.02   # m between via points of a straight-line move
_SPEED_SAMPLES = 401


def _move_peaks(scene, seg, dof):
    """Peak ``|q̇|`` (dof,), peak ``|q̈|`` (dof,) and peak TCP speed (m/s) of a move.

    A move without a path (already at its target) has zero peaks.
    """
    if seg.path is None:
        return np.zeros(dof), np.zeros(dof), 0.0
    ts = np.linspace(0.0, seg.path.duration, _SPEED_SAMPLES)
    qs, qds, qdds = seg.path.sample(ts)
    J = scene.kinematics.jacobian(qs)                      # (n, 3, dof) in B
    v_tcp = np.linalg.norm(np.einsum("nij,nj->ni", J, qds), axis=1)
    return np.abs(qds).max(axis=0), np.abs(qdds).max(axis=0), float(v_tcp.max())


def _via_points(seg, dof):
    """Interior waypoints of a movel, about every VIA_STEP m of TCP path, (k, dof).

    A line shorter than VIA_STEP keeps its middle waypoint. A line of two
    waypoints (or none: zero length) has no interior point: its verified
    path is the joint-space line, so the result is empty, (0, dof).
    """
    qs = seg.waypoints
    if seg.path is None or len(qs) <= 2:
        return np.empty((0, dof))
    from crobots_drake.planning.cycle import MOVEL_STEP
    stride = max(1, int(round(VIA_STEP / MOVEL_STEP)))
    inner = qs[stride:-1:stride]
    if len(inner) == 0:
        inner = qs[len(qs) // 2:len(qs) // 2 + 1]
    return inner


def tcp_orientations(scene, qs):
    """The TCP orientation in W at joint values ``qs`` (N, dof): unit
    quaternions (w, x, y, z), (N, 4), from Drake's frames of the scene's plant
    (the robot's TCP frame at X_WB), or None for a robot of three joints or
    fewer (a positioner, whose tool orientation follows from its position)."""
    if scene.robot.dof <= 3:
        return None
    plant = scene.plant
    context = plant.CreateDefaultContext()
    tcp = plant.GetFrameByName(scene.robot_model.tcp_frame, scene.robot_instance)
    out = []
    for q in np.asarray(qs, float).reshape(-1, scene.robot.dof):
        plant.SetPositions(context, scene.robot_instance, q)
        quat = tcp.CalcRotationMatrixInWorld(context).ToQuaternion()
        out.append([quat.w(), quat.x(), quat.y(), quat.z()])
    return np.array(out).reshape(-1, 4)


def sample_cycle_at(*, scene, cycle, dt):
    """SampledTrajectory of a cycle at period ``dt`` (s) (last step may be shorter)."""
    ts = np.arange(0.0, cycle.duration, dt)
    if len(ts) == 0 or ts[-1] < cycle.duration - 1e-12:
        ts = np.append(ts, cycle.duration)
    qs, qds, _ = cycle.sample(ts)
    return SampledTrajectory(t=ts, q=qs, qd=qds, p_WTcp=scene.p_WTcp(qs))


def make_export_data(*, scene, cycle, report, source="", sampled_dt=None,
                     simulated_p_WTcp=None, simulated_note=""):
    """ExportData of a timed cycle and its check report.

    Parameters
    ----------
    scene : workcell.scene.Scene
    cycle : planning.cycle.Cycle
    report : report.CheckReport (``ok`` decides ``verified``)
    sampled_dt : float, optional
        Period (s) of the sampled trajectory (csv/json ``--sampled``).
    simulated_p_WTcp : (K, 3) array, optional
        The simulated TCP path (m), for the DXF export.
    simulated_note : str
        How the simulated path was obtained (DXF header).
    """
    dof = scene.robot.dof
    names, p_W, qs, kinds = [], [], [], []
    tcp_speeds, joint_speeds, joint_accels, vias = [], [], [], []
    instructions = []
    for seg in cycle.segments:
        ins = seg.instruction
        move = ins.is_move
        instructions.append(ExportInstruction(
            index=ins.index, label=seg.label, kind=ins.kind, duration=seg.duration,
            **({"point": len(names)} if move else {"wait": ins.wait})))
        if not move:
            continue
        names.append(ins.target)
        qs.append(seg.q_end)
        p_W.append(scene.p_WTcp(seg.q_end))
        kinds.append(ins.kind)
        vias.append(_via_points(seg, dof) if ins.kind == "movel" else None)
        v, a, v_tcp = _move_peaks(scene, seg, dof)
        joint_speeds.append(v)
        joint_accels.append(a)
        tcp_speeds.append(v_tcp)
    return ExportData(
        robot_name=getattr(scene.robot, "model", "") or scene.robot.configuration,
        convention=getattr(scene.robot, "convention", None),
        joint_names=list(scene.robot.joint_names),
        joint_types=list(scene.robot.joint_types),
        point_names=names,
        p_WTcp=np.array(p_W).reshape(-1, 3),
        qs=np.array(qs).reshape(-1, dof),
        move_kinds=kinds,
        tcp_speeds=np.array(tcp_speeds),
        joint_speeds=np.array(joint_speeds).reshape(-1, dof),
        joint_accels=np.array(joint_accels).reshape(-1, dof),
        joint_velocity_limits=scene.robot.velocity_limits,
        via_qs=vias,
        sampled=(sample_cycle_at(scene=scene, cycle=cycle, dt=sampled_dt)
                 if sampled_dt is not None else None),
        simulated_p_WTcp=simulated_p_WTcp,
        simulated_note=simulated_note,
        verified=bool(report.ok),
        verification_note=report.summary_line(),
        source=source,
        instructions=instructions,
        q_start=np.asarray(cycle.q_start, float),
        quat_WTcp=tcp_orientations(scene, qs) if qs else None)
