"""Tests of the work cell layer: workcell.yaml loading, validation, the Scene.

References are independent of the code under test: the mesh's documented
size (200 x 150 x 100 mm tray), hand-computed box extents, the robot's
dimensions (penetration depths by hand), and plain SceneGraph queries of the
scene's own diagram (``sg_clearance`` in conftest) instead of the certified
checker.
"""

import math
import re
import shutil

import numpy as np
import pytest
from pydrake.math import RigidTransform

from crobots_drake import cli
from crobots_drake.collision import CertifiedChecker
from crobots_drake.errors import ConfigError, CrobotsError, WorkcellError
from crobots_drake.program import solve_point
from crobots_drake.workcell.config import load_workcell
from crobots_drake.workcell.scene import MakeScene

from conftest import WORKCELLS

EXAMPLE_CELLS = sorted(p.parent.name for p in WORKCELLS.glob("*/workcell.yaml"))
TRAY_MESH = WORKCELLS / "meshes" / "fixture_tray_mm.stl"

# A bare revolute arm (demo dimensions) standing on a floor; obstacles are
# appended by the tests.
BARE = """\
name: bare
robot:
  spec:
    configuration: revolute
    dimensions: {base_height: 0.5, link1: 0.5, link2: 0.45}
  tool: {p_WristTcp: [0, 0, 0.10], mass: 0.2}
  mounted_on: [floor]
obstacles:
  - name: floor
    box: {size: [3, 3, 0.02]}
    X_WO: {translation: [0, 0, -0.011]}
"""


def _write_cell(folder, text):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "workcell.yaml").write_text(text)
    return folder


def _checker(scene, tol=1e-3):
    return CertifiedChecker(robot_model_instance=scene.robot_instance, diagram=scene.diagram,
                            clearance_tolerance=tol)


# --------------------------------------------------------------------------- #
# Every example cell loads and builds.
# --------------------------------------------------------------------------- #
def test_example_cells_are_found():
    assert {"demo", "weld", "scara_assembly", "gantry", "collision"} <= set(EXAMPLE_CELLS)


@pytest.mark.parametrize("name", EXAMPLE_CELLS)
@pytest.mark.parametrize("as_file", [False, True], ids=["folder", "yaml"])
def test_example_cell_loads_and_builds(name, as_file):
    target = WORKCELLS / name / "workcell.yaml" if as_file else WORKCELLS / name
    cell = load_workcell(target)
    assert cell.path == WORKCELLS / name / "workcell.yaml"
    scene = MakeScene(workcell=target)
    names = [o.name for o in cell.config.obstacles]
    assert scene.obstacle_names == names
    # Each obstacle is a body of the plant named after it, with collision
    # geometry; a STEP/IGES assembly is one body "<name>/<part>" per part.
    plant = scene.plant
    cell_bodies = [plant.get_body(b).name() for b in
                   plant.GetBodyIndices(plant.GetModelInstanceByName("workcell"))]
    for n in names:
        bodies = [b for b in cell_bodies if b == n or b.startswith(n + "/")]
        assert bodies, n
        for b in bodies:
            assert plant.GetCollisionGeometriesForBody(plant.GetBodyByName(b))
    # Home is inside the limits and the closed-form FK agrees with the plant's
    # tcp frame (world), an independent model of the same robot.
    assert np.all(scene.q_home >= scene.robot.lower - 1e-12)
    assert np.all(scene.q_home <= scene.robot.upper + 1e-12)
    context = scene.plant.CreateDefaultContext()
    scene.plant.SetPositions(context, scene.robot_instance, scene.q_home)
    X_WTcp = scene.plant.GetFrameByName(scene.robot_model.tcp_frame,
                                        scene.robot_instance).CalcPoseInWorld(context)
    np.testing.assert_allclose(scene.p_WTcp(scene.q_home), X_WTcp.translation(), atol=1e-9)


def test_missing_workcell_file(tmp_path):
    with pytest.raises(WorkcellError, match="no such work cell file"):
        load_workcell(tmp_path / "nothing")


# --------------------------------------------------------------------------- #
# Error cases: file, line and key in the message; the CLI exits 2, one line.
# --------------------------------------------------------------------------- #
def _line_of(folder, needle, occurrence=1):
    """1-based line number of the n-th line containing ``needle``."""
    lines = (folder / "workcell.yaml").read_text().splitlines()
    hits = [k + 1 for k, line in enumerate(lines) if needle in line]
    return hits[occurrence - 1]


