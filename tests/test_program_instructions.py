"""Tests of the controller instructions of a program (moveabsj, tcp_speed_mm_s,
set_output, wait_input) and of the cell's equipment (tools, payloads, I/O).

References: the programs' and cells' own line numbers, the labels and times
written out by hand, and the physical rules of a rotational inertia (the
principal moments' triangle inequality, checked here on hand-built cases).
"""

import re

import numpy as np
import pytest

from crobots_drake.errors import ConfigError, ProgramError, WorkcellError
from crobots_drake.planning.cycle import plan_cycle
from crobots_drake.program import load_program, resolve_program
from crobots_drake.workcell.config import load_workcell
from crobots_drake.workcell.equipment import inertia_matrix

IO = """
outputs:
  gripper_close: {number: 1}
  vacuum: {number: 7, controller_name: doVacuum}
inputs:
  part_present: {number: 3}
"""


@pytest.fixture(scope="module")
def io_cell(tmp_path_factory):
    """The demo cell with two outputs and one input declared."""
    import shutil
    from conftest import WORKCELLS
    folder = tmp_path_factory.mktemp("io") / "demo"
    shutil.copytree(WORKCELLS / "demo", folder)
    path = folder / "workcell.yaml"
    path.write_text(path.read_text() + IO)
    return folder


@pytest.fixture(scope="module")
def io_scene(io_cell):
    from crobots_drake.workcell.scene import MakeScene
    return MakeScene(workcell=io_cell)


def _write(folder, text, name="p.yaml"):
    path = folder / name
    path.write_text(text)
    return path


PROGRAM = """\
name: io
points:
  a: {xyz: [0.6, -0.3, 0.75]}
  j: {joints: {base_deg: 20, shoulder_deg: 20, elbow_deg: 80}}
instructions:
  - home: true
  - movej: a
  - set_output: {name: gripper_close, value: true}
  - wait_input: {name: part_present, value: true, timeout: 1.5}
  - wait: 0.25
  - moveabsj: j
  - moveabsj: ready
  - set_output: {name: vacuum, value: false}
  - movel: a
    tcp_speed_mm_s: 150
"""


def test_io_instructions_resolve_with_labels_signals_and_times(io_scene, tmp_path):
    program = resolve_program(program=load_program(_write(tmp_path, PROGRAM)), scene=io_scene)
    ins = program.instructions
    assert [i.kind for i in ins] == ["home", "movej", "set_output", "wait_input", "wait",
                                     "moveabsj", "moveabsj", "set_output", "movel"]
    assert [i.is_move for i in ins] == [True, True, False, False, False, True, True, False,
                                        True]
    assert ins[2].label == "2: set_output gripper_close = 1"
    assert ins[2].signal == ("gripper_close", True) and ins[2].wait == 0.0
    assert ins[3].label == "3: wait_input part_present = 1 (timeout 1.5 s)"
    assert ins[3].signal == ("part_present", True) and ins[3].wait == 1.5
    assert ins[7].signal == ("vacuum", False)
    # moveabsj to a joints: point and to a cell position, by hand in rad.
    np.testing.assert_allclose(ins[5].q, np.radians([20, 20, 80]), atol=1e-12)
    np.testing.assert_allclose(ins[6].q, np.radians([0, 20, 80]), atol=1e-12)
    assert ins[8].tcp_speed == pytest.approx(0.150)   # mm/s -> m/s
    assert all(i.tool == "default" and i.payload is None for i in ins)
    # Timing: the robot holds still through the non-moves, for wait and for
    # the wait_input's timeout; set_output takes no time.
    cycle = plan_cycle(scene=io_scene, program=program)
    d = [s.duration for s in cycle.segments]
    assert d[2] == 0.0 and d[3] == pytest.approx(1.5) and d[4] == pytest.approx(0.25)
    assert d[7] == 0.0
    for k in (2, 3, 4, 7):
        np.testing.assert_array_equal(cycle.segments[k].q_start, cycle.segments[k].q_end)
    # the cycle time is the sum of its parts
    assert cycle.duration == pytest.approx(sum(d), abs=1e-12)


