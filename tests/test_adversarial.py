"""Adversarial program and cell files: each is refused with file:line: key."""

import json
import re
import shutil
from pathlib import Path

import pytest

from crobots_drake.errors import ConfigError, SpecError
from crobots_drake.program import load_program
from crobots_drake.robot.spec import JointLimits, RobotSpec, ToolSpec, resolve
from crobots_drake.robot.urdf import make_robot_urdf
from crobots_drake.workcell.config import load_workcell

DEMO = Path(__file__).resolve().parent.parent / "workcells" / "demo"


@pytest.mark.parametrize("text, pattern", [
    ("instructions: null\n",
     r"program\.yaml:1: instructions: expected a list, got null"),
    ("points: {a: {xyz: [1e5, 0, 0]}}\ninstructions: [{movej: a}]\n",
     r"program\.yaml:1: points\.a\.xyz: .* is beyond 1000 m"),
    # Beyond any plausible setting: refused while reading, at the value itself.
    ("points: {a: {xyz: [1e308, 0, 0]}}\ninstructions: [{movej: a}]\n",
     r"program\.yaml:1: points\.a\.xyz\[0\]: '1e308' is beyond ±1e\+12"),
    ("points: {a: {xyz_mm: [2e6, 0, 0]}}\ninstructions: [{movej: a}]\n",
     r"points\.a\.xyz_mm: .* is beyond 1e\+06 mm"),
    ("points: {a: {xyz: [0.5, 0, 0.5]}}\ninstructions: [{movej: a, speed: 1e-9}]\n",
     r"program\.yaml:2: instructions\[0\]\.speed: speed 1e-09 must be a fraction in "
     r"\[0\.001, 1\]"),
    ("points:\n  a: {xyz: [0.5, 0, 0.5]}\n  a: {xyz: [0.5, 0, 0.6]}\n"
     "instructions: [{movej: a}]\n",
     r"program\.yaml:3: points\.a: key 'a' is given twice"),
    ("instructions: [{movej: a, wait: 2}]\n",
     r"program\.yaml:1: instructions\[0\]: instruction 0 needs exactly one of home, movej, "
     r"moveabsj, movel, wait, set_output, wait_input, tool, payload \(got movej, wait\)"),
    ("points: {a: {xyz: [0.5, 0, .inf]}}\ninstructions: [{movej: a}]\n",
     r"program\.yaml:1: points\.a\.xyz\[2\]: '\.inf' is not a finite number"),
    ("instructions: [{home: maybe}]\n",
     r"program\.yaml:1: instructions\[0\]\.home: expected true or false, got 'maybe'"),
])
def test_bad_program_is_refused_with_its_line(tmp_path, text, pattern):
    path = tmp_path / "program.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=pattern):
        load_program(path)


@pytest.mark.parametrize("text, pattern", [
    ("", r"robot: the robot needs exactly one of spec"),
    ("- a\n", r"workcell\.yaml:1: expected a mapping of name, description, robot"),
    ("name: x\nrobot: ~\n", r"workcell\.yaml:2: robot: expected a mapping, got null"),
    ("name: x\nobstacles:\n", r"workcell\.yaml:2: obstacles: expected a list, got null"),
])
def test_bad_cell_is_refused_with_its_line(tmp_path, text, pattern):
    folder = tmp_path / "cell"
    shutil.copytree(DEMO, folder)
    (folder / "workcell.yaml").write_text(text)
    with pytest.raises(ConfigError, match=pattern):
        load_workcell(folder)


