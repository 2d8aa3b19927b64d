"""Tools and payloads (``tool: NAME``, ``payload: NAME``) in IK, timing,
the simulation and the report (crobots_drake.workcell.loads).

References, each independent of the code under test:

- the payload's and the tool's gravity torques and mass-matrix diagonal
  against the rigid-body closed forms τ_j = a_j · ((p_Cm − o_j) × m g) and
  ΔM_jj = m |a_j × (p_Cm − o_j)|² + a_jᵀ I_W a_j, with the joint axes a_j,
  origins o_j and the TCP/flange frames from Drake's own frames;
- the TCP after a tool change: Drake's ``tcp`` frame of the new tool's plant
  at the solved joints is the taught pose (1e-9);
- timing: the heavy payload's move is torque-limited (Drake's inverse
  dynamics along the path reach the effort limit) and slower;
- simulation: the simulated holding torque before and after the pickup is
  Drake's gravity of the unloaded and the loaded arm, and their difference
  the closed form above.
"""

import shutil

import numpy as np
import pytest

from conftest import WORKCELLS, assert_one_line_error, crobots

G = 9.81

PROGRAM = """\
name: loads
points:
  above_pick:  {xyz: [0.32, -0.25, 0.30], rpy_deg: [0, 180, 0]}
  above_place: {xyz: [0.32, 0.25, 0.30], rpy_deg: [0, 180, 0]}
instructions:
  - home: true
  - tool: gripper
  - movej: above_pick
  - wait: 0.4
  - payload: part
  - wait: 0.4
  - movej: above_place
"""

HEAVY = """\
  heavy:                             # torque-limits the IRB 120's wrist (15 N·m)
    mass: 15.0
    p_com: [0, 0, 0.03]
    inertia: [0.002, 0.002, 0.002, 0, 0, 0]
"""


def _cell(folder, *, program=PROGRAM, extra_payload=True, edit=None):
    shutil.copytree(WORKCELLS / "pick_place_io", folder)
    text = (folder / "workcell.yaml").read_text()
    if extra_payload:
        text = text.replace("payloads:\n", "payloads:\n" + HEAVY, 1)
    if edit is not None:
        text = edit(text)
    (folder / "workcell.yaml").write_text(text)
    (folder / "program.yaml").write_text(program)
    return folder


@pytest.fixture(scope="module")
def loaded(tmp_path_factory):
    """(session, program, cycle) of the test program on the example cell."""
    from crobots_drake.pipeline import open_session
    from crobots_drake.pipeline.plan import plan
    folder = _cell(tmp_path_factory.mktemp("loads") / "cell")
    session = open_session(workcell=folder)
    planned = plan(session)
    assert planned.ok, planned.failure
    return session, planned.program, planned.cycle


def _scene(session, tool, payload):
    from crobots_drake.workcell.loads import scene_for_load
    return scene_for_load(session.scene, tool=tool, payload=payload)


def _gravity_and_mass(scene, q):
    plant = scene.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, scene.robot_instance, q)
    return plant.CalcGravityGeneralizedForces(context), plant.CalcMassMatrix(context), context


def _joint_axes(scene, context):
    """[(a_W (3,), o_W (3,))] of the robot's revolute joints, plant order (Drake's frames)."""
    plant = scene.plant
    out = []
    for j in plant.GetJointIndices(scene.robot_instance):
        joint = plant.get_joint(j)
        if joint.num_positions() != 1:
            continue
        X_WJ = joint.frame_on_child().CalcPoseInWorld(context)
        out.append((joint.velocity_start(),
                    X_WJ.rotation().matrix() @ np.asarray(joint.revolute_axis()),
                    X_WJ.translation()))
    return [(a, o) for _, a, o in sorted(out, key=lambda t: t[0])]


def _rigid_body_reference(axes, *, mass, p_WCm, I_W):
    """(Δτ_g (n,), ΔM diagonal (n,)) of a rigid body on the last link."""
    F = np.array([0.0, 0.0, -mass * G])
    tau = np.array([a @ np.cross(p_WCm - o, F) for a, o in axes])
    m_diag = np.array([mass * np.sum(np.cross(a, p_WCm - o) ** 2) + a @ I_W @ a
                       for a, o in axes])
    return tau, m_diag


def _q_of(program, label):
    return next(i.q for i in program.instructions if i.label.endswith(label))


