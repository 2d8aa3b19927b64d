"""Controller data of the robot-language exports, through ExportData directly.

References: Drake's RotationMatrix / RollPitchYaw / AngleAxis for the pose
forms (quaternion, KUKA's ZYX A/B/C, UR's rotation vector); hand-computed
tool and load data (mm, kg, kg·m², the parallel-axis theorem); and a
six-axis program with every instruction kind (tool and payload changes,
outputs, bounded input waits) read back with the independent parsers of
tests/robot_languages.py and compared with the data it was written from.
Tool and payload changes cannot be planned yet (program.scene_for_load),
so they are tested here, not through a cell.
"""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix
from robot_languages import parse_krl, parse_rapid, parse_urscript

from crobots_drake.errors import ExportError
from crobots_drake.export import ExportData, ExportInstruction, export
from crobots_drake.export.controller import (
    ExportPayload, ExportSignal, ExportTool, combined_load, matrix_of_quat, matrix_of_zyx_deg,
    principal_axes, quat_of, rotvec_of, zyx_deg_of)
from crobots_drake.robot.library.models import MODELS
from crobots_drake.robot.model import RobotModel
from crobots_drake.robot.wrist import rpy_rotation

TOL = 1e-6
DEG = math.pi / 180.0


def random_rotations(n, seed=3):
    rng = np.random.default_rng(seed)
    quats = rng.normal(size=(n, 4))
    Rs = [RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix() for q in quats]
    # Edge cases: identity, half turns about each axis and a diagonal, gimbal lock.
    Rs += [np.eye(3), np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1]),
           RotationMatrix(AngleAxis(math.pi, np.array([1.0, 1, 0]) / math.sqrt(2))).matrix(),
           RollPitchYaw(0.3, math.pi / 2, -0.2).ToRotationMatrix().matrix(),
           RollPitchYaw(0.3, -math.pi / 2, 0.5).ToRotationMatrix().matrix()]
    return Rs


# ---------------------------------------------------------------------------
# Pose forms against Drake
# ---------------------------------------------------------------------------

def test_quaternion_is_drakes_up_to_sign():
    for R in random_rotations(50):
        q = quat_of(R)
        drake = RotationMatrix(R).ToQuaternion()
        ref = np.array([drake.w(), drake.x(), drake.y(), drake.z()])
        assert q[0] >= 0
        assert min(np.abs(q - ref).max(), np.abs(q + ref).max()) < 1e-12
        np.testing.assert_allclose(matrix_of_quat(q), R, atol=1e-12)


def test_kuka_abc_is_drakes_roll_pitch_yaw():
    """R = Rz(A) Ry(B) Rx(C): Drake's RollPitchYaw(roll=C, pitch=B, yaw=A)."""
    for R in random_rotations(50):
        a, b, c = zyx_deg_of(R)
        np.testing.assert_allclose(
            RollPitchYaw(c * DEG, b * DEG, a * DEG).ToRotationMatrix().matrix(), R, atol=1e-12)
        np.testing.assert_allclose(matrix_of_zyx_deg([a, b, c]), R, atol=1e-12)
        assert -90 - 1e-9 <= b <= 90 + 1e-9
    # Away from the gimbal lock, Drake's own angles.
    R = RollPitchYaw(0.4, -0.7, 2.0).ToRotationMatrix().matrix()
    np.testing.assert_allclose(zyx_deg_of(R), np.degrees([2.0, -0.7, 0.4]), atol=1e-12)


def test_ur_rotation_vector_is_drakes_angle_axis():
    for R in random_rotations(50):
        r = rotvec_of(R)
        angle = np.linalg.norm(r)
        assert angle <= math.pi + 1e-12
        if angle < 1e-12:
            np.testing.assert_allclose(R, np.eye(3), atol=1e-12)
            continue
        np.testing.assert_allclose(
            RotationMatrix(AngleAxis(angle, r / angle)).matrix(), R, atol=1e-12)
    np.testing.assert_allclose(rotvec_of(np.diag([1.0, -1, -1])), [math.pi, 0, 0], atol=1e-12)


