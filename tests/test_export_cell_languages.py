"""A six-axis cell's verified program, exported to RAPID, KRL and URScript, read back.

The cell is a copy of workcells/kr6_r700_pick with the robot's base moved
and turned (X_WB: 20 mm, -10 mm, yaw 5 deg), a gripper output and a
part-present input, and a program with ``set_output``, ``wait_input`` and a
movel at ``tcp_speed_mm_s``. References, each independent of the writers:

- the taught points re-read from the YAML text, put in the base frame with
  the X_WB written here (numpy), for every Cartesian target (robtarget,
  E6POS, ``p[...]``) to 1e-6 m / 1e-6 rad;
- the exported joint values (KUKA's convention) turned back with
  ``convention.to_internal`` and put through the scene's Drake plant (its
  ``tcp`` frame): they reproduce the Cartesian targets of the same rows;
- the cell's home / joint targets in KUKA's degrees, from the YAML text;
- the program's waits, signals (numbers and names from the YAML) and
  programmed TCP speed; the instruction labels of the timed cycle.
"""

import dataclasses
import math
import shutil

import numpy as np
import pytest
import yaml
from conftest import WORKCELLS, drake_tcp_W
from robot_languages import parse_krl, parse_rapid, parse_urscript

from crobots_drake.export import export, make_export_data
from crobots_drake.planning.cycle import plan_cycle
from crobots_drake.program import load_program, resolve_program

DEG = math.pi / 180.0
TOL = 1e-6
YAW = 5.0 * DEG
T_WB = np.array([0.02, -0.01, 0.0])
R_WB = np.array([[math.cos(YAW), -math.sin(YAW), 0], [math.sin(YAW), math.cos(YAW), 0],
                 [0, 0, 1.0]])
SIGNALS = """outputs:
  gripper_close: {number: 1, controller_name: doGrip}
inputs:
  part_present: {number: 3}
"""


def Ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def Rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def Rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def q_matrix(q):
    w, x, y, z = np.asarray(q) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rotvec_matrix(r):
    angle = np.linalg.norm(r)
    k = np.asarray(r) / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


@dataclasses.dataclass
class StandInReport:
    ok: bool = True

    def summary_line(self):
        return "OK: stand-in check"


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cell") / "kr6_io"
    shutil.copytree(WORKCELLS / "kr6_r700_pick", folder)
    w = (folder / "workcell.yaml").read_text()
    old = "  X_WB: {translation: [0, 0, 0]}"
    assert old in w
    w = w.replace(old, "  X_WB: {translation: [0.02, -0.01, 0.0], rotation: !Rpy {deg: [0, 0, 5]}}")
    (folder / "workcell.yaml").write_text(w + SIGNALS)
    p = (folder / "program.yaml").read_text()
    edits = [("  - wait: 0.3            # s: close the gripper\n",
              "  - set_output: {name: gripper_close, value: true}\n"
              "  - wait_input: {name: part_present, value: true, timeout: 0.75}\n"
              "  - wait: 0.3            # s: close the gripper\n"),
             ("  - movel: at_place\n    speed: 0.1\n",
              "  - movel: at_place\n    speed: 0.1\n    tcp_speed_mm_s: 150\n"),
             ("  - wait: 0.3            # s: open the gripper\n",
              "  - set_output: {name: gripper_close, value: false}\n"
              "  - wait: 0.3            # s: open the gripper\n")]
    for old, new in edits:
        assert old in p
        p = p.replace(old, new, 1)
    (folder / "program.yaml").write_text(p)
    from crobots_drake.workcell.scene import MakeScene
    scene = MakeScene(workcell=folder)
    program = resolve_program(program=load_program(folder / "program.yaml"), scene=scene)
    cycle = plan_cycle(scene=scene, program=program)
    data = make_export_data(scene=scene, cycle=cycle, report=StandInReport(),
                            source=f"workcell {folder}")
    out = tmp_path_factory.mktemp("out")
    files = {"rapid": export(data=data, format="rapid", path=out / "io.mod"),
             "krl": export(data=data, format="krl", path=out / "io.src"),
             "urscript": export(data=data, format="urscript", path=out / "io.script")}
    taught = yaml.safe_load(p)
    cell_yaml = yaml.safe_load(w.replace("!Rpy", ""))
    return {"scene": scene, "cycle": cycle, "data": data, "files": files,
            "taught": taught, "cell": cell_yaml}


