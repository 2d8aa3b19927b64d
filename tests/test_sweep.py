"""crobots sweep (crobots_drake.pipeline.sweep, sweep_outputs, cli.sweep).

References:

- the sweep's rows against each case run alone in this process through the
  same public function (:func:`run_case`, with the worker cache cleared):
  bit-for-bit;
- the speed factor against the closed-form trapezoid of a velocity-limited
  single-joint move: T(s) = d / (s v') + v' / a' per move, with
  v' = (1 - m) v, a' = (1 - m) a (the timing's margin m = 1e-3, and the
  speed override scaling the velocity and acceleration limits both);
- the payload against Newton on the vertical axis: the peak z force of an
  upward move at the acceleration limit is (m + M) (g + a'), so two payloads
  differ in peak force by Δm (g + a');
- the parameter grammar by hand (linspace values written out);
- the files read back with the csv and json modules.
"""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from crobots_drake.errors import ConfigError
from crobots_drake.pipeline.sweep import (
    clear_worker_cache, grid, parse_over, parse_parameter, ray_available, run_case,
    run_sweep)
from crobots_drake.pipeline.sweep_outputs import columns, write_sweep
from tests.conftest import WORKCELLS

# A cartesian robot (x, y, z prismatic; limits v = 1, 1, 0.5 m/s, a = 4 m/s²,
# effort 800, 600, 600 N), a move of 0.6 m along x, then 0.15 m up along z.
CELL = """\
name: sweep_test
robot:
  spec:
    configuration: cartesian
    dimensions: {x_travel: 1.0, y_travel: 0.8, z_travel: 0.5, height: 0.9}
    payload: 1.0
  X_WB: {translation: [0, 0, 0]}
  tool: {p_WristTcp: [0, 0, -0.05], mass: 0.5, radius: 0.015}
  mounted_on: [floor]
obstacles:
  - name: floor
    box: {size: [2.5, 2.5, 0.02]}
    X_WO: {translation: [0.5, 0.4, -0.011]}
home: {x_m: 0.2, y_m: 0.4, z_m: -0.2}
exports: []
"""
PROGRAM = """\
name: two_moves
points:
  p1: {xyz: [0.8, 0.4, 0.65]}
  p2: {xyz: [0.8, 0.4, 0.80]}
instructions:
  - home: true
  - movej: p1
  - movej: p2
"""
MOVES = [(0.6, 1.0, 4.0), (0.15, 0.5, 4.0)]   # (d m, v m/s, a m/s²)
MARGIN = 1e-3
G = 9.81
EFFORT_Z = 600.0

OVER = {"payload": [1.0, 20.0, 40.0, 100.0], "speed": [0.5, 1.0], "wn": [10.0, 2000.0]}


def trapezoid_time(speed):
    """Closed-form duration (s) of the program's two moves at a speed factor."""
    total = 0.0
    for d, v, a in MOVES:
        vm, am = (1 - MARGIN) * speed * v, (1 - MARGIN) * speed * a
        assert d >= vm * vm / am   # the move reaches its top speed
        total += d / vm + vm / am
    return total


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep_cell")
    (d / "workcell.yaml").write_text(CELL)
    (d / "program.yaml").write_text(PROGRAM)
    return d


@pytest.fixture(scope="module")
def swept(cell):
    """The sweep of OVER on the pool (2 spawned workers): 16 cases."""
    return run_sweep(workcell=cell, over=OVER, workers=2, backend="pool")


def rows_by(result, **values):
    return [r for r in result.rows if all(r[k] == v for k, v in values.items())]


# -- the grammar -------------------------------------------------------------------


