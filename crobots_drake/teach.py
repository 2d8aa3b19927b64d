"""Teach: record TCP points into a program (thesis §5.3 "Teach", ``ikrevo.lsp``).

The thesis's Teach function asks for a target location, solves the closed-form
IK, repositions the arm and records the TCP point ``(x y z)`` in the ASCII
file ``teach.txt`` (Appendix B.2). Here a taught point is checked before it is
recorded (reachable, not singular, collision-free at that pose) and is
recorded either

- in a ``program.yaml``: a point line ``name: {xyz: [x, y, z], branch: b}`` at
  the end of ``points:`` and a move to it (``movej``/``movel``) at the end of
  ``instructions:``, or
- in a thesis teach file (``.txt``): one more ``(x y z)`` line.

A robot that sets the tool orientation (``kinematics.has_orientation``: a
six-axis arm) is taught poses: a point comes with the TCP's orientation in
the world (``R_WTcp``; ``crobots teach --rpy`` / ``--quat``, the pendant's
roll/pitch/yaw sliders), the IK is of the full pose, and the point is
recorded with ``rpy_deg: [r, p, y]`` (URDF's RollPitchYaw, R =
Rz(y)·Ry(p)·Rx(r), deg, exact decimals). Such a robot needs a
``program.yaml`` (a thesis teach file holds positions only); a robot that
cannot set the orientation refuses one (bad input).

The YAML file is edited **as text** (:mod:`crobots_drake.yaml_text`: comments,
blank lines and key order stay as the user wrote them); the new text is loaded
back in memory with :func:`crobots_drake.program.load_program_text` and must
hold the same point before the file is replaced, atomically
(:mod:`crobots_drake.fileio`). A refused point or an invalid edit leaves the
file byte-identical.

This module holds the teach logic: check a pose, choose a name, record.

Library use::

    session = open_teach_session(workcell="workcells/demo")
    taught = teach_point(session=session, p_WTcp=[0.6, 0.1, 0.7])
    # a six-axis robot: taught = teach_point(session=session, p_WTcp=[...],
    #                                        R_WTcp=rotation_from_rpy_deg([180, 0, 0]))
    record(session=session, taught=taught)       # rewrites program.yaml

Coordinates: TCP positions in the world frame W (m); joint values in the
plant's joint order (rad for revolute joints, m for prismatic ones).
"""

import dataclasses
import math
from pathlib import Path

import numpy as np

from crobots_drake.errors import (
    CrobotsError, PointRefusedError, ProgramError, SingularityError,
    UnreachableError)
from crobots_drake.fileio import atomic_write_text
from crobots_drake.orientation import rotation_from_rpy_deg, rpy_deg_of
from crobots_drake.program import MIN_SPEED, load_program_text
from crobots_drake.yaml_text import (
    MOVES, NAME_PATTERN, new_program_text, plain_key_type, program_text_with_point,
    teach_text_with_point)

TEACH_SUFFIXES = (".txt", ".teach")


class PoseCollisionError(PointRefusedError):
    """A taught pose is in collision (clearance below the cell's tolerance).

    ``distance`` is the clearance (m) at the pose (negative: penetration
    depth), ``bodies`` the two bodies closest to each other.
    """


# Errors of a point that was checked and refused (CLI exit status 1).
REFUSALS = (PointRefusedError,)


# ------------------------------------------------------------------ session
@dataclasses.dataclass
class TeachSession:
    """The pipeline's session of a cell and the program file being taught.

    The cell, its scene and its checker are the pipeline's :class:`Session`,
    built once by :func:`crobots_drake.pipeline.open_session`; ``text`` is the
    program file's text as read or last saved (None: the file does not exist
    yet and will be created by the first :func:`record`), the one thing
    teaching changes.
    """
    session: object         # pipeline.Session (cell, scene, checker, program path)
    text: str | None        # current file text (None: no file yet)

    @property
    def scene(self):
        return self.session.scene

    @property
    def checker(self):
        return self.session.checker

    def checker_for(self, tool, payload):
        """The checker of a load scene (:meth:`pipeline.Session.checker_for`)."""
        return self.session.checker_for(tool, payload)

    @property
    def program_path(self):
        """The program.yaml or teach file (.txt) being taught."""
        return self.session.program_path

    @property
    def is_teach_file(self):
        """True for a thesis teach file (``(x y z)`` lines)."""
        return self.program_path.suffix.lower() in TEACH_SUFFIXES

    @property
    def clearance_tolerance(self):
        """Clearance (m) below which a pose counts as a collision."""
        return self.checker.clearance_tolerance


