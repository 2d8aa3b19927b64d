"""A movel's tcp_speed_mm_s in the timing (planning/tcp_speed.py, timing.py, cycle.py).

Independent references:

- the TCP speed by central finite differences *in time* of Drake's own
  ``tcp`` frame of the scene's plant (``CalcPointsPositions``), not crobots'
  kinematics nor its finite differences along q̇;
- the arc length along the line from those Drake positions;
- a hand bound of the move time: a feasible rest-to-rest trapezoid in arc
  length at the TCP limit v with the TCP acceleration A that every joint
  allows along the line (``|q_j'(σ)| A + |q_j''(σ)| v² <= a_j``, q' and q''
  by finite differences of the line's IK waypoints in the Drake arc length),
  so the time-optimal move takes at most L/v + v/A (and at least L/v); the
  time-optimal profile dominates the trapezoid's, so the TCP cruises at v
  from v²/(2A) after the start to v²/(2A) before the stop;
- the same move without a limit (a limit above what the joints allow
  changes nothing);
- the program file's own line numbers for the bad-input messages.

Both a 3-joint positioner (the demo cell) and a six-axis arm (the KUKA
KR 6 R700 sixx cell, a tmp copy of workcells/kr6_r700_pick).
"""

import shutil

import numpy as np
import pytest

from conftest import WORKCELLS, assert_one_line_error, crobots
from crobots_drake.planning.cycle import cycle_limits, plan_cycle
from crobots_drake.planning.tcp_speed import TcpSpeedLimit, tcp_speed
from crobots_drake.planning.timing import time_parameterize
from crobots_drake.program import load_program, resolve_program

MARGIN = 1e-3   # time_parameterize's default margin: cruise at v (1 - margin)

# cell -> (the two line ends as point lines, the TCP limit v (m/s) that binds)
CELLS = {
    "demo": ("  a: {xyz: [0.6, -0.2, 0.7]}\n  b: {xyz: [0.6, 0.2, 0.7]}\n", 0.2),
    "kr6_r700_pick": ("  a: {xyz: [0.40, -0.35, 0.40], rpy_deg: [0, 180, 0]}\n"
                      "  b: {xyz: [0.40, 0.35, 0.40], rpy_deg: [0, 180, 0]}\n", 0.25),
}


def _program(points, tcp_speed_mm_s=None):
    extra = "" if tcp_speed_mm_s is None else f"\n    tcp_speed_mm_s: {tcp_speed_mm_s}"
    return f"points:\n{points}instructions:\n  - movej: a\n  - movel: b{extra}\n"


def _plan(scene, folder, text, name):
    path = folder / f"{name}.yaml"
    path.write_text(text)
    program = resolve_program(program=load_program(path), scene=scene)
    return plan_cycle(scene=scene, program=program)


def _drake_tcp(scene, qs):
    """TCP positions (n, 3) m in the world: Drake's tcp frame of the scene's plant."""
    plant = scene.plant
    context = plant.CreateDefaultContext()
    tcp = plant.GetFrameByName("tcp", scene.robot_instance)
    out = np.empty((len(qs), 3))
    for k, q in enumerate(qs):
        plant.SetPositions(context, scene.robot_instance, q)
        out[k] = plant.CalcPointsPositions(context, tcp, np.zeros((3, 1)),
                                           plant.world_frame())[:, 0]
    return out


def _drake_speed(scene, sample, t0, t1, n=1501, h=1e-5):
    """(times (n,), TCP speed (n,) m/s, TCP positions (n, 3) m) of a timed
    motion ``sample(ts) -> qs`` on [t0, t1]: central differences in time of
    Drake's TCP positions (one-sided inside the ends)."""
    ts = np.linspace(t0, t1, n)
    ta, tb = np.maximum(ts - h, t0), np.minimum(ts + h, t1)
    p = _drake_tcp(scene, sample(np.concatenate([ta, tb, ts])))
    speed = np.linalg.norm(p[n:2 * n] - p[:n], axis=1) / (tb - ta)
    return ts, speed, p[2 * n:]