def test_principal_axes_rebuild_the_inertia():
    rng = np.random.default_rng(4)
    A = rng.normal(size=(3, 3))
    inertia = A @ A.T
    moments, R = principal_axes(inertia)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R @ np.diag(moments) @ R.T, inertia, atol=1e-12)
    moments, R = principal_axes(np.diag([0.004, 0.005, 0.002]))
    np.testing.assert_array_equal(R, np.eye(3))
    np.testing.assert_array_equal(moments, [0.004, 0.005, 0.002])


def test_combined_load_by_hand():
    """Tool 1 kg at z 50 mm; 2 kg payload 50 mm beyond the TCP at z 100 mm, both
    point masses: 3 kg at z = (50 + 2·150)/3 mm; Ixx = Iyy = Σ m d², Izz = 0."""
    tool = ExportTool(p_FlangeTcp=np.array([0, 0, 0.1]), quat_FlangeTcp=np.array([1.0, 0, 0, 0]),
                      mass=1.0, p_com=np.array([0, 0, 0.05]))
    load = ExportPayload(mass=2.0, p_com=np.array([0, 0, 0.05]))
    mass, com, inertia = combined_load(tool, load)
    z = (0.05 + 2 * 0.15) / 3
    assert mass == 3.0
    np.testing.assert_allclose(com, [0, 0, z], atol=1e-15)
    ixx = 1.0 * (0.05 - z) ** 2 + 2.0 * (0.15 - z) ** 2
    np.testing.assert_allclose(inertia, np.diag([ixx, ixx, 0.0]), atol=1e-15)
    # A tool turned 90 deg about x carries the payload's +z along the flange's -y.
    turned = dataclasses.replace(tool, quat_FlangeTcp=quat_of(rpy_rotation([math.pi / 2, 0, 0])))
    _, com, _ = combined_load(turned, load)
    np.testing.assert_allclose(com, [0, -2 * 0.05 / 3, (0.05 + 2 * 0.1) / 3], atol=1e-15)


# ---------------------------------------------------------------------------
# A six-axis program with every instruction kind
# ---------------------------------------------------------------------------

GRIPPER = ExportTool(
    p_FlangeTcp=np.array([0.01, 0.0, 0.16]), quat_FlangeTcp=quat_of(rpy_rotation([0, 0, math.pi / 2])),
    mass=1.2, p_com=np.array([0.0, 0.0, 0.07]), inertia=np.diag([0.004, 0.005, 0.002]))
PART = ExportPayload(mass=2.5, p_com=np.array([0.0, 0.0, 0.04]),
                     inertia=np.diag([0.003, 0.003, 0.004]))
FLANGE = ExportTool(p_FlangeTcp=np.zeros(3), quat_FlangeTcp=np.array([1.0, 0, 0, 0]), mass=0.5,
                    p_com=np.array([0, 0, 0.02]))

# (kind, point or None, extra): the program written below.
PROGRAM = [
    ("home", "home", {}),
    ("movej", "above", {"cartesian": True, "speed": 0.64}),
    ("set_output", None, {"signal": ExportSignal("grip", 1, True, "doGrip")}),
    ("tool", None, {"tool": "gripper"}),
    ("movel", "pick", {"tcp_speed": 0.25}),
    ("wait_input", None, {"signal": ExportSignal("present", 3, True), "wait": 0.75}),
    ("payload", None, {"payload": "part"}),
    ("wait", None, {"wait": 0.5}),
    ("movel", "above2", {"tcp_speed": 0.1}),
    ("moveabsj", "ready", {"speed": 0.3}),
    ("payload", None, {"payload": None}),
    ("set_output", None, {"signal": ExportSignal("grip", 1, False, "doGrip")}),
    ("tool", None, {"tool": "default"}),
    ("home", "home", {}),
]
POSES = {"above": ((0.9, 0.1, 0.8), (180, 0, 0)), "pick": ((0.9, 0.1, 0.6), (180, 0, 30)),
         "above2": ((0.8, -0.2, 0.9), (150, 10, 0))}