def test_payload_gravity_and_inertia_are_the_rigid_body_closed_form(loaded):
    session, program, _ = loaded
    cell = session.scene.config
    part = cell.payloads["part"]
    q = _q_of(program, "movej above_pick")
    tool_scene = _scene(session, "gripper", None)
    part_scene = _scene(session, "gripper", "part")
    g0, M0, _ = _gravity_and_mass(tool_scene, q)
    g1, M1, context = _gravity_and_mass(part_scene, q)
    X_WTcp = part_scene.plant.GetFrameByName("tcp").CalcPoseInWorld(context)
    R = X_WTcp.rotation().matrix()
    p_WCm = X_WTcp.multiply(np.array(part.p_com))
    I_T = np.array([[3.3e-4, 0, 0], [0, 3.3e-4, 0], [0, 0, 4.2e-4]])
    tau, m_diag = _rigid_body_reference(_joint_axes(part_scene, context), mass=part.mass,
                                        p_WCm=p_WCm, I_W=R @ I_T @ R.T)
    np.testing.assert_allclose(g1 - g0, tau, atol=1e-9)
    np.testing.assert_allclose(np.diag(M1 - M0), m_diag, rtol=1e-9, atol=1e-12)
    # The load is real: the shoulder feels its m g r (r = the CoM's reach, m).
    assert abs(tau[1]) > 0.5 * part.mass * G * 0.2


def test_tool_mass_com_and_inertia_are_honoured(loaded):
    session, program, _ = loaded
    tool = session.scene.config.tools["gripper"]
    q = _q_of(program, "movej above_pick")
    g0, M0, _ = _gravity_and_mass(session.scene, q)          # no tool (the flange)
    tool_scene = _scene(session, "gripper", None)
    g1, M1, context = _gravity_and_mass(tool_scene, q)
    X_WF = tool_scene.plant.GetFrameByName("flange").CalcPoseInWorld(context)
    R = X_WF.rotation().matrix()
    ixx, iyy, izz = tool.inertia[:3]
    tau, m_diag = _rigid_body_reference(
        _joint_axes(tool_scene, context), mass=tool.mass,
        p_WCm=X_WF.multiply(np.array(tool.p_com)), I_W=R @ np.diag([ixx, iyy, izz]) @ R.T)
    np.testing.assert_allclose(g1 - g0, tau, atol=1e-9)
    np.testing.assert_allclose(np.diag(M1 - M0), m_diag, rtol=1e-9, atol=1e-12)


def test_tool_change_solves_targets_for_the_new_tcp(loaded):
    from crobots_drake.orientation import rotation_from_rpy_deg
    session, program, _ = loaded
    ins = next(i for i in program.instructions if i.label.endswith("movej above_pick"))
    assert ins.tool == "gripper" and ins.payload is None
    tool_scene = _scene(session, "gripper", None)
    for scene, off in ((tool_scene, 0.0), (session.scene, 0.10)):
        plant = scene.plant
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, scene.robot_instance, ins.q)
        X = plant.GetFrameByName("tcp", scene.robot_instance).CalcPoseInWorld(context)
        # The gripper's TCP is at the taught pose; the bare flange 0.10 m above it.
        np.testing.assert_allclose(X.translation(), [0.32, -0.25, 0.30 + off], atol=1e-9)
        np.testing.assert_allclose(X.rotation().matrix(), rotation_from_rpy_deg([0, 180, 0]),
                                   atol=1e-9)


def test_instructions_carry_their_load_and_scenes_are_cached(loaded):
    session, program, cycle = loaded
    loads = [(i.label, i.tool, i.payload) for i in program.instructions]
    assert loads[0] == ("0: home home", "default", None)
    assert loads[1][1:] == ("gripper", None) and loads[4][1:] == ("gripper", "part")
    assert loads[-1][1:] == ("gripper", "part")
    assert _scene(session, "gripper", "part") is _scene(session, "gripper", "part")
    assert _scene(session, "default", None) is session.scene
    body = _scene(session, "gripper", "part").plant.GetBodyByName("part")
    assert body.default_mass() == pytest.approx(1.0)