def _hand_acceleration(scene, waypoints, v):
    """The TCP acceleration A (m/s²) every joint allows along the line at
    cruise speed v, from the waypoints (N, dof) and Drake's TCP arc length;
    also asserts the joints allow v itself."""
    robot = scene.robot
    p = _drake_tcp(scene, waypoints)
    sigma = np.linalg.norm(p - p[0], axis=1)
    assert np.all(np.diff(sigma) > 0)
    dq = np.gradient(waypoints, sigma, axis=0, edge_order=2)
    ddq = np.gradient(dq, sigma, axis=0, edge_order=2)
    assert np.all(np.abs(dq) * v <= (1 - MARGIN) * robot.velocity_limits), \
        "the joints must allow the TCP limit for this reference"
    a = (1 - MARGIN) * robot.acceleration_limits
    with np.errstate(divide="ignore"):
        room = np.where(np.abs(dq) > 1e-9, (a - np.abs(ddq) * v**2) / np.abs(dq), np.inf)
    A = float(np.min(room))
    assert A > 0
    return A, float(sigma[-1])


@pytest.fixture(scope="module", params=sorted(CELLS))
def case(request, tmp_path_factory):
    """(scene, cycle limited, cycle unlimited, v, the movel segments of both)."""
    from crobots_drake.workcell.scene import MakeScene
    name = request.param
    folder = tmp_path_factory.mktemp(name)
    cell = folder / name
    shutil.copytree(WORKCELLS / name, cell)
    scene = MakeScene(workcell=cell)
    points, v = CELLS[name]
    limited = _plan(scene, folder, _program(points, v * 1000), "limited")
    free = _plan(scene, folder, _program(points), "free")
    return dict(name=name, scene=scene, v=v, limited=limited, free=free,
                seg=limited.segments[1], seg_free=free.segments[1])


def test_the_tcp_never_exceeds_its_limit_and_cruises_at_it(case):
    scene, v, seg, cycle = case["scene"], case["v"], case["seg"], case["limited"]
    assert seg.instruction.kind == "movel" and seg.instruction.tcp_speed == pytest.approx(v)
    ts, speed, p = _drake_speed(scene, lambda t: cycle.sample(t)[0], seg.t_start, seg.t_end)
    assert speed.max() <= v * (1 + 1e-3), speed.max()
    # Without the limit the joints would move the TCP far faster: it binds.
    _, free_speed, _ = _drake_speed(scene, lambda t: case["free"].sample(t)[0],
                                    case["seg_free"].t_start, case["seg_free"].t_end)
    assert free_speed.max() > 3 * v
    # The cruise: from v²/(2A) after the start to v²/(2A) before the stop
    # (the time-optimal profile dominates the hand trapezoid), within 1 % of v.
    A, L = _hand_acceleration(scene, seg.waypoints, v)
    sigma = np.linalg.norm(p - p[0], axis=1)
    d_ramp = v**2 / (2 * A)
    cruise = (sigma >= d_ramp) & (sigma <= L - d_ramp)
    assert cruise.sum() > 0.9 * len(ts)
    assert np.all(np.abs(speed[cruise] - v) <= 0.01 * v), \
        (speed[cruise].min(), speed[cruise].max())
    # The TCP stays on the straight line (Drake's positions).
    u = (p[-1] - p[0]) / np.linalg.norm(p[-1] - p[0])
    off = (p - p[0]) - np.outer((p - p[0]) @ u, u)
    assert np.max(np.linalg.norm(off, axis=1)) < 1e-4


