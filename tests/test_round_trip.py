"""Round trips through the controller languages: export -> import -> the same program.

For RAPID (the ABB IRB 120 cell workcells/pick_place_io), KRL (the same cell
on a KUKA KR 6 R700 sixx) and URScript (on a UR5e), a program with every
instruction kind (home, movej, moveabsj, movel with a TCP speed, wait,
wait_input, set_output, tool and payload changes) is verified, exported
with crobots' writer, read back with crobots' importer and resolved again in
the same cell. The references are the original program's own resolved
instructions:

- the same instructions in order (a joint move stays a joint move: RAPID
  MoveAbsJ / KRL PTP to an E6AXIS / URScript movej of a joint list all read
  back as joint targets, so ``home`` comes back as ``moveabsj`` or
  ``movej``), with the same waits, timeouts, signals, tools and payloads;
- the same joint targets to 1e-6 rad and TCP poses to 1e-6 m / 1e-6 rad
  (through Drake's frames of each instruction's load scene);
- the same speeds: every movel's TCP speed to 1e-9 m/s; a joint move's
  speed in each language's native form (RAPID: its TCP speed limit, as
  MoveJ's v_tcp; KRL: the whole percent of $VEL_AXIS; URScript: the leading
  axis's v of a UR5e, whose joints share one limit);
- the same verified cycle time (to 1 ms), since the same instructions under
  the same limits must time the same.
"""

import re
import shutil

import numpy as np
import pytest

from conftest import WORKCELLS, crobots
from crobots_drake.program import load_program, resolve_program
from crobots_drake.workcell.loads import instruction_scene
from crobots_drake.workcell.scene import MakeScene

# language -> (file suffix, the cell's robot model, its home in the vendor's convention,
#              how a joint move's speed is written in the program)
LANGUAGES = {
    "rapid": (".mod", "abb_irb120",
              "{j1_deg: 0, j2_deg: 0, j3_deg: 0, j4_deg: 0, j5_deg: 30, j6_deg: 0}",
              "tcp_speed_mm_s: 600"),
    "krl": (".src", "kuka_kr6_r700_sixx",
            "{j1_deg: 0, j2_deg: -90, j3_deg: 90, j4_deg: 0, j5_deg: 90, j6_deg: 0}",
            "speed: 0.5"),
    "urscript": (".script", "ur5e",
                 "{j1_deg: 0, j2_deg: -90, j3_deg: 90, j4_deg: -90, j5_deg: -90, j6_deg: 0}",
                 "speed: 0.5"),
}
JOINT_MOVES = ("home", "movej", "moveabsj")