def test_heavy_payload_move_is_torque_limited_and_slower(tmp_path):
    from pydrake.multibody.tree import MultibodyForces
    from crobots_drake.pipeline import open_session
    from crobots_drake.pipeline.plan import plan
    durations, peaks = {}, {}
    for payload in ("part", "heavy"):
        text = PROGRAM.replace("payload: part", f"payload: {payload}")
        session = open_session(workcell=_cell(tmp_path / payload, program=text))
        planned = plan(session)
        assert planned.ok, planned.failure
        seg = planned.cycle.segments[-1]
        durations[payload] = seg.duration
        # Drake's inverse dynamics along the move, in the heavy and the light plant.
        ts = np.linspace(0.0, seg.path.duration, 801)
        q, qd, qdd = seg.path.sample(ts)
        limit = session.scene.robot.effort_limits
        for name in ("part", "heavy"):
            scene = _scene(session, "gripper", name)
            plant = scene.plant
            context = plant.CreateDefaultContext()
            none = MultibodyForces(plant)   # no applied forces: M q̈ + C q̇
            worst = 0.0
            for k in range(len(ts)):
                plant.SetPositionsAndVelocities(context, np.concatenate([q[k], qd[k]]))
                tau = plant.CalcInverseDynamics(context, qdd[k], none)
                tau = tau - plant.CalcGravityGeneralizedForces(context)
                worst = max(worst, float(np.max(np.abs(tau) / limit)))
            peaks[(payload, name)] = worst
    assert durations["heavy"] > durations["part"] * 1.05
    # Timed with the heavy payload, the move is at its torque limit ...
    assert 0.98 < peaks[("heavy", "heavy")] <= 1.0 + 1e-3
    # ... which the same path does not reach with the light one.
    assert peaks[("heavy", "part")] < 0.98


@pytest.mark.slow
def test_simulated_holding_torque_changes_at_the_pickup(loaded):
    from crobots_drake.pipeline.simulate import load_pieces, simulate_program
    session, program, cycle = loaded
    report = simulate_program(session=session, cycle=cycle)
    assert report.error is None and report.tracking_ok, report.first_problem()
    pieces = load_pieces(cycle, cycle.duration + 0.5)
    # (home takes no time: the program starts there.)
    assert [p[2:] for p in pieces] == [("gripper", None), ("gripper", "part")]
    pick = next(s for s in cycle.segments if s.instruction.kind == "payload")
    t_pick = pick.t_start
    assert pieces[1][0] == pytest.approx(t_pick)
    r = report.result
    before = (r.ts > t_pick - 0.15) & (r.ts < t_pick - 0.01)
    after = (r.ts > t_pick + 0.25) & (r.ts < t_pick + 0.39)
    # Gravity where the simulated arm is (within its tracking error of the target).
    g_tool, _, _ = _gravity_and_mass(_scene(session, "gripper", None),
                                     r.q[before].mean(axis=0))
    g_part, _, context = _gravity_and_mass(_scene(session, "gripper", "part"),
                                           r.q[after].mean(axis=0))
    tau_before = r.tau_total[before].mean(axis=0)
    tau_after = r.tau_total[after].mean(axis=0)
    # Holding still, the drives carry gravity: −τ_g of the arm without and with the part.
    np.testing.assert_allclose(tau_before, -g_tool, rtol=1e-4, atol=2e-3)
    np.testing.assert_allclose(tau_after, -g_part, rtol=1e-4, atol=2e-3)
    scene = _scene(session, "gripper", "part")
    X_WTcp = scene.plant.GetFrameByName("tcp").CalcPoseInWorld(context)
    tau_ref, _ = _rigid_body_reference(
        _joint_axes(scene, context), mass=1.0, p_WCm=X_WTcp.multiply(np.array([0, 0, 0.02])),
        I_W=np.zeros((3, 3)))
    np.testing.assert_allclose(tau_after - tau_before, -tau_ref, rtol=1e-3, atol=3e-3)
    # The change is at the pickup: the first torque after it is already the new one.
    k = int(np.searchsorted(r.ts, t_pick + 1e-9))
    assert abs((r.tau_total[k] - tau_before)[1] + tau_ref[1]) < 0.05 * abs(tau_ref[1])
    # The report names each instruction's load.
    data = report.check.to_dict()["instructions"]
    assert data[4]["payload"] == "part" and data[4]["tool"] == "gripper"


# -- the certified check with the payload's geometry ------------------------------

BAR = """\
  - name: bar                        # top at z = 0.28: under the TCP line at 0.30
    box: {size: [0.10, 0.04, 0.02]}
    X_WO: {translation: [0.32, 0.0, 0.27]}
    color: [0.8, 0.2, 0.2, 1]
"""