@pytest.fixture(scope="module")
def six_axis():
    """(ExportData, kinematics, convention) of PROGRAM on the IRB 2400 library model."""
    model = RobotModel.from_spec(MODELS["abb_irb2400_10"].spec)
    kin, robot = model.kinematics(), model.robot
    tool, payload = "default", None
    tools = {"default": FLANGE, "gripper": GRIPPER}
    R_FT = {"default": np.eye(3), "gripper": matrix_of_quat(GRIPPER.quat_FlangeTcp)}
    p_FT = {"default": np.zeros(3), "gripper": GRIPPER.p_FlangeTcp}
    q_home = np.array([0, 0, 0.5, 0, 0.4, 0.0])
    q_ready = np.array([0.3, 0.1, 0.4, 0.2, 0.6, -0.3])
    rows, instructions = [], []
    for k, (kind, point, extra) in enumerate(PROGRAM):
        tool = extra.get("tool", tool)
        payload = extra.get("payload", payload) if kind == "payload" else payload
        row = None
        if point is not None:
            if point in POSES:
                p, rpy = POSES[point]
                R_BT = rpy_rotation(np.radians(rpy))
                # The flange pose that puts the active tool's TCP there.
                R_BF = R_BT @ R_FT[tool].T
                p_BF = np.array(p) - R_BF @ p_FT[tool]
                q = kin.solve_pose(R_BF, p_BF)[0].q
            else:
                q = q_home if point == "home" else q_ready
            R_BF, p_BF = kin.forward_pose(q)
            rows.append((point, kind, q, R_BF @ R_FT[tool], p_BF + R_BF @ p_FT[tool],
                         extra.get("cartesian", kind == "movel"), extra.get("tcp_speed")))
            row = len(rows) - 1
        label = f"{k}: {kind} {point or extra.get('tool') or extra.get('payload') or ''}"
        instructions.append(ExportInstruction(
            index=k, label=label.strip(), kind=kind, point=row, wait=extra.get("wait", 0.0),
            duration=0.1 * k, signal=extra.get("signal"), tool=tool, payload=payload,
            tcp_speed=extra.get("tcp_speed"), speed=extra.get("speed", 1.0)))
    n = len(rows)
    qs = np.array([r[2] for r in rows])
    rng = np.random.default_rng(8)
    data = ExportData(
        robot_name="abb_irb2400_10", joint_names=robot.joint_names,
        joint_types=robot.joint_types, point_names=[r[0] for r in rows],
        p_WTcp=np.array([r[4] for r in rows]), qs=qs, move_kinds=[r[1] for r in rows],
        tcp_speeds=np.array([r[6] if r[6] else 0.3 + 0.01 * i for i, r in enumerate(rows)]),
        tcp_accels=np.full(n, 2.0), joint_speeds=rng.uniform(0.1, 1.0, (n, 6)),
        joint_accels=rng.uniform(0.5, 3.0, (n, 6)),
        joint_velocity_limits=robot.velocity_limits,
        joint_acceleration_limits=robot.acceleration_limits, verified=True,
        convention=robot.convention, instructions=instructions, q_start=q_home,
        cell_name="test_cell", created="2026-12-25T08:00:00Z",
        p_BTcp=np.array([r[4] for r in rows]),
        quat_BTcp=np.array([quat_of(r[3]) for r in rows]),
        cartesian=[r[5] for r in rows], confdata=kin.abb_confdata(qs),
        kuka_status=kin.kuka_status(qs), tools=tools, payloads={"part": PART})
    return data, kin, robot.convention


def _kinds(program):
    return [[s[0] for s in ins["statements"]] for ins in program]