def test_the_move_takes_at_least_l_over_v_and_the_hand_bound_at_most(case):
    scene, v, seg = case["scene"], case["v"], case["seg"]
    robot = scene.robot
    A, L = _hand_acceleration(scene, seg.waypoints, v)
    # Joint velocity and acceleration limits only: the hand bound is a
    # theorem there (torque would need its own).
    ends = "not-a-knot" if scene.kinematics.has_orientation else "natural"
    path = time_parameterize(qs=seg.waypoints, v_max=robot.velocity_limits,
                             a_max=robot.acceleration_limits, spline_ends=ends,
                             tcp=TcpSpeedLimit(v, scene.p_WTcp))
    # The trapezoid under limits reduced by the margin, and 0.1 % for toppra's grid.
    t_hand = (L / v + v / A) / (1 - MARGIN) * (1 + 1e-3)
    assert L / v <= path.duration <= t_hand, (L / v, path.duration, t_hand)
    _, speed, _ = _drake_speed(scene, lambda t: path.sample(t)[0], 0.0, path.duration)
    assert speed.max() <= v * (1 + 1e-3)
    # The planned move (torque limits too) is no faster than L/v either, and
    # at this speed the torques do not slow it beyond the hand bound.
    assert L / v <= seg.duration <= t_hand, (L / v, seg.duration, t_hand)


@pytest.mark.parametrize("factor", [1.05, "max"])
def test_a_limit_above_what_the_joints_allow_changes_nothing(case, tmp_path, factor):
    scene = case["scene"]
    free = case["seg_free"]
    _, speed, _ = _drake_speed(scene, lambda t: case["free"].sample(t)[0],
                               free.t_start, free.t_end)
    mm_s = 10000 if factor == "max" else round(factor * speed.max() * 1000, 1)
    points, _ = CELLS[case["name"]]
    cycle = _plan(scene, tmp_path, _program(points, mm_s), "above")
    seg = cycle.segments[1]
    assert seg.duration == pytest.approx(free.duration, rel=1e-6, abs=0)
    ts = np.linspace(0.0, free.duration, 201)
    np.testing.assert_allclose(seg.path.sample(ts)[0], free.path.sample(ts)[0], atol=1e-6)


def test_cycle_limits_report_each_movels_peak_tcp_speed_and_limit(case):
    scene, v = case["scene"], case["v"]
    for cycle, limit in ((case["limited"], v), (case["free"], None)):
        lims = cycle_limits(scene=scene, cycle=cycle)
        assert lims[0]["tcp_speed"] is None          # a movej: not measured
        seg, lim = cycle.segments[1], lims[1]
        assert lim["tcp_limit"] == (None if limit is None else pytest.approx(limit))
        _, speed, _ = _drake_speed(scene, lambda t: cycle.sample(t)[0], seg.t_start,
                                   seg.t_end, n=2001)
        assert lim["tcp_speed"] == pytest.approx(speed.max(), rel=2e-3)
        assert lim["ok"]


@pytest.mark.parametrize("v_tcp", [0.5, 0.05])
def test_a_cartesian_gantrys_diagonal_is_the_closed_form_trapezoid(v_tcp):
    """Two prismatic joints, TCP p = (q0, q1, 0): along the diagonal the TCP
    speed is |q̇| and each joint takes 1/√2 of the TCP's acceleration, so the
    move is the rest-to-rest trapezoid of length L = √2 d at speed v_tcp and
    acceleration √2 a (the joints' own speed limit 1 m/s does not bind)."""
    d, a = 0.8, 2.0
    qs = np.linspace([0.0, 0.0], [d, d], 5)
    path = time_parameterize(qs=qs, v_max=1.0, a_max=a,
                             tcp=TcpSpeedLimit(v_tcp, lambda q: np.column_stack(
                                 [q[:, 0], q[:, 1], np.zeros(len(q))])))
    L, A = np.sqrt(2) * d, np.sqrt(2) * a
    t_closed = L / v_tcp + v_tcp / A
    assert path.duration == pytest.approx(t_closed / (1 - MARGIN), rel=2e-3)
    assert path.duration >= L / v_tcp
    ts = np.linspace(0, path.duration, 2001)
    _, qds, _ = path.sample(ts)
    speed = np.linalg.norm(qds, axis=1)
    assert speed.max() <= v_tcp
    assert speed.max() == pytest.approx(v_tcp * (1 - MARGIN), rel=1e-6)


