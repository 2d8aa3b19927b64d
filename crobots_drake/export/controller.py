"""What a controller needs beyond joint values: tools, loads, signals, pose forms.

Data (SI units, the frames named in each field):

- :class:`ExportTool`: a tool's TCP in the flange frame (the frame a tool is
  mounted on: ABB's ``tool0``, KUKA's ``$NULLFRAME`` tool / FLANGE, UR's
  ``tool0`` flange frame; crobots' own flange frame is each of these, see
  :mod:`crobots_drake.robot.library.models`), its mass, centre of mass and
  inertia.
- :class:`ExportPayload`: a carried load's mass, centre of mass and inertia,
  in the TCP frame of the tool that holds it.
- :class:`ExportSignal`: a digital signal of an instruction (its name in the
  cell, the controller's number and name, the value).

Pose forms (pure numpy, checked in the tests against Drake's
``RotationMatrix``, ``RollPitchYaw`` and ``AngleAxis``):

- :func:`quat_of` -- unit quaternion (w, x, y, z), w >= 0 (RAPID's
  ``[q1, q2, q3, q4]`` order);
- :func:`zyx_deg_of` -- KUKA's A, B, C (deg): R = Rz(A)·Ry(B)·Rx(C);
- :func:`rotvec_of` -- UR's rotation vector (rx, ry, rz) = angle·axis (rad),
  angle in [0, π];
- :func:`principal_axes` -- the principal moments and axes of an inertia
  (ABB's ``aom``/``ix, iy, iz``, KUKA's ``CM`` A, B, C and ``J``);
- :func:`combined_load` -- tool and payload as one rigid body about the
  flange (KUKA's ``$LOAD`` and UR's ``set_payload`` take the whole load on
  the flange; ABB's tooldata and GripLoad keep them apart).
"""

import dataclasses
import math

import numpy as np

from crobots_drake.errors import ExportError


@dataclasses.dataclass
class ExportTool:
    """A tool as the controller's tool data holds it.

    Attributes
    ----------
    p_FlangeTcp : np.ndarray, shape (3,)
        The TCP in the flange frame (m).
    quat_FlangeTcp : np.ndarray, shape (4,)
        The TCP frame's orientation in the flange frame, unit (w, x, y, z).
    mass : float
        kg.
    p_com : np.ndarray, shape (3,)
        Centre of mass in the flange frame (m).
    inertia : np.ndarray, shape (3, 3)
        About the centre of mass, flange axes (kg·m²); zeros: a point mass.
    """

    p_FlangeTcp: np.ndarray
    quat_FlangeTcp: np.ndarray
    mass: float = 0.0
    p_com: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((3, 3)))


@dataclasses.dataclass
class ExportPayload:
    """A carried load: mass (kg), p_com (3,) m and inertia (3, 3) kg·m² about
    its centre of mass, both in the TCP frame of the tool that holds it."""

    mass: float
    p_com: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((3, 3)))


@dataclasses.dataclass
class ExportSignal:
    """The digital signal of a ``set_output`` / ``wait_input`` instruction.

    Attributes
    ----------
    name : str
        The cell's name of the signal (``outputs:``/``inputs:`` key).
    number : int
        The controller's signal number (KRL ``$OUT[n]``, URScript ``n``).
    controller_name : str
        The controller's name of it (RAPID's ``SetDO <name>``); "" = ``name``.
    value : bool
        The value set or waited for.
    """

    name: str
    number: int
    value: bool
    controller_name: str = ""

    @property
    def rapid_name(self):
        """The signal's name in RAPID: the controller's, else the cell's."""
        return self.controller_name or self.name


# ---------------------------------------------------------------------------
# Rotation forms
# ---------------------------------------------------------------------------

def matrix_of_quat(quat):
    """Rotation matrix (3, 3) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(quat, float) / np.linalg.norm(quat)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def quat_of(R):
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd), the one of ±q
    whose first nonzero component is positive (w > 0 but for half turns)."""
    R = np.asarray(R, float)
    t = np.trace(R)
    candidates = [t, R[0, 0], R[1, 1], R[2, 2]]
    k = int(np.argmax(candidates))
    if k == 0:
        s = 2.0 * math.sqrt(max(1.0 + t, 0.0))
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s,
             (R[1, 0] - R[0, 1]) / s]
    else:
        i = k - 1
        j, m = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(max(1.0 + R[i, i] - R[j, j] - R[m, m], 0.0))
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (R[m, j] - R[j, m]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + m] = (R[m, i] + R[i, m]) / s
    q = np.array(q)
    q /= np.linalg.norm(q)
    # One of ±q: w > 0, or for a half turn (w = 0) the first nonzero component > 0.
    lead = q[np.argmax(np.abs(q) > 1e-12)]
    return -q if lead < 0 else q


