"""Teaching at the end of a program that changed its tool and carries a payload.

Reference: Drake's own ``tcp`` frame of the load scene (the cell's gripper
on the flange, workcells/pick_place_io), at the joint values the teach
records: a point appended after ``tool: gripper`` is solved for the
gripper's TCP, not for the robot's bare flange, and its clearance is the
one of the arm carrying what the program carries there.
"""

import shutil

import numpy as np
import pytest

from conftest import WORKCELLS
from crobots_drake.teach import end_load, open_teach_session, teach_point
from crobots_drake.workcell.loads import scene_for_load


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    folder = tmp_path_factory.mktemp("teach") / "cell"
    shutil.copytree(WORKCELLS / "pick_place_io", folder)
    return open_teach_session(workcell=folder)


def _drake_tcp(scene, q):
    plant = scene.plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, scene.robot_instance, q)
    return plant.GetFrameByName(scene.robot_model.tcp_frame, scene.robot_instance) \
        .CalcPoseInWorld(context)


def test_a_point_appended_after_a_tool_change_is_solved_for_that_tool(session):
    p_W = np.array([0.30, 0.0, 0.30])
    R_down = np.diag([-1.0, 1.0, -1.0])     # rpy (0, 180, 0): the tool z straight down
    taught = teach_point(session=session, p_WTcp=p_W, R_WTcp=R_down, name="extra")
    gripper = scene_for_load(session.scene, tool="gripper", payload=None)
    X = _drake_tcp(gripper, taught.q)
    np.testing.assert_allclose(X.translation(), p_W, atol=1e-9)
    np.testing.assert_allclose(X.rotation().matrix(), R_down, atol=1e-9)
    # The bare flange (the robot's own tool) is 0.10 m above it, along the tool z.
    X_flange = _drake_tcp(session.scene, taught.q)
    np.testing.assert_allclose(X_flange.translation(), p_W + [0, 0, 0.10], atol=1e-9)


def test_the_end_load_is_the_last_instructions_tool_and_payload(session):
    text = session.text
    scene, checker = end_load(session=session, text=text)
    assert scene.load == ("gripper", None)    # the program ends with the part dropped
    # Cut the program after `payload: part`: the end carries the part.
    cut = text[:text.index("  - movel: above_pick\n    tcp_speed_mm_s: 200\n  - movej: above_place")]
    scene, checker = end_load(session=session, text=cut)
    body_names = {scene.plant.get_body(b).name()
                  for b in scene.plant.GetBodyIndices(scene.robot_instance)}
    assert "part" in body_names
    assert checker is session.checker_for("gripper", "part")