def taught_pose_B(cell, name):
    """(R_BTcp, p_BTcp) of a taught point from the YAML: rpy_deg = Rz(y) Ry(p) Rx(r)."""
    point = cell["taught"]["points"][name]
    r, p, y = np.radians(point["rpy_deg"])
    R_W = Rz(y) @ Ry(p) @ Rx(r)
    return R_WB.T @ R_W, R_WB.T @ (np.array(point["xyz"]) - T_WB)


def fk_B(cell, q_controller):
    """Drake's tcp frame (base frame) at controller joint values (rad)."""
    conv = cell["scene"].robot.convention
    R_W, p_W = drake_tcp_W(cell["scene"], conv.to_internal(np.asarray(q_controller)))
    return R_WB.T @ R_W, R_WB.T @ (p_W - T_WB)


def labels(cell):
    return [seg.label for seg in cell["cycle"].segments]


def targets_of(cell):
    """[(instruction kind, point name)] of the moves, from the program YAML."""
    out = []
    for ins in cell["taught"]["instructions"]:
        for kind in ("home", "movej", "movel"):
            if kind in ins:
                out.append((kind, "home" if kind == "home" else ins[kind]))
    return out


def test_rapid_reads_back_as_the_program(cell):
    text = cell["files"]["rapid"][0].read_text()
    r = parse_rapid(text)
    assert [ins["label"] for ins in r["program"]] == labels(cell)
    moves = [s for ins in r["program"] for s in ins["statements"] if s[0] == "move"]
    home = cell["cell"]["home"]
    for (kind, name), m in zip(targets_of(cell), moves, strict=True):
        point = cell["taught"]["points"].get(name, {})
        if "rpy_deg" in point:
            assert m[4] == ("MoveL" if kind == "movel" else "MoveJ")
            t = r["robtargets"][m[1]]
            R, p = taught_pose_B(cell, name)
            np.testing.assert_allclose(t["trans"] / 1000, p, atol=TOL)
            np.testing.assert_allclose(q_matrix(t["rot"]), R, atol=TOL)
        else:
            assert m[4] == "MoveAbsJ"
            joints = home if name == "home" else point["joints"]
            np.testing.assert_allclose(
                r["targets"][m[1]], [joints[f"j{i}_deg"] for i in range(1, 7)], atol=1e-9)
    assert [s[1:] for ins in r["program"] for s in ins["statements"]
            if s[0] in ("set", "wait_input", "wait")] == [
        ("doGrip", True), ("part_present", True, 0.75, "crb_timed_out"), (0.3,),
        ("doGrip", False), (0.3,)]
    # The movel at tcp_speed_mm_s 150: ABB's predefined v150.
    (at_place,) = [m for (k, n), m in zip(targets_of(cell), moves) if n == "at_place"]
    assert at_place[2] == "v150"
    header = "\n".join(ln for ln in text.splitlines() if ln.strip().startswith("!"))
    assert "cell: kr6_r700_pick" in header and "date: " in header and "verified: yes" in header


def test_krl_reads_back_as_the_program(cell):
    dat, src = cell["files"]["krl"]
    r = parse_krl(dat.read_text(), src.read_text(), "io")
    assert [ins["label"] for ins in r["program"]] == labels(cell)
    moves = [s for ins in r["program"] for s in ins["statements"] if s[0] == "move"]
    status = {"front-up": 2, "back-down": 3, "front-down": 0, "back-up": 1}
    kin = cell["scene"].kinematics
    for (kind, name), m, seg in zip(targets_of(cell), moves,
                                    [s for s in cell["cycle"].segments if s.instruction.is_move],
                                    strict=True):
        point = cell["taught"]["points"].get(name, {})
        if "rpy_deg" in point:
            assert m[4] == ("LIN" if kind == "movel" else "PTP")
            pose = r["poses"][m[1]]
            R, p = taught_pose_B(cell, name)
            np.testing.assert_allclose([pose[k] / 1000 for k in "XYZ"], p, atol=TOL)
            a, b, c = (pose[k] * DEG for k in "ABC")
            np.testing.assert_allclose(Rz(a) @ Ry(b) @ Rx(c), R, atol=TOL)
            # S: the verified branch (crobots_drake.robot.opw's table); T: negative axes.
            arm, flip = kin.branch_of(seg.q_end).rsplit("-", 1)
            assert pose["S"] == status[arm] + (4 if flip == "flip" else 0)
            q_kuka = cell["scene"].robot.convention.to_controller(seg.q_end)
            assert pose["T"] == sum(1 << i for i in range(6) if q_kuka[i] < 0)
        else:
            assert m[4] == "PTP"
            joints = cell["cell"]["home"] if name == "home" else point["joints"]
            np.testing.assert_allclose([r["decls"][m[1]][f"A{i}"] for i in range(1, 7)],
                                       [joints[f"j{i}_deg"] for i in range(1, 7)], atol=1e-9)
        if name == "at_place":
            assert m[6] == pytest.approx(0.15, abs=1e-12)     # $VEL.CP, m/s
    stmts = [s for ins in r["program"] for s in ins["statements"]
             if s[0] in ("out", "wait_input", "wait")]
    assert stmts == [("out", 1, True), ("wait_input", 3, True, 0.75), ("wait", 0.3),
                     ("out", 1, False), ("wait", 0.3)]
    assert r["init"][0] == "BAS(#INITMOV,0)"
    assert r["frames"]["TOOL_default"] == pytest.approx(
        {"X": 0, "Y": 0, "Z": 100.0, "A": 0, "B": 0, "C": 0}, abs=1e-12)
    assert r["loads"]["LOAD_default"]["M"] == 0.5


