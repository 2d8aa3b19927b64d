"""The I/O and the TCP speeds in the reports: check JSON and text, JUnit, verify.

Independent references:

- the cell's own ``workcell.yaml`` read with PyYAML (not crobots' loader)
  for the signals' numbers and controller names;
- the cycle planned again here (resolve_program + plan_cycle) and each
  signal's time summed from the durations of the segments before it
  (never their ``t_start``); a wait_input's timeout and a wait's value from
  the program text;
- Python's strict JSON reader, the Jenkins xUnit plugin's junit-10.xsd
  (xmlschema) and junitparser for the JUnit file;
- each movel's peak TCP speed against central finite differences in time of
  Drake's ``tcp`` frame (the scene's plant).

The cell: a tmp copy of workcells/kr6_r700_pick (six-axis) with outputs and
inputs declared, and a program with set_output, wait_input and TCP speeds.
"""

import io
import json
import shutil

import junitparser
import numpy as np
import pytest
import xmlschema
import yaml

from conftest import WORKCELLS, crobots
from crobots_drake.report import CheckReport, InstructionReport, SignalEvent, junit_tree
from test_junit import XSD

SIGNALS = """
outputs:
  gripper: {number: 3}
  blow: {number: 17, controller_name: doBlow}
inputs:
  part_present: {number: 12}
"""

PROGRAM = """\
name: io_cycle
points:
  above_pick:  {xyz: [0.40, -0.35, 0.40], rpy_deg: [0, 180, 0]}
  at_pick:     {xyz: [0.40, -0.35, 0.26], rpy_deg: [0, 180, 0]}
  above_place: {xyz: [0.40, 0.35, 0.40], rpy_deg: [0, 180, 0]}
  at_place:    {xyz: [0.40, 0.35, 0.26], rpy_deg: [0, 180, 0]}
instructions:
  - home: true
  - set_output: {name: blow, value: false}
  - movej: above_pick
  - movel: at_pick
    tcp_speed_mm_s: 100
  - wait_input: {name: part_present, value: true, timeout: 0.5}
  - set_output: {name: gripper, value: true}
  - wait: 0.3
  - movel: above_pick
  - movej: above_place
  - movel: at_place
    tcp_speed_mm_s: 250
  - set_output: {name: gripper, value: false}
  - set_output: {name: blow, value: true}
  - wait: 0.2
  - movel: above_place
  - home: true
"""

# instruction index -> the program's own values
OUTPUTS = {1: ("blow", False), 5: ("gripper", True), 10: ("gripper", False),
           11: ("blow", True)}
INPUTS = {4: ("part_present", True, 0.5)}
TCP_LIMITS = {3: 0.100, 7: None, 9: 0.250, 13: None}   # movel index -> limit m/s


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    folder = tmp_path_factory.mktemp("io") / "kr6_io"
    shutil.copytree(WORKCELLS / "kr6_r700_pick", folder)
    with open(folder / "workcell.yaml", "a") as f:
        f.write(SIGNALS)
    (folder / "program.yaml").write_text(PROGRAM)
    return folder


@pytest.fixture(scope="module")
def declared(cell):
    """The signals as the cell file declares them (PyYAML)."""
    data = yaml.safe_load((cell / "workcell.yaml").read_text())
    return data["outputs"], data["inputs"]


@pytest.fixture(scope="module")
def planned(cell):
    """(scene, cycle) planned here; the start time of every instruction summed
    from the durations of the segments before it."""
    from crobots_drake.planning.cycle import plan_cycle
    from crobots_drake.program import load_program, resolve_program
    from crobots_drake.workcell.scene import MakeScene
    scene = MakeScene(workcell=cell)
    program = resolve_program(program=load_program(cell / "program.yaml"), scene=scene)
    cycle = plan_cycle(scene=scene, program=program)
    durations = [seg.t_end - seg.t_start for seg in cycle.segments]
    starts = {seg.instruction.index: float(sum(durations[:k]))
              for k, seg in enumerate(cycle.segments)}
    return scene, cycle, starts


@pytest.fixture(scope="module")
def check_json(cell):
    proc = crobots("check", cell, cell / "program.yaml", "--json")
    assert proc.returncode == 0, proc.stderr

    def refuse(token):
        raise AssertionError(f"not JSON: {token}")
    return json.loads(proc.stdout, parse_constant=refuse)


@pytest.fixture(scope="module")
def check_text(cell, tmp_path_factory):
    junit = tmp_path_factory.mktemp("junit") / "junit.xml"
    proc = crobots("check", cell, cell / "program.yaml", "--junit", junit)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout, junit