# (id, edits of demo/workcell.yaml, the line to be named (text on it), key, message regex)
ERROR_CASES = [
    ("unknown_top_key", [("name: demo\n", "name: demo\ncolour: red\n")],
     "colour: red", "colour", "unknown key 'colour'"),
    ("unknown_nested_key",
     [("    color: [0.55, 0.40, 0.25, 1]\n  - name: tray",
       "    colour: [0.55, 0.40, 0.25, 1]\n  - name: tray")],
     "colour:", r"obstacles\[1\]\.colour", "unknown key 'colour'.*did you mean 'color'"),
    ("wrong_type", [("payload: 1.0 ", "payload: heavy ")],
     "payload: heavy", r"robot\.spec\.payload", "expected a number, got 'heavy'"),
    ("nan", [("payload: 1.0 ", "payload: .nan ")],
     "payload: .nan", r"robot\.spec\.payload", "not a finite number"),
    ("duplicate_obstacle", [("- name: fence", "- name: table")],
     ("- name: table", 2), r"obstacles\[4\]\.name", "'table' is used twice"),
    ("two_shapes", [("    box: {size: [0.03, 2.0, 1.4]}",
                     "    box: {size: [0.03, 2.0, 1.4]}\n    sphere: {radius: 0.1}")],
     "- name: fence", r"obstacles\[4\]", "exactly one of box, cylinder, sphere, mesh "
                                         r"\(got box, sphere\)"),
    ("no_shape", [("    box: {size: [0.03, 2.0, 1.4]}\n", "")],
     "- name: fence", r"obstacles\[4\]", r"exactly one of .*\(got none\)"),
    ("unknown_configuration", [("configuration: revolute", "configuration: delta")],
     "configuration: delta", r"robot\.spec\.configuration",
     "unknown robot configuration 'delta'"),
    ("negative_box_size", [("size: [0.03, 2.0, 1.4]", "size: [0.03, -2.0, 1.4]")],
     "size: [0.03, -2.0", r"obstacles\[4\]\.box\.size", "three positive lengths"),
    # FCL fails on a 1e30 m box (a fence "collides" at -1284 mm, issue 11);
    # numbers beyond 1e12 are refused by the YAML reader, sizes beyond 1 km here.
    ("huge_box_size", [("size: [0.03, 2.0, 1.4]", "size: [0.03, 1e5, 1.4]")],
     "size: [0.03, 1e5", r"obstacles\[4\]\.box\.size",
     r"three positive lengths \(m\) of at most 1000 m"),
    ("huge_translation", [("X_WO: {translation: [0.75, 0, 0.20]}",
                           "X_WO: {translation: [1e5, 0, 0.20]}")],
     "translation: [1e5", r"obstacles\[1\]\.X_WO\.translation",
     r"100000 m is farther than 1000 m from the world origin"),
    ("huge_robot_translation", [("X_WB: {translation: [0, 0, 0]}",
                                 "X_WB: {translation: [0, -2e3, 0]}")],
     "X_WB: {translation: [0, -2e3", r"robot\.X_WB\.translation",
     r"-2000 m is farther than 1000 m"),
    ("bad_color", [("color: [0.9, 0.8, 0.1, 1]", "color: [0.9, 0.8, 1.5, 1]")],
     "color: [0.9, 0.8, 1.5", r"obstacles\[4\]\.color", "RGBA, each 0..1"),
    ("unknown_mounted_on", [("mounted_on: [floor]", "mounted_on: [flor]")],
     "mounted_on", r"robot\.mounted_on", "unknown obstacle 'flor'"),
    ("home_without_unit", [("home: {base_deg: 0,", "home: {base: 0,")],
     "home:", r"home\.base", "needs a unit suffix"),
    ("home_wrong_unit", [("home: {base_deg: 0,", "home: {base_mm: 0,")],
     "home:", r"home\.base_mm", "joint base is revolute: use _deg or _rad"),
    ("home_out_of_limits", [("home: {base_deg: 0,", "home: {base_deg: 200,")],
     "home:", r"home\.base_deg", r"base_deg=200 is outside the joint's limits \[-3.14159, "
                                 r"3.14159\] rad"),
    ("position_unknown_joint", [("ready: {base_deg: 0,", "ready: {wrist_deg: 0,")],
     "ready:", r"positions\.ready\.wrist_deg", "unknown joint 'wrist'"),
    ("malformed_yaml", [("  - name: fence\n", "  - name: fence\n   bad: [\n")],
     "bad: [", None, "invalid YAML"),
]