# ------------------------------------------------------ robot spec types
@pytest.mark.parametrize("make, key, pattern", [
    (lambda: RobotSpec(dimensions=[1, 2]), ("dimensions",),
     r"^dimensions must be a mapping of dimension names to lengths \(m\), got \[1, 2\] "
     r"\(list\)$"),
    (lambda: RobotSpec(name=5), ("name",), r"^name must be text, got 5 \(int\)$"),
    (lambda: RobotSpec(configuration=None), ("configuration",), r"must be text, got None"),
    (lambda: RobotSpec(tool=3), ("tool",), r"^tool must be a mapping of p_WristTcp, mass, "
                                           r"radius, rpy_deg; got 3 \(int\)$"),
    (lambda: RobotSpec(tool=ToolSpec(p_WristTcp="0 0 1")), ("tool", "p_WristTcp"),
     r"tool\.p_WristTcp must be 3 numbers \(m\), got '0 0 1' \(str\)"),
    (lambda: RobotSpec(tool=ToolSpec(mass=[1])), ("tool", "mass"),
     r"tool\.mass must be a number, got \[1\] \(list\)"),
    (lambda: RobotSpec(joint_limits={"elbow": 3}), ("joint_limits", "elbow"),
     r"joint_limits\.elbow must be a mapping of lower, upper"),
    (lambda: RobotSpec(joint_limits=["elbow"]), ("joint_limits",),
     r"joint_limits must be a mapping of joint names"),
    (lambda: RobotSpec(dimensions={3: 0.5}), ("dimensions",), r"the name 3 \(int\) must be text"),
    (lambda: RobotSpec(dimensions={"link1": "0.5"}), ("dimensions", "link1"),
     r"dimension link1 must be a number, got '0\.5' \(str\)"),
    (lambda: RobotSpec(payload=True), ("payload",), r"payload must be a number, got True"),
    (lambda: RobotSpec(link_mass="heavy"), ("link_mass",), r"link_mass must be a number"),
    (lambda: RobotSpec(joint_limits={"elbow": JointLimits(upper=[1.0])}),
     ("joint_limits", "elbow", "upper"), r"joint elbow upper limit must be a number"),
])
def test_spec_of_wrong_types_is_refused_with_its_key(make, key, pattern):
    # Python callers and the spec embedded in a URDF bypass the YAML checks;
    # resolve() must still refuse with a SpecError, never an AttributeError.
    with pytest.raises(SpecError, match=pattern) as info:
        resolve(make())
    assert info.value.key == key


def test_urdf_with_a_corrupt_embedded_spec_names_file_line_and_key(tmp_path):
    from conftest import assert_one_line_error, crobots
    urdf = make_robot_urdf(RobotSpec())
    good = urdf.split(" crobots_drake spec: ", 1)[1].split(" -->", 1)[0]
    bad = json.loads(good)
    bad["dimensions"] = [1, 2]
    (tmp_path / "robot.urdf").write_text(urdf.replace(good, json.dumps(bad)))
    (tmp_path / "workcell.yaml").write_text("name: x\nrobot:\n  urdf: robot.urdf\n")
    err = assert_one_line_error(crobots("home", tmp_path))
    assert re.search(r"workcell\.yaml:3: robot\.urdf: .*robot\.urdf: crobots_drake spec "
                     r"comment: dimensions must be a mapping", err), err


@pytest.mark.parametrize("old, new, pattern", [
    ("    dimensions: {base_height: 0.5, link1: 0.5, link2: 0.45}   # G, H, E (m)",
     "    dimensions: [1, 2]",
     r"workcell\.yaml:8: robot\.spec\.dimensions: expected a mapping, got a list"),
    ("    payload: 1.0", "    payload: 1.0\n    name: 5",
     r"workcell\.yaml:10: robot\.spec\.name: expected text, got '5' \(a number\)"),
    ("  tool: {p_WristTcp: [0, 0, 0.10], mass: 0.2}", "  tool: 3",
     r"workcell\.yaml:11: robot\.tool: expected a mapping of p_WristTcp, mass, p_com, inertia, radius, rpy_deg; "
     r"got a value '3'"),
    ("    payload: 1.0", "    payload: 1.0\n    tool: [0, 0, 1]",
     r"workcell\.yaml:10: robot\.spec\.tool: expected a mapping of p_WristTcp"),
    ("  tool: {p_WristTcp: [0, 0, 0.10], mass: 0.2}", "  tool: {p_WristTcp: 0.1}",
     r"workcell\.yaml:11: robot\.tool\.p_WristTcp: expected a list, got a value '0\.1'"),
    ("    payload: 1.0", "    payload: 1.0\n    joint_limits: {elbow: 2}",
     r"workcell\.yaml:10: robot\.spec\.joint_limits\.elbow: expected a mapping of lower"),
    ("    payload: 1.0", "    payload: [1.0]",
     r"workcell\.yaml:9: robot\.spec\.payload: expected a number, got a list"),
])
def test_cell_spec_of_wrong_types_exits_2_with_file_line_key(tmp_path, old, new, pattern):
    from conftest import assert_one_line_error, crobots
    folder = tmp_path / "cell"
    shutil.copytree(DEMO, folder)
    text = (folder / "workcell.yaml").read_text()
    assert old in text
    (folder / "workcell.yaml").write_text(text.replace(old, new, 1))
    err = assert_one_line_error(crobots("check", folder))
    assert re.search(pattern, err), err