def open_teach_session(*, workcell, program=None, meshcat=None, clearance_tolerance=None):
    """Loads the cell and (if it exists) the program to teach into.

    The pipeline's :func:`~crobots_drake.pipeline.open_session`, with a
    program file that may not exist yet (it is read here as text, validated
    in memory, and edited as text); the motion planner (toppra) is not
    imported.

    Parameters
    ----------
    workcell : path
        Work cell folder or its ``workcell.yaml``.
    program : path, optional
        ``program.yaml`` or a thesis teach file (``.txt``); default the
        cell's ``program.yaml``. Created on the first record if missing.
    meshcat : pydrake.geometry.Meshcat, optional
        Draw the scene into this Meshcat (needed by the pendant).
    clearance_tolerance : float, optional
        Clearance (m); default the cell's ``check.clearance_tolerance``.

    Raises
    ------
    CrobotsError
        Malformed work cell or program (an existing program must load).
    """
    from crobots_drake.pipeline.session import default_program_path, open_session
    from crobots_drake.workcell.config import load_workcell
    cell = load_workcell(workcell)
    path = Path(program) if program is not None else default_program_path(cell)
    if path.is_dir():
        path = path / "program.yaml"
    from crobots_drake.importers import is_controller_program
    if is_controller_program(path):
        raise ProgramError(f"{path}: teach edits crobots programs (program.yaml or a teach "
                           f"file), not a controller's; import it first: crobots import "
                           f"{path} --cell CELL -o program.yaml")
    text = None
    if path.exists():
        text = _read_text(path)
        load_program_text(text, path=path)
    session = open_session(workcell=cell, program=path, load_program=False,
                           meshcat=meshcat, clearance_tolerance=clearance_tolerance)
    return TeachSession(session=session, text=text)


def _read_text(path):
    from crobots_drake.fileio import read_capped
    return read_capped(path, what="program file", error=ProgramError)


# ---------------------------------------------------------------- naming
def point_names(*, session, text=None):
    """Names of the program's points (file order); for a teach file p1..pN."""
    text = session.text if text is None else text
    if text is None:
        return []
    return list(load_program_text(text, path=session.program_path).config.points)


def next_point_name(existing):
    """The first free name ``p1``, ``p2``, ... not in ``existing``."""
    existing = set(existing)
    k = 1
    while f"p{k}" in existing:
        k += 1
    return f"p{k}"


# ---------------------------------------------------------------- checking
@dataclasses.dataclass
class TaughtPoint:
    """A checked pose, ready to record."""
    name: str
    p_WTcp: np.ndarray      # (3,) TCP in the world (m)
    q: np.ndarray           # (dof,) joint values (rad / m), plant order
    branch: str             # IK branch of q
    clearance: float        # m, at q
    bodies: tuple           # the closest pair of bodies (may be empty)
    move: str = "movej"     # movej | movel
    speed: float | None = None  # fraction of the joint limits; None: default
    # The TCP's orientation in the world as recorded, roll, pitch, yaw (deg),
    # for a robot that sets it; None for a positioner.
    rpy_deg: np.ndarray | None = None

    @property
    def R_WTcp(self):
        """(3, 3) the recorded TCP orientation in the world, or None."""
        return None if self.rpy_deg is None else rotation_from_rpy_deg(self.rpy_deg)


def _xyz(p):
    return ", ".join(f"{v:.4g}" for v in p)


