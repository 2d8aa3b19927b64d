"""Tests of robot programs: loading, validation, resolution against a scene,
the thesis teach file, and the planning errors of straight TCP lines.

References: the closed-form FK of the robot from its dimensions (computed by
hand here, not with crobots_drake.robot.kinematics), unit conversions by
hand, and the programs' own line numbers.
"""

import math
import re

import numpy as np
import pytest

from crobots_drake.errors import (
    ConfigError, CrobotsError, PathInfeasibleError, ProgramError,
    UnreachableError)
from crobots_drake.planning.cycle import plan_cycle
from crobots_drake.program import load_program, resolve_program
from crobots_drake.workcell.scene import MakeScene

from conftest import WORKCELLS

# Demo robot (revolute): base height G = 0.5, link1 H = 0.5, link2 E = 0.45,
# tool 0.10 along link 2, base at the world origin.
G, H, E_TOOL = 0.5, 0.5, 0.45 + 0.10


def _fk_demo(q):
    """Hand-written FK of the demo arm: TCP (3,) in the world (m)."""
    a, b, e = q
    rho = H * math.sin(b) + E_TOOL * math.sin(b + e)
    return np.array([math.cos(a) * rho, math.sin(a) * rho,
                     G + H * math.cos(b) + E_TOOL * math.cos(b + e)])