def test_urscript_joints_reproduce_the_cartesian_targets(cell):
    """URScript's movej joints (KUKA's convention, rad) through Drake's plant give
    the robtarget of the same row; its movel p[] are the taught poses."""
    rapid = parse_rapid(cell["files"]["rapid"][0].read_text())
    rmoves = [s for ins in rapid["program"] for s in ins["statements"] if s[0] == "move"]
    ur = parse_urscript(cell["files"]["urscript"][0].read_text())
    assert [ins["label"] for ins in ur["program"]] == labels(cell)
    umoves = [s for ins in ur["program"] for s in ins["statements"] if s[0] in ("move", "movel")]
    checked = 0
    for (kind, name), rm, um in zip(targets_of(cell), rmoves, umoves, strict=True):
        if um[0] == "movel":
            R, p = taught_pose_B(cell, name)
            np.testing.assert_allclose(um[1][:3], p, atol=TOL)
            np.testing.assert_allclose(rotvec_matrix(um[1][3:]), R, atol=TOL)
            if name == "at_place":
                assert um[3] == pytest.approx(0.15, abs=1e-12)
            continue
        R, p = fk_B(cell, um[1])
        if rm[4] == "MoveJ":
            t = rapid["robtargets"][rm[1]]
            np.testing.assert_allclose(p, t["trans"] / 1000, atol=TOL)
            np.testing.assert_allclose(R, q_matrix(t["rot"]), atol=TOL)
        else:
            # A joint target: the same joints, ABB axes in deg and UR's in rad.
            np.testing.assert_allclose(rapid["targets"][rm[1]] * DEG, um[1], atol=TOL)
        checked += 1
    assert checked == 5
    stmts = [s for ins in ur["program"] for s in ins["statements"]
             if s[0] in ("out", "wait_input", "wait")]
    assert stmts == [("out", 1, True), ("wait_input", 3, True, 0.75), ("wait", 0.3),
                     ("out", 1, False), ("wait", 0.3)]
    assert [s[0] for s in ur["init"]] == ["tcp", "payload"]
    np.testing.assert_allclose(ur["init"][0][1], [0, 0, 0.1, 0, 0, 0], atol=1e-15)
    assert ur["init"][1][1] == 0.5


def test_the_verified_joints_reach_every_exported_pose(cell):
    """Each Cartesian row's verified joints (the cycle's) through Drake's plant:
    the pose all three files carry."""
    data = cell["data"]
    conv = cell["scene"].robot.convention
    for row in range(data.num_points):
        if not data.is_cartesian(row):
            continue
        R, p = fk_B(cell, conv.to_controller(cell["data"].qs[row]))
        np.testing.assert_allclose(p, data.p_BTcp[row], atol=TOL)
        np.testing.assert_allclose(R, q_matrix(data.quat_BTcp[row]), atol=TOL)