def check_pose(*, session, q, name="point", load=None):
    """Checks joint values for recording: within limits, not singular, no collision.

    Parameters
    ----------
    q : array_like, shape (dof,)
        Joint values (rad / m), plant order.
    load : (scene, checker), optional
        The load scene and its checker (:func:`end_load`); default the
        session's (the robot's own tool, no payload).

    Returns
    -------
    (clearance (m), (body_a, body_b))

    Raises
    ------
    PointRefusedError
        A joint value is outside its limits, or the pose is singular;
        PoseCollisionError (a PointRefusedError) when the clearance is below
        the cell's tolerance.
    """
    scene, checker = load if load is not None else (session.scene, session.checker)
    robot = scene.robot
    q = np.asarray(q, dtype=float)
    conv = getattr(robot, "convention", None)
    for j, (joint, kind) in enumerate(zip(robot.joint_names, robot.joint_types)):
        if not (robot.lower[j] - 1e-12 <= q[j] <= robot.upper[j] + 1e-12):
            to = 180.0 / math.pi if kind == "revolute" else 1.0
            unit = "deg" if kind == "revolute" else "m"
            value, lo, hi = q[j], robot.lower[j], robot.upper[j]
            where = ""
            if conv is not None:   # said in the controller's values
                value = conv.to_controller(q)[j]
                lo, hi = sorted((conv.signs[j] * lo + conv.offsets[j],
                                 conv.signs[j] * hi + conv.offsets[j]))
                where = f" ({conv.vendor or 'controller'} convention)"
            raise PointRefusedError(
                f"point {name!r}: joint {joint} = {value * to:.4g} {unit} is outside its "
                f"limits [{lo * to:.4g}, {hi * to:.4g}] {unit}{where}",
                distance=0.0)
    p = scene.p_WTcp(q)
    singular = scene.kinematics.singularities(q)
    if singular:
        raise PointRefusedError(
            f"point {name!r} ({_xyz(p)}) m is at a singularity ({', '.join(singular)}) "
            f"of the {scene.kinematics.configuration} robot")
    c = checker.clearance(q)
    bodies = (c.body_a, c.body_b) if c.body_a else ()
    if c.distance < session.clearance_tolerance:
        raise PoseCollisionError(
            f"point {name!r} ({_xyz(p)}) m is in collision: {c.body_a} vs {c.body_b} "
            f"at {c.distance * 1000:.2f} mm (tolerance "
            f"{session.clearance_tolerance * 1000:g} mm)",
            distance=c.distance, bodies=bodies)
    return c.distance, bodies


def _resolved_end(session, text):
    """(joint values (dof,), tool, payload) where the program ends: home, the
    robot's own tool and no payload if it does not resolve."""
    from crobots_drake.program import resolve_program
    from crobots_drake.workcell.equipment import DEFAULT_TOOL
    scene = session.scene
    if text is None:
        return scene.q_home.copy(), DEFAULT_TOOL, None
    try:
        program = resolve_program(
            program=load_program_text(text, path=session.program_path), scene=scene)
    except CrobotsError:
        return scene.q_home.copy(), DEFAULT_TOOL, None
    qs = [i.q for i in program.instructions if i.q is not None]
    last = program.instructions[-1] if program.instructions else None
    tool, payload = (last.tool, last.payload) if last is not None else (DEFAULT_TOOL, None)
    return (qs[-1] if qs else scene.q_home).copy(), tool, payload


def last_pose(*, session, text=None):
    """Joint values (dof,) where the program ends (home if it does not resolve)."""
    return _resolved_end(session, session.text if text is None else text)[0]


def end_load(*, session, text=None):
    """(scene, checker) of the tool and payload active where the program ends:
    a point appended there is solved for that tool's TCP and checked with
    that payload (the session's own scene when the program does not resolve)."""
    return _end_load(session, _resolved_end(session, session.text if text is None else text))


def _end_load(session, end):
    from crobots_drake.workcell.loads import scene_for_load
    _, tool, payload = end
    scene = scene_for_load(session.scene, tool=tool, payload=payload)
    return scene, session.checker_for(tool, payload)


def _check_name(name, existing, positions):
    if not NAME_PATTERN.match(name):
        raise ProgramError(
            f"point name {name!r}: use letters, digits, '_', '-', '.', starting "
            "with a letter or '_'")
    kind = plain_key_type(name)
    if kind != "str":
        raise ProgramError(f"point name {name!r} reads as a YAML {kind}; choose another")
    if name in existing:
        raise ProgramError(f"point name {name!r} already exists in the program")
    if name in positions:
        raise ProgramError(f"point name {name!r} is a position of the work cell")


