"""End-to-end tests of ``crobots export`` (issue "Export point arrays for robot
controllers and CAD"), run as the installed ``crobots`` console script.

Every export of the demo cell is parsed back with an independent reader (the
csv module, json, small regex parsers for RAPID, KRL and URScript, ezdxf) and
compared with independent references:

- the taught points, re-read from ``workcells/demo/program.yaml`` with
  ``yaml.safe_load`` (xyz in m), and the home pose from ``workcell.yaml``
  (deg in the file);
- the closed-form forward kinematics of the cell's robot
  (:class:`crobots_drake.robot.kinematics.Kinematics` built from the spec read
  from the YAML, base at the world origin): FK of every exported joint target
  is its exported TCP and its taught point; the via points of a ``movel`` lie
  on the taught straight line;
- hand values for ``--units mm,deg`` (0.70 m -> 700 mm; deg = rad 180/pi);
- ``crobots check --json`` for the cycle time of ``--sampled``.

The CLI runs are expensive (a plan + certified check each, ~3-4 s of CPU), so
they all run once, three at a time, in one module fixture.
"""

import csv
import io
import json
import math
import re
import shutil
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
import yaml

from crobots_drake.robot.kinematics import Kinematics
from crobots_drake.robot.spec import RobotSpec, ToolSpec

from conftest import WORKCELLS, assert_one_line_error, crobots
from robot_languages import instruction_list, parse_krl, parse_rapid, parse_urscript

pytestmark = pytest.mark.slow

DEMO = WORKCELLS / "demo"
COLLISION = WORKCELLS / "collision"
TOL = 1e-6          # m or rad: round trip of every exported value
DEG = 180.0 / math.pi
V_MAX = np.array([2.0, 2.0, 2.5])    # rad/s, the demo robot's joint speed limits
A_MAX = np.array([8.0, 8.0, 10.0])   # rad/s², its acceleration limits
NUM = r"[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?"
STILL_PROGRAM = """\
# A movel of zero length and a movel shorter than the via-point spacing.
name: still_and_short
points:
  above_tray: {xyz: [0.70, -0.35, 0.75]}
  near:       {xyz: [0.70, -0.35, 0.74]}    # 10 mm below
instructions:
  - home: true
  - movej: above_tray
  - movel: above_tray      # zero length: already there
  - wait: 0.2
  - movel: near            # 10 mm
  - movel: near            # zero length again
  - home: true
"""


# ---------------------------------------------------------------- references
@pytest.fixture(scope="module")
def ref():
    """Independent reference of the demo cell: taught points, home, FK."""
    cell = yaml.safe_load((DEMO / "workcell.yaml").read_text().replace("!Rpy", ""))
    program = yaml.safe_load((DEMO / "program.yaml").read_text())
    robot = cell["robot"]
    assert robot["X_WB"]["translation"] == [0, 0, 0]  # so p_W = p_B below
    kin = Kinematics(RobotSpec(
        configuration=robot["spec"]["configuration"],
        dimensions=dict(robot["spec"]["dimensions"]),
        tool=ToolSpec(p_WristTcp=list(robot["tool"]["p_WristTcp"]))))
    home_deg = cell["home"]
    q_home = np.radians([home_deg["base_deg"], home_deg["shoulder_deg"],
                         home_deg["elbow_deg"]])
    points = {name: np.array(p["xyz"], float) for name, p in program["points"].items()}
    points["home"] = kin.forward(q_home)
    moves = []  # (kind, target) of each move, in program order (waits skipped)
    numbered = []  # (position in the file, kind, target or seconds), waits included
    for k, ins in enumerate(program["instructions"]):
        if "home" in ins:
            moves.append(("home", "home"))
        elif "movej" in ins:
            moves.append(("movej", ins["movej"]))
        elif "movel" in ins:
            moves.append(("movel", ins["movel"]))
        else:
            numbered.append((k, "wait", float(ins["wait"])))
            continue
        numbered.append((k, *moves[-1]))
    return {"kin": kin, "q_home": q_home, "points": points, "moves": moves,
            "instructions": numbered,
            "numbered_moves": [n for n in numbered if n[1] != "wait"],
            "joints": ["base", "shoulder", "elbow"]}