@pytest.mark.parametrize("case", ERROR_CASES, ids=[c[0] for c in ERROR_CASES])
def test_error_names_file_line_key(make_cell, case):
    _, edits, line_text, key, message = case
    folder = make_cell("demo", workcell=edits)
    if isinstance(line_text, tuple):
        line = _line_of(folder, *line_text)
    else:
        line = _line_of(folder, line_text)
    with pytest.raises(CrobotsError) as info:
        MakeScene(workcell=folder)  # loads, validates, builds
    text = str(info.value)
    assert isinstance(info.value, (ConfigError, WorkcellError))
    prefix = re.escape(f"{folder / 'workcell.yaml'}:{line}: ")
    assert re.match(prefix + (key + ":" if key else ""), text), text
    assert re.search(message, text), text
    assert "\n" not in text


@pytest.mark.parametrize("shape, key", [
    ("cylinder: {radius: 1e5, length: 0.1}", "cylinder.radius"),
    ("cylinder: {radius: 0.1, length: 2000}", "cylinder.length"),
    ("sphere: {radius: 1e5}", "sphere.radius"),
    ("sphere: {radius: 0}", "sphere.radius"),
])
def test_error_cylinder_and_sphere_sizes_are_bounded(tmp_path, shape, key):
    text = BARE + f"  - name: post\n    {shape}\n    X_WO: {{translation: [1, 0, 0.5]}}\n"
    folder = _write_cell(tmp_path / "c", text)
    line = _line_of(folder, shape)
    with pytest.raises(WorkcellError) as info:
        load_workcell(folder)
    assert str(info.value).startswith(f"{folder / 'workcell.yaml'}:{line}: obstacles[1].{key}: ")
    assert "must be positive and at most 1000 m" in str(info.value)


def test_error_reversed_joint_limits(make_cell):
    """Reversed limits name the joint_limits entry's line and key.

    Found: MakeScene reports every resolve() error at ``robot.spec`` (the line
    of ``spec:``), so the message names the joint but not its line.
    """
    folder = make_cell("demo", workcell=[(
        "    payload: 1.0 ",
        "    joint_limits:\n      elbow: {lower: 1.0, upper: -1.0}\n    payload: 1.0 ")])
    line = _line_of(folder, "elbow: {lower: 1.0")
    with pytest.raises(WorkcellError) as info:
        MakeScene(workcell=folder)
    text = str(info.value)
    assert re.search(r"joint elbow: lower limit 1 is not below the upper limit -1", text)
    assert text.startswith(f"{folder / 'workcell.yaml'}:{line}: "
                           "robot.spec.joint_limits.elbow"), text


def test_error_missing_mesh_names_absolute_path(make_cell):
    folder = make_cell("demo", workcell=[("file: fixture_tray_mm.stl", "file: parts/nope.stl")])
    expected = (folder / "parts" / "nope.stl").resolve()
    line = _line_of(folder, "parts/nope.stl")
    with pytest.raises(WorkcellError) as info:
        load_workcell(folder)
    text = str(info.value)
    assert text.startswith(f"{folder / 'workcell.yaml'}:{line}: obstacles[2].mesh.file: ")
    assert text.endswith(f"mesh file not found: {expected}")
    assert expected.is_absolute()


def test_error_malformed_yaml_line(tmp_path):
    folder = _write_cell(tmp_path / "c", "name: x\nrobot:\n  spec: {configuration: [\n")
    with pytest.raises(ConfigError, match=r"workcell\.yaml:\d+: invalid YAML"):
        load_workcell(folder)
    # A tab at line 3 is named at line 3.
    folder = _write_cell(tmp_path / "d", "name: x\nrobot:\n\tspec: {}\n")
    with pytest.raises(ConfigError, match=r"workcell\.yaml:3: invalid YAML"):
        load_workcell(folder)


@pytest.mark.parametrize("edits", [
    # NaN inside a Drake Transform (X_WO, X_WB, Rpy): once let through by
    # yaml_config._walk, a RuntimeError then escaped from SceneGraph (fixed).
    [("translation: [-0.75, 0, 0.70]", "translation: [-0.75, .nan, 0.70]")],
    [("!Rpy {deg: [0, 0, -63.43]}", "!Rpy {deg: [0, .nan, -63.43]}")],
    [("X_WB: {translation: [0, 0, 0]}", "X_WB: {translation: [0, .inf, 0]}")],
], ids=["X_WO_translation_nan", "rpy_nan", "X_WB_inf"])
def test_error_nan_in_transform(make_cell, capsys, edits):
    # Like every other number of the file, a NaN pose is bad input: refused on
    # load with file:line: key, and `crobots check` exits 2.
    folder = make_cell("demo", workcell=edits)
    with pytest.raises(CrobotsError, match=r"workcell\.yaml:\d+: .*(nan|inf|finite)"):
        load_workcell(folder)
    assert cli.main(["check", str(folder)]) == 2
    assert len(capsys.readouterr().err.splitlines()) == 1


