"""Helpers every writer shares: headers, units, axis maps, numbers, statements.

Headers: every file starts with the same lines (:func:`header_lines`): the
robot, the source, the verification verdict (or the FORCED EXPORT line) and
the units. The robot languages add an axis map (:func:`axis_map_lines`):
plant joint ``i`` (0-based) is controller axis ``i + 1`` (RAPID rax_1.., KRL
A1.., URScript q[0]..); unused axes are 0.

Numbers: the robot languages write exact fixed-point decimals
(:func:`robot_num`, no exponent, |x| < 1e-12 as 0.0); CSV and JSON write
Python's shortest round-trip ``repr`` (:func:`real`).

Statements: :func:`robot_program` turns the cycle of an ExportData into one
:class:`Group` of :class:`Step` per instruction, with unique, valid,
unreserved identifiers (:mod:`crobots_drake.export.identifiers`);
:func:`program_lines` writes the groups in any of the three languages.
"""

import dataclasses

import numpy as np

from crobots_drake.errors import ExportError
from crobots_drake.export.identifiers import make_identifier
from crobots_drake.export.teach import format_real

NUM_CONTROLLER_AXES = 6


# ---------------------------------------------------------------------------
# Text and headers
# ---------------------------------------------------------------------------

def one_line(text):
    """``text`` with every run of whitespace (newlines too) as one space."""
    return " ".join(str(text).split())


def forced_line(data):
    """The header line of a forced export of an unverified program."""
    note = one_line(data.verification_note) or "no verification result"
    return f"FORCED EXPORT: program NOT verified: {note}"


def header_lines(data, format, units_line):
    """Header comment lines common to every format (without comment markers)."""
    lines = [f"CROBOTS export ({format}) of robot '{one_line(data.robot_name)}'"]
    if data.cell_name:
        lines.append(f"cell: {one_line(data.cell_name)}")
    if data.created:
        lines.append(f"date: {one_line(data.created)}")
    if data.source:
        lines.append(f"source: {one_line(data.source)}")
    if data.verified:
        note = f" ({one_line(data.verification_note)})" if data.verification_note else ""
        lines.append(f"verified: yes{note}")
    else:
        lines.append(forced_line(data))
    lines.append(f"units: {units_line}")
    conv = getattr(data, "convention", None)
    if conv is not None:
        lines += [one_line(line) for line in conv.header(
            revolute=[kind == "revolute" for kind in data.joint_types])]
    return lines


def units_line(data, units):
    """The ``units:`` header text of the point arrays (csv, json)."""
    ju = units.joint_units(data.joint_types)
    joints = ", ".join(f"{n} {u}" for n, u in zip(data.joint_names, ju))
    return (f"length {units.length}, angle {units.angle}, time s "
            f"(TCP in {units.length} in the world frame; joints: {joints}; "
            f"speeds per s)")


def axis_map_lines(data, *, axis_names, units):
    """``axis map:`` lines: which robot joint is which controller axis, in ``units``."""
    lines = ["axis map (robot joint -> controller axis):"]
    joint_units = units.joint_units(data.joint_types)
    for i, (name, kind) in enumerate(zip(data.joint_names, data.joint_types)):
        lines.append(f"  {axis_names[i]} = {one_line(name)} ({kind}, {joint_units[i]})")
    if data.dof < len(axis_names):
        unused = axis_names[data.dof:]
        span = unused[0] if len(unused) == 1 else f"{unused[0]}..{unused[-1]}"
        lines.append(f"  {span} = 0 (unused by this {data.dof}-axis robot)")
    return lines


# ---------------------------------------------------------------------------
# Numbers
# ---------------------------------------------------------------------------

def real(value):
    """Python's shortest round-trip text of a float (csv, json)."""
    return repr(float(value))


def robot_num(value):
    """A number for a robot-language file: exact fixed-point, |x| < 1e-12 -> 0.0."""
    value = float(value)
    if abs(value) < 1e-12:
        return "0.0"
    return format_real(value)


def fill_axes(q_controller):
    """Pads a joint vector to the 6 controller axes with zeros, shape (6,)."""
    out = np.zeros(NUM_CONTROLLER_AXES)
    out[:len(q_controller)] = q_controller
    return out


