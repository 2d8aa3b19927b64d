"""Tests of the ABB RAPID writer (crobots_drake.export.writers.rapid), read back with an
independent parser (tests/robot_languages.py)."""

import numpy as np
import pytest
from export_helpers import (
    ROBOT_JOINT_TYPES, TOL, hand_data, make_data, parse_rapid, si_joint_scale)

from crobots_drake.export import export


@pytest.mark.parametrize("joint_types", ROBOT_JOINT_TYPES)
def test_rapid_round_trip(tmp_path, joint_types):
    data = make_data(joint_types=joint_types)
    path = tmp_path / "cell-1.mod"
    export(data=data, format="rapid", path=path)
    text = path.read_text()
    targets, speeds, moves = parse_rapid(text)
    assert text.startswith("MODULE cell_1\n")
    js = si_joint_scale(data.joint_types, "mm", "deg")
    fine = [m for m in moves if m[2] == "fine"]
    assert len(fine) == data.num_points
    for i, (target, speed, _) in enumerate(fine):
        rax = targets[target]
        np.testing.assert_allclose(rax[:3] / js, data.qs[i], atol=TOL, rtol=0)
        np.testing.assert_array_equal(rax[3:], 0.0)
        # Speed from the timed TCP speed in mm/s; the zero speed of move 1
        # (already at home) takes the program's smallest.
        expected = data.tcp_speeds[i] if data.tcp_speeds[i] > 0 else data.tcp_speeds[1:].min()
        assert speeds[speed][0] == pytest.approx(1000.0 * expected, abs=1e-9)
        np.testing.assert_array_equal(speeds[speed][1:], [500, 5000, 1000])
    # The movel (move 3) goes through its 3 via points with zone z1.
    vias = [m for m in moves if m[2] != "fine"]
    assert len(vias) == 3 and all(m[2] == "z1" for m in vias)
    for via, q in zip(vias, data.via_qs[2]):
        np.testing.assert_allclose(targets[via[0]][:3] / js, q, atol=TOL, rtol=0)
    # Home is visited twice with the same target: one declaration.
    assert fine[0][0] == fine[-1][0]
    unit = {"revolute": "deg", "prismatic": "mm"}
    assert f"rax_2 = lift ({joint_types[1]}, {unit[joint_types[1]]})" in text
    assert "rax_4..rax_6 = 0" in text


def test_rapid_units_hand_values(tmp_path):
    """pi/2 rad -> 90 deg, 0.25 m -> 250 mm, 0.2 m/s -> 200 mm/s: ABB's predefined v200."""
    data = hand_data()
    export(data=data, format="rapid", path=tmp_path / "a.mod")
    text = (tmp_path / "a.mod").read_text()
    targets, speeds, moves = parse_rapid(text)
    np.testing.assert_allclose(targets["jt_A"], [90.0, 250.0, 100.0, 0, 0, 0], atol=1e-9)
    assert moves == [("jt_A", "v200", "fine")] and "CONST speeddata" not in text
    # 0.25 m/s is v250, not a predefined speed: a CONST speeddata of 250 mm/s.
    data.tcp_speeds[0] = 0.25
    export(data=data, format="rapid", path=tmp_path / "b.mod")
    _, speeds, moves = parse_rapid((tmp_path / "b.mod").read_text())
    assert moves == [("jt_A", "v_mv0", "fine")]
    np.testing.assert_allclose(speeds["v_mv0"], [250.0, 500, 5000, 1000], atol=1e-9)