@pytest.mark.parametrize("edit, needle, message", [
    ("  - moveabsj: j\n", "  - moveabsj: a\n",
     r"instructions\[5\]\.moveabsj: moveabsj moves to a joint target, but point 'a' is a "
     r"TCP point"),
    ("{name: gripper_close, value: true}", "{name: gripper_open, value: true}",
     r"instructions\[2\]\.set_output\.name: unknown output 'gripper_open'; the cell's "
     r"outputs: gripper_close, vacuum"),
    ("{name: part_present, value: true, timeout: 1.5}",
     "{name: part_absent, value: true, timeout: 1.5}",
     r"instructions\[3\]\.wait_input\.name: unknown input 'part_absent'"),
])
def test_io_instructions_refer_to_the_cell(io_scene, tmp_path, edit, needle, message):
    path = _write(tmp_path, PROGRAM.replace(edit, needle))
    line = 1 + path.read_text().splitlines().index(needle.rstrip("\n")) \
        if needle.endswith("\n") else None
    with pytest.raises(ProgramError) as info:
        resolve_program(program=load_program(path), scene=io_scene)
    text = str(info.value)
    assert re.search(message, text), text
    assert text.startswith(f"{path}:"), text
    if line is not None:
        assert text.startswith(f"{path}:{line}:"), text


@pytest.mark.parametrize("instruction, message", [
    ("{wait: 1, tcp_speed_mm_s: 100}",
     r"tcp_speed_mm_s is a move's TCP speed limit: it belongs to a move \(home, movej, "
     r"moveabsj, movel\), not a wait"),
    # NaN is refused by the YAML reader before the program sees it
    ("{movel: a, tcp_speed_mm_s: .nan}", r"tcp_speed_mm_s: '\.nan' is not a finite number"),
    ("{movel: a, tcp_speed_mm_s: -5}", r"TCP speed \(mm/s\) -5(\.0)? must be a positive"),
    ("{movel: a, tcp_speed_mm_s: 0}", r"TCP speed \(mm/s\) 0(\.0)? must be a positive"),
    ("{movel: a, tcp_speed_mm_s: 20000}", r"20000 mm/s is beyond 10000 mm/s"),
    ("{wait_input: {name: part_present}}", r"wait_input needs a timeout \(s\)"),
    ("{wait_input: {name: part_present, timeout: -1}}", r"timeout -1(\.0)? s must be >= 0"),
    ("{set_output: {value: true}}", r"set_output needs the signal's name"),
    ("{set_output: {name: x, value: true}, wait: 1}",
     r"needs exactly one of .* \(got set_output, wait\)"),
    ("{tool: ''}", r"tool names a point, tool or payload; got ''"),
])
def test_instruction_fields_are_validated_naming_file_line_key(tmp_path, instruction,
                                                               message):
    text = f"points:\n  a: {{xyz: [0.6, 0, 0.7]}}\ninstructions:\n  - {instruction}\n"
    path = _write(tmp_path, text)
    with pytest.raises((ProgramError, ConfigError)) as info:
        load_program(path)
    text = str(info.value)
    assert text.startswith(f"{path}:4: instructions[0]"), text
    assert re.search(message, text), text


def test_set_output_value_must_be_a_bool(tmp_path):
    path = _write(tmp_path, "instructions:\n  - set_output: {name: x, value: 3}\n")
    with pytest.raises((ProgramError, ConfigError)) as info:
        load_program(path)
    assert f"{path}:2:" in str(info.value) and "value" in str(info.value)


# --------------------------------------------------------------------------- #
# The cell's equipment.
# --------------------------------------------------------------------------- #
def test_inertia_matrix_is_the_symmetric_tensor():
    I = inertia_matrix([1.0, 2.0, 2.5, 0.1, -0.2, 0.3], where="here")
    np.testing.assert_array_equal(I, [[1.0, 0.1, -0.2], [0.1, 2.0, 0.3], [-0.2, 0.3, 2.5]])
    # A thin rod along z: Ixx = Iyy, Izz = 0 is the limit of the triangle rule.
    inertia_matrix([1.0, 1.0, 0.0, 0, 0, 0], where="here")