def test_ranges_and_lists_by_hand():
    assert parse_parameter("payload=0.5:3:6") == ("payload", [0.5, 1.0, 1.5, 2.0, 2.5, 3.0])
    assert parse_parameter("speed=0.5,0.8,1") == ("speed", [0.5, 0.8, 1.0])
    assert parse_parameter("wn=10:10:1") == ("wn", [10.0])
    assert parse_parameter("ki=0,50") == ("ki", [0.0, 50.0])
    over = parse_over(["payload=0.5:3:6", "speed=0.5,0.8,1", "wn=10,20"])
    cases = grid(over)
    assert len(cases) == 36
    # The first parameter varies slowest, the last fastest.
    assert cases[0] == {"payload": 0.5, "speed": 0.5, "wn": 10.0}
    assert cases[1] == {"payload": 0.5, "speed": 0.5, "wn": 20.0}
    assert cases[2] == {"payload": 0.5, "speed": 0.8, "wn": 10.0}
    assert cases[-1] == {"payload": 3.0, "speed": 1.0, "wn": 20.0}


@pytest.mark.parametrize("arg, words", [
    ("mass=1,2", "unknown parameter 'mass'"),
    ("payload", "expected name=a:b:n"),
    ("payload=1:2", "a:b:n"),
    ("payload=0:1:0", "at least 1"),
    ("payload=0:1:2.5", "not a whole number"),
    ("payload=0:1:1", "start = stop"),
    ("payload=nan,1", "not a finite number"),
    ("payload=x", "not a number"),
    ("payload=-1,1", "outside [0, ∞)"),
    ("speed=0,0.5", "outside (0, 1]"),
    ("speed=0.5,1.2", "speed=1.2 is outside (0, 1]"),
    ("wn=0,10", "outside (0, ∞)"),
    ("speed=0.5,0.5", "repeated"),
])
def test_bad_parameters_name_the_argument(arg, words):
    with pytest.raises(ConfigError) as e:
        parse_parameter(arg)
    assert f"--over {arg}" in str(e.value) and words in str(e.value)


def test_a_parameter_twice_and_none_are_refused():
    with pytest.raises(ConfigError, match="given twice"):
        parse_over(["wn=10", "wn=20"])
    with pytest.raises(ConfigError, match="at least one"):
        parse_over([])


# -- the results -------------------------------------------------------------------


def test_sweep_rows_equal_each_case_alone(swept, cell):
    assert swept.backend == "pool" and len(swept.rows) == 16
    for row in swept.rows:
        clear_worker_cache()
        alone = run_case(workcell=cell, values={k: row[k] for k in OVER})
        for key, value in alone.items():
            if isinstance(value, float):
                assert abs(row[key] - value) <= 1e-12, (key, row, alone)
            else:
                assert row[key] == value, (key, row, alone)
        assert row["cycle_time_s"] == alone["cycle_time_s"]       # bit for bit
        assert row["min_clearance_m"] == alone["min_clearance_m"]


def test_speed_scales_a_velocity_limited_move_as_the_trapezoid(swept):
    times = {}
    for s in (0.5, 1.0):
        (row,) = rows_by(swept, payload=1.0, speed=s, wn=10.0)
        assert row["verdict"] == "safe"
        times[s] = row["cycle_time_s"]
        assert row["cycle_time_s"] == pytest.approx(trapezoid_time(s), rel=1e-3)
    # The cruise part doubles, the ramps (v/a, unchanged by the factor) do not.
    ramps = sum(v / a for _, v, a in MOVES)
    assert times[0.5] - ramps == pytest.approx(2 * (times[1.0] - ramps), rel=1e-3)


def test_payload_never_shortens_the_cycle_nor_lowers_the_torque(swept):
    rows = sorted(rows_by(swept, speed=1.0, wn=10.0), key=lambda r: r["payload"])
    timed = [r for r in rows if r["cycle_time_s"] is not None]
    assert [r["payload"] for r in timed] == [1.0, 20.0, 40.0]
    for a, b in zip(timed, timed[1:]):
        assert b["cycle_time_s"] >= a["cycle_time_s"]
        if b["cycle_time_s"] == a["cycle_time_s"]:
            assert b["peak_torque_fraction_planned"] >= a["peak_torque_fraction_planned"]
    # Newton on z, accelerating up at a' = (1 - m) a: Δτ = Δm (g + a').
    a_up = (1 - MARGIN) * MOVES[1][2]
    d_force = (timed[2]["peak_torque_fraction_planned"]
               - timed[1]["peak_torque_fraction_planned"]) * EFFORT_Z
    assert d_force == pytest.approx(20.0 * (G + a_up), rel=1e-3)