def test_rapid_confdata_is_the_verified_branch(tmp_path):
    """The IRB 2400 weld cell: each robtarget's cfx is its verified IK branch's
    (crobots_drake.robot.opw's table), cf1/cf4/cf6 the quadrants of axes 1, 4, 6,
    and its pose the taught one (X_WB is the identity there)."""
    from crobots_drake.workcell.scene import MakeScene
    folder = WORKCELLS / "irb2400_weld"
    scene = MakeScene(workcell=folder)
    program = resolve_program(program=load_program(folder / "program.yaml"), scene=scene)
    cycle = plan_cycle(scene=scene, program=program)
    data = make_export_data(scene=scene, cycle=cycle, report=StandInReport())
    (path,) = export(data=data, format="rapid", path=tmp_path / "weld.mod")
    r = parse_rapid(path.read_text())
    taught = yaml.safe_load((folder / "program.yaml").read_text())["points"]
    cfx = {"front-up-noflip": 0, "front-up-flip": 1, "front-down-noflip": 2,
           "front-down-flip": 3, "back-down-noflip": 4, "back-down-flip": 5,
           "back-up-noflip": 6, "back-up-flip": 7}
    segments = [s for s in cycle.segments if s.instruction.is_move]
    moves = [s for ins in r["program"] for s in ins["statements"] if s[0] == "move"]
    seen = 0
    for seg, m in zip(segments, moves, strict=True):
        if m[4] == "MoveAbsJ":
            continue
        t = r["robtargets"][m[1]]
        q = seg.q_end
        assert t["conf"] == [*(math.floor(q[i] / (math.pi / 2)) for i in (0, 3, 5)),
                             cfx[scene.kinematics.branch_of(q)]]
        point = taught[seg.instruction.target]
        r_, p_, y_ = np.radians(point["rpy_deg"])
        np.testing.assert_allclose(t["trans"] / 1000, point["xyz"], atol=TOL)
        np.testing.assert_allclose(q_matrix(t["rot"]), Rz(y_) @ Ry(p_) @ Rx(r_), atol=TOL)
        seen += 1
    assert seen == 4
    assert [m[4] for m in moves] == ["MoveAbsJ", "MoveJ", "MoveL", "MoveL", "MoveL", "MoveAbsJ"]


def test_a_scara_without_branch_codes(tmp_path):
    """The 4-axis SCARA cell has no ABB/KUKA configuration codes: its joint moves
    stay jointtargets / E6AXIS, and each MoveL robtarget / LIN E6POS is the pose
    Drake's plant gives at the verified joints (in the base frame)."""
    from crobots_drake.workcell.scene import MakeScene
    folder = WORKCELLS / "scara4_assembly"
    scene = MakeScene(workcell=folder)
    program = resolve_program(program=load_program(folder / "program.yaml"), scene=scene)
    cycle = plan_cycle(scene=scene, program=program)
    data = make_export_data(scene=scene, cycle=cycle, report=StandInReport())
    assert data.confdata is None and data.kuka_status is None
    (mod,) = export(data=data, format="rapid", path=tmp_path / "s.mod")
    dat, src = export(data=data, format="krl", path=tmp_path / "s.src")
    r = parse_rapid(mod.read_text())
    k = parse_krl(dat.read_text(), src.read_text(), "s")
    X = scene.X_WB
    segments = [s for s in cycle.segments if s.instruction.is_move]
    rm = [s for ins in r["program"] for s in ins["statements"] if s[0] == "move"]
    km = [s for ins in k["program"] for s in ins["statements"] if s[0] == "move"]
    lines = 0
    for seg, a, b in zip(segments, rm, km, strict=True):
        if seg.instruction.kind != "movel":
            assert a[4] == "MoveAbsJ" and b[4] == "PTP" and b[1] in k["decls"]
            continue
        assert a[4] == "MoveL" and b[4] == "LIN"
        R_W, p_W = drake_tcp_W(scene, seg.q_end)
        R_B = X.rotation().matrix().T @ R_W
        p_B = X.rotation().matrix().T @ (p_W - X.translation())
        t = r["robtargets"][a[1]]
        np.testing.assert_allclose(t["trans"] / 1000, p_B, atol=TOL)
        np.testing.assert_allclose(q_matrix(t["rot"]), R_B, atol=TOL)
        q = seg.q_end
        assert t["conf"] == [math.floor(q[0] / (math.pi / 2)), math.floor(q[3] / (math.pi / 2)),
                             0, 0]
        pose = k["poses"][b[1]]
        np.testing.assert_allclose([pose[c] / 1000 for c in "XYZ"], p_B, atol=TOL)
        a_, b_, c_ = (pose[c] * DEG for c in "ABC")
        np.testing.assert_allclose(Rz(a_) @ Ry(b_) @ Rx(c_), R_B, atol=TOL)
        lines += 1
    assert lines >= 2