def teach_point(*, session, p_WTcp=None, R_WTcp=None, q=None, name=None, branch=None,
                move="movej", speed=None, q_near=None, text=None):
    """Checks a taught point; nothing is written (see :func:`record`).

    Exactly one of ``p_WTcp`` (IK picks the branch, or ``branch``) and ``q``.

    Parameters
    ----------
    p_WTcp : array_like, shape (3,), optional
        TCP position in the world frame (m).
    R_WTcp : array_like, shape (3, 3), optional
        TCP orientation in the world frame, with ``p_WTcp``: required by a
        robot that sets the tool orientation, refused by one that cannot.
    q : array_like, shape (dof,), optional
        Joint values (rad / m), plant order.
    name : str, optional
        Point name; default the next free ``p1``, ``p2``, ...
    branch : str, optional
        IK branch (with ``p_WTcp`` only).
    move : "movej" or "movel"
    speed : float, optional
        Fraction [0.001, 1] of the joint limits.
    q_near : array_like, shape (dof,), optional
        Pose the IK solution should be nearest; default where the program ends.
    text : str, optional
        Program text to check names against; default the session's file.

    Returns
    -------
    TaughtPoint

    Raises
    ------
    ProgramError
        Bad input: unknown branch, bad or duplicate name, bad speed, a
        program-only option on a teach file, an orientation the robot cannot
        set (or none for one that needs it), an orientation with ``q``.
    PointRefusedError
        The point is refused (out of range, singular, in collision).
    """
    from crobots_drake.program import solve_point
    text = session.text if text is None else text
    # Solved for the tool active where the point is appended, checked with its payload.
    end = _resolved_end(session, text)   # the program resolved once, for both
    load = _end_load(session, end)
    scene = load[0]
    if (p_WTcp is None) == (q is None):
        raise ProgramError("give exactly one of a TCP point and joint values")
    if move not in MOVES:
        raise ProgramError(f"move {move!r} must be movej or movel")
    if speed is not None and not (math.isfinite(speed) and MIN_SPEED <= speed <= 1.0):
        raise ProgramError(f"speed {speed:g} must be a fraction in [{MIN_SPEED:g}, 1] of "
                           "the joint limits")
    if session.is_teach_file and (move != "movej" or speed is not None or branch is not None):
        raise ProgramError(
            f"{session.program_path}: a thesis teach file records only (x y z); "
            "--movel, --speed and --branch need a program.yaml")
    sets = bool(scene.kinematics.has_orientation)
    if session.is_teach_file and sets:
        raise ProgramError(
            f"{session.program_path}: a thesis teach file records only (x y z), and this "
            "robot sets the tool orientation: teach into a program.yaml")
    if R_WTcp is not None:
        if q is not None:
            raise ProgramError("joint values set the orientation; do not give one")
        R_WTcp = np.asarray(R_WTcp, dtype=float)
        if R_WTcp.shape != (3, 3) or not np.all(np.isfinite(R_WTcp)):
            raise ProgramError(f"the TCP orientation must be a finite 3x3 rotation, got "
                               f"shape {R_WTcp.shape}")
        if not sets:
            raise ProgramError("this robot cannot set the tool orientation; give the TCP "
                               "position only (no --rpy or --quat)")
    elif p_WTcp is not None and sets:
        raise ProgramError("this robot sets the tool orientation: give it with the point "
                           "(--rpy R P Y or --quat W X Y Z, world frame)")
    if session.is_teach_file:
        count = 0 if text is None else len(point_names(session=session, text=text))
        existing = [f"p{k}" for k in range(1, count + 1)]
        default = f"p{count + 1}"
        if name is not None and name != default:
            raise ProgramError(
                f"{session.program_path}: a teach file's points are numbered; the next "
                f"one is {default}, not {name!r}")
    else:
        existing = point_names(session=session, text=text)
        default = next_point_name(list(existing) + list(scene.positions))
    name = default if name is None else name
    if not session.is_teach_file:
        _check_name(name, existing, scene.positions)
    if p_WTcp is not None:
        p_WTcp = np.asarray(p_WTcp, dtype=float).reshape(-1)
        if p_WTcp.size != 3 or not np.all(np.isfinite(p_WTcp)):
            raise ProgramError(f"point {name!r}: {list(p_WTcp)} is not three finite "
                               "numbers x, y, z (m)")
        if branch is not None and branch not in scene.kinematics.branches:
            raise ProgramError(
                f"point {name!r}: unknown IK branch {branch!r}; the "
                f"{scene.kinematics.configuration} robot's branches are "
                f"{', '.join(scene.kinematics.branches)}")
        if q_near is None:
            q_near = end[0].copy()
        rpy_deg = None
        if R_WTcp is not None:
            # Solved for the orientation as it will be recorded (rpy_deg).
            rpy_deg = rpy_deg_of(R_WTcp)
            R_WTcp = rotation_from_rpy_deg(rpy_deg)
        try:
            q, branch = solve_point(scene=scene, p_WTcp=p_WTcp, R_WTcp=R_WTcp,
                                    branch=branch, q_near=q_near, name=name)
        except (UnreachableError, SingularityError) as e:
            # Out of range or singular: the point was checked and refused.
            raise PointRefusedError(str(e), distance=getattr(e, "distance", math.nan)) \
                from None
    else:
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.size != scene.robot.dof or not np.all(np.isfinite(q)):
            raise ProgramError(
                f"point {name!r}: needs {scene.robot.dof} finite joint values "
                f"({', '.join(scene.robot.joint_names)}), got {list(q)}")
        if branch is not None:
            raise ProgramError("joint values set the IK branch; do not give --branch")
    distance, bodies = check_pose(session=session, q=q, name=name, load=load)
    if p_WTcp is None:
        from crobots_drake.program import tcp_rotation_W
        p_WTcp = scene.p_WTcp(q)
        branch = scene.kinematics.branch_of(q)
        rpy_deg = rpy_deg_of(tcp_rotation_W(scene, q)) if sets else None
    return TaughtPoint(name=name, p_WTcp=np.array(p_WTcp, float), q=np.array(q, float),
                       branch=branch, clearance=distance, bodies=bodies, move=move,
                       speed=speed, rpy_deg=None if rpy_deg is None else np.array(rpy_deg))