def test_error_unknown_key_in_transform_names_line(make_cell):
    folder = make_cell("demo", workcell=[("X_WB: {translation: [0, 0, 0]}",
                                          "X_WB: {translaton: [0, 0, 0]}")])
    line = _line_of(folder, "translaton")
    with pytest.raises(ConfigError) as info:
        load_workcell(folder)
    text = str(info.value)
    assert "translaton" in text
    assert f"workcell.yaml:{line}:" in text, text


@pytest.mark.parametrize("old, new, needle, key", [
    ("translation: [-0.75, 0, 0.70]", "translation: [-0.75, 0.70]", "[-0.75, 0.70]",
     r"obstacles\[4\]\.X_WO\.translation"),
    ("!Rpy {deg: [0, 0, -63.43]}", "!Rpy {deg: [0, -63.43]}", "deg: [0, -63.43]",
     r"obstacles\[3\]\.X_WO\.rotation"),
    ("X_WO: {translation: [-0.75, 0, 0.70]}", "X_WO: [-0.75, 0, 0.70]", "X_WO: [-0.75",
     r"obstacles\[4\]\.X_WO"),
    ("translation: [-0.75, 0, 0.70]", "translation: here", "translation: here",
     r"obstacles\[4\]\.X_WO\.translation"),
], ids=["translation_two_numbers", "rpy_two_angles", "X_WO_list", "translation_text"])
def test_error_malformed_transform_names_line_and_key(make_cell, capsys, old, new, needle, key):
    """A pose with the wrong shape is refused with file:line: key, in one short line.

    Found: two numbers give Drake's pybind "incompatible function arguments"
    with no line; a list for X_WO raised AssertionError from pydrake.common.yaml
    (a traceback, exit 1).
    """
    folder = make_cell("demo", workcell=[(old, new)])
    line = _line_of(folder, needle)
    with pytest.raises(ConfigError) as info:
        load_workcell(folder)
    text = str(info.value)
    assert re.match(re.escape(f"{folder / 'workcell.yaml'}:{line}: ") + key, text), text
    assert len(text) < 300 and "pydrake" not in text, text
    assert cli.main(["check", str(folder)]) == 2
    assert len(capsys.readouterr().err.splitlines()) == 1


def test_transform_base_frame_is_not_silently_ignored(make_cell):
    """``X_WO: {base_frame: table, ...}`` must be honoured or refused.

    Found: Transform's schema accepts base_frame, but MakeScene takes
    GetDeterministicValue() (which drops base_frame), so the fence was placed
    in the world frame without a word.
    """
    folder = make_cell("demo", workcell=[(
        "X_WO: {translation: [-0.75, 0, 0.70]}",
        "X_WO: {base_frame: table, translation: [-0.75, 0, 0.70]}")])
    try:
        scene = MakeScene(workcell=folder)
    except CrobotsError as e:
        assert "base_frame" in str(e) and re.search(r"workcell\.yaml:\d+: ", str(e)), e
        return
    context = scene.plant.CreateDefaultContext()
    X_WT = scene.plant.EvalBodyPoseInWorld(context, scene.plant.GetBodyByName("table"))
    X_WF = scene.plant.EvalBodyPoseInWorld(context, scene.plant.GetBodyByName("fence"))
    expected = X_WT.multiply(RigidTransform([-0.75, 0, 0.70]))
    np.testing.assert_allclose(X_WF.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-12)


@pytest.mark.parametrize("old, new, needle", [
    ("home: {base_deg: 0,", "home: {base_deg: 0, base_deg: 45,", "home:"),
    ("ready: {base_deg: 0,", "ready: {base_deg: 0, base_deg: 45,", "ready:"),
    ("positions:\n", "positions:\n  ready: {base_deg: 9, shoulder_deg: 9, elbow_deg: 9}\n",
     "ready: {base_deg: 9"),
], ids=["home", "position_joint", "position_name"])
def test_error_duplicate_mapping_key_refused(make_cell, old, new, needle):
    """A key given twice in a mapping is refused (PyYAML keeps the last one).

    Found: the "given twice" check only covers dataclass mappings; in dict
    fields (home, positions, a program's points) the first value is dropped
    silently.
    """
    folder = make_cell("demo", workcell=[(old, new)])
    with pytest.raises(CrobotsError, match=r"workcell\.yaml:\d+: .*(given twice|twice)"):
        load_workcell(folder)