def zyx_deg_of(R):
    """KUKA's (A, B, C) in deg of R = Rz(A)·Ry(B)·Rx(C), B in [-90°, 90°].

    At B = ±90° (gimbal lock) C is 0 and A carries the whole turn.
    """
    R = np.asarray(R, float)
    cb = math.hypot(R[0, 0], R[1, 0])
    b = math.atan2(-R[2, 0], cb)
    if cb < 1e-10:
        a = math.atan2(-R[0, 1], R[1, 1])
        c = 0.0
    else:
        a = math.atan2(R[1, 0], R[0, 0])
        c = math.atan2(R[2, 1], R[2, 2])
    abc = np.degrees([a, b, c])
    # -180° and +180° are one angle: write +180° (atan2's -π of a rounded -0.0).
    abc[np.abs(abc + 180.0) < 1e-9] = 180.0
    return abc


def matrix_of_zyx_deg(abc):
    """R = Rz(A)·Ry(B)·Rx(C) of (A, B, C) in deg."""
    a, b, c = np.radians(np.asarray(abc, float))
    ca, sa, cb, sb, cc, sc = (math.cos(a), math.sin(a), math.cos(b), math.sin(b),
                              math.cos(c), math.sin(c))
    Rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1.0]])
    Ry = np.array([[cb, 0, sb], [0, 1.0, 0], [-sb, 0, cb]])
    Rx = np.array([[1.0, 0, 0], [0, cc, -sc], [0, sc, cc]])
    return Rz @ Ry @ Rx


def rotvec_of(R):
    """UR's rotation vector (rx, ry, rz) = angle·axis (rad), angle in [0, π]."""
    w, *v = quat_of(R)
    v = np.array(v)
    s = np.linalg.norm(v)
    if s < 1e-15:
        return np.zeros(3)
    angle = 2.0 * math.atan2(s, w)
    return angle * v / s


def principal_axes(inertia):
    """``(moments (3,), R (3, 3))``: inertia = R·diag(moments)·Rᵀ, det R = +1.

    An inertia that is already diagonal keeps its axes (R = I, moments in
    x, y, z order); otherwise the moments are ascending.
    """
    inertia = np.asarray(inertia, float)
    scale = max(float(np.max(np.abs(inertia))), 1e-300)
    off = inertia - np.diag(np.diag(inertia))
    if np.max(np.abs(off)) <= 1e-12 * scale:
        return np.diag(inertia).copy(), np.eye(3)   # already principal: keep the axes
    moments, R = np.linalg.eigh(0.5 * (inertia + inertia.T))
    if np.linalg.det(R) < 0:
        R[:, 2] = -R[:, 2]
    return moments, R


def combined_load(tool, payload=None, X_FlangeTcp=None):
    """Tool plus payload as one rigid body: ``(mass, p_com (3,), inertia (3, 3))``
    in the flange frame (m, kg·m² about the combined centre of mass).

    ``X_FlangeTcp`` = ``(R, p)`` of the tool's TCP (the payload's frame);
    default from ``tool``.
    """
    if X_FlangeTcp is None:
        X_FlangeTcp = (matrix_of_quat(tool.quat_FlangeTcp), np.asarray(tool.p_FlangeTcp))
    bodies = [(float(tool.mass), np.asarray(tool.p_com, float),
               np.asarray(tool.inertia, float))]
    if payload is not None:
        R, p = X_FlangeTcp
        bodies.append((float(payload.mass), p + R @ np.asarray(payload.p_com, float),
                       R @ np.asarray(payload.inertia, float) @ R.T))
    mass = sum(m for m, _, _ in bodies)
    if mass <= 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    com = sum(m * c for m, c, _ in bodies) / mass
    inertia = np.zeros((3, 3))
    for m, c, I in bodies:
        d = c - com
        inertia += I + m * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