CARRY = """\
name: carry
points:
  above_pick:  {xyz: [0.32, -0.25, 0.30], rpy_deg: [0, 180, 0]}
  above_place: {xyz: [0.32, 0.25, 0.30], rpy_deg: [0, 180, 0]}
instructions:
  - home: true
  - tool: gripper
  - movej: above_pick
  - payload: part
  - DROP
  - movel: above_place
"""


@pytest.fixture(scope="module")
def bar_cell(tmp_path_factory):
    return _cell(tmp_path_factory.mktemp("bar") / "cell", program=CARRY,
                 edit=lambda t: t.replace("obstacles:\n", "obstacles:\n" + BAR, 1))


def test_payload_box_hits_what_the_tool_clears(bar_cell):
    import json
    program = bar_cell / "program.yaml"
    program.write_text(CARRY.replace("  - DROP\n", ""))
    proc = crobots("check", bar_cell, program, "--json")
    assert proc.returncode == 1, proc.stderr
    data = json.loads(proc.stdout)
    first = data["first_collision"]
    assert first["instruction"] == "4: movel above_place"
    assert sorted(first["bodies"]) == ["bar", "part"]
    line = data["instructions"][4]
    assert line["tool"] == "gripper" and line["payload"] == "part"
    # By hand: the box's bottom is 40 mm below the TCP line (z = 0.26 m), the
    # bar's top at 0.28 m: 20 mm deep (the search's accuracy: 10 % of it).
    assert line["min_clearance"] == pytest.approx(-0.020, abs=2e-3)
    # Dropped first (payload: none), the same line clears the bar: the tool
    # cylinder ends 20 mm above its top.
    program.write_text(CARRY.replace("DROP", "payload: none"))
    proc = crobots("check", bar_cell, program, "--json")
    assert proc.returncode == 0, proc.stdout[-2000:]
    data = json.loads(proc.stdout)
    line = data["instructions"][5]
    assert line["payload"] is None and line["collision"] is None
    assert "part" not in line["min_clearance_bodies"]


# -- bad input ----------------------------------------------------------------------


@pytest.mark.parametrize("edit, expect", [
    (lambda t: t.replace("    mass: 1.0 ", "    mass: .nan "), "payloads.part.mass"),
    (lambda t: t.replace("    mass: 1.0 ", "    mass: -1.0 "), "payloads.part.mass"),
    (lambda t: t.replace("[0.00033, 0.00033, 0.00042, 0, 0, 0]",
                         "[0.0001, 0.0001, 0.001, 0, 0, 0]"), "payloads.part.inertia"),
    (lambda t: t.replace("[0.0008, 0.0008, 0.0004, 0, 0, 0]", "[0.0008, 0.0008]"),
     "tools.gripper.inertia"),
    (lambda t: t.replace("p_WristTcp: [0, 0, 0.10]", "p_WristTcp: [0, 0, 3.0]"),
     "tools.gripper.p_WristTcp"),
])
def test_bad_equipment_is_exit_2_naming_file_line_key(tmp_path, edit, expect):
    folder = _cell(tmp_path / "cell", extra_payload=False, edit=edit)
    err = assert_one_line_error(crobots("check", folder))
    assert "workcell.yaml:" in err and expect in err, err


def test_unknown_tool_is_exit_2_naming_the_program_line(tmp_path):
    folder = _cell(tmp_path / "cell", program=PROGRAM.replace("tool: gripper", "tool: wrench"))
    err = assert_one_line_error(crobots("check", folder))
    assert "program.yaml:7: instructions[1].tool" in err and "'wrench'" in err, err


def test_tool_change_on_a_robot_file_is_refused(tmp_path):
    folder = tmp_path / "vendor"
    shutil.copytree(WORKCELLS / "vendor_arm", folder)
    text = (folder / "workcell.yaml").read_text()
    text += "tools:\n  gripper: {p_WristTcp: [0, 0, 0.1], mass: 0.5}\n"
    (folder / "workcell.yaml").write_text(text)
    program = (folder / "program.yaml").read_text()
    program = program.replace("instructions:\n", "instructions:\n  - tool: gripper\n", 1)
    (folder / "program.yaml").write_text(program)
    err = assert_one_line_error(crobots("check", folder))
    assert "instructions[0].tool" in err and "tools.gripper" in err and "robot file" in err