def _program(tmp_path, text, name="program.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _line(path, needle):
    return 1 + next(k for k, line in enumerate(path.read_text().splitlines()) if needle in line)


def _resolve(scene, path):
    return resolve_program(program=load_program(path), scene=scene)


# --------------------------------------------------------------------------- #
# Example programs load and resolve.
# --------------------------------------------------------------------------- #
def test_demo_program_resolves_to_its_points(demo_scene):
    program = _resolve(demo_scene, WORKCELLS / "demo")  # a folder: its program.yaml
    assert program.name == "pick_and_place"
    assert [i.kind for i in program.instructions] == [
        "home", "movej", "movel", "wait", "movel", "movej", "movel", "wait", "movel", "home"]
    points = program.file.config.points
    for ins in program.instructions:
        if ins.kind in ("movej", "movel"):
            np.testing.assert_allclose(_fk_demo(ins.q), points[ins.target].xyz, atol=1e-9)
            np.testing.assert_allclose(ins.p_WTcp, points[ins.target].xyz, atol=1e-9)
        if ins.kind == "home":
            np.testing.assert_allclose(ins.q, np.radians([0, 0, 90]), atol=1e-12)
    assert program.instructions[3].wait == pytest.approx(0.3)
    assert program.instructions[2].label == "2: movel in_tray"
    assert program.instructions[3].label == "3: wait 0.3 s"


# --------------------------------------------------------------------------- #
# Points.
# --------------------------------------------------------------------------- #
def test_xyz_and_xyz_mm_are_the_same_point(demo_scene, tmp_path):
    path = _program(tmp_path, """\
points:
  a: {xyz: [0.62, -0.21, 0.73]}
  b: {xyz_mm: [620, -210, 730]}
instructions:
  - movej: a
  - movej: b
""")
    program = _resolve(demo_scene, path)
    qa, qb = program.instructions[0].q, program.instructions[1].q
    np.testing.assert_allclose(qa, qb, atol=1e-12)
    np.testing.assert_allclose(_fk_demo(qb), [0.62, -0.21, 0.73], atol=1e-9)


def test_joint_targets_with_unit_suffixes(demo_scene, tmp_path):
    path = _program(tmp_path, """\
points:
  j: {joints: {base_deg: 30, shoulder_rad: 0.2, elbow_deg: 45}}
instructions:
  - movej: j
  - movel: ready        # a position of the work cell
""")
    program = _resolve(demo_scene, path)
    np.testing.assert_allclose(program.instructions[0].q,
                               [math.pi / 6, 0.2, math.pi / 4], atol=1e-15)
    np.testing.assert_allclose(program.instructions[0].p_WTcp,
                               _fk_demo([math.pi / 6, 0.2, math.pi / 4]), atol=1e-12)
    np.testing.assert_allclose(program.instructions[1].q, np.radians([0, 20, 80]),
                               atol=1e-15)


def test_prismatic_joint_targets_in_m_and_mm(tmp_path):
    scene = MakeScene(workcell=WORKCELLS / "gantry")
    path = _program(tmp_path, """\
points:
  j: {joints: {x_mm: 250, y_m: 0.4, z_mm: -100}}
instructions:
  - movej: j
""")
    program = _resolve(scene, path)
    np.testing.assert_allclose(program.instructions[0].q, [0.25, 0.4, -0.1], atol=1e-15)
    bad = _program(tmp_path, "points:\n  j: {joints: {x_deg: 10, y_m: 0, z_m: 0}}\n"
                             "instructions:\n  - movej: j\n", "bad.yaml")
    with pytest.raises(CrobotsError, match=r"bad\.yaml:2: points\.j\.joints\.x_deg: "
                                          r"joint x is prismatic: use _m or _mm"):
        _resolve(scene, bad)


def test_preferred_branch_is_honoured(demo_scene, tmp_path):
    p = [0.5, 0.2, 1.0]  # reachable on all four branches within the limits
    text = "points:\n"
    for b in ("front-up", "front-down", "back-up", "back-down"):
        text += f"  {b}: {{xyz: {p}, branch: {b}}}\n"
    text += "instructions:\n" + "".join(
        f"  - movej: {b}\n" for b in ("front-up", "front-down", "back-up", "back-down"))
    program = _resolve(demo_scene, _program(tmp_path, text))
    qs = {}
    for ins in program.instructions:
        assert ins.branch == ins.target
        np.testing.assert_allclose(_fk_demo(ins.q), p, atol=1e-9)
        qs[ins.target] = ins.q
    # Front: base toward the point; back: base turned half a turn.
    assert qs["front-up"][0] == pytest.approx(math.atan2(0.2, 0.5), abs=1e-9)
    assert abs(abs(qs["back-up"][0] - qs["front-up"][0]) - math.pi) < 1e-9
    # Up and down differ in the elbow's sign.
    assert np.sign(qs["front-up"][2]) == -np.sign(qs["front-down"][2])
    # Four distinct solutions.
    all_q = np.array(list(qs.values()))
    assert min(np.linalg.norm(all_q[i] - all_q[j]) for i in range(4)
               for j in range(i + 1, 4)) > 0.1


def test_without_branch_nearest_previous_pose(demo_scene, tmp_path):
    # Starting from each branch's solution of a point, a nearby point without a
    # branch keeps that branch.
    text = """\
points:
  a: {xyz: [0.5, 0.2, 1.0], branch: front-down}
  b: {xyz: [0.51, 0.19, 0.99]}
  c: {xyz: [0.5, 0.2, 1.0], branch: front-up}
instructions:
  - movej: a
  - movej: b
  - movej: c
  - movej: b
"""
    program = _resolve(demo_scene, _program(tmp_path, text))
    assert program.instructions[1].branch == "front-down"
    assert program.instructions[3].branch == "front-up"


# --------------------------------------------------------------------------- #
# Errors name the file and the line.
# --------------------------------------------------------------------------- #
GOOD = """\
name: p
points:
  a: {xyz: [0.6, -0.2, 0.7]}
  b: {xyz: [0.6, 0.2, 0.7]}
instructions:
  - home: true
  - movej: a
    speed: 0.5
  - wait: 0.2
  - movel: b
"""

PROGRAM_ERRORS = [
    ("unknown_point", ("  - movel: b", "  - movel: bb"), "movel: bb",
     r"instructions\[3\]\.movel: unknown point 'bb'; known points: a, b, ready"),
    ("unknown_branch", ("[0.6, -0.2, 0.7]}", "[0.6, -0.2, 0.7], branch: sideways}"), "a: {",
     r"points\.a: point 'a': unknown IK branch 'sideways'.*front-up"),
    ("two_kinds", ("[0.6, -0.2, 0.7]}", "[0.6, -0.2, 0.7], xyz_mm: [600, -200, 700]}"), "a: {",
     r"points\.a: point 'a' needs exactly one of xyz, xyz_mm, joints \(got xyz, xyz_mm\)"),
    ("no_kind", ("{xyz: [0.6, -0.2, 0.7]}", "{}"), "a: {}",
     r"points\.a: .*\(got none\)"),
    ("speed_zero", ("speed: 0.5", "speed: 0"), "speed:",
     r"instructions\[1\]\.speed: speed 0 must be a fraction in \[0\.001, 1\]"),
    ("speed_above_one", ("speed: 0.5", "speed: 1.5"), "speed:",
     r"instructions\[1\]\.speed: speed 1.5 must be"),
    ("negative_wait", ("wait: 0.2", "wait: -0.2"), "wait:",
     r"instructions\[2\]\.wait: wait -0.2 s must be >= 0"),
    ("two_instruction_kinds", ("  - movel: b", "  - movel: b\n    movej: a"), "movel: b",
     r"instructions\[3\]: instruction 3 needs exactly one of home, movej, moveabsj, movel, wait, set_output"),
    ("unknown_key", ("speed: 0.5", "sped: 0.5"), "sped:",
     r"instructions\[1\]\.sped: unknown key 'sped' \(did you mean 'speed'\?\)"),
    ("nan", ("[0.6, 0.2, 0.7]", "[0.6, .nan, 0.7]"), "b: {",
     r"points\.b\.xyz\[1\]: '\.nan' is not a finite number"),
    ("two_coordinates", ("[0.6, 0.2, 0.7]", "[0.6, 0.2]"), "b: {",
     r"points\.b\.xyz: needs three numbers x, y, z \(m\)"),
    # YAML oddities: each named with its line and key, never an internal error.
    ("number_as_point_name", ("  - movel: b", "  - movel: 5"), "movel: 5",
     r"instructions\[3\]\.movel: expected text, got '5' \(a number\); quote it"),
    ("huge_integer", ("wait: 0.2", "wait: " + "9" * 400), "wait:",
     r"instructions\[2\]\.wait: '9999999999\.\.\.999999' \(400 characters\) is beyond "
     r"±1e\+12"),
    ("merge_key", ("a: {xyz", "a: {<<: {branch: front-up}, xyz"), "a: {",
     r"points\.a: YAML merge keys \(<<\) are not supported"),
    ("python_tag", ("speed: 0.5", "speed: !!python/name:os.system ''"), "speed:",
     r"instructions\[1\]\.speed: the YAML tag !!python/name:os\.system is not supported"),
    ("custom_tag", ("  - movel: b", "  - movel: !point b"), "movel:",
     r"instructions\[3\]\.movel: the YAML tag !point is not allowed here"),
    ("list_as_key", ("  b: {xyz", "  ? [b]\n  : {xyz"), "? [b]",
     r"points: a list cannot be a key"),
]


@pytest.mark.parametrize("case", PROGRAM_ERRORS, ids=[c[0] for c in PROGRAM_ERRORS])
def test_program_errors_name_file_and_line(demo_scene, tmp_path, case):
    _, (old, new), line_text, message = case
    assert old in GOOD
    path = _program(tmp_path, GOOD.replace(old, new))
    line = _line(path, line_text)
    with pytest.raises(CrobotsError) as info:
        _resolve(demo_scene, path)
    assert isinstance(info.value, (ProgramError, ConfigError))
    text = str(info.value)
    assert text.startswith(f"{path}:{line}: "), text
    assert re.search(message, text), text
    assert "\n" not in text


def test_an_aliased_point_is_the_same_point(demo_scene, tmp_path):
    # Plain aliases are YAML, not an oddity: b is a by alias, both resolve alike.
    path = _program(tmp_path, GOOD.replace("  b: {xyz: [0.6, 0.2, 0.7]}", "  b: *pa")
                    .replace("  a: {xyz", "  a: &pa {xyz"))
    program = _resolve(demo_scene, path)
    a, b = program.instructions[1], program.instructions[3]
    assert (a.target, b.target) == ("a", "b")
    np.testing.assert_allclose(_fk_demo(b.q), [0.6, -0.2, 0.7], atol=1e-9)
    np.testing.assert_allclose(_fk_demo(a.q), [0.6, -0.2, 0.7], atol=1e-9)


@pytest.mark.parametrize("text", ["points: {}\ninstructions: []\n", "name: empty\n"])
def test_no_instructions(demo_scene, tmp_path, text):
    path = _program(tmp_path, text)
    with pytest.raises(ProgramError, match=rf"{re.escape(str(path))}:\d+: instructions: "
                                           "the program has no instructions"):
        load_program(path)


def test_missing_program_file(tmp_path):
    with pytest.raises(ProgramError, match="no such program file"):
        load_program(tmp_path / "none.yaml")


def test_unreachable_point_names_point_and_distance(demo_scene, tmp_path):
    # Outside the sphere of reach about the shoulder (0, 0, G): radius H + E' =
    # 1.05 m. (1.2, 0.5, 1.3): horizontal 1.3, vertical 0.8 from the shoulder.
    p = (1.2, 0.5, 1.3)
    expected = math.hypot(math.hypot(p[0], p[1]), p[2] - G) - (H + E_TOOL)
    path = _program(tmp_path, f"points:\n  far: {{xyz: {list(p)}}}\n"
                              "instructions:\n  - home: true\n  - movej: far\n")
    with pytest.raises(UnreachableError) as info:
        _resolve(demo_scene, path)
    text = str(info.value)
    assert text.startswith(f"{path}:2: points.far: point 'far' ")
    assert f"outside the working range by {expected:.4f} m" in text
    assert "(instruction 1: movej far)" in text
    assert info.value.distance == pytest.approx(expected, abs=1e-12)


def test_unreachable_point_in_offset_base_cell(tmp_path):
    # The weld robot stands on a 0.6 m pedestal (X_WB z = 0.6): G = 0.45,
    # H = 0.55, E' = 0.5 + 0.14. The point (1.5, 0, 1.05) is level with the
    # shoulder (0.6 + 0.45), 1.5 m from its axis: out by 1.5 - 1.19 m.
    scene = MakeScene(workcell=WORKCELLS / "weld")
    path = _program(tmp_path, "points:\n  far: {xyz: [1.5, 0, 1.05]}\n"
                              "instructions:\n  - movej: far\n")
    with pytest.raises(UnreachableError, match=r"outside the working range by 0\.3100 m") as info:
        _resolve(scene, path)
    assert info.value.distance == pytest.approx(1.5 - (0.55 + 0.64), abs=1e-12)


# --------------------------------------------------------------------------- #
# The thesis teach file.
# --------------------------------------------------------------------------- #
def test_teach_file_is_a_program(demo_scene, tmp_path):
    points = [(0.6, -0.3, 0.7), (0.65, 0.0, 0.8), (0.5, 0.35, 0.6)]
    path = tmp_path / "cycle.txt"
    path.write_text("".join(f"({x} {y} {z})\n" for x, y, z in points))
    program = _resolve(demo_scene, path)
    kinds = [(i.kind, i.target) for i in program.instructions]
    assert kinds == [("home", "home"), ("movej", "p1"), ("movej", "p2"), ("movej", "p3")]
    for ins, p in zip(program.instructions[1:], points):
        np.testing.assert_allclose(_fk_demo(ins.q), p, atol=1e-9)
    assert program.name == "cycle"
    # And it plans.
    cycle = plan_cycle(scene=demo_scene, program=program)
    assert cycle.duration > 0
    np.testing.assert_allclose(_fk_demo(cycle.position(cycle.duration)), points[-1], atol=1e-9)


def test_teach_file_bad_line_names_line(tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text("(0.6 -0.3 0.7)\n(0.6 0.3)\n")
    with pytest.raises(ProgramError, match=rf"{re.escape(str(path))}:2: expected 3 coordinates"):
        load_program(path)


# --------------------------------------------------------------------------- #
# Straight TCP lines that cannot be followed (plan_cycle).
# --------------------------------------------------------------------------- #
def test_movel_through_base_axis_is_a_singularity(demo_scene, tmp_path):
    # The line (0.3, -0.3, 0.8) -> (-0.3, 0.3, 0.8) passes through the base
    # axis at its midpoint.
    path = _program(tmp_path, """\
points:
  a: {xyz: [0.3, -0.3, 0.8]}
  b: {xyz: [-0.3, 0.3, 0.8]}
instructions:
  - movej: a
  - movel: b
""")
    program = _resolve(demo_scene, path)  # both points are fine on their own
    with pytest.raises(PathInfeasibleError) as info:
        plan_cycle(scene=demo_scene, program=program)
    text = str(info.value)
    assert text.startswith(f"{path}:6: instructions[1]: instruction 1: movel b: ")
    assert "base-axis" in text and "50 %" in text


CYLINDRICAL = """\
name: cyl
robot:
  spec:
    configuration: cylindrical
    dimensions: {base_height: 0.4, lift_travel: 0.6, arm_length: 0.4, reach_travel: 0.5}
home: {base_deg: 0, lift_m: 0.2, reach_m: 0.2}
"""


def test_movel_through_the_inner_cylinder_leaves_the_working_range(tmp_path):
    # A cylindrical robot reaches radii 0.4..0.9 m. The line (0.5, -0.5) ->
    # (-0.5, 0.5) at z = 0.6 passes through the base axis; at line fraction s
    # its radius is sqrt(2) |0.5 - s|, below 0.4 m from s = 0.2172.
    from crobots_drake.planning.cycle import MOVEL_STEP
    (tmp_path / "cell").mkdir()
    (tmp_path / "cell" / "workcell.yaml").write_text(CYLINDRICAL)
    scene = MakeScene(workcell=tmp_path / "cell")
    path = _program(tmp_path, """\
points:
  a: {xyz: [0.5, -0.5, 0.6]}
  b: {xyz: [-0.5, 0.5, 0.6]}
instructions:
  - movej: a
  - movel: b
""")
    program = _resolve(scene, path)  # both ends are reachable
    with pytest.raises(PathInfeasibleError) as info:
        plan_cycle(scene=scene, program=program)
    text = str(info.value)
    assert text.startswith(f"{path}:6: instructions[1]: instruction 1: movel b: ")
    # The first waypoint (every MOVEL_STEP along the line) inside r < 0.4.
    n = math.ceil(math.sqrt(2.0) / MOVEL_STEP) + 1
    s = np.linspace(0, 1, n)
    r = math.sqrt(2.0) * np.abs(0.5 - s)
    i = int(np.flatnonzero(r < 0.4)[0])
    assert f"leaves the working range by {0.4 - r[i]:.4f} m at {100 * s[i]:.0f} % " in text
    assert info.value.distance == pytest.approx(0.4 - r[i], abs=1e-12)


def test_movel_into_a_joint_limit_is_unreachable(demo_scene, tmp_path):
    # Level with the shoulder and 0.27 m from the base axis the front-up arm
    # would need an elbow beyond its 150 deg limit (the folded arm reaches
    # no nearer than sqrt(H^2 + E'^2 - 2 H E' cos 30) = 0.276 m).
    path = _program(tmp_path, """\
points:
  a: {xyz: [0.5, -0.5, 0.5]}
  b: {xyz: [0.1, -0.1, 0.5]}
  c: {xyz: [-0.5, 0.5, 0.5]}
instructions:
  - movej: a
  - movel: c
""")
    program = _resolve(demo_scene, path)
    with pytest.raises(PathInfeasibleError) as info:
        plan_cycle(scene=demo_scene, program=program)
    text = str(info.value)
    assert text.startswith(f"{path}:7: instructions[1]: instruction 1: movel c: ")
    assert re.search(r"has no front-(up|down) solution within the joint limits at \d+ %", text)
    m = re.search(r"\(([-0-9.]+), ([-0-9.]+), ([-0-9.]+)\) m$", text)
    x, y, z = map(float, m.groups())
    inner = math.sqrt(H**2 + E_TOOL**2 - 2 * H * E_TOOL * math.cos(math.radians(30)))
    assert math.hypot(math.hypot(x, y), z - G) <= inner + 0.01


def test_movel_and_movej_follow_their_paths(demo_scene, tmp_path):
    path = _program(tmp_path, """\
points:
  a: {xyz: [0.6, -0.3, 0.7]}
  b: {xyz: [0.6, 0.3, 0.5]}
instructions:
  - movej: a
  - movel: b
    speed: 0.5
""")
    program = _resolve(demo_scene, path)
    cycle = plan_cycle(scene=demo_scene, program=program)
    seg = cycle.segments[1]
    ts = np.linspace(seg.t_start, seg.t_end, 101)
    qs = cycle.sample(ts)[0]
    p = np.array([_fk_demo(q) for q in qs])
    a, b = np.array([0.6, -0.3, 0.7]), np.array([0.6, 0.3, 0.5])
    # Every sample lies on the segment a-b (the waypoints are 5 mm apart; the
    # joint-space interpolation between them strays by far less than 1 mm).
    u = (b - a) / np.linalg.norm(b - a)
    off = (p - a) - ((p - a) @ u)[:, None] * u
    assert np.max(np.linalg.norm(off, axis=1)) < 1e-4
    s = (p - a) @ u
    assert np.all(np.diff(s) >= -1e-9)  # monotone along the line
    np.testing.assert_allclose(p[0], a, atol=1e-9)
    np.testing.assert_allclose(p[-1], b, atol=1e-9)


def test_duplicate_point_name_is_refused(demo_scene, tmp_path):
    """Two points of the same name: refused, not the first silently dropped.

    Found: PyYAML keeps the last value of a repeated mapping key and
    yaml_config only checks repeated keys of dataclass mappings, so a
    re-taught point silently replaced the first (here: the program then
    failed as unreachable, pointing at line 3, without saying why).
    """
    path = _program(tmp_path, """\
points:
  a: {xyz: [0.7, -0.35, 0.75]}
  a: {xyz: [0.6, 0.35, 0.75]}
instructions:
  - movej: a
""")
    with pytest.raises(CrobotsError, match=rf"{re.escape(str(path))}:3: points\.a: .*twice"):
        load_program(path)