def test_rapid_every_instruction_in_place(tmp_path, six_axis):
    data, kin, conv = six_axis
    export(data=data, format="rapid", path=tmp_path / "cell.mod")
    text = (tmp_path / "cell.mod").read_text()
    r = parse_rapid(text)
    assert [ins["label"] for ins in r["program"]] == [i.label for i in data.instructions]
    assert _kinds(r["program"]) == [
        ["move"], ["move"], ["set"], [], ["move"], ["wait_input"], ["gripload"], ["wait"],
        ["move"], ["move"], ["gripload"], ["set"], [], ["move"]]
    moves = [s for ins in r["program"] for s in ins["statements"] if s[0] == "move"]
    assert [m[4] for m in moves] == ["MoveAbsJ", "MoveJ", "MoveL", "MoveL", "MoveAbsJ",
                                     "MoveAbsJ"]
    assert [m[5] for m in moves] == ["t_default", "t_default", "t_gripper", "t_gripper",
                                     "t_gripper", "t_default"]
    assert all(m[3] == "fine" for m in moves)
    for row, m in enumerate(moves):
        if m[4] == "MoveAbsJ":
            q = conv.to_internal(r["targets"][m[1]] * DEG)
            np.testing.assert_allclose(q, data.qs[row], atol=TOL)
            continue
        t = r["robtargets"][m[1]]
        np.testing.assert_allclose(t["trans"] / 1000.0, data.p_BTcp[row], atol=TOL)
        np.testing.assert_allclose(matrix_of_quat(t["rot"]),
                                   matrix_of_quat(data.quat_BTcp[row]), atol=TOL)
        # confdata: quadrants of axes 1, 4, 6 (ABB's values: no offset on these).
        q_abb = conv.to_controller(data.qs[row])
        assert t["conf"][:3] == [math.floor(q_abb[i] / (math.pi / 2)) for i in (0, 3, 5)]
        assert t["conf"][3] == int(data.confdata[row][3])
        # The robtarget with its tool reproduces the verified joints' flange pose.
        R_BF, p_BF = kin.forward_pose(data.qs[row])
        tool = r["tools"][m[5]]
        R_FT = matrix_of_quat(tool["rot"])
        np.testing.assert_allclose(matrix_of_quat(t["rot"]), R_BF @ R_FT, atol=TOL)
        np.testing.assert_allclose(t["trans"], 1000 * p_BF + R_BF @ tool["trans"], atol=1e-6)
    # Speeds: the programmed movel speeds (mm/s), standard names where they are.
    assert moves[2][2] == "v_mv4" and r["speeds"]["v_mv4"][0] == pytest.approx(250.0)
    assert moves[3][2] == "v100"
    sets = [s for ins in r["program"] for s in ins["statements"] if s[0] == "set"]
    assert sets == [("set", "doGrip", True), ("set", "doGrip", False)]
    (wait_di,) = [s for ins in r["program"] for s in ins["statements"] if s[0] == "wait_input"]
    assert wait_di[1:4] == ("present", True, 0.75)
    grips = [s[1] for ins in r["program"] for s in ins["statements"] if s[0] == "gripload"]
    assert grips == ["l_part", "load0"]
    # Hand-checked tool and load data: mm, kg, kg·m², quaternion (w, x, y, z).
    g = r["tools"]["t_gripper"]
    assert g["robhold"] and g["mass"] == 1.2
    np.testing.assert_allclose(g["trans"], [10.0, 0.0, 160.0], atol=1e-12)
    np.testing.assert_allclose(g["rot"], [math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)],
                               atol=1e-12)
    np.testing.assert_allclose(g["cog"], [0.0, 0.0, 70.0], atol=1e-12)
    np.testing.assert_allclose(g["aom"], [1, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(g["ixyz"], [0.004, 0.005, 0.002], atol=1e-15)
    p = r["loads"]["l_part"]
    assert p["mass"] == 2.5
    np.testing.assert_allclose(p["cog"], [0, 0, 40.0], atol=1e-12)
    np.testing.assert_allclose(p["ixyz"], [0.003, 0.003, 0.004], atol=1e-15)
    header = "\n".join(ln for ln in text.splitlines() if ln.strip().startswith("!"))
    for needed in ("cell: test_cell", "date: 2026-12-25T08:00:00Z", "verified: yes",
                   "units:", "rax_1 = j1"):
        assert needed in header


def test_krl_every_instruction_in_place(tmp_path, six_axis):
    data, kin, conv = six_axis
    dat, src = export(data=data, format="krl", path=tmp_path / "cell.src")
    r = parse_krl(dat.read_text(), src.read_text(), "cell")
    assert [ins["label"] for ins in r["program"]] == [i.label for i in data.instructions]
    assert r["init"][:2] == ["BAS(#INITMOV,0)", "$BASE={X 0.0, Y 0.0, Z 0.0, A 0.0, B 0.0, C 0.0}"]
    assert r["init"][2:] == [("tool", "TOOL_default"), ("load", "LOAD_default")]
    assert _kinds(r["program"]) == [
        ["move"], ["move"], ["out"], ["tool", "load"], ["move"], ["wait_input"], ["load"],
        ["wait"], ["move"], ["move"], ["load"], ["out"], ["tool", "load"], ["move"]]
    moves = [s for ins in r["program"] for s in ins["statements"] if s[0] == "move"]
    assert [m[4] for m in moves] == ["PTP", "PTP", "LIN", "LIN", "PTP", "PTP"]
    assert [m[7] for m in moves] == ["TOOL_default", "TOOL_default", "TOOL_gripper",
                                     "TOOL_gripper", "TOOL_gripper", "TOOL_default"]
    assert [m[8] for m in moves] == ["LOAD_default", "LOAD_default", "LOAD_gripper",
                                     "LOAD_gripper_part", "LOAD_gripper_part", "LOAD_default"]
    for row, m in enumerate(moves):
        if m[1] in r["decls"]:
            axes = np.array([r["decls"][m[1]][f"A{i}"] for i in range(1, 7)]) * DEG
            np.testing.assert_allclose(conv.to_internal(axes), data.qs[row], atol=TOL)
            continue
        pose = r["poses"][m[1]]
        np.testing.assert_allclose([pose[k] / 1000 for k in "XYZ"], data.p_BTcp[row], atol=TOL)
        np.testing.assert_allclose(matrix_of_zyx_deg([pose[k] for k in "ABC"]),
                                   matrix_of_quat(data.quat_BTcp[row]), atol=TOL)
        assert pose["S"] == data.kuka_status[row]
        q_c = conv.to_controller(data.qs[row])
        assert pose["T"] == sum(1 << i for i in range(6) if q_c[i] < 0)
        if m[4] == "LIN":   # the programmed TCP speed, m/s
            assert m[6] == pytest.approx(data.instructions[data.instructions.index(next(
                i for i in data.instructions if i.point == row))].tcp_speed, abs=1e-12)
    # Joint moves: $VEL_AXIS = $ACC_AXIS = the speed override in %, every axis.
    for row in (1, 4):
        ins = next(i for i in data.instructions if i.point == row)
        percent = max(1, math.floor(100 * ins.speed + 1e-9))
        assert moves[row][3] == {i + 1: percent for i in range(6)}
        assert moves[row][5] == {i + 1: percent for i in range(6)}
    outs = [s for ins in r["program"] for s in ins["statements"] if s[0] == "out"]
    assert outs == [("out", 1, True), ("out", 1, False)]
    waits = [s for ins in r["program"] for s in ins["statements"] if s[0] == "wait_input"]
    assert waits == [("wait_input", 3, True, 0.75)]
    # Tool frame and loads by hand: mm, deg, kg, kg·m², tool and payload as one body.
    assert r["frames"]["TOOL_gripper"] == pytest.approx(
        {"X": 10.0, "Y": 0.0, "Z": 160.0, "A": 90.0, "B": 0.0, "C": 0.0}, abs=1e-12)
    load = r["loads"]["LOAD_gripper_part"]
    assert load["M"] == pytest.approx(3.7)
    # The part's CoM is 40 mm beyond the TCP (10, 0, 160) mm.
    z = (1.2 * 70 + 2.5 * 200) / 3.7
    x = 2.5 * 10 / 3.7
    np.testing.assert_allclose([load["CM"][k] for k in "XYZ"], [x, 0, z], atol=1e-9)
    tool_only = r["loads"]["LOAD_gripper"]
    assert tool_only["M"] == 1.2
    np.testing.assert_allclose([tool_only["J"][k] for k in "XYZ"], [0.004, 0.005, 0.002],
                               atol=1e-15)


def test_urscript_every_instruction_in_place(tmp_path, six_axis):
    data, kin, conv = six_axis
    (path,) = export(data=data, format="urscript", path=tmp_path / "cell.script")
    r = parse_urscript(path.read_text())
    assert [ins["label"] for ins in r["program"]] == [i.label for i in data.instructions]
    assert [s[0] for s in r["init"]] == ["tcp", "payload"]
    np.testing.assert_allclose(r["init"][1][2], [0, 0, 0.02], atol=1e-15)
    assert _kinds(r["program"]) == [
        ["move"], ["move"], ["out"], ["tcp", "payload"], ["movel"], ["wait_input"],
        ["payload"], ["wait"], ["movel"], ["move"], ["payload"], ["out"], ["tcp", "payload"],
        ["move"]]
    stmts = [s for ins in r["program"] for s in ins["statements"] if s[0] in ("move", "movel")]
    for row, s in enumerate(stmts):
        if s[0] == "move":   # joints in rad, UR's (here ABB's) convention
            np.testing.assert_allclose(conv.to_internal(s[1]), data.qs[row], atol=TOL)
            continue
        pose = s[1]
        np.testing.assert_allclose(pose[:3], data.p_BTcp[row], atol=TOL)
        angle = np.linalg.norm(pose[3:])
        R = RotationMatrix(AngleAxis(angle, pose[3:] / angle)).matrix()
        np.testing.assert_allclose(R, matrix_of_quat(data.quat_BTcp[row]), atol=TOL)
        assert s[3] == pytest.approx({2: 0.25, 3: 0.1}[row], abs=1e-12)   # m/s
        assert s[2] == 2.0                                               # m/s²
    tcps = [s for ins in r["program"] for s in ins["statements"] if s[0] == "tcp"]
    np.testing.assert_allclose(tcps[0][1][:3], [0.01, 0, 0.16], atol=1e-15)
    np.testing.assert_allclose(tcps[0][1][3:], [0, 0, math.pi / 2], atol=1e-12)
    np.testing.assert_allclose(tcps[1][1], np.zeros(6), atol=1e-15)
    payloads = [s for ins in r["program"] for s in ins["statements"] if s[0] == "payload"]
    assert [p[1] for p in payloads] == [1.2, pytest.approx(3.7), 1.2, 0.5]
    np.testing.assert_allclose(payloads[1][2], [2.5 * 0.01 / 3.7, 0, (1.2 * 0.07 + 2.5 * 0.2)
                                                / 3.7], atol=1e-12)
    outs = [s for ins in r["program"] for s in ins["statements"] if s[0] == "out"]
    assert outs == [("out", 1, True), ("out", 1, False)]
    waits = [s for ins in r["program"] for s in ins["statements"] if s[0] == "wait_input"]
    assert waits == [("wait_input", 3, True, 0.75)]


def test_tool_data_is_required_and_named(tmp_path, six_axis):
    data, _, _ = six_axis
    with pytest.raises(ExportError, match=r"tools: rapid writes Cartesian targets"):
        export(data=dataclasses.replace(data, tools=None), format="rapid",
               path=tmp_path / "a.mod")
    with pytest.raises(ExportError, match=r"tool = 'gripper': not in tools"):
        export(data=dataclasses.replace(data, tools={"default": FLANGE}), format="krl",
               path=tmp_path / "a.src")
    bad = dataclasses.replace(data, payloads={"part": dataclasses.replace(PART, mass=0.0)})
    with pytest.raises(ExportError, match=r"payloads\['part'\]\.mass = 0\.0"):
        export(data=bad, format="urscript", path=tmp_path / "a.script")
    assert list(tmp_path.iterdir()) == []


def test_an_integer_ms_timeout_and_rounding(tmp_path, six_axis):
    """KRL's $TIMER counts ms: a 0.75 s timeout is -750; 0.1234 s rounds to 123 ms."""
    data, _, _ = six_axis
    instructions = [dataclasses.replace(i, wait=0.1234) if i.kind == "wait_input" else i
                    for i in data.instructions]
    dat, src = export(data=dataclasses.replace(data, instructions=instructions),
                      format="krl", path=tmp_path / "t.src")
    assert "$TIMER[1]=-123\n" in src.read_text()


@pytest.mark.parametrize("change, match", [
    ({"quat_BTcp": None}, r"p_BTcp and quat_BTcp: give both"),
    ({"confdata": np.zeros((2, 4))}, r"confdata: shape \(2, 4\), expected \(6, 4\)"),
    ({"kuka_status": np.zeros(7)}, r"kuka_status: shape \(7,\), expected \(6\)"),
    ({"cartesian": [True]}, r"cartesian: 1 entries for 6 points"),
    ({"joint_acceleration_limits": np.zeros(6)}, r"joint_acceleration_limits: must be > 0"),
    ({"tcp_accels": -np.ones(6)}, r"tcp_accels: peak speeds/accelerations must be >= 0"),
])
def test_bad_controller_fields_are_named(tmp_path, six_axis, change, match):
    data, _, _ = six_axis
    with pytest.raises(ExportError, match=match):
        export(data=dataclasses.replace(data, **change), format="rapid",
               path=tmp_path / "a.mod")


@pytest.mark.parametrize("k, change, match", [
    (2, {"signal": None}, r"instructions\[2\]: a set_output needs signal="),
    (2, {"wait": 0.5}, r"instructions\[2\]\.wait = 0\.5: a set_output holds for 0 s"),
    (7, {"signal": ExportSignal("grip", 1, True)}, r"instructions\[7\]: a wait has no signal"),
    (6, {"payload": "box"}, r"instructions\[6\]\.payload = 'box': not in payloads"),
    (5, {"signal": ExportSignal("present", -3, True)}, r"signal\.number = -3"),
])
def test_bad_instructions_are_named(tmp_path, six_axis, k, change, match):
    data, _, _ = six_axis
    instructions = list(data.instructions)
    instructions[k] = dataclasses.replace(instructions[k], **change)
    with pytest.raises(ExportError, match=match):
        export(data=dataclasses.replace(data, instructions=instructions), format="krl",
               path=tmp_path / "a.src")


def test_a_positioner_keeps_joint_targets_with_io(tmp_path):
    """A 3-joint positioner without tools: MoveAbsJ with tool0, PTP E6AXIS, movej;
    its outputs and input waits in place all the same."""
    from export_helpers import make_data
    data = make_data()
    instructions = [ExportInstruction(index=k, label=f"{k}: movej {name}",
                                      kind=kind, point=k)
                    for k, (kind, name) in enumerate(zip(data.move_kinds, data.point_names))]
    instructions.insert(2, ExportInstruction(
        index=90, label="90: set_output lamp = 1", kind="set_output",
        signal=ExportSignal("lamp", 7, True)))
    instructions.insert(3, ExportInstruction(
        index=91, label="91: wait_input go = 0 (timeout 2 s)", kind="wait_input", wait=2.0,
        signal=ExportSignal("go", 2, False)))
    data = dataclasses.replace(data, instructions=instructions)
    export(data=data, format="rapid", path=tmp_path / "p.mod")
    r = parse_rapid((tmp_path / "p.mod").read_text())
    moves = [s for ins in r["program"] for s in ins["statements"] if s[0] == "move"]
    assert {m[4] for m in moves} == {"MoveAbsJ"} and {m[5] for m in moves} == {"tool0"}
    assert not r["tools"] and not r["robtargets"]
    stmts = [s[1:] for ins in r["program"] for s in ins["statements"] if s[0] != "move"]
    assert stmts == [("lamp", True), ("go", False, 2.0, "crb_timed_out")]
    dat, src = export(data=data, format="krl", path=tmp_path / "p.src")
    k = parse_krl(dat.read_text(), src.read_text(), "p")
    assert not k["frames"] and not k["loads"] and "$TOOL" not in src.read_text()
    assert [s for ins in k["program"] for s in ins["statements"] if s[0] != "move"] == [
        ("out", 7, True), ("wait_input", 2, False, 2.0)]
    (path,) = export(data=data, format="urscript", path=tmp_path / "p.script")
    u = parse_urscript(path.read_text())
    assert u["init"] == []
    assert [s for ins in u["program"] for s in ins["statements"]
            if s[0] not in ("move",)] == [("out", 7, True), ("wait_input", 2, False, 2.0)]


def test_export_tool_and_payload_of_the_cell_specs():
    """A ToolSpec / PayloadConfig by hand: rpy_deg (0, 0, 90) is the quaternion
    (cos 45°, 0, 0, sin 45°); no p_com is the middle of the tool; the inertia list
    [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] is the symmetric matrix."""
    from crobots_drake.export.program_data import export_payload, export_tool
    from crobots_drake.robot.spec import ToolSpec
    from crobots_drake.workcell.equipment import PayloadConfig
    tool = export_tool(ToolSpec(p_WristTcp=[0, 0, 0.2], rpy_deg=[0, 0, 90], mass=1.0))
    np.testing.assert_allclose(tool.quat_FlangeTcp, [math.sqrt(0.5), 0, 0, math.sqrt(0.5)],
                               atol=1e-15)
    np.testing.assert_allclose(tool.p_com, [0, 0, 0.1], atol=1e-15)
    np.testing.assert_array_equal(tool.inertia, np.zeros((3, 3)))
    tool = export_tool(ToolSpec(p_WristTcp=[0, 0, 0.2], mass=1.0, p_com=[0.01, 0, 0.05],
                                inertia=[0.004, 0.005, 0.006, 0.001, 0.0, -0.0005]))
    np.testing.assert_allclose(tool.p_com, [0.01, 0, 0.05])
    np.testing.assert_allclose(tool.inertia, [[0.004, 0.001, 0.0], [0.001, 0.005, -0.0005],
                                              [0.0, -0.0005, 0.006]])
    bare = export_tool(None)
    assert bare.mass == 0.0 and list(bare.quat_FlangeTcp) == [1, 0, 0, 0]
    load = export_payload(PayloadConfig(mass=2.5, p_com=[0, 0, 0.04]))
    assert load.mass == 2.5 and not load.inertia.any()
    np.testing.assert_allclose(load.p_com, [0, 0, 0.04])


@pytest.mark.parametrize("wrist, z_mass", [("spherical", 0.1), ("none", 0.0)])
def test_the_specs_payload_is_part_of_the_own_tool(wrist, z_mass):
    """RobotSpec.payload (2 kg) sits at the TCP (a robot with a wrist) or at the
    wrist (without one): with the 1 kg tool's CoM at 50 mm, 3 kg at the mean."""
    import types

    from crobots_drake.export.program_data import _own_tool
    from crobots_drake.robot.spec import ToolSpec
    spec = types.SimpleNamespace(tool=ToolSpec(p_WristTcp=[0, 0, 0.1], mass=1.0),
                                 payload=2.0, wrist=wrist)
    tool = _own_tool(types.SimpleNamespace(spec=spec))
    z = (1.0 * 0.05 + 2.0 * z_mass) / 3.0
    assert tool.mass == 3.0
    np.testing.assert_allclose(tool.p_com, [0, 0, z], atol=1e-15)
    izz_free = 1.0 * (0.05 - z) ** 2 + 2.0 * (z_mass - z) ** 2
    np.testing.assert_allclose(tool.inertia, np.diag([izz_free, izz_free, 0]), atol=1e-15)