def positive(values, floor):
    """Replaces zero speeds (no motion) by the smallest positive one, else ``floor``."""
    values = np.array(values, dtype=float)
    moving = values[values > 1e-12]
    fill = moving.min() if moving.size else floor
    values[values <= 1e-12] = fill
    return np.maximum(values, floor)


def require(data, field, format):
    """``data.<field>``, which ``format`` needs (the timed speeds)."""
    if getattr(data, field) is None:
        raise ExportError(
            f"{field}: {format} takes its speeds from the timed trajectory; "
            f"ExportData.{field} is None")
    return getattr(data, field)


def moves_by_row(data):
    """Row -> the ExportInstruction of the move arriving at that point."""
    return {ins.point: ins for ins in data.cycle() if ins.point is not None}


# ---------------------------------------------------------------------------
# Robot-language statements
# ---------------------------------------------------------------------------

@dataclasses.dataclass
class Step:
    """One statement of a robot-language program.

    ``kind``: ``"via"`` (a joint via point of a positioner's movel),
    ``"target"`` (a joint target), ``"pose"`` (a Cartesian target: the
    row's TCP pose in the base frame), ``"wait"`` or ``"still"`` (a
    set_output / wait_input / tool / payload: the writer renders it from
    the group's instruction).
    """
    kind: str
    ident: str | None = None  # declared identifier of the target
    q: np.ndarray | None = None
    row: int | None = None    # row of the move in ExportData
    seconds: float = 0.0      # wait


@dataclasses.dataclass
class Declaration:
    """A target a file declares: ``kind`` ``"joint"`` or ``"pose"`` (row's TCP pose)."""
    ident: str
    kind: str
    q: np.ndarray
    row: int
    note: str
    tool: str = "default"


@dataclasses.dataclass
class Group:
    """The statements of one program instruction, headed by its comment."""
    instruction: object       # ExportInstruction
    steps: list
    notes: list               # extra comment lines


def instruction_comment(ins):
    """The comment heading an instruction's statements in every robot language.

    ``instruction <label> (verified duration <s> s)``: the label is the
    check report's (``Instruction.label``).
    """
    text = f"instruction {one_line(ins.label)}"
    if ins.duration is not None:
        text += f" (verified duration {robot_num(ins.duration)} s)"
    return text


def _keys(data, cycle):
    """The key and label of every target statement, in statement order."""
    keys, labels = [], []
    for ins in cycle:
        if ins.point is None:
            continue
        i = ins.point
        if data.is_cartesian(i):
            # The same pose (to 1e-9 m and 1e-9 of the quaternion) on the same
            # branch with the same tool is one declaration.
            keys.append(("pose", data.point_names[i], tuple(np.round(data.p_BTcp[i], 9)),
                         tuple(np.round(data.quat_BTcp[i], 9)),
                         None if data.confdata is None else tuple(data.confdata[i]),
                         None if data.kuka_status is None else int(data.kuka_status[i]),
                         tuple(np.signbit(data.qs[i])), ins.tool))
            labels.append(data.point_names[i])
            continue
        via = None if data.via_qs is None else data.via_qs[i]
        if via is not None and not data.oriented:
            for k in range(1, len(via) + 1):
                keys.append(("via", i, k))
                labels.append(f"V{ins.index}_{k}")
        keys.append(("target", data.point_names[i], tuple(data.qs[i])))
        labels.append(data.point_names[i])
    return keys, labels


def _identifiers(keys, labels, format, prefix, pose_prefix, taken):
    idents = {}
    taken = list(taken)
    for key in dict.fromkeys(keys):
        ident = make_identifier(labels[keys.index(key)], language=format,
                                prefix=pose_prefix if key[0] == "pose" else prefix,
                                taken=taken)
        taken.append(ident)
        idents[key] = ident
    return [idents[key] for key in keys], taken