def test_tcp_speed_is_r_omega_and_zero_for_a_joint_that_does_not_move_the_tcp():
    """tcp_speed's finite differences: a point at radius r turning at ω moves
    at r ω (closed form); a joint that does not move it gives 0."""
    def p_of_q(q):   # a planar point at radius 0.5 m about z, angle q[0]; q[1] unused
        return np.stack([0.5 * np.cos(q[:, 0]), 0.5 * np.sin(q[:, 0]),
                         np.zeros(len(q))], axis=1)
    qs = np.array([[0.3, 0.0], [1.2, 2.0]])
    qds = np.array([[2.0, 0.0], [0.0, 5.0]])
    np.testing.assert_allclose(tcp_speed(p_of_q, qs, qds), [1.0, 0.0], atol=1e-9)


# ------------------------------------------------------------------ bad input
BAD = [
    ("wait", "- wait: 1\n    tcp_speed_mm_s: 100", "not a wait"),
    ("nan", "- movel: b\n    tcp_speed_mm_s: .nan", "finite"),
    ("negative", "- movel: b\n    tcp_speed_mm_s: -5", "positive"),
    ("zero", "- movel: b\n    tcp_speed_mm_s: 0", "positive"),
    ("above", "- movel: b\n    tcp_speed_mm_s: 10001", "10000 mm/s"),
]


@pytest.mark.parametrize("name, instruction, why", BAD, ids=[b[0] for b in BAD])
def test_bad_tcp_speeds_are_exit_2_naming_file_line_and_key(tmp_path, name, instruction, why):
    cell = tmp_path / "demo"
    shutil.copytree(WORKCELLS / "demo", cell)
    points, _ = CELLS["demo"]
    path = tmp_path / "bad.yaml"
    path.write_text(f"points:\n{points}instructions:\n  - home: true\n  {instruction}\n")
    line = 1 + next(k for k, text in enumerate(path.read_text().splitlines())
                    if "tcp_speed_mm_s" in text)
    err = assert_one_line_error(crobots("check", cell, path))
    assert f"{path}:{line}: instructions[1].tcp_speed_mm_s" in err, err
    assert why in err, err


def test_a_joint_moves_tcp_speed_limit_bounds_the_tcp_along_its_joint_path(case):
    """RAPID MoveJ's v_tcp: a movej with tcp_speed_mm_s keeps the TCP (Drake's
    frame, finite differences in time) under the limit on its joint path,
    which is the same path as without the limit."""
    from crobots_drake.program import load_program_text
    scene = case["scene"]
    points, _ = CELLS[case["name"]]
    free_text = f"points:\n{points}instructions:\n  - movej: a\n  - movej: b\n"
    limited_text = free_text + "    tcp_speed_mm_s: 50\n"
    cycles = []
    for text in (free_text, limited_text):
        program = resolve_program(program=load_program_text(
            text, path=scene.workcell.folder / "j.yaml"), scene=scene)
        cycles.append(plan_cycle(scene=scene, program=program))
    free, limited = (c.segments[1] for c in cycles)
    _, speed, _ = _drake_speed(scene, lambda t: cycles[1].sample(t)[0], limited.t_start,
                               limited.t_end)
    assert speed.max() <= 0.050 * (1 + 1e-3)
    assert limited.duration > free.duration
    # the same joint-space line: the limited move's waypoints are the free one's
    np.testing.assert_allclose(limited.waypoints, free.waypoints, atol=1e-12)
    lims = cycle_limits(scene=scene, cycle=cycles[1])
    assert lims[1]["tcp_limit"] == pytest.approx(0.050)
    assert lims[1]["tcp_speed"] == pytest.approx(speed.max(), rel=2e-3)