@pytest.mark.parametrize("values, message", [
    ([1.0, 1.0, 2.5, 0, 0, 0], r"principal moments .* I1 \+ I2 >= I3"),   # 1 + 1 < 2.5
    ([-1.0, 1.0, 1.0, 0, 0, 0], r"must be >= 0"),
    ([1.0, 1.0, 1.0, 0, 0], r"must be six numbers"),
    ([1.0, 1.0, float("nan"), 0, 0, 0], r"must be six numbers"),
    # positive diagonal, but the products make it indefinite: eigenvalues 0.5 -/+ 2
    ([0.5, 0.5, 1.0, 2.0, 0, 0], r"principal moments"),
])
def test_inertia_matrix_refuses_what_no_body_has(values, message):
    with pytest.raises(WorkcellError, match=message):
        inertia_matrix(values, where="cell.yaml:3: payloads.part.inertia")


@pytest.mark.parametrize("block, key, message", [
    ("outputs:\n  a: {number: 1}\n  b: {number: 1}\n", "b",
     r"outputs\.b\.number: output 'b' has number 1, as 'a' has"),
    ("outputs:\n  a: {number: -1}\n", "a", r"signal number -1 must be an integer in 0\.\.4096"),
    ("inputs:\n  2bad: {number: 1}\n", "2bad", r"input name '2bad' must be an identifier"),
    ("tools:\n  default: {p_WristTcp: [0, 0, 0.1]}\n", "default",
     r"'default' is the robot's own tool"),
    ("tools:\n  t: {p_WristTcp: [0, 0, 0.1], mass: -1}\n", "t", r"tool mass -1"),
    ("tools:\n  t: {p_WristTcp: [0, 0, 0.1], inertia: [1, 1, 3, 0, 0, 0]}\n", "t",
     r"tools\.t\.inertia: inertia .* is not a rigid body's"),
    ("payloads:\n  none: {mass: 1}\n", "none", r"'none' means no payload"),
    ("payloads:\n  p: {mass: .nan}\n", "p", r"payloads\.p\.mass: '\.nan' is not a finite"),
    ("payloads:\n  p: {mass: 0}\n", "p", r"payload mass 0(\.0)? must be a positive"),
    ("payloads:\n  p: {mass: 1, p_com: [0, 0]}\n", "p", r"p_com: centre of mass"),
    ("payloads:\n  p: {mass: 1, box: {size: [0.1, 0.1]}, sphere: {radius: 0.1}}\n", "p",
     r"payload 'p' has box and sphere; give at most one"),
    ("payloads:\n  p: {mass: 1, box: {size: [0.1, 0.1, 0]}}\n", "p",
     r"box size .* must be three positive lengths"),
    ("payloads:\n  p: {mass: 1, sphere: {radius: -0.1}}\n", "p", r"radius -0\.1 must be a positive"),
    ("payloads:\n  p: {mass: 1, X_TcpP: {translation: [0, 0, 50]}}\n", "p",
     r"X_TcpP\.translation: translation .* within 10 m"),
])
def test_equipment_errors_name_file_line_key(tmp_path, block, key, message):
    import shutil
    from conftest import WORKCELLS
    folder = tmp_path / "demo"
    shutil.copytree(WORKCELLS / "demo", folder)
    path = folder / "workcell.yaml"
    text = path.read_text() + block
    path.write_text(text)
    line = text.splitlines().index(next(ln for ln in block.splitlines()
                                        if ln.strip().startswith(f"{key}:"))) + 1
    with pytest.raises((WorkcellError, ConfigError)) as info:
        load_workcell(folder)
    err = str(info.value)
    assert re.search(message, err), err
    assert err.startswith(f"{path}:"), err
    # Errors about a whole entry name its line; a sub-key may sit on it too.
    assert int(err.split(":")[1]) == line, (err, line)


def test_unknown_equipment_keys_are_refused(tmp_path):
    import shutil
    from conftest import WORKCELLS
    folder = tmp_path / "demo"
    shutil.copytree(WORKCELLS / "demo", folder)
    path = folder / "workcell.yaml"
    path.write_text(path.read_text() + "payloads:\n  p: {mass: 1, weight: 2}\n")
    with pytest.raises(ConfigError, match=r"payloads\.p.*weight"):
        load_workcell(folder)