# ---------------------------------------------------------------- the runs
@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Every CLI run of this module, once: {key: (CompletedProcess, path)}."""
    d = tmp_path_factory.mktemp("export")
    # Files that a refused / failing run must leave byte-identical.
    (d / "refused.csv").write_bytes(b"old content\r\n\x00keep me\n")
    (d / "badunits.csv").write_bytes(b"previous export\n")
    (d / "keep.dat").write_bytes(b"old dat\n")
    (d / "keep.src").write_bytes(b"old src\n")
    jobs = {
        "csv": ("--format", "csv", "-o", d / "demo.csv"),
        "json": ("--format", "json", "-o", d / "demo.json"),
        "teach": ("--format", "teach", "-o", d / "demo.txt"),
        "rapid": ("--format", "rapid", "-o", d / "demo.mod"),
        "krl": ("--format", "krl", "-o", d / "demo.src"),
        "urscript": ("--format", "urscript", "-o", d / "demo.script"),
        "dxf": ("--format", "dxf", "-o", d / "demo.dxf"),
        "csv_mm": ("--format", "csv", "--units", "mm,deg", "-o", d / "demo_mm.csv"),
        "dxf_mm": ("--format", "dxf", "--units", "mm,deg", "-o", d / "demo_mm.dxf"),
        "csv_sampled": ("--format", "csv", "--sampled", "0.01", "-o", d / "sampled.csv"),
        "json_sampled_mm": ("--format", "json", "--sampled", "0.05", "--units", "mm,deg",
                            "-o", d / "sampled_mm.json"),
        "bad_units": ("--format", "csv", "--units", "furlong,deg", "-o",
                      d / "badunits.csv"),
        "krl_bad_units": ("--format", "krl", "--units", "mm,rad", "-o", d / "keep.src"),
    }
    commands = {k: ("export", DEMO, *v) for k, v in jobs.items()}
    commands["check"] = ("check", DEMO, "--json")
    commands["refused"] = ("export", COLLISION, "--format", "csv", "-o", d / "refused.csv")
    commands["refused_new"] = ("export", COLLISION, "--format", "rapid", "-o",
                               d / "refused_new.mod")
    commands["forced_csv"] = ("export", COLLISION, "--format", "csv", "--force", "-o",
                              d / "forced.csv")
    commands["forced_urscript"] = ("export", COLLISION, "--format", "urscript", "--force",
                                   "-o", d / "forced.script")
    # The controller simulation the DXF's SIMULATED_PATH must show.
    commands["simulate"] = ("simulate", DEMO, "--out", d / "sim")
    # A movel of zero length and one shorter than the via-point spacing.
    still = d / "still"
    shutil.copytree(DEMO, still)
    (still / "program.yaml").write_text(STILL_PROGRAM)
    commands["still_check"] = ("check", still, "--json")
    for fmt, name in (("rapid", "still.mod"), ("krl", "still.src"), ("urscript", "still.script")):
        commands[f"still_{fmt}"] = ("export", still, "--format", fmt, "-o", d / name)
    # Programs and files named after reserved words.
    commands["reserved_rapid"] = ("export", DEMO, "--format", "rapid", "-o", d / "IF.mod")
    commands["reserved_krl"] = ("export", DEMO, "--format", "krl", "-o", d / "end.src")
    commands["reserved_urscript"] = ("export", DEMO, "--format", "urscript", "-o",
                                     d / "end.script")
    with ThreadPoolExecutor(max_workers=3) as pool:
        futures = {k: pool.submit(crobots, *c) for k, c in commands.items()}
        results = {k: f.result() for k, f in futures.items()}
    return {"dir": d, **results}


def ok_text(runs, key, path):
    proc = runs[key]
    assert proc.returncode == 0, (key, proc.stdout, proc.stderr)
    assert "wrote" in proc.stdout
    return (runs["dir"] / path).read_text()


def read_csv(text):
    comments = [line[1:].strip() for line in text.splitlines() if line.startswith("#")]
    body = "\n".join(line for line in text.splitlines() if not line.startswith("#"))
    return comments, list(csv.DictReader(io.StringIO(body)))


# ---------------------------------------------------------------- points
def check_points(ref, names, kinds, p_W, qs):
    """Exported points (N,), TCP (N, 3) m and joint targets (N, 3) rad vs the references."""
    assert list(zip(kinds, names)) == ref["moves"]
    p_W, qs = np.asarray(p_W, float), np.asarray(qs, float)
    for name, p, q in zip(names, p_W, qs):
        np.testing.assert_allclose(p, ref["points"][name], atol=TOL, err_msg=name)
        np.testing.assert_allclose(ref["kin"].forward(q), p, atol=TOL, err_msg=name)
        if name == "home":
            np.testing.assert_allclose(q, ref["q_home"], atol=TOL)


def test_csv_points_round_trip(runs, ref):
    comments, rows = read_csv(ok_text(runs, "csv", "demo.csv"))
    assert any(c.startswith("verified: yes") for c in comments)
    assert any("length m, angle rad" in c for c in comments)
    check_points(ref, [r["name"] for r in rows], [r["move"] for r in rows],
                 [[float(r[f"tcp_{a}_m"]) for a in "xyz"] for r in rows],
                 [[float(r[f"{j}_rad"]) for j in ref["joints"]] for r in rows])
    # Each row names its instruction as the check report does, and its index is
    # the instruction's position in the program file (waits count).
    check = json.loads(runs["check"].stdout)["instructions"]
    assert [r["instruction"] for r in rows] == [i["label"] for i in check
                                                if i["kind"] != "wait"]
    assert [int(r["index"]) for r in rows] == [n[0] for n in ref["numbered_moves"]]
    speeds = np.array([[float(r[f"{j}_speed_rad_s"]) for j in ref["joints"]] for r in rows])
    assert np.all(speeds >= 0) and np.all(speeds <= 2.5 + 1e-9)  # joint limits 2, 2, 2.5 rad/s


def test_json_points_round_trip(runs, ref):
    doc = json.loads(ok_text(runs, "json", "demo.json"))
    assert doc["verified"] is True and doc["forced"] is False
    assert doc["units"] == {"length": "m", "angle": "rad", "time": "s"}
    assert [j["name"] for j in doc["joints"]] == ref["joints"]
    pts = doc["points"]
    check_points(ref, [p["name"] for p in pts], [p["move"] for p in pts],
                 [p["p_WTcp"] for p in pts], [p["q"] for p in pts])


def test_teach_lines_are_the_taught_points(runs, ref):
    text = ok_text(runs, "teach", "demo.txt")
    lines = text.splitlines()
    # A verified teach file has no comments (the thesis's playback.lsp reads every line).
    assert all(re.fullmatch(rf"\(({NUM}) ({NUM}) ({NUM})\)", line) for line in lines), text
    assert "e" not in text.lower()  # fixed-point: AutoLISP's reader
    p = np.array([[float(v) for v in line[1:-1].split()] for line in lines])
    expected = np.array([ref["points"][name] for _, name in ref["moves"]])
    np.testing.assert_allclose(p, expected, atol=TOL)


# ---------------------------------------------------------------- robot languages
def check_robot_targets(ref, targets, vias, *, header, axis_names, unit):
    """Targets [(name, q6)] and vias {move index: [q6]} in controller units."""
    scale = DEG if unit == "deg" else 1.0
    assert [name for name, _ in targets] == [name for _, name in ref["moves"]]
    q6 = np.array([q for _, q in targets])
    assert q6.shape == (len(ref["moves"]), 6)
    np.testing.assert_array_equal(q6[:, 3:], 0.0)   # unused axes filled with 0
    check_points(ref, [n for n, _ in targets], [k for k, _ in ref["moves"]],
                 [ref["points"][n] for n, _ in targets], q6[:, :3] / scale)
    # Via points of each movel lie on the taught straight line (what the check verified).
    for i, (kind, name) in enumerate(ref["moves"]):
        if kind != "movel":
            assert i not in vias, (i, name)
            continue
        assert len(vias.get(i, [])) >= 5, (i, name)
        a, b = ref["points"][ref["moves"][i - 1][1]], ref["points"][name]
        u = (b - a) / np.linalg.norm(b - a)
        last_s = 0.0
        for q in vias[i]:
            assert np.all(np.asarray(q)[3:] == 0.0)
            p = ref["kin"].forward(np.asarray(q[:3]) / scale)
            s = float((p - a) @ u)
            np.testing.assert_allclose(p, a + s * u, atol=TOL)  # on the line
            assert last_s < s < np.linalg.norm(b - a)             # in order, strictly inside
            last_s = s
    # The header documents the axis mapping and the units.
    for k, joint in enumerate(ref["joints"]):
        assert re.search(rf"{re.escape(axis_names[k])} = {joint} \(revolute, {unit}\)",
                         header), (joint, header)
    assert re.search(rf"{re.escape(axis_names[3])}\.\.{re.escape(axis_names[5])} = 0",
                     header), header
    assert "verified: yes" in header


def test_rapid_module(runs, ref):
    text = ok_text(runs, "rapid", "demo.mod")
    lines = text.splitlines()
    assert lines[0] == "MODULE demo" and lines[-1] == "ENDMODULE"
    header = "\n".join(line for line in lines if line.strip().startswith("!"))
    decl = {}
    for m in re.finditer(r"CONST jointtarget (\w+):=\[\[([^\]]*)\],\[([^\]]*)\]\];", text):
        axes = [float(v) for v in m.group(2).split(",")]
        assert m.group(3).split(",") == ["9E9"] * 6   # external axes not used
        assert m.group(1) not in decl
        decl[m.group(1)] = axes
    speeds = {m.group(1): float(m.group(2)) for m in re.finditer(
        rf"CONST speeddata (\w+):=\[({NUM}),500,5000,1000\];", text)}
    proc = re.search(r"PROC main\(\)\n(.*?)\n\s*ENDPROC", text, re.S).group(1)
    targets, vias, comment = [], {}, None
    for line in proc.splitlines():
        m = re.fullmatch(r"\s*! instruction \d+: (\w+) (\w+) \(verified .*\)", line)
        if m:
            comment = m.group(2)
            continue
        if re.fullmatch(r"\s*(! .*|WaitTime \\InPos, [0-9.]+;)", line):
            continue
        m = re.fullmatch(r"\s*MoveAbsJ (\w+), (\w+), (fine|z1), tool0;", line)
        assert m, line
        assert m.group(1) in decl and m.group(2) in speeds
        assert speeds[m.group(2)] > 0                         # mm/s
        if m.group(3) == "fine":
            targets.append((comment, decl[m.group(1)]))
        else:
            vias.setdefault(len(targets), []).append(decl[m.group(1)])
    check_robot_targets(ref, targets, vias, header=header,
                        axis_names=[f"rax_{i}" for i in range(1, 7)], unit="deg")
    assert "mm/s" in header


def test_krl_pair(runs, ref):
    proc = runs["krl"]
    assert proc.returncode == 0, proc.stderr
    d = runs["dir"]
    assert f"wrote {d / 'demo.dat'}" in proc.stdout and f"wrote {d / 'demo.src'}" in proc.stdout
    src, dat = (d / "demo.src").read_text(), (d / "demo.dat").read_text()
    src_lines, dat_lines = src.splitlines(), dat.splitlines()
    assert src_lines[0] == "DEF demo()" and src_lines[-1] == "END"
    assert dat_lines[0] == "DEFDAT demo PUBLIC" and dat_lines[-1] == "ENDDAT"
    decl = {}
    for m in re.finditer(r"DECL E6AXIS (\w+)=\{([^}]*)\}", dat):
        fields = dict(f.strip().split() for f in m.group(2).split(","))
        assert list(fields) == [f"A{i}" for i in range(1, 7)] + [f"E{i}" for i in range(1, 7)]
        assert all(float(fields[f"E{i}"]) == 0.0 for i in range(1, 7))
        decl[m.group(1)] = [float(fields[f"A{i}"]) for i in range(1, 7)]
    targets, vias, comment = [], {}, None
    for line in src_lines[1:-1]:
        if line.startswith(";"):
            m = re.fullmatch(r"; instruction \d+: (\w+) (\w+) \(verified .*\)", line)
            comment = m.group(2) if m else comment
            continue
        if (re.fullmatch(r"IF NOT CRB_[0-9a-f]{16} THEN|  HALT|ENDIF|WAIT SEC [0-9.]+"
                         r"|BAS\(#INITMOV,0\)", line)):
            continue
        if line.startswith(("$VEL_AXIS", "$ACC_AXIS")) or line == "$APO.CPTP=1":
            m = re.fullmatch(r"\$(?:VEL|ACC)_AXIS\[([1-3])\]=(\d+)", line)
            assert m is None or 1 <= int(m.group(2)) <= 100, line
            continue
        m = re.fullmatch(r"PTP (\w+)( C_PTP)?", line)
        assert m and m.group(1) in decl, line
        if m.group(2):
            vias.setdefault(len(targets), []).append(decl[m.group(1)])
        else:
            targets.append((comment, decl[m.group(1)]))
    header = "\n".join(line for line in src_lines if line.startswith(";"))
    check_robot_targets(ref, targets, vias, header=header,
                        axis_names=[f"A{i}" for i in range(1, 7)], unit="deg")
    dat_header = "\n".join(line for line in dat_lines if line.startswith(";"))
    assert "A1 = base (revolute, deg)" in dat_header


def test_urscript_program(runs, ref):
    text = ok_text(runs, "urscript", "demo.script")
    body = [line for line in text.splitlines() if not line.startswith("#")]
    assert body[0] == "def demo():" and body[-1] == "end"   # named after the file
    header = "\n".join(line for line in text.splitlines() if line.startswith("#"))
    targets, vias, comment = [], {}, None
    for line in body[1:-1]:
        m = re.fullmatch(r"\s*# instruction \d+: (\w+) (\w+) \(verified .*\)", line)
        if m:
            comment = m.group(2)
            continue
        if re.fullmatch(r"\s*(# .*|sleep\([0-9.]+\))", line):
            continue
        m = re.fullmatch(rf"\s*movej\(\[([^\]]*)\], a=({NUM}), v=({NUM})(, r=0\.001)?\)", line)
        assert m, line
        q = [float(v) for v in m.group(1).split(",")]
        a, v = float(m.group(2)), float(m.group(3))
        assert a > 0 and 0 < v <= 2.5 + 1e-9          # rad/s², rad/s (limits 2, 2, 2.5)
        if m.group(4):
            vias.setdefault(len(targets), []).append(q)
        else:
            targets.append((comment, q))
    check_robot_targets(ref, targets, vias, header=header,
                        axis_names=[f"q[{i}]" for i in range(6)], unit="rad")


# ---------------------------------------------------------------- DXF
def read_dxf(path):
    import ezdxf
    doc = ezdxf.readfile(path)
    msp = doc.modelspace()
    points = [np.array(e.dxf.location) for e in msp.query("POINT")
              if e.dxf.layer == "TAUGHT_POINTS"]
    polylines = {}
    for e in msp.query("POLYLINE"):
        assert e.is_3d_polyline
        polylines.setdefault(e.dxf.layer, []).append(np.array(list(e.points())))
    labels = [e.dxf.text for e in msp.query("TEXT") if e.dxf.layer == "TAUGHT_LABELS"]
    return doc, np.array(points), polylines, labels


@pytest.mark.parametrize("key, scale, insunits", [("dxf", 1.0, 6), ("dxf_mm", 1000.0, 4)])
def test_dxf_points_and_paths(runs, ref, key, scale, insunits):
    assert runs[key].returncode == 0, runs[key].stderr
    path = runs["dir"] / ("demo.dxf" if key == "dxf" else "demo_mm.dxf")
    doc, points, polylines, labels = read_dxf(path)
    assert doc.header["$INSUNITS"] == insunits
    expected = np.array([ref["points"][name] for _, name in ref["moves"]])
    np.testing.assert_allclose(points, expected * scale, atol=TOL * scale)
    assert labels == [name for _, name in ref["moves"]]
    assert set(polylines) >= {"TAUGHT_PATH", "PLANNED_PATH"}
    (taught,) = polylines["TAUGHT_PATH"]
    np.testing.assert_allclose(taught, expected * scale, atol=TOL * scale)
    (planned,) = polylines["PLANNED_PATH"]
    planned = planned / scale
    # The planned path starts and ends at home and passes through every taught point.
    np.testing.assert_allclose(planned[0], ref["points"]["home"], atol=TOL)
    np.testing.assert_allclose(planned[-1], ref["points"]["home"], atol=TOL)
    for name, p in ref["points"].items():
        assert np.linalg.norm(planned - p, axis=1).min() < 2e-3, name
    # The simulated path: the same samples `crobots simulate` logs, through the
    # closed-form FK (tests/test_export_cli.py::test_dxf_simulated_path_*).
    assert "SIMULATED_PATH" in polylines
    header = " ".join(v for k, v in doc.header.custom_vars if k.startswith("CROBOTS_HEADER"))
    assert "verified: yes" in header


# ---------------------------------------------------------------- units
def test_units_mm_deg_against_hand_values(runs, ref):
    _, rows_si = read_csv(ok_text(runs, "csv", "demo.csv"))
    comments, rows = read_csv(ok_text(runs, "csv_mm", "demo_mm.csv"))
    assert any("length mm, angle deg" in c for c in comments)
    assert "tcp_x_mm" in rows[0] and "base_deg" in rows[0] and "base_speed_deg_s" in rows[0]
    by_name = {r["name"]: r for r in rows}
    # Hand values: above_tray at (0.70, -0.35, 0.75) m -> (700, -350, 750) mm;
    # its base angle is atan2(-0.35, 0.70) = -26.565... deg; home elbow 90 deg.
    np.testing.assert_allclose([float(by_name["above_tray"][f"tcp_{a}_mm"]) for a in "xyz"],
                               [700.0, -350.0, 750.0], atol=1e-6)
    assert float(by_name["in_tray"]["tcp_z_mm"]) == pytest.approx(480.0, abs=1e-6)
    assert float(by_name["above_tray"]["base_deg"]) == pytest.approx(
        math.degrees(math.atan2(-0.35, 0.70)), abs=1e-9)
    assert float(by_name["home"]["elbow_deg"]) == pytest.approx(90.0, abs=1e-9)
    for r, s in zip(rows, rows_si):
        for j in ref["joints"]:
            assert float(r[f"{j}_deg"]) == pytest.approx(float(s[f"{j}_rad"]) * DEG,
                                                         rel=1e-12, abs=1e-12)
            assert float(r[f"{j}_speed_deg_s"]) == pytest.approx(
                float(s[f"{j}_speed_rad_s"]) * DEG, rel=1e-12, abs=1e-12)
        for a in "xyz":
            assert float(r[f"tcp_{a}_mm"]) == pytest.approx(float(s[f"tcp_{a}_m"]) * 1000,
                                                            rel=1e-12, abs=1e-12)
        assert float(r["tcp_speed_mm_s"]) == pytest.approx(float(s["tcp_speed_m_s"]) * 1000,
                                                           rel=1e-12, abs=1e-12)


# ---------------------------------------------------------------- sampled
def check_sampled(ref, t, q, qd, p, dt, cycle_time):
    """Sampled t (M,), q, q̇ (M, 3) SI, TCP (M, 3) m."""
    steps = np.diff(t)
    assert t[0] == 0.0
    np.testing.assert_allclose(steps[:-1], dt, atol=1e-9)      # fixed period
    assert 0.0 < steps[-1] <= dt + 1e-9                          # last step to the end
    assert t[-1] == pytest.approx(cycle_time, abs=1e-9)          # as `crobots check` says
    np.testing.assert_allclose(q[0], ref["q_home"], atol=TOL)    # starts at home
    np.testing.assert_allclose(q[-1], ref["q_home"], atol=TOL)   # and ends there
    np.testing.assert_allclose(qd[0], 0.0, atol=1e-6)
    np.testing.assert_allclose(qd[-1], 0.0, atol=1e-6)
    np.testing.assert_allclose(ref["kin"].forward(q), p, atol=TOL)
    # q̇ is the derivative of q: the trapezoid rule over a step is exact for constant
    # q̈ and off by at most dt²/4 max|Δq̈| <= dt²/4 (2 a_max) when q̈ jumps in it.
    increments = (qd[1:] + qd[:-1]) / 2 * steps[:, None]
    residual = np.abs(np.diff(q, axis=0) - increments)
    assert np.all(residual <= 0.5 * A_MAX * dt ** 2 + 1e-9), residual.max(axis=0)
    assert residual.max() < 0.05 * np.abs(np.diff(q, axis=0)).max()  # not vacuous
    assert np.all(np.abs(qd) <= V_MAX + 1e-6)                    # joint speed limits
    # The robot stops at every taught point: each one is (nearly) sampled.
    for name, point in ref["points"].items():
        assert np.linalg.norm(p - point, axis=1).min() < 5e-3, name


def test_sampled_csv(runs, ref):
    check = runs["check"]
    assert check.returncode == 0, check.stderr
    cycle_time = json.loads(check.stdout)["cycle_time"]
    comments, rows = read_csv(ok_text(runs, "csv_sampled", "sampled.csv"))
    assert any("dt = 0.01 s" in c for c in comments)
    assert any("length m, angle rad, time s" in c for c in comments)
    J = ref["joints"]
    assert list(rows[0]) == ["t_s", *[f"{j}_rad" for j in J], *[f"{j}_vel_rad_s" for j in J],
                             "tcp_x_m", "tcp_y_m", "tcp_z_m"]
    a = np.array([[float(v) for v in r.values()] for r in rows])
    assert len(a) == math.ceil(cycle_time / 0.01 - 1e-9) + 1
    check_sampled(ref, a[:, 0], a[:, 1:4], a[:, 4:7], a[:, 7:10], 0.01, cycle_time)


def test_sampled_json_mm_deg(runs, ref):
    cycle_time = json.loads(runs["check"].stdout)["cycle_time"]
    doc = json.loads(ok_text(runs, "json_sampled_mm", "sampled_mm.json"))
    assert doc["units"] == {"length": "mm", "angle": "deg", "time": "s"}
    tr = doc["trajectory"]
    assert tr["dt"] == 0.05
    t = np.array(tr["t"])
    check_sampled(ref, t, np.array(tr["q"]) / DEG, np.array(tr["qd"]) / DEG,
                  np.array(tr["p_WTcp"]) / 1000.0, 0.05, cycle_time)
    # The points are kept, in mm and deg.
    pts = doc["points"]
    check_points(ref, [p["name"] for p in pts], [p["move"] for p in pts],
                 np.array([p["p_WTcp"] for p in pts]) / 1000.0,
                 np.array([p["q"] for p in pts]) / DEG)


# ---------------------------------------------------------------- refused / forced
def test_unverified_program_is_refused_and_existing_file_kept(runs):
    err = assert_one_line_error(runs["refused"])
    assert "not verified" in err and "refused" in err and "--force" in err
    assert "pillar" in err                       # says why
    assert (runs["dir"] / "refused.csv").read_bytes() == b"old content\r\n\x00keep me\n"
    err = assert_one_line_error(runs["refused_new"])
    assert not (runs["dir"] / "refused_new.mod").exists()
    assert runs["refused"].stdout == "" and runs["refused_new"].stdout == ""


def test_forced_export_says_so(runs):
    proc = runs["forced_csv"]
    assert proc.returncode == 0, proc.stderr
    assert "FORCED" in proc.stderr and "Traceback" not in proc.stderr
    comments, rows = read_csv((runs["dir"] / "forced.csv").read_text())
    assert any("FORCED EXPORT: program NOT verified" in c and "pillar" in c for c in comments)
    assert not any(c.startswith("verified: yes") for c in comments)
    assert [r["name"] for r in rows] == ["home", "left", "right", "home"]
    proc = runs["forced_urscript"]
    assert proc.returncode == 0, proc.stderr
    text = (runs["dir"] / "forced.script").read_text()
    header = [line for line in text.splitlines() if line.startswith("#")]
    assert any("FORCED EXPORT: program NOT verified" in line for line in header)
    assert "def forced():" in text               # named after the file


def test_no_temporary_files_left(runs):
    leftovers = [p.name for p in runs["dir"].iterdir()
                 if p.name.startswith(".") or p.suffix in (".tmp", ".bak")]
    assert leftovers == []


# ---------------------------------------------------------------- atomic writes
def test_failing_run_keeps_existing_file(runs):
    err = assert_one_line_error(runs["bad_units"])
    assert "'furlong,deg'" in err
    assert (runs["dir"] / "badunits.csv").read_bytes() == b"previous export\n"


def test_failing_krl_keeps_both_files(runs):
    err = assert_one_line_error(runs["krl_bad_units"])
    assert "mm,rad" in err and "krl" in err
    assert (runs["dir"] / "keep.src").read_bytes() == b"old src\n"
    assert (runs["dir"] / "keep.dat").read_bytes() == b"old dat\n"


# ---------------------------------------------------------------- bad output paths
@pytest.mark.parametrize("target", ["a_folder", "a_file/sub.csv"])
def test_unwritable_output_path_is_a_one_line_error(tmp_path, target):
    """-o naming a folder, or a path under a file, is bad input (exit 2), no traceback."""
    (tmp_path / "a_folder").mkdir()
    (tmp_path / "a_file").write_text("x")
    proc = crobots("export", DEMO, "--format", "csv", "-o", tmp_path / target)
    err = assert_one_line_error(proc)
    assert target.split("/")[0] in err
    assert (tmp_path / "a_file").read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "a_folder"]
    assert list((tmp_path / "a_folder").iterdir()) == []


# ---------------------------------------------------------------- the whole cycle
def robot_program(runs, fmt, stem="demo"):
    """The parsed program of a robot-language export of ``runs`` (one dict per instruction)."""
    d = runs["dir"]
    if fmt == "rapid":
        return parse_rapid((d / f"{stem}.mod").read_text())["program"]
    if fmt == "krl":
        return parse_krl((d / f"{stem}.dat").read_text(), (d / f"{stem}.src").read_text(),
                         stem)["program"]
    return parse_urscript((d / f"{stem}.script").read_text())["program"]


@pytest.mark.parametrize("fmt", ["rapid", "krl", "urscript"])
def test_robot_export_is_the_whole_verified_cycle(runs, ref, fmt):
    """Every instruction of program.yaml, waits included, in order, named by the check
    report's label, with the check's per-instruction time."""
    assert runs[fmt].returncode == 0, runs[fmt].stderr
    check = json.loads(runs["check"].stdout)
    got = instruction_list(robot_program(runs, fmt))
    assert [g[0] for g in got] == [i["label"] for i in check["instructions"]]
    assert [(g[1], g[2]) for g in got] == [
        ("wait", seconds) if kind == "wait" else ("move", None)
        for _, kind, seconds in [(n[0], n[1], n[2]) for n in ref["instructions"]]]
    assert sum(g[1] == "wait" for g in got) == 2                # the demo's two waits
    np.testing.assert_allclose([g[3] for g in got],
                               [i["duration"] for i in check["instructions"]],
                               rtol=0, atol=1e-9)
    assert sum(g[3] for g in got) == pytest.approx(check["cycle_time"], abs=1e-9)


# ---------------------------------------------------------------- DXF simulated path
def simulation_log_q(runs):
    """q (K, 3) rad of `crobots simulate --out`'s simulation.csv (its own run)."""
    text = (runs["dir"] / "sim" / "simulation.csv").read_text()
    comments, rows = read_csv(text)
    return np.array([[float(r[f"q_{j}"]) for j in ("base", "shoulder", "elbow")]
                     for r in rows])