@pytest.fixture(scope="module")
def verified(cell, tmp_path_factory):
    from crobots_drake.pipeline.verify import print_summary, verify
    out = tmp_path_factory.mktemp("verify") / "report"
    result = verify(workcell=cell, program=cell / "program.yaml", out=out, replay=False,
                    plots=False)
    text = io.StringIO()
    print_summary(result, file=text)
    return json.loads((out / "summary.json").read_text()), text.getvalue()


def _expected_outputs(declared, starts):
    outputs, _ = declared
    return [{"instruction_index": k, "name": name, "value": value,
             "number": outputs[name]["number"],
             "controller_name": outputs[name].get("controller_name", name),
             "time": starts[k]}
            for k, (name, value) in sorted(OUTPUTS.items())]


# ------------------------------------------------------------------ check --json
def test_check_json_lists_outputs_with_their_times_and_numbers(check_json, declared, planned):
    _, _, starts = planned
    got = check_json["outputs"]
    want = _expected_outputs(declared, starts)
    assert [(o["index"], o["name"], o["value"], o["number"], o["controller_name"])
            for o in got] == [(w["instruction_index"], w["name"], w["value"], w["number"],
                               w["controller_name"]) for w in want]
    for o, w in zip(got, want):
        assert o["time"] == pytest.approx(w["time"], abs=1e-9)
        assert "timeout" not in o
    # The report's instruction rows agree: each output at its instruction's start.
    rows = {i["index"]: i for i in check_json["instructions"]}
    for o in got:
        assert rows[o["index"]]["label"] == o["instruction"]
        assert rows[o["index"]]["t_start"] == pytest.approx(o["time"], abs=1e-12)
    # The first output is set before the robot moves; two outputs in a row
    # are set at the same time (set_output takes no time).
    assert got[0]["time"] == 0.0
    assert got[2]["time"] == got[3]["time"]


def test_check_json_lists_inputs_with_timeout_and_time(check_json, declared, planned):
    _, inputs = declared
    _, _, starts = planned
    (k, (name, value, timeout)), = INPUTS.items()
    (got,) = check_json["inputs"]
    assert (got["index"], got["name"], got["value"], got["timeout"]) == (k, name, value,
                                                                         timeout)
    assert got["number"] == inputs[name]["number"]
    assert got["time"] == pytest.approx(starts[k], abs=1e-9)
    # The cycle waits for the timeout: the next instruction starts that much later.
    assert starts[k + 1] - starts[k] == pytest.approx(timeout, abs=1e-12)


def test_check_json_gives_each_movels_peak_tcp_speed_and_limit(check_json, planned):
    from test_tcp_speed import _drake_speed
    scene, cycle, _ = planned
    rows = {i["index"]: i for i in check_json["instructions"]}
    assert {k for k, r in rows.items() if "peak_tcp_speed_m_s" in r} == set(TCP_LIMITS)
    segs = {seg.instruction.index: seg for seg in cycle.segments}
    for k, limit in TCP_LIMITS.items():
        row, seg = rows[k], segs[k]
        assert row["tcp_speed_limit_m_s"] == (None if limit is None else pytest.approx(limit))
        _, speed, _ = _drake_speed(scene, lambda t: cycle.sample(t)[0], seg.t_start,
                                   seg.t_end, n=2001)
        assert row["peak_tcp_speed_m_s"] == pytest.approx(speed.max(), rel=2e-3)
        if limit is not None:
            assert limit * 0.99 <= row["peak_tcp_speed_m_s"] <= limit
    assert check_json["ok"]


# ------------------------------------------------------------------ text and JUnit
def test_check_text_prints_the_io_and_tcp_speeds(check_text, declared, planned):
    text, _ = check_text
    outputs, inputs = declared
    _, _, starts = planned
    for k, (name, value) in OUTPUTS.items():
        alias = outputs[name].get("controller_name")
        number = f"number {outputs[name]['number']}" + (f", {alias}" if alias else "")
        assert (f"{k}: set_output {name} ({number}) = {int(value)} at t={starts[k]:.3f} s"
                in text), text
    for k, (name, value, timeout) in INPUTS.items():
        assert (f"{k}: wait_input {name} (number {inputs[name]['number']}) = {int(value)} "
                f"at t={starts[k]:.3f} s, timeout {timeout:g} s") in text, text
    assert "3: movel at_pick: peak TCP speed" in text and "(limit 100 mm/s)" in text
    assert "(limit 250 mm/s)" in text
    assert "7: movel above_pick: peak TCP speed" in text and "(joint limits only)" in text