def test_part_resting_on_its_table_needs_its_allowed_pair(tmp_path):
    import json
    folder = _cell(tmp_path / "cell", extra_payload=False,
                   edit=lambda t: t.replace("  - [part, pick_table]\n", ""))
    (folder / "program.yaml").write_text((WORKCELLS / "pick_place_io" / "program.yaml")
                                         .read_text())
    proc = crobots("check", folder, "--json")
    assert proc.returncode == 1, proc.stderr
    first = json.loads(proc.stdout)["first_collision"]
    # Picked up, the part touches the pick table (its box ends at the table top).
    assert first["instruction"] == "7: payload part"
    assert sorted(first["bodies"]) == ["part", "pick_table"]
    assert abs(first["distance"]) < 1e-6


def test_payload_on_a_robot_file(tmp_path):
    """A robot file (no spec) carries a payload as a body welded to its TCP
    frame: its gravity is the closed form at the file's tcp (tool0)."""
    from crobots_drake.pipeline import open_session
    folder = tmp_path / "vendor"
    shutil.copytree(WORKCELLS / "vendor_arm", folder)
    with open(folder / "workcell.yaml", "a") as f:
        f.write("payloads:\n  box: {mass: 4.0, p_com: [0.01, 0.0, 0.05], "
                "box: {size: [0.1, 0.1, 0.1]}, X_TcpP: {translation: [0, 0, 0.05]}}\n")
    session = open_session(workcell=folder)
    scene = _scene(session, "default", "box")
    q = session.scene.q_home
    g0, _, _ = _gravity_and_mass(session.scene, q)
    g1, _, context = _gravity_and_mass(scene, q)
    X_WT = scene.plant.GetFrameByName(scene.robot_model.tcp_frame).CalcPoseInWorld(context)
    tau, _ = _rigid_body_reference(_joint_axes(scene, context), mass=4.0,
                                   p_WCm=X_WT.multiply(np.array([0.01, 0.0, 0.05])),
                                   I_W=np.zeros((3, 3)))
    np.testing.assert_allclose(g1 - g0, tau, atol=1e-9)
    assert scene.plant.GetCollisionGeometriesForBody(scene.plant.GetBodyByName("box"))


def test_payload_is_filtered_against_its_tool_and_checked_against_the_rest(loaded):
    session, _, _ = loaded
    scene = _scene(session, "gripper", "part")
    plant, inspector = scene.plant, scene.scene_graph.model_inspector()
    (part,) = plant.GetCollisionGeometriesForBody(plant.GetBodyByName("part"))
    assert inspector.GetShape(part).size() == pytest.approx([0.05, 0.05, 0.04])

    def filtered(name):
        return inspector.CollisionFiltered(
            part, plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name))[0])
    # Gripped: never against the tool (nor the flange link it is welded to);
    # the allowed pairs of the cell; everything else is checked.
    assert filtered("tool") and filtered("link6")
    assert filtered("pick_table") and filtered("place_table")
    assert not any(filtered(n) for n in ("link5", "link4", "link1", "base_link", "floor"))


def test_simulated_check_uses_the_payload_too(bar_cell):
    """check_simulated checks each window with its load's checker: the planned
    motion, logged as if simulated, hits the bar with the part."""
    from crobots_drake.pipeline import open_session
    from crobots_drake.pipeline.check import check_simulated
    from crobots_drake.pipeline.plan import plan
    program = bar_cell / "carry_sim.yaml"
    program.write_text(CARRY.replace("  - DROP\n", ""))
    session = open_session(workcell=bar_cell, program=program)
    planned = plan(session)
    assert planned.ok, planned.failure
    cycle = planned.cycle
    ts = np.linspace(0.0, cycle.duration + 0.1, 1201)
    report = check_simulated(session, cycle, ts=ts, qs=cycle.sample(ts)[0])
    assert not report.ok
    first = report.collisions[0]
    assert first.instruction == "4: movel above_place" and sorted(first.bodies) == ["bar", "part"]
    assert [(r.tool, r.payload) for r in report.instructions][3:] == [
        ("gripper", "part")] * 3   # payload, movel and the settling window


def test_a_tool_that_does_not_fit_is_refused_even_unused(tmp_path):
    program = PROGRAM.replace("  - tool: gripper\n", "").replace("payload: part", "wait: 0")
    folder = _cell(tmp_path / "cell", program=program, extra_payload=False,
                   edit=lambda t: t.replace("p_com: [0, 0, 0.045]", "p_com: [0, 0, 2.5]"))
    err = assert_one_line_error(crobots("check", folder))
    assert "workcell.yaml:" in err and "tools.gripper.p_com" in err, err