def test_unsafe_cases_are_rows_and_the_rest_stay_safe(swept):
    for row in swept.rows:
        if row["wn"] == 2000.0:
            # wn T = 2 at the 1 ms loop: the sampled loop is unstable.
            assert row["verdict"] == "unsafe" and "unstable" in row["reason"], row
        elif row["payload"] == 100.0:
            # (100 + M) g > 600 N: the z axis cannot hold it.
            assert row["verdict"] == "unsafe" and "against gravity" in row["reason"], row
            assert row["cycle_time_s"] is None
        else:
            assert row["verdict"] == "safe", row
    assert swept.exit_status == 1


def test_files_read_back_as_the_same_rows(swept, tmp_path):
    paths = write_sweep(tmp_path, swept.rows, swept.parameters)
    assert [p.name for p in paths] == ["sweep.csv", "sweep.json", "sweep.png"]
    names = columns(swept.parameters)
    with open(tmp_path / "sweep.csv", newline="") as f:
        read = list(csv.DictReader(f))
    doc = json.loads((tmp_path / "sweep.json").read_text())
    assert len(read) == len(doc) == len(swept.rows)
    for row, c, j in zip(swept.rows, read, doc):
        assert list(c) == names and list(j) == names
        for k in names:
            v = row[k]
            assert j[k] == v
            if v is None:
                assert c[k] == ""
            elif isinstance(v, str):
                assert c[k] == v
            else:
                assert float(c[k]) == v   # 17 digits: exact
    assert (tmp_path / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# -- the command -------------------------------------------------------------------


@pytest.mark.parametrize("over", [["foo=1"], ["speed=1.5"], ["payload=0:1:0"],
                                  ["wn=nan"], ["speed=0.5", "speed=1"]])
def test_cli_bad_parameters_exit_2(cell, tmp_path, capsys, over):
    from crobots_drake.cli import main
    out = tmp_path / "out"
    assert main(["sweep", str(cell), "--over", *over, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--over" in err and err.count("\n") == 1
    assert not out.exists()


def test_cli_refuses_payload_of_a_library_robot_and_address_with_pool(tmp_path, capsys,
                                                                      cell):
    from crobots_drake.cli import main
    out = tmp_path / "out"
    assert main(["sweep", str(WORKCELLS / "kr6_r700_pick"), "--over", "payload=1,2",
                 "--out", str(out), "--backend", "pool"]) == 2
    assert "spec:" in capsys.readouterr().err
    assert main(["sweep", str(cell), "--over", "wn=10", "--out", str(out),
                 "--backend", "pool", "--address", "auto"]) == 2
    assert "--address" in capsys.readouterr().err
    assert not out.exists()


def test_cli_exit_status_and_files(cell, tmp_path, capsys):
    from crobots_drake.cli import main
    out = tmp_path / "ok"
    assert main(["sweep", str(cell), "--over", "speed=0.5,1", "--out", str(out),
                 "--backend", "pool", "--jobs", "1"]) == 0
    doc = json.loads((out / "sweep.json").read_text())
    assert [r["verdict"] for r in doc] == ["safe", "safe"]
    assert [r["speed"] for r in doc] == [0.5, 1.0]
    assert doc[0]["cycle_time_s"] == pytest.approx(trapezoid_time(0.5), rel=1e-3)
    out = tmp_path / "bad"
    assert main(["sweep", str(cell), "--over", "wn=10,2000", "--out", str(out),
                 "--backend", "pool", "--jobs", "1"]) == 1
    text = capsys.readouterr().out
    assert "1 safe" in text and "1 unsafe" in text and (out / "sweep.png").exists()


@pytest.mark.slow
@pytest.mark.skipif(not ray_available(), reason="ray is not installed "
                    "(pip install 'crobots_drake[ray]')")
def test_local_ray_equals_the_pool(cell, swept):
    over = {"payload": [1.0, 100.0], "speed": [0.5, 1.0], "wn": [10.0]}
    result = run_sweep(workcell=cell, over=over, workers=2, backend="ray")
    assert result.backend == "ray" and len(result.rows) == 4
    for row in result.rows:
        (pool_row,) = rows_by(swept, **{k: row[k] for k in over})
        for k, v in row.items():
            if k == "case":
                continue
            if isinstance(v, float) and not math.isnan(v):
                assert pool_row[k] == v, (k, row, pool_row)   # bit for bit
            else:
                assert pool_row[k] == v, (k, row, pool_row)
    assert np.array([r["verdict"] for r in result.rows]).tolist() == [
        "safe", "safe", "unsafe", "unsafe"]


@pytest.mark.slow
@pytest.mark.skipif(not ray_available(), reason="ray is not installed "
                    "(pip install 'crobots_drake[ray]')")
def test_verify_all_on_ray_equals_the_pool(cell, tmp_path):
    from crobots_drake.pipeline.verify import verify_all
    folder = tmp_path / "cells"
    for name, program in (("a", PROGRAM), ("b", PROGRAM.replace("0.80]", "0.75]"))):
        (folder / name).mkdir(parents=True)
        (folder / name / "workcell.yaml").write_text(CELL.replace("sweep_test", name))
        (folder / name / "program.yaml").write_text(program)
    pool = verify_all(folder=folder, out=tmp_path / "pool", workers=2)
    ray = verify_all(folder=folder, out=tmp_path / "ray", workers=2, backend="ray")
    assert [(Path(c).name, s, line) for c, s, line in ray] == [
        (Path(c).name, s, line) for c, s, line in pool]
    assert [s for _, s, _ in ray] == [0, 0]
    for name in ("a", "b"):
        p = json.loads((tmp_path / "pool" / name / "summary.json").read_text())
        r = json.loads((tmp_path / "ray" / name / "summary.json").read_text())
        assert r["cycle_time"] == p["cycle_time"]
        assert r["min_clearance"] == p["min_clearance"]


def test_error_rows_exit_2_unless_a_case_is_unsafe(tmp_path, capsys):
    from crobots_drake.cli import main
    d = tmp_path / "cell"
    d.mkdir()
    (d / "workcell.yaml").write_text(CELL)
    (d / "program.yaml").write_text(PROGRAM.replace("0.80]", "0.95]"))  # z out of range
    out = tmp_path / "out"
    assert main(["sweep", str(d), "--over", "speed=0.5,1", "--out", str(out),
                 "--backend", "pool", "--jobs", "1"]) == 2
    doc = json.loads((out / "sweep.json").read_text())
    assert [r["verdict"] for r in doc] == ["error", "error"]
    assert all("outside the working range" in r["reason"] for r in doc)
    assert "2 error" in capsys.readouterr().out


# -- a named payload of the cell (--payload NAME, any robot) ----------------------------

PICK = WORKCELLS / "pick_place_io"   # an ABB IRB 120 (library model) carrying "part"
PART_LINE = "    mass: 1.0                        # kg\n"
PART_INERTIA = "    inertia: [0.00033, 0.00033, 0.00042, 0, 0, 0]"


def _cell_with_part(tmp_path, mass):
    """A copy of pick_place_io whose workcell.yaml gives the part ``mass`` kg
    and the inertia of the same box at that mass (written in the file: the
    reference path, not the sweep's)."""
    import shutil
    folder = tmp_path / f"part_{mass:g}"
    shutil.copytree(PICK, folder)
    path = folder / "workcell.yaml"
    text = path.read_text()
    assert PART_LINE in text and PART_INERTIA in text
    scaled = ", ".join(repr(v * mass) for v in (0.00033, 0.00033, 0.00042)) + ", 0, 0, 0"
    text = text.replace(PART_LINE, f"    mass: {mass!r}\n").replace(
        PART_INERTIA, f"    inertia: [{scaled}]")
    path.write_text(text)
    return folder


@pytest.fixture(scope="module")
def part_swept():
    clear_worker_cache()
    return run_sweep(workcell=PICK, over={"payload": [0.5, 3.0]}, workers=1,
                     backend="pool", payload_name="part")


def test_a_named_payload_sweep_equals_the_cell_file_with_that_mass(part_swept, tmp_path):
    """Each row is the in-memory verify of a copy of the cell whose file
    says that mass (and the box's inertia at it): the same verdict, cycle
    time, clearances and torque fractions, bit for bit."""
    assert [r["verdict"] for r in part_swept.rows] == ["safe", "safe"]
    for row in part_swept.rows:
        clear_worker_cache()
        alone = run_case(workcell=_cell_with_part(tmp_path, row["payload"]), values={})
        for k in ("verdict", "cycle_time_s", "min_clearance_m", "simulated_min_clearance_m",
                  "peak_torque_fraction_planned", "peak_torque_fraction_simulated",
                  "max_tracking_error"):
            assert row[k] == alone[k], (k, row, alone)
    light, heavy = part_swept.rows
    # The mass loads the arm: the heavier part never lowers the planned torque.
    assert heavy["peak_torque_fraction_planned"] > light["peak_torque_fraction_planned"]


def test_the_named_payload_keeps_its_box_and_scales_its_inertia():
    from crobots_drake.pipeline.sweep import _with_payload
    from crobots_drake.workcell.config import load_workcell
    cell = load_workcell(PICK)
    part = cell.config.payloads["part"]
    swept = _with_payload(cell, 2.5, "part").config.payloads["part"]
    assert swept.mass == 2.5 and part.mass == 1.0          # a new value
    np.testing.assert_allclose(swept.inertia, [2.5 * 0.00033, 2.5 * 0.00033, 2.5 * 0.00042,
                                               0, 0, 0], rtol=1e-15)
    assert swept.box == part.box and swept.p_com == part.p_com
    assert swept.X_TcpP == part.X_TcpP


def test_named_payload_refusals_name_what_is_wrong(tmp_path, capsys):
    from crobots_drake.cli import main
    from crobots_drake.pipeline.sweep import _with_payload
    from crobots_drake.workcell.config import load_workcell
    out = tmp_path / "out"
    base = ["sweep", str(PICK), "--out", str(out), "--backend", "pool", "--jobs", "1"]
    assert main([*base, "--over", "payload=1,2", "--payload", "box"]) == 2
    err = capsys.readouterr().err
    assert "--payload box" in err and "'box'" in err and "part" in err
    assert main([*base, "--over", "speed=0.5", "--payload", "part"]) == 2
    assert "no payload parameter" in capsys.readouterr().err
    # Without --payload, a library robot's refusal points to it.
    assert main([*base, "--over", "payload=1,2"]) == 2
    assert "--payload NAME (part)" in capsys.readouterr().err
    assert not out.exists()
    # An inertia on a massless payload (which a cell file refuses already, so
    # built in memory) cannot be scaled.
    import dataclasses
    cell = load_workcell(PICK)
    part = dataclasses.replace(cell.config.payloads["part"], mass=0.0)
    cell = dataclasses.replace(cell, config=dataclasses.replace(
        cell.config, payloads={"part": part}))
    with pytest.raises(ConfigError, match=r"payloads.*inertia.*mass 0 kg cannot be scaled"):
        _with_payload(cell, 1.0, "part")


def test_a_program_that_never_carries_the_payload_is_an_error_row(tmp_path):
    import shutil
    folder = tmp_path / "cell"
    shutil.copytree(PICK, folder)
    program = folder / "program.yaml"
    lines = [line for line in program.read_text().splitlines()
             if "payload:" not in line]
    program.write_text("\n".join(lines) + "\n")
    clear_worker_cache()
    result = run_sweep(workcell=folder, over={"payload": [1.0]}, workers=1,
                       backend="pool", payload_name="part")
    (row,) = result.rows
    assert row["verdict"] == "error" and "never picks it up" in row["reason"]
    assert result.exit_status == 2