def test_error_tool_names_robot_tool(make_cell):
    """A bad robot.tool is reported at robot.tool, not at robot.spec.

    Found: MakeScene wraps every resolve() error as ``robot.spec`` (the line
    of spec:), although the tool comes from ``robot.tool``.
    """
    folder = make_cell("demo", workcell=[("p_WristTcp: [0, 0, 0.10]", "p_WristTcp: [0, 0]")])
    line = _line_of(folder, "p_WristTcp: [0, 0]")
    with pytest.raises(WorkcellError) as info:
        MakeScene(workcell=folder)
    text = str(info.value)
    assert "p_WristTcp" in text
    assert text.startswith(f"{folder / 'workcell.yaml'}:{line}: robot.tool"), text


def test_error_bool_field_names_line(make_cell):
    folder = make_cell("demo", workcell=[("exports: [csv, teach, rapid]",
                                          "exports: [csv, teach, rapid]\n"
                                          "check: {self_collision: maybe}")])
    line = _line_of(folder, "self_collision: maybe")
    with pytest.raises(ConfigError) as info:
        load_workcell(folder)
    text = str(info.value)
    assert "maybe" in text
    assert text.startswith(f"{folder / 'workcell.yaml'}:{line}: check.self_collision"), text


CLI_CASES = ["unknown_nested_key", "nan", "duplicate_obstacle", "negative_box_size",
             "huge_box_size",
             "home_without_unit", "malformed_yaml"]


@pytest.mark.parametrize("case", [c for c in ERROR_CASES if c[0] in CLI_CASES],
                         ids=[c[0] for c in ERROR_CASES if c[0] in CLI_CASES])
def test_cli_check_bad_cell_exits_2_one_line(make_cell, capsys, case):
    folder = make_cell("demo", workcell=case[1])
    status = cli.main(["check", str(folder)])
    out, err = capsys.readouterr()
    assert status == 2
    assert out == ""
    assert len(err.splitlines()) == 1, err
    assert err.startswith("crobots: error: ") and str(folder / "workcell.yaml") in err
    assert "Traceback" not in err
    assert re.search(case[4], err)


@pytest.mark.slow
def test_cli_check_bad_cell_subprocess_no_traceback(make_cell):
    """The real executable: exit 2, one stderr line, no traceback, nothing on stdout."""
    import subprocess
    folder = make_cell("demo", workcell=[("size: [0.03, 2.0, 1.4]", "size: [0.03, -2.0, 1.4]")])
    r = subprocess.run(["crobots", "check", str(folder)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2
    assert r.stdout == ""
    assert "Traceback" not in r.stderr
    lines = [ln for ln in r.stderr.splitlines() if not ln.startswith("INFO:drake")]
    assert len(lines) == 1 and "three positive lengths" in lines[0], r.stderr


# --------------------------------------------------------------------------- #
# Geometry in the plant.
# --------------------------------------------------------------------------- #
def _world_hull_bounds(scene, body_name):
    """World-frame AABB (2, 3) m of the convex hulls of a body's collision geometry."""
    plant = scene.plant
    inspector = scene.scene_graph.model_inspector()
    context = plant.CreateDefaultContext()
    body = plant.GetBodyByName(body_name)
    X_WB = plant.EvalBodyPoseInWorld(context, body)
    points = []
    for gid in plant.GetCollisionGeometriesForBody(body):
        X_BG = inspector.GetPoseInFrame(gid)
        shape = inspector.GetShape(gid)
        if type(shape).__name__ == "Box":  # corners, from the size
            half = np.array([shape.width(), shape.depth(), shape.height()]) / 2
            v = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                          for sz in (-1, 1)]) * half
        else:
            hull = shape.GetConvexHull()
            v = np.array([hull.vertex(i) for i in range(hull.num_vertices())])
        points.append(X_WB.multiply(X_BG).multiply(v.T).T)
    points = np.vstack(points)
    return np.array([points.min(0), points.max(0)])