# ---------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------

def _vec(value, name, shape):
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ExportError(f"{name}: not a numeric array ({value!r:.60})") from None
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise ExportError(f"{name}: expected {shape} finite numbers, got {array.tolist()}")
    return array


def _mass(value, name):
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise ExportError(f"{name}.mass = {value!r}: expected a mass >= 0 (kg)")
    return float(value)


def _inertia(value, name):
    I = _vec(value, f"{name}.inertia", (3, 3))
    if np.max(np.abs(I - I.T)) > 1e-12 * max(1.0, float(np.max(np.abs(I)))):
        raise ExportError(f"{name}.inertia: not symmetric")
    if np.linalg.eigvalsh(I)[0] < -1e-12:
        raise ExportError(f"{name}.inertia: a principal moment is negative")
    return I


def validate_tools(tools):
    """``{name: ExportTool}`` checked (a unit quaternion, finite values)."""
    if tools is None:
        return None
    out = {}
    for name, tool in tools.items():
        where = f"tools[{name!r}]"
        if not isinstance(tool, ExportTool):
            raise ExportError(f"{where}: expected ExportTool, got {type(tool).__name__}")
        quat = _vec(tool.quat_FlangeTcp, f"{where}.quat_FlangeTcp", (4,))
        if abs(np.linalg.norm(quat) - 1.0) > 1e-9:
            raise ExportError(f"{where}.quat_FlangeTcp: not a unit quaternion (w, x, y, z)")
        out[name] = ExportTool(
            p_FlangeTcp=_vec(tool.p_FlangeTcp, f"{where}.p_FlangeTcp", (3,)),
            quat_FlangeTcp=quat, mass=_mass(tool.mass, where),
            p_com=_vec(tool.p_com, f"{where}.p_com", (3,)),
            inertia=_inertia(tool.inertia, where))
    return out


def validate_payloads(payloads):
    """``{name: ExportPayload}`` checked (a positive mass, finite values)."""
    if payloads is None:
        return None
    out = {}
    for name, load in payloads.items():
        where = f"payloads[{name!r}]"
        if not isinstance(load, ExportPayload):
            raise ExportError(f"{where}: expected ExportPayload, got {type(load).__name__}")
        mass = _mass(load.mass, where)
        if mass <= 0:
            raise ExportError(f"{where}.mass = {load.mass!r}: a payload has a mass > 0 (kg)")
        out[name] = ExportPayload(mass=mass, p_com=_vec(load.p_com, f"{where}.p_com", (3,)),
                                  inertia=_inertia(load.inertia, where))
    return out


def check_still_instruction(ins, where, tools, payloads):
    """Checks a non-move ExportInstruction's own fields: signal, hold time, tool, payload.

    Raises
    ------
    ExportError
        Naming ``where`` and the field.
    """
    if ins.kind in ("set_output", "wait_input"):
        sig = ins.signal
        if not isinstance(sig, ExportSignal):
            raise ExportError(f"{where}: a {ins.kind} needs signal=ExportSignal(...)")
        if not (isinstance(sig.number, int) and sig.number >= 0):
            raise ExportError(f"{where}.signal.number = {sig.number!r}: expected an "
                              "integer >= 0")
        if not isinstance(sig.value, (bool, np.bool_)):
            raise ExportError(f"{where}.signal.value = {sig.value!r}: expected a bool")
    elif ins.signal is not None:
        raise ExportError(f"{where}: a {ins.kind} has no signal")
    if ins.kind != "wait_input" and ins.kind != "wait" and ins.wait != 0.0:
        raise ExportError(f"{where}.wait = {ins.wait!r}: a {ins.kind} holds for 0 s")
    if tools is not None and ins.tool not in tools:
        raise ExportError(f"{where}.tool = {ins.tool!r}: not in tools ({', '.join(tools)})")
    if ins.payload is not None and (payloads is None or ins.payload not in payloads):
        raise ExportError(f"{where}.payload = {ins.payload!r}: not in payloads")


__all__ = ["ExportPayload", "ExportSignal", "ExportTool", "check_still_instruction",
           "combined_load", "matrix_of_quat",
           "matrix_of_zyx_deg", "principal_axes", "quat_of", "rotvec_of", "validate_payloads",
           "validate_tools", "zyx_deg_of"]
