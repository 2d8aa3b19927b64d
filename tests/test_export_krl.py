"""Tests of the KUKA KRL writer (crobots_drake.export.writers.krl): the .src/.dat pair read
back with an independent parser (tests/robot_languages.py), $VEL_AXIS by hand, and
the pair written and read as one unit (sha256 and pair tag).
"""

import dataclasses
import hashlib
import os

import numpy as np
import pytest
from export_helpers import (
    ROBOT_JOINT_TYPES, TOL, hand_data, make_data, parse_krl, si_joint_scale)
from robot_languages import E6AXIS_KEYS
from robot_languages import parse_krl as _parse_krl

from crobots_drake.errors import ExportError
from crobots_drake.export import export, read_krl_pair, vel_axis_percent


@pytest.mark.parametrize("joint_types", ROBOT_JOINT_TYPES)
def test_krl_round_trip(tmp_path, joint_types):
    data = make_data(joint_types=joint_types)
    # Speed overrides 1.0, 0.9, 0.8, ... (0.7 and 0.3: not exact in binary).
    speeds = [1.0, 0.7, 0.555, 0.3, 0.011]
    data = dataclasses.replace(data, instructions=[
        dataclasses.replace(ins, speed=v) for ins, v in zip(data.cycle(), speeds)])
    paths = export(data=data, format="krl", path=tmp_path / "demo.src")
    assert paths == [tmp_path / "demo.dat", tmp_path / "demo.src"]
    decls, moves = parse_krl(paths[0].read_text(), paths[1].read_text(), "demo")
    js = si_joint_scale(data.joint_types, "mm", "deg")
    targets = [m for m in moves if not m[1]]
    assert len(targets) == data.num_points
    for i, (ident, _, vel) in enumerate(targets):
        axes = decls[ident]
        q = np.array([axes["A1"], axes["A2"], axes["A3"]]) / js
        np.testing.assert_allclose(q, data.qs[i], atol=TOL, rtol=0)
        assert [axes[k] for k in E6AXIS_KEYS[3:]] == [0.0] * 9
        # hand values: every axis at the move's speed override in %, rounded down
        expected = {0: 100, 1: 70, 2: None, 3: 30, 4: 1}[i]
        if expected is not None:   # (row 2 is the movel: $VEL.CP, not $VEL_AXIS)
            assert [vel[k] for k in (1, 2, 3)] == [expected] * 3
    assert sum(m[1] for m in moves) == 3  # via points of the movel, blended
    text = paths[1].read_text()
    unit = {"revolute": "deg", "prismatic": "mm"}
    assert f"A2 = lift ({joint_types[1]}, {unit[joint_types[1]]})" in text
    assert "A4..A6 = 0" in text


def test_krl_units_hand_values(tmp_path):
    """pi/2 rad -> 90 deg, 0.25 m -> 250 mm; $VEL_AXIS by hand."""
    data = hand_data()
    data = dataclasses.replace(data, instructions=[
        dataclasses.replace(data.cycle()[0], speed=0.5)])
    paths = export(data=data, format="krl", path=tmp_path / "a")
    decls, moves = parse_krl(paths[0].read_text(), paths[1].read_text(), "a")
    assert decls["XA"]["A1"] == pytest.approx(90.0, abs=1e-9)
    assert decls["XA"]["A2"] == pytest.approx(250.0, abs=1e-9)
    # speed 0.5 -> every axis 50 % of its limits
    assert moves[0][2] == {1: 50, 2: 50, 3: 50}


def test_vel_axis_percent_rounds_down_and_clamps():
    np.testing.assert_array_equal(
        vel_axis_percent(np.array([0.999, 0.0, 3.0, 0.5]), np.array([1.0, 1.0, 2.0, 1.0])),
        [99, 1, 100, 50])


def fail_the_src_rename(monkeypatch):
    """Makes the rename of a .src into place fail (the second of the pair's renames)."""
    real_replace = os.replace

    def replace(src, dst):
        if str(dst).endswith(".src"):
            raise OSError("replace failed (simulated)")
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", replace)


def test_krl_pair_second_replace_failure_restores_first(tmp_path, monkeypatch):
    paths = export(data=make_data(seed=1), format="krl", path=tmp_path / "prog")
    before = {p: p.read_bytes() for p in paths}
    fail_the_src_rename(monkeypatch)
    with pytest.raises(OSError, match="replace failed"):
        export(data=make_data(seed=2), format="krl", path=tmp_path / "prog")
    monkeypatch.undo()
    assert sorted(tmp_path.iterdir()) == sorted(before)
    for p, content in before.items():
        assert p.read_bytes() == content, p.name


def test_krl_pair_failure_without_previous_files_leaves_nothing(tmp_path, monkeypatch):
    fail_the_src_rename(monkeypatch)
    with pytest.raises(OSError, match="replace failed"):
        export(data=make_data(), format="krl", path=tmp_path / "prog")
    assert list(tmp_path.iterdir()) == []


def test_krl_without_limits_does_not_set_vel_axis(tmp_path):
    data = dataclasses.replace(make_data(), joint_velocity_limits=None)
    paths = export(data=data, format="krl", path=tmp_path / "p")
    src = paths[1].read_text()
    assert "$VEL_AXIS" not in src.replace("; speeds: no joint velocity limits given, "
                                          "$VEL_AXIS NOT set", "")
    assert "$VEL_AXIS NOT set" in src


# ---------------------------------------------------------------------------
# The KRL pair as one unit
# ---------------------------------------------------------------------------

def test_krl_src_names_its_dat_hash_and_shares_a_pair_tag(tmp_path):
    paths = export(data=make_data(seed=1), format="krl", path=tmp_path / "a" / "prog")
    dat, src = paths
    parsed = _parse_krl(dat.read_text(), src.read_text(), "prog")
    assert parsed["dat_sha"] == hashlib.sha256(dat.read_bytes()).hexdigest()
    assert read_krl_pair(src) == (dat.read_text(), src.read_text())
    # Another export's pair has another tag: its .src does not link with this .dat.
    other = export(data=make_data(seed=2), format="krl", path=tmp_path / "b" / "prog")
    other_parsed = _parse_krl(other[0].read_text(), other[1].read_text(), "prog")
    assert other_parsed["tag"] != parsed["tag"]
    assert f"DECL BOOL {parsed['tag']}=TRUE" not in other[0].read_text()


def test_torn_krl_pair_is_refused_by_the_reader(tmp_path):
    new = export(data=make_data(seed=2), format="krl", path=tmp_path / "new" / "prog")
    old = export(data=make_data(seed=1), format="krl", path=tmp_path / "old" / "prog")
    old[0].write_bytes(new[0].read_bytes())  # a new .dat beside the old .src
    with pytest.raises(ExportError, match=r"prog\.src: torn KRL pair: the \.src was written "
                                          r"with a \.dat of sha256 [0-9a-f]{12}\.\.\., but "
                                          r"prog\.dat has sha256 [0-9a-f]{12}"):
        read_krl_pair(old[1])
    (tmp_path / "plain.src").write_text("DEF plain()\nEND\n")
    (tmp_path / "plain.dat").write_text("DEFDAT plain\nENDDAT\n")
    with pytest.raises(ExportError, match=r"plain\.src: no '; pair:"):
        read_krl_pair(tmp_path / "plain")