@pytest.fixture(scope="module")
def tray_cells(tmp_path_factory):
    """The tray (mm STL) placed at X_WO = (0.3, -0.2, 0.1), rotated 0; pieces and hull."""
    root = tmp_path_factory.mktemp("tray")
    shutil.copy(TRAY_MESH, root / "tray.stl")
    scenes = {}
    for decompose in (True, False):
        text = BARE + (
            "  - name: tray\n"
            f"    mesh: {{file: tray.stl, scale: 0.001, decompose: {str(decompose).lower()}}}\n"
            "    X_WO: {translation: [0.3, -0.2, 0.1]}\n")
        folder = _write_cell(root / f"d{int(decompose)}", text)
        shutil.copy(TRAY_MESH, folder / "tray.stl")
        scenes[decompose] = MakeScene(workcell=folder)
    return scenes


def test_mesh_mm_scale_bounding_box_in_plant(tray_cells):
    # 200 x 150 x 100 mm, centred in x and y, z from 0, placed at (0.3, -0.2, 0.1) m.
    expected = np.array([[0.3 - 0.1, -0.2 - 0.075, 0.1], [0.3 + 0.1, -0.2 + 0.075, 0.2]])
    hull = _world_hull_bounds(tray_cells[False], "tray")
    np.testing.assert_allclose(hull, expected, atol=1e-6)
    pieces = _world_hull_bounds(tray_cells[True], "tray")
    # The pieces are padded outward (< 0.1 mm) so that they contain the mesh.
    assert np.all(pieces[0] <= expected[0]) and np.all(pieces[1] >= expected[1])
    np.testing.assert_allclose(pieces, expected, atol=1e-4)


def test_box_rotated_90_about_z_swaps_extents(tmp_path):
    text = BARE + (
        "  - name: beam\n"
        "    box: {size: [0.4, 0.1, 0.2]}\n"
        "    X_WO: {translation: [1.0, 0.5, 0.3], rotation: !Rpy {deg: [0, 0, 90]}}\n")
    scene = MakeScene(workcell=_write_cell(tmp_path / "c", text))
    bounds = _world_hull_bounds(scene, "beam")
    # Rotated 90 deg about z: x extent 0.1, y extent 0.4, z unchanged.
    expected = np.array([[1.0 - 0.05, 0.5 - 0.2, 0.2], [1.0 + 0.05, 0.5 + 0.2, 0.4]])
    np.testing.assert_allclose(bounds, expected, atol=1e-9)


def test_convex_decomposition_cache_is_reused(tmp_path, monkeypatch):
    from crobots_drake.workcell.geometry import decompose  # CoACD runs in a child started here
    monkeypatch.setenv("CROBOTS_CACHE_DIR", str(tmp_path / "cache"))
    real = decompose._run_coacd
    calls = []

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(decompose, "_run_coacd", counting)
    folder = _write_cell(tmp_path / "c", BARE + (
        "  - name: tray\n"
        "    mesh: {file: tray.stl, scale: 0.001}\n"
        "    X_WO: {translation: [0.6, 0, 0]}\n"))
    shutil.copy(TRAY_MESH, folder / "tray.stl")
    first = MakeScene(workcell=folder)
    assert len(calls) == 1
    assert list((tmp_path / "cache" / "convex").glob("pieces-*/manifest.json"))

    def refuse(*args, **kwargs):
        raise AssertionError("coacd ran again although the cache holds the pieces")

    monkeypatch.setattr(decompose, "_run_coacd", refuse)
    second = MakeScene(workcell=folder)
    n1 = len(first.plant.GetCollisionGeometriesForBody(first.plant.GetBodyByName("tray")))
    n2 = len(second.plant.GetCollisionGeometriesForBody(second.plant.GetBodyByName("tray")))
    assert n1 == n2 > 1


# --------------------------------------------------------------------------- #
# Non-convex meshes: no false collision in the pocket; the hull collides.
# --------------------------------------------------------------------------- #
def _ik(scene, p_W, branch=None):
    q, _ = solve_point(scene=scene, p_WTcp=np.asarray(p_W, float), branch=branch)
    return q


def test_demo_tool_in_tray_pocket_is_clear(demo_scene, sg_clearance):
    in_tray = [0.70, -0.35, 0.48]  # the demo program's in_tray point, 50 mm above the floor
    q = _ik(demo_scene, in_tray)
    np.testing.assert_allclose(demo_scene.p_WTcp(q), in_tray, atol=1e-9)
    d, a, b = sg_clearance(demo_scene, q)
    assert d > 0.005, (d, a, b)
    c = _checker(demo_scene).clearance(q)
    assert c.distance == pytest.approx(d, abs=1e-9)


