"""Shared inputs and independent readers of the export tests (not a test module).

``make_data`` is a seeded cylindrical-like 3-axis program with awkward names
and a movel with via points; the readers (csv, json, ezdxf and the regex
parsers of :mod:`robot_languages`) are written from the file formats' rules,
not from the writers.
"""

import csv
import dataclasses
import json
import math
from pathlib import Path

import ezdxf
import numpy as np
from robot_languages import flat
from robot_languages import parse_krl as _parse_krl
from robot_languages import parse_rapid as _parse_rapid
from robot_languages import parse_urscript as _parse_urscript

from crobots_drake.export import ExportData, ExportInstruction, SampledTrajectory

TOL = 1e-6  # m or rad, after undoing the unit conversion
NOTE = "collision at t=1.23 s between link2 and fence"
DEG = 180.0 / math.pi


def make_data(*, verified=True, joint_types=("revolute", "prismatic", "prismatic"),
              names=("home", "P 1", "P-1", "1st", "home"), seed=0):
    """A cylindrical-like 3-axis program with awkward names and a movel with via points."""
    rng = np.random.default_rng(seed)
    n = len(names)
    qs = rng.uniform(-1.5, 1.5, size=(n, 3))
    qs[-1] = qs[0]  # back home: the same target as move 1
    p_WTcp = rng.uniform(-0.8, 0.8, size=(n, 3))
    p_WTcp[-1] = p_WTcp[0]
    move_kinds = ["home"] + ["movej"] * (n - 1)
    move_kinds[2] = "movel"
    via_qs = [None] * n
    via_qs[2] = np.linspace(qs[1], qs[2], 5)[1:-1]  # 3 configurations on the way
    tcp_speeds = rng.uniform(0.05, 0.5, size=n)
    tcp_speeds[0] = 0.0  # already at home
    joint_speeds = rng.uniform(0.05, 1.0, size=(n, 3))
    joint_speeds[0] = 0.0
    return ExportData(
        robot_name="cylindrical", joint_names=["base", "lift", "reach"],
        joint_types=list(joint_types), point_names=list(names), p_WTcp=p_WTcp, qs=qs,
        move_kinds=move_kinds, tcp_speeds=tcp_speeds, joint_speeds=joint_speeds,
        joint_accels=rng.uniform(0.5, 3.0, size=(n, 3)),
        joint_velocity_limits=np.array([2.0, 1.5, 1.2]), via_qs=via_qs,
        simulated_p_WTcp=rng.uniform(-0.8, 0.8, size=(40, 3)),
        verified=verified, verification_note="" if verified else NOTE,
        source="workcells/demo.yaml + programs/demo.yaml")


def make_sampled(data, dt):
    """A sampled trajectory at period dt (s) with a shorter last step."""
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 1.0, dt)
    t = np.append(t, t[-1] + 0.3 * dt)
    m = t.size
    return SampledTrajectory(t=t, q=rng.normal(size=(m, data.dof)),
                             qd=rng.normal(size=(m, data.dof)),
                             p_WTcp=rng.normal(size=(m, 3)))


def out_path(tmp_path, fmt):
    return tmp_path / ("prog" if fmt == "krl" else f"prog.{fmt}")


def read_text(paths):
    return "".join(Path(p).read_text(encoding="utf-8") for p in paths)


# ---------------------------------------------------------------------------
# Independent readers
# ---------------------------------------------------------------------------

def parse_rapid(text):
    """(jointtargets {id: (6,)}, speeddata {id: (4,)}, moves [(id, speed, zone)])."""
    r = _parse_rapid(text)
    return r["targets"], r["speeds"], [m[1:4] for m in flat(r["program"])]


def parse_krl(dat_text, src_text, name):
    """(E6AXIS {id: {key: value}}, moves [(id, blend, {axis: vel%})])."""
    r = _parse_krl(dat_text, src_text, name)
    return r["decls"], [m[1:4] for m in flat(r["program"])]


def parse_urscript(text):
    """The movej calls [(q (6,), a, v, r or None)]."""
    return [m[1:] for m in flat(_parse_urscript(text)["program"])]


def read_csv(path):
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    rows = list(csv.DictReader([ln for ln in lines if not ln.startswith("#")]))
    return comments, rows


def header_text(fmt, paths):
    """The header/metadata text of an exported file, by format."""
    if fmt == "dxf":
        doc = ezdxf.readfile(paths[0])
        return "\n".join(v for _, v in doc.header.custom_vars)
    if fmt == "json":
        return "\n".join(json.loads(Path(paths[0]).read_text())["header"])
    marker = {"csv": "#", "teach": ";", "rapid": "!", "krl": ";", "urscript": "#"}[fmt]
    return "\n".join(ln for ln in read_text(paths).splitlines()
                     if ln.strip().startswith(marker))


def si_joint_scale(joint_types, length, angle):
    """Factor from SI to the file's unit per joint, written independently of the code."""
    return np.array([(1000.0 if length == "mm" else 1.0) if k == "prismatic"
                     else (DEG if angle == "deg" else 1.0) for k in joint_types])


ROBOT_JOINT_TYPES = [("revolute", "prismatic", "prismatic"), ("revolute",) * 3]


def hand_data():
    """One point: TCP (0.5, 0, 0.25) m; base pi/2 rad, lift 0.25 m, reach 0.1 m."""
    return ExportData(
        robot_name="cylindrical", joint_names=["base", "lift", "reach"],
        joint_types=["revolute", "prismatic", "prismatic"], point_names=["A"],
        p_WTcp=np.array([[0.5, 0.0, 0.25]]), qs=np.array([[math.pi / 2, 0.25, 0.1]]),
        move_kinds=["movej"], tcp_speeds=np.array([0.2]),
        joint_speeds=np.array([[1.0, 0.1, 0.3]]),
        joint_velocity_limits=np.array([2.0, 0.5, 0.4]), verified=True)


def make_cycle_data(seed=11):
    """make_data plus a cycle: waits before, between (two in a row) and after moves.

    Labels are written as ``Instruction.label`` writes them ("3: wait 0.25 s",
    "2: movel P-1"); durations are seeded random (s).
    """
    data = make_data()
    rng = np.random.default_rng(seed)
    rows = iter(range(data.num_points))
    program = ["wait 0.5", "move", "move", "wait 0.25", "move", "wait 0", "wait 1.5",
               "move", "move", "wait 0.125"]
    instructions = []
    for k, item in enumerate(program):
        if item.startswith("wait"):
            seconds = float(item.split()[1])
            instructions.append(ExportInstruction(
                index=k, label=f"{k}: wait {seconds:g} s", kind="wait", wait=seconds,
                duration=seconds))
        else:
            row = next(rows)
            kind, name = data.move_kinds[row], data.point_names[row]
            instructions.append(ExportInstruction(
                index=k, label=f"{k}: {kind} {name}", kind=kind, point=row,
                duration=float(rng.uniform(0.1, 3.0))))
    return dataclasses.replace(data, instructions=instructions)


def expected_program(data):
    """[(label, "move"/"wait", seconds or None, duration)] from the ExportData input."""
    return [(ins.label, "wait" if ins.kind == "wait" else "move",
             ins.wait if ins.kind == "wait" else None, ins.duration)
            for ins in data.instructions]


def read_program(fmt, paths):
    """The parsed program (one dict per instruction) of a robot-language export."""
    if fmt == "rapid":
        return _parse_rapid(paths[0].read_text())["program"]
    if fmt == "krl":
        return _parse_krl(paths[0].read_text(), paths[1].read_text(),
                          paths[1].stem)["program"]
    return _parse_urscript(paths[0].read_text())["program"]