# --------------------------------------------------------------- recording
def text_with_point(*, session, taught, text=None):
    """The program text with ``taught`` recorded, validated (nothing written).

    Parameters
    ----------
    text : str, optional
        Text to edit; default the session's file (a new program if none).

    Raises
    ------
    ProgramError
        The edit would not load back as the same point (nothing is written).
    """
    text = session.text if text is None else text
    path = session.program_path
    try:
        if session.is_teach_file:
            new = teach_text_with_point(text, p_WTcp=taught.p_WTcp)
        else:
            base = text if text is not None else new_program_text(path.parent.name)
            branch = taught.branch if len(session.scene.kinematics.branches) > 1 else None
            new = program_text_with_point(
                base, name=taught.name, p_WTcp=taught.p_WTcp, branch=branch,
                move=taught.move, speed=taught.speed, path=path, rpy_deg=taught.rpy_deg)
        program = load_program_text(new, path=path)
    except CrobotsError as e:
        raise ProgramError(f"recording {taught.name!r} would break the program "
                           f"({e}); nothing written") from None
    # The thesis file's points are p1..pN, its moves movej: the last must be it.
    point = program.config.points.get(taught.name)
    last = program.config.instructions[-1]
    got = None if point is None or point.xyz is None else point.xyz
    if getattr(last, taught.move) != taught.name:
        got = None
    if point is not None and (point.rpy_deg is None) != (taught.rpy_deg is None):
        got = None
    if point is not None and taught.rpy_deg is not None and not np.array_equal(
            np.asarray(point.rpy_deg, float), taught.rpy_deg):
        got = None
    if got is None or not np.array_equal(np.asarray(got, float), taught.p_WTcp):
        raise ProgramError(f"{path}: recording {taught.name!r} did not read back as "
                           "the same point; nothing written")
    return new


def save_text(*, session, text):
    """Writes the program text atomically and makes it the session's text."""
    atomic_write_text(session.program_path, text)
    session.text = text


def record(*, session, taught):
    """Records a checked point: rewrites the program file atomically.

    Returns
    -------
    str
        The new text of the file.
    """
    new = text_with_point(session=session, taught=taught)
    save_text(session=session, text=new)
    return new


def format_joints(*, robot, q):
    """``base=+12.3456 deg, lift=0.1000 m``: joint values with units (a robot
    with a vendor convention: the controller's values of internal q)."""
    from crobots_drake.robot.convention import controller_values
    q = controller_values(getattr(robot, "convention", None), q)
    out = []
    for name, kind, v in zip(robot.joint_names, robot.joint_types, q):
        if kind == "revolute":
            out.append(f"{name}={math.degrees(v):+.4f} deg ({v:+.6f} rad)")
        else:
            out.append(f"{name}={v:+.6f} m")
    return ", ".join(out)


def joint_values_dict(*, robot, q):
    """``{"base_rad": .., "base_deg": .., "lift_m": ..}`` (plant order); the
    controller's values of internal q for a robot with a vendor convention."""
    from crobots_drake.robot.convention import controller_values
    q = controller_values(getattr(robot, "convention", None), q)
    out = {}
    for name, kind, v in zip(robot.joint_names, robot.joint_types, q):
        if kind == "revolute":
            out[f"{name}_rad"] = float(v)
            out[f"{name}_deg"] = math.degrees(float(v))
        else:
            out[f"{name}_m"] = float(v)
    return out