def test_demo_tray_as_hull_collides_in_pocket(demo_scene, make_cell, sg_clearance):
    folder = make_cell("demo", workcell=[("scale: 0.001}", "scale: 0.001, decompose: false}")])
    hull_scene = MakeScene(workcell=folder)
    q = _ik(hull_scene, [0.70, -0.35, 0.48])
    d, a, b = sg_clearance(hull_scene, q)
    assert d < -0.01 and b == "tray", (d, a, b)
    c = _checker(hull_scene).clearance(q)
    assert c.distance < -0.01 and c.body_b == "tray"


@pytest.mark.parametrize("p_W, what", [
    ([0.70, -0.35, 0.42], "10 mm into the pocket floor (top z = 0.43)"),
    ([0.775, -0.35, 0.47], "the tip inside the +x wall (x 0.76..0.80)"),
], ids=["floor", "wall"])
def test_demo_tool_pushed_into_tray_collides(demo_scene, sg_clearance, p_W, what):
    q = _ik(demo_scene, p_W)
    d, a, b = sg_clearance(demo_scene, q)
    assert d < -1e-3 and b == "tray", (what, d, a, b)
    c = _checker(demo_scene).clearance(q)
    assert c.distance == pytest.approx(d, abs=1e-9)
    assert c.body_b == "tray"


# --------------------------------------------------------------------------- #
# Collision filters.
# --------------------------------------------------------------------------- #
def _geometries(scene, body_name):
    plant = scene.plant
    return plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body_name))


def _filtered(scene, body_a, body_b):
    inspector = scene.scene_graph.model_inspector()
    return {inspector.CollisionFiltered(a, b)
            for a in _geometries(scene, body_a) for b in _geometries(scene, body_b)}


def test_adjacent_links_filtered_other_pairs_not(demo_scene):
    for a, b in [("base_link", "turret"), ("turret", "link1"), ("link1", "link2"),
                 ("link2", "tool")]:
        assert _filtered(demo_scene, a, b) == {True}, (a, b)
    for a, b in [("base_link", "link1"), ("base_link", "link2"), ("base_link", "tool"),
                 ("turret", "link2"), ("link1", "tool")]:
        assert _filtered(demo_scene, a, b) == {False}, (a, b)


def test_folded_elbow_adjacent_overlap_not_reported(demo_scene, sg_clearance):
    # Shoulder 0 (link 1 vertical), elbow 150 deg: link 2 (radius 0.034) folds
    # back along link 1 (radius 0.04). 0.1 m from the elbow link 2's axis is
    # 0.1 sin 30 = 0.05 m from link 1's axis: 0.05 - 0.034 < 0.04, they overlap
    # geometrically, but they are adjacent (elbow joint) and must not count.
    q = np.array([0.0, 0.0, math.radians(150)])
    d, a, b = sg_clearance(demo_scene, q)
    c = _checker(demo_scene).clearance(q)
    assert c.distance == pytest.approx(d, abs=1e-9)
    assert c.distance > 0.0 and {c.body_a, c.body_b} != {"link1", "link2"}


def test_base_vs_mounted_on_not_reported_vs_other_obstacle_reported(tmp_path, sg_clearance):
    # base_link: cylinder r = 0.12, z 0..0.03, then r = 0.07 up to z = 0.40.
    # A box overlapping the lower base by 20 mm (x from 0.10), not in mounted_on.
    text = BARE + (
        "  - name: crate\n"
        "    box: {size: [0.2, 0.2, 0.2]}\n"
        "    X_WO: {translation: [0.2, 0, 0.1]}\n")
    scene = MakeScene(workcell=_write_cell(tmp_path / "c", text))
    assert _filtered(scene, "base_link", "floor") == {True}
    assert _filtered(scene, "base_link", "crate") == {False}
    q = np.array([math.pi, 0.0, 0.5])  # arm away from the crate
    d, a, b = sg_clearance(scene, q)
    assert (a, b) == ("base_link", "crate")
    assert d == pytest.approx(-0.02, abs=1e-6)  # 0.12 - 0.10
    c = _checker(scene).clearance(q)
    assert (c.body_a, c.body_b) == ("base_link", "crate")
    assert c.distance == pytest.approx(-0.02, abs=1e-6)
    # Without mounted_on, the base standing 1 mm above the floor is reported.
    scene2 = MakeScene(workcell=_write_cell(tmp_path / "d", BARE.replace(
        "  mounted_on: [floor]\n", "")))
    assert _filtered(scene2, "base_link", "floor") == {False}
    c2 = _checker(scene2).clearance(q)
    assert (c2.body_a, c2.body_b) == ("base_link", "floor")
    assert c2.distance == pytest.approx(0.001, abs=1e-6)