def robot_program(data, format, *, prefix, pose_prefix=None, taken=(), joint_poses=True):
    """The statements a robot-language file makes, grouped per instruction.

    Returns ``(groups, declarations, taken)``: one :class:`Group` per
    instruction of ``data.cycle()`` (waits and I/O included), the unique
    target :class:`Declaration` s, and the identifiers used. A repeated
    visit of the same point with the same joint target (and, for a pose,
    the same tool) reuses its declaration. Identifiers are valid and
    unreserved in ``format``; joint targets get ``prefix``, poses
    ``pose_prefix`` (default ``prefix``). ``joint_poses`` False writes
    every joint move as a joint target (a language without the branch
    codes for this robot).

    A robot that orients its tool (``data.oriented``) writes a ``movel``
    as one Cartesian target (the controller's own straight line, no via
    points) and a joint move to a taught pose as a pose too; a positioner
    writes every move as joint targets, a ``movel`` through its via points.

    Raises
    ------
    ExportError
        A positioner's ``movel`` without via points that is not a move to
        where the robot already is (its joint-interpolated path would not be
        the verified straight line).
    """
    cycle = data.cycle()
    if not joint_poses:
        data = dataclasses.replace(data, cartesian=None)
    keys, labels = _keys(data, cycle)
    idents, taken = _identifiers(keys, labels, format, prefix,
                                 prefix if pose_prefix is None else pose_prefix, taken)
    next_ident = iter(idents)
    groups, declarations, declared = [], [], set()
    q_prev = data.q_start
    for ins in cycle:
        if ins.kind == "wait":
            groups.append(Group(ins, [Step("wait", seconds=ins.wait)], []))
            continue
        if ins.point is None:
            groups.append(Group(ins, [Step("still", seconds=ins.wait)], []))
            continue
        i = ins.point
        name = data.point_names[i]
        via = None if data.via_qs is None else data.via_qs[i]
        notes = []
        still = q_prev is not None and np.allclose(data.qs[i], q_prev, rtol=0, atol=1e-9)
        if still:
            notes.append(f"zero length: a move to {one_line(name)}, where the robot "
                         f"already is")
        pose = data.is_cartesian(i)
        if ins.kind == "movel" and not pose and via is None and not still:
            raise ExportError(
                f"instruction {ins.label!r} (point {name!r}) is a movel, but {format} "
                f"is written with joint moves only for this robot: supply "
                f"ExportData.via_qs[{i}] (joint configurations along the verified line) "
                f"or teach it as movej")
        steps = [] if (via is None or pose) else [("via", q) for q in via]
        steps.append(("pose" if pose else "target", data.qs[i]))
        out = []
        for kind, q in steps:
            ident = next(next_ident)
            if ident not in declared:
                declared.add(ident)
                comment = (f"via point of instruction {ins.label}" if kind == "via"
                           else f"point {name}" + (f" (tool {ins.tool})" if pose else ""))
                declarations.append(Declaration(
                    ident, "pose" if kind == "pose" else "joint", np.asarray(q), i, comment,
                    ins.tool))
            out.append(Step(kind, ident=ident, q=np.asarray(q), row=i))
        groups.append(Group(ins, out, notes))
        q_prev = data.qs[i]
    return groups, declarations, taken


def declaration_lines(declarations, *, comment, declare):
    """Each target's comment line and declaration ``declare(Declaration)``.

    ``comment`` is the comment marker (with its indentation).
    """
    lines = []
    for decl in declarations:
        lines.append(f"{comment}{one_line(decl.note)}")
        lines.append(declare(decl))
    return lines


def program_lines(groups, *, comment, wait, move, before_moves=None, still=None):
    """The statements of every instruction, each group headed by its comment.

    Parameters
    ----------
    groups : list of Group
    comment : str
        The comment marker, with its indentation (``"    ! "``).
    wait : callable ``(seconds) -> str``
        The statement of a wait.
    move : callable ``(Step) -> str``
        The statement of a via, target or pose step.
    before_moves : callable ``(Group) -> list[str]``, optional
        Statements ahead of a move's steps (KRL's ``$VEL_AXIS``).
    still : callable ``(ExportInstruction) -> list[str]``, optional
        The statements of a set_output / wait_input / tool / payload
        (required when the program has one).
    """
    lines = []
    for g in groups:
        lines.append(f"{comment}{instruction_comment(g.instruction)}")
        lines += [f"{comment}{one_line(note)}" for note in g.notes]
        if before_moves is not None and g.instruction.point is not None:
            lines += before_moves(g)
        for step in g.steps:
            if step.kind == "wait":
                lines.append(wait(step.seconds))
            elif step.kind == "still":
                if still is None:
                    raise ExportError(f"instruction {g.instruction.label!r}: "
                                      f"{g.instruction.kind} is not supported here")
                lines += still(g.instruction)
            else:
                lines.append(move(step))
    return lines


def text_of(lines):
    """The text of a file of ``lines``, each ended by a newline."""
    return "".join(line + "\n" for line in lines)