def test_junit_properties_list_the_io_at_their_times(check_text, declared, planned):
    _, path = check_text
    errors = list(xmlschema.XMLSchema(str(XSD)).iter_errors(str(path)))
    assert not errors, errors[0]
    xml = junitparser.JUnitXml.fromfile(str(path))
    (suite,) = list(xml)
    props = [(p.name, p.value) for p in suite.properties()]
    _, _, starts = planned
    outputs, inputs = declared
    expected = sorted([*((k, name, outputs[name]["number"]) for k, (name, _) in OUTPUTS.items()),
                       *((k, name, inputs[name]["number"])
                         for k, (name, _, _) in INPUTS.items())])
    assert len(props) == len(expected)
    for (name, value), (k, signal, number) in zip(props, expected):
        assert name.startswith(f"{k}: ") and signal in name
        assert f"at t={starts[k]:.3f} s" in value and f"number {number}" in value
    cases = {c.name: c for c in suite}
    out = cases["3: movel at_pick"].system_out
    assert "peak TCP speed" in out and "limit 100 mm/s" in out


# ------------------------------------------------------------------ verify
def test_verify_summary_lists_the_io_and_tcp_speeds(verified, check_json, planned):
    summary, text = verified
    _, _, starts = planned
    assert summary["ok"]
    for key in ("outputs", "inputs"):
        assert [(e["index"], e["name"], e["number"]) for e in summary[key]] == \
            [(e["index"], e["name"], e["number"]) for e in check_json[key]]
        for e in summary[key]:
            assert e["time"] == pytest.approx(starts[e["index"]], abs=1e-9)
        # The simulated report names the same I/O at the same (planned) times.
        assert [e["time"] for e in summary["simulated"]["check"][key]] == \
            [e["time"] for e in summary[key]]
    speeds = summary["tcp_speeds"]
    assert set(speeds) == {r["label"] for r in check_json["instructions"]
                           if r["index"] in TCP_LIMITS}
    for label, v in speeds.items():
        k = int(label.split(":")[0])
        assert v["limit_m_s"] == (None if TCP_LIMITS[k] is None else pytest.approx(TCP_LIMITS[k]))
        if TCP_LIMITS[k] is not None:
            assert v["peak_m_s"] <= TCP_LIMITS[k]
    lines = text.splitlines()
    for k, (name, value) in OUTPUTS.items():
        assert any(line.split()[0] == "output" and f"t={starts[k]:.3f} s" in line
                   and f"set_output {name} = {int(value)}" in line for line in lines), text
    assert any(line.split()[0] == "input" and "wait_input part_present" in line
               for line in lines), text
    assert sum(line.strip().startswith("TCP speed") for line in lines) == len(TCP_LIMITS)


# ------------------------------------------------------------------ hand-built reports
def _event(kind, **kw):
    base = dict(kind=kind, index=2, instruction=f"2: {kind} valve = 1", name="valve",
                value=True, number=5, controller_name="doValve", time=1.25)
    base.update(kw)
    return SignalEvent(**base)


def test_signal_event_dict_and_text():
    out = _event("set_output")
    assert out.to_dict() == {"instruction": "2: set_output valve = 1", "index": 2,
                             "name": "valve", "value": True, "number": 5,
                             "controller_name": "doValve", "time": 1.25}
    assert out.text() == "set_output valve (number 5, doValve) = 1 at t=1.250 s"
    wait = _event("wait_input", name="part", controller_name="part", value=False, timeout=2.0)
    assert wait.to_dict()["timeout"] == 2.0
    assert wait.text() == "wait_input part (number 5) = 0 at t=1.250 s, timeout 2 s"


def test_a_report_without_io_has_empty_lists_and_no_junit_properties():
    inst = InstructionReport(index=0, label="0: movej a", kind="movej", t_start=0.0, t_end=1.0,
                             min_clearance=0.02, min_clearance_time=0.5,
                             min_clearance_bodies=["tool", "table"], clearance_tolerance=1e-3)
    report = CheckReport(workcell="w", program="p", motion="planned", clearance_tolerance=1e-3,
                         cycle_time=1.0, min_clearance=0.02, min_clearance_time=0.5,
                         min_clearance_bodies=["tool", "table"], instructions=[inst],
                         collisions=[], errors=[])
    d = report.to_dict()
    assert d["outputs"] == [] and d["inputs"] == []
    assert "peak_tcp_speed_m_s" not in d["instructions"][0]   # not a movel
    assert junit_tree([report]).getroot().find("testsuite/properties") is None
    report.signals = [_event("set_output"), _event("wait_input", index=3, timeout=0.5)]
    assert [e.kind for e in report.outputs] == ["set_output"]
    assert [e.kind for e in report.inputs] == ["wait_input"]
    props = junit_tree([report]).getroot().findall("testsuite/properties/property")
    assert [p.get("name") for p in props] == [e.instruction for e in report.signals]
    assert np.all([p.get("value") == e.text() for p, e in zip(props, report.signals)])