def test_self_collision_link2_into_base_is_reported(tmp_path, sg_clearance):
    # Shoulder -120 deg: the elbow is at x = -0.5 sin 120 = -0.433, z = 0.5 -
    # 0.25 = 0.25. Elbow -150 deg points link 2 along +x at z = 0.25; its
    # collision cylinder (0.06..0.45 from the elbow) ends at x = 0.017 m inside
    # the base column (r = 0.07, z 0.03..0.40): depth 0.07 + 0.017 along x.
    scene = MakeScene(workcell=_write_cell(tmp_path / "c", BARE))
    q = np.array([0.0, math.radians(-120), math.radians(-150)])
    depth = 0.07 + (0.45 - 0.5 * math.sin(math.radians(120)))
    d, a, b = sg_clearance(scene, q)
    assert {a, b} == {"base_link", "link2"}
    assert d == pytest.approx(-depth, abs=1e-6)
    c = _checker(scene).clearance(q)
    assert {c.body_a, c.body_b} == {"base_link", "link2"}
    assert c.distance == pytest.approx(-depth, abs=1e-6)


# --------------------------------------------------------------------------- #
# robot.urdf
# --------------------------------------------------------------------------- #
def test_urdf_from_crobots_create_is_the_robot(tmp_path, demo_scene, capsys):
    folder = tmp_path / "c"
    folder.mkdir()
    status = cli.main(["create", "revolute", "--base-height", "0.5", "--link1", "0.5",
                       "--link2", "0.45", "--payload", "1.0",
                       "-o", str(folder / "robot.urdf")])
    capsys.readouterr()
    assert status == 0
    text = BARE.replace(
        "  spec:\n    configuration: revolute\n"
        "    dimensions: {base_height: 0.5, link1: 0.5, link2: 0.45}\n",
        "  urdf: robot.urdf\n")
    assert "urdf: robot.urdf" in text
    scene = MakeScene(workcell=_write_cell(folder, text))
    assert scene.robot.joint_names == demo_scene.robot.joint_names
    np.testing.assert_allclose(scene.robot.lower, demo_scene.robot.lower)
    np.testing.assert_allclose(scene.robot.upper, demo_scene.robot.upper)
    rng = np.random.default_rng(7)
    qs = rng.uniform(demo_scene.robot.lower, demo_scene.robot.upper, size=(20, 3))
    # Same kinematics as the demo's spec: closed form, and the plant's tcp frame.
    np.testing.assert_allclose(scene.p_WTcp(qs), demo_scene.p_WTcp(qs), atol=1e-12)
    context = scene.plant.CreateDefaultContext()
    tcp = scene.plant.GetFrameByName("tcp", scene.robot_instance)
    for q in qs:
        scene.plant.SetPositions(context, scene.robot_instance, q)
        np.testing.assert_allclose(tcp.CalcPoseInWorld(context).translation(),
                                   demo_scene.p_WTcp(q), atol=1e-9)


def test_unusable_robot_file_is_refused_clearly(tmp_path):
    # A robot file of its own is allowed (numerical IK, see test_robot_file.py),
    # but this one has no joints and no TCP frame.
    folder = tmp_path / "c"
    folder.mkdir()
    (folder / "robot.urdf").write_text(
        '<?xml version="1.0"?><robot name="r"><link name="base_link"/></robot>')
    text = BARE.replace(
        "  spec:\n    configuration: revolute\n"
        "    dimensions: {base_height: 0.5, link1: 0.5, link2: 0.45}\n",
        "  urdf: robot.urdf\n")
    _write_cell(folder, text)
    line = _line_of(folder, "urdf: robot.urdf")
    # The file is read once, by the scene's RobotModel (load_workcell reads the YAML).
    with pytest.raises(WorkcellError) as info:
        MakeScene(workcell=folder)
    message = str(info.value)
    assert message.startswith(f"{folder / 'workcell.yaml'}:{line}: robot.urdf: ")
    # No tcp_frame given: the TCP would be the chain's last link, but there is no chain.
    assert "no moving joint" in message
    with pytest.raises(WorkcellError, match="URDF file not found: .*missing.urdf"):
        load_workcell(_write_cell(tmp_path / "d", text.replace("robot.urdf", "missing.urdf")))