@pytest.mark.parametrize("key, path, scale", [("dxf", "demo.dxf", 1.0),
                                              ("dxf_mm", "demo_mm.dxf", 1000.0)])
def test_dxf_simulated_path_is_the_controller_simulation(runs, ref, key, path, scale):
    assert runs["simulate"].returncode == 0, runs["simulate"].stderr
    doc, _, polylines, _ = read_dxf(runs["dir"] / path)
    (simulated,) = polylines["SIMULATED_PATH"]
    expected = ref["kin"].forward(simulation_log_q(runs))      # FK of the logged q
    assert simulated.shape == expected.shape
    np.testing.assert_allclose(simulated / scale, expected, atol=TOL)
    # It starts at home and differs from the planned path by the tracking error only.
    np.testing.assert_allclose(simulated[0] / scale, ref["points"]["home"], atol=1e-6)
    (planned,) = polylines["PLANNED_PATH"]
    gap = [np.linalg.norm(planned / scale - p, axis=1).min() for p in simulated / scale]
    assert 0 < max(gap) < 0.03                                  # m
    header = " ".join(v for k, v in doc.header.custom_vars)
    assert "SIMULATED_PATH: TCP path of the controller simulation" in header


# ---------------------------------------------------------------- zero-length movel
def test_zero_length_and_short_movel_export(runs, ref):
    check = runs["still_check"]
    assert check.returncode == 0, check.stderr
    labels = [i["label"] for i in json.loads(check.stdout)["instructions"]]
    for fmt in ("rapid", "krl", "urscript"):
        proc = runs[f"still_{fmt}"]
        assert proc.returncode == 0, (fmt, proc.stderr)
        assert "internal" not in proc.stderr
    d = runs["dir"]
    urscript = parse_urscript((d / "still.script").read_text())["program"]
    assert [ins["label"] for ins in urscript] == labels
    moves = [[s[1] for s in ins["statements"] if s[0] == "move"] for ins in urscript]
    # Instructions 2 and 5 are movel of zero length: one move to where the robot is.
    for k in (2, 5):
        assert len(moves[k]) == 1
        np.testing.assert_array_equal(moves[k][0], moves[k - 1][-1])
        assert any("zero length" in c for c in urscript[k]["comments"])
    # Instruction 4, a 10 mm movel, goes through a via point on its line.
    a = ref["kin"].forward(moves[1][-1][:3])                    # above_tray
    b = ref["kin"].forward(moves[4][-1][:3])
    np.testing.assert_allclose(a - b, [0.0, 0.0, 0.01], atol=TOL)
    assert len(moves[4]) >= 2
    for q in moves[4][:-1]:
        p = ref["kin"].forward(q[:3])
        np.testing.assert_allclose(p[:2], a[:2], atol=TOL)
        assert b[2] < p[2] < a[2]
    for fmt, text in (("rapid", (d / "still.mod").read_text()),
                      ("krl", (d / "still.src").read_text())):
        program = (parse_rapid(text)["program"] if fmt == "rapid" else parse_krl(
            (d / "still.dat").read_text(), text, "still")["program"])
        assert [ins["label"] for ins in program] == labels, fmt


# ---------------------------------------------------------------- reserved names
def test_program_named_after_a_reserved_word(runs):
    assert runs["reserved_rapid"].returncode == 0, runs["reserved_rapid"].stderr
    module = parse_rapid((runs["dir"] / "IF.mod").read_text(),
                         reserved=["IF", "MODULE", "PROC"])["module"]
    assert module.upper() != "IF" and module.upper().startswith("IF")
    err = assert_one_line_error(runs["reserved_krl"])
    assert "KRL program name 'end' is a KRL keyword" in err and "end_.src" in err
    assert not (runs["dir"] / "end.src").exists() and not (runs["dir"] / "end.dat").exists()
    assert runs["reserved_urscript"].returncode == 0, runs["reserved_urscript"].stderr
    text = (runs["dir"] / "end.script").read_text()
    assert parse_urscript(text, reserved=["end", "def"])["name"] == "end_"