@pytest.fixture(scope="module", params=sorted(LANGUAGES))
def trip(request, tmp_path_factory):
    """(language, scene, the original program path, the imported program path)."""
    language = request.param
    suffix, model, home, joint_speed = LANGUAGES[language]
    folder = tmp_path_factory.mktemp(language) / "cell"
    shutil.copytree(WORKCELLS / "pick_place_io", folder)
    cell = folder / "workcell.yaml"
    text = cell.read_text().replace("model: abb_irb120", f"model: {model}")
    cell.write_text(re.sub(r"home: \{.*\}", f"home: {home}", text))
    program = (folder / "program.yaml").read_text()
    program = re.sub(r"ready: +\{joints: \{.*\}\}",
                     "ready: {joints: " + home.replace("j1_deg: 0", "j1_deg: 45") + "}",
                     program)
    program = program.replace("speed: 0.5", joint_speed)
    assert joint_speed in program
    if language == "rapid":
        # RAPID has no joint speed fraction: every joint move carries its v_tcp.
        for move in ("- home: true\n", "- moveabsj: ready\n"):
            assert move in program
            program = program.replace(move, move + f"    {joint_speed}\n")
    (folder / "program.yaml").write_text(program)
    out = folder.parent / f"exported{suffix}"
    proc = crobots("export", folder, "--format", language, "-o", out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    back = folder.parent / "imported.yaml"
    proc = crobots("import", out, "--cell", folder, "-o", back)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    scene = MakeScene(workcell=folder)
    return language, scene, folder / "program.yaml", back, out


def _resolved(scene, path):
    return resolve_program(program=load_program(path), scene=scene).instructions


def _same_kind(a, b):
    if b.kind in JOINT_MOVES:
        return a.kind in JOINT_MOVES
    return a.kind == b.kind


def test_the_same_instructions_targets_and_equipment_come_back(trip):
    language, scene, original, back, _ = trip
    before, after = _resolved(scene, original), _resolved(scene, back)
    assert len(after) == len(before), ([i.label for i in after], [i.label for i in before])
    for a, b in zip(after, before):
        assert _same_kind(a, b), (a.label, b.label)
        assert (a.tool, a.payload) == (b.tool, b.payload), (a.label, b.label)
        assert a.wait == pytest.approx(b.wait, abs=1e-12)
        assert a.signal == b.signal
        if not b.is_move:
            continue
        np.testing.assert_allclose(a.q, b.q, atol=1e-6, rtol=0)
        # The TCP pose through Drake's tcp frame of the instruction's load scene.
        for ins in (a, b):
            load = instruction_scene(scene, ins)
            plant = load.plant
            context = plant.CreateDefaultContext()
            plant.SetPositions(context, load.robot_instance, ins.q)
            ins.X_W = plant.GetFrameByName(load.robot_model.tcp_frame, load.robot_instance) \
                .CalcPoseInWorld(context)
        np.testing.assert_allclose(a.X_W.translation(), b.X_W.translation(), atol=1e-6)
        np.testing.assert_allclose(a.X_W.rotation().matrix(), b.X_W.rotation().matrix(),
                                   atol=1e-6)


def test_the_same_speeds_come_back(trip):
    language, scene, original, back, _ = trip
    before, after = _resolved(scene, original), _resolved(scene, back)
    for a, b in zip(after, before):
        if b.kind == "movel":
            assert a.tcp_speed == pytest.approx(b.tcp_speed, abs=1e-9)
        elif b.kind in ("movej", "moveabsj") and language == "rapid":
            # RAPID's MoveJ/MoveAbsJ v_tcp: the TCP speed limit of the joint move
            assert a.tcp_speed == pytest.approx(b.tcp_speed, abs=1e-9)
            assert a.speed == b.speed == 1.0
        elif b.kind in ("movej", "moveabsj"):
            assert a.speed == pytest.approx(b.speed, abs=1e-9), (a.label, b.label)


def test_the_same_cycle_time_comes_back(trip):
    language, scene, original, back, _ = trip
    from crobots_drake.planning.cycle import plan_cycle
    cycles = [plan_cycle(scene=scene, program=resolve_program(program=load_program(p),
                                                              scene=scene))
              for p in (original, back)]
    assert cycles[1].duration == pytest.approx(cycles[0].duration, abs=1e-3)


def test_the_exported_file_checks_directly_with_the_same_verdict(trip):
    language, scene, original, back, exported = trip
    proc = crobots("check", scene.workcell.folder, exported)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "OK:" in proc.stdout


def test_a_movel_without_tcp_speed_is_said_to_run_faster_on_the_controller(tmp_path):
    """kr6_r700_pick's movels have speed fractions only: the KRL export writes
    their verified peak TCP speed as $VEL.CP and says so; read back, the
    program's cycle is indeed shorter (the controller cruises at the peak)."""
    out = tmp_path / "pick.src"
    proc = crobots("export", WORKCELLS / "kr6_r700_pick", "--format", "krl", "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert "movel without tcp_speed_mm_s (3: movel at_pick;" in proc.stderr
    original = crobots("check", WORKCELLS / "kr6_r700_pick")
    back = crobots("check", WORKCELLS / "kr6_r700_pick", out)

    def cycle_time(proc):
        return float(re.search(r"cycle ([0-9.]+) s", proc.stdout).group(1))
    assert cycle_time(back) < cycle_time(original)


def test_every_movel_with_a_tcp_speed_gets_no_such_note(tmp_path, trip):
    language, scene, _, _, _ = trip
    proc = crobots("export", scene.workcell.folder, "--format", language,
                   "-o", tmp_path / f"again{LANGUAGES[language][0]}")
    assert proc.returncode == 0 and "tcp_speed_mm_s" not in proc.stderr, proc.stderr
