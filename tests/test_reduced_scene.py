"""Tests of crobots_drake.collision.reduced_scene: the checker's private scene.

The private copy must answer exactly like the user's own SceneGraph (the
independent reference: a plain signed-distance query of the user's
diagram), on the lead robots, small URDF arms and random kinematic trees,
with the user's collision filters; its fields map back to the user's plant
(which bodies are robot, where each robot geometry is for any q).
"""

import math

import numpy as np
import pytest
from pydrake.geometry import Role
from pydrake.multibody.plant import MultibodyPlantConfig

from collision_scenes import (
    ARM_URDF,
    FOLD_LABELS,
    FOLD_QS,
    FOLD_TIMES,
    build_scene,
    checker_of,
    lead_robot_scene,
    make_block_scene,
    make_plate_scene,
    random_tree,
    reference_clearance,
)
from crobots_drake.collision import CertifiedChecker
from crobots_drake.collision.reach import KinematicTree, robot_joints
from crobots_drake.collision.reduced_scene import build_reduced_scene


def _robot_position_limits(plant, robot):
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    lower = np.where(np.isfinite(lower), lower, -math.pi)
    upper = np.where(np.isfinite(upper), upper, math.pi)
    return [plant.GetPositionsFromArray(robot, v) for v in (lower, upper)]


@pytest.mark.parametrize("seed", range(3))
def test_fields_map_back_to_the_users_plant(seed):
    diagram, plant, scene_graph, robot = random_tree(seed)
    joints = robot_joints(plant, robot)
    scene = build_reduced_scene(plant=plant, scene_graph=scene_graph, diagram=diagram, robot_model_instance=robot,
                                tree=KinematicTree(plant, scene_graph.model_inspector()), robot_joints=joints)
    # Robot geometry: every collision geometry of the robot's bodies and of
    # the bodies its joints move (the welded tool), by the plant's own account.
    moving = set(plant.GetBodiesKinematicallyAffectedBy([j.index() for j in joints]))
    moving |= set(plant.GetBodyIndices(robot))
    expected = [int(b) for b in moving for _ in plant.GetCollisionGeometriesForBody(plant.get_body(b))]
    assert sorted(int(b) for b in scene.robot_geometry.values()) == sorted(expected)
    assert [j.type_name() for j in scene.joints] == [j.type_name() for j in joints]
    # Every proximity geometry of the user's scene is there once, named after
    # its body (a random tree has no geometry on the world body).
    inspector = scene_graph.model_inspector()
    user_names = [plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name()
                  for g in inspector.GetAllGeometryIds(Role.kProximity)]
    assert sorted(scene.names.values()) == sorted(user_names)
    # For any q (set through q_index), each robot geometry sits where the
    # user's plant puts its body, times the geometry's own pose in the body.
    context = plant.CreateDefaultContext()
    lower, upper = _robot_position_limits(plant, robot)
    rng = np.random.default_rng(900 + seed)
    for _ in range(5):
        q = rng.uniform(lower, upper)
        plant.SetPositions(context, robot, q)
        q_full = np.zeros(scene.plant.num_positions())
        q_full[scene.q_index] = q
        scene.plant.SetPositions(scene.plant_context, q_full)
        query = scene.query_port.Eval(scene.sg_context)
        for gid, b in scene.robot_geometry.items():
            X_WG = plant.EvalBodyPoseInWorld(context, plant.get_body(b)) @ query.inspector().GetPoseInFrame(gid)
            assert query.GetPoseInWorld(gid).IsNearlyEqualTo(X_WG, 1e-10)


def test_plant_and_scene_graph_without_diagram_agree():
    block_scene = make_block_scene()
    _, plant, scene_graph, robot = block_scene
    standalone = CertifiedChecker(plant=plant, scene_graph=scene_graph, robot_model_instance=robot)
    in_diagram = checker_of(block_scene)
    q = np.array([0.2, -0.4, 0.7])
    assert standalone.clearance(q) == in_diagram.clearance(q)


@pytest.mark.parametrize("configuration", ["revolute", "cartesian", "cylindrical", "spherical", "scara"])
def test_clearance_agrees_with_users_scene_graph_on_lead_robots(configuration):
    diagram, plant, scene_graph, robot = lead_robot_scene(configuration)
    checker = CertifiedChecker(diagram=diagram, robot_model_instance=robot)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    rng = np.random.default_rng(11)
    for _ in range(30):
        q = rng.uniform(lower, upper)
        expected = reference_clearance(diagram, plant, scene_graph, robot, q)
        assert checker.clearance(q).distance == pytest.approx(expected, abs=1e-12)


def test_clearance_agrees_with_users_scene_graph_on_test_arm():
    rng = np.random.default_rng(5)
    for scene in (make_plate_scene(), make_block_scene()):
        diagram, plant, scene_graph, robot = scene
        checker = checker_of(scene)
        for _ in range(30):
            q = rng.uniform(-3.0, 3.0, size=3)
            expected = reference_clearance(diagram, plant, scene_graph, robot, q)
            assert checker.clearance(q).distance == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_private_scene_answers_like_the_users_scene_graph_on_random_trees(seed):
    # The checker's reduced copy of the scene rebuilds every weld and joint
    # frame; offsets lost there would move its geometry.
    diagram, plant, scene_graph, robot = random_tree(seed)
    checker = CertifiedChecker(diagram=diagram, robot_model_instance=robot)
    moving = {plant.GetModelInstanceByName(n) for n in ("robot", "tool")}
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    rng = np.random.default_rng(50 + seed)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    lower = np.where(np.isfinite(lower), lower, -math.pi)
    upper = np.where(np.isfinite(upper), upper, math.pi)
    for _ in range(20):
        q = rng.uniform(lower, upper)
        plant.SetPositions(plant_context, robot, q)
        query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
        inspector = query.inspector()

        def on_robot(gid):
            return plant.GetBodyFromFrameId(inspector.GetFrameId(gid)).model_instance() in moving

        expected = min((p.distance for p in query.ComputeSignedDistancePairwiseClosestPoints()
                        if on_robot(p.id_A) or on_robot(p.id_B)), default=math.inf)
        # 0.1 mm: Drake's GJK on curved shapes (capsule, cylinder, ellipsoid)
        # differs by up to ~2e-5 m between two poses of the same pair; a lost
        # offset moves geometry by centimetres.
        assert checker.clearance(q).distance == pytest.approx(expected, abs=1e-4)


def test_adjacent_contact_is_reported_without_the_plant_filter():
    config = MultibodyPlantConfig(time_step=0.0, adjacent_bodies_collision_filters=False)
    diagram, _, _, robot = build_scene(ARM_URDF, config=config)
    checker = CertifiedChecker(diagram=diagram, robot_model_instance=robot)
    d, a, b = checker.clearance(np.zeros(3))
    assert d <= 1e-9 and {a, b} in ({"link1", "base_link"}, {"link1", "link2"}, {"link2", "link3"})
    assert not checker.check_path(times=[0, 1], qs=[[0, 0, 0], [0.3, 0, 0]]).ok


def test_declared_filter_hides_the_self_collision():
    diagram, _, _, robot = build_scene(ARM_URDF, exclude=[("link2", "base_link")])
    checker = CertifiedChecker(diagram=diagram, robot_model_instance=robot)
    result = checker.check_path(times=FOLD_TIMES, qs=FOLD_QS, labels=FOLD_LABELS)
    assert result.ok, result.first_contact
    no_self = CertifiedChecker(diagram=diagram, robot_model_instance=robot, self_collision=False)
    assert no_self.clearance([0.3, 1.6, 0.0]).distance == math.inf


@pytest.mark.parametrize("which", ["tree0", "tree1", "tree2", "revolute", "scara"])
def test_default_poses_from_the_plant_are_scene_graphs(which):
    """The copy anchors the cell at poses computed from the plant's default
    context alone (no context of the whole diagram): for every geometry they
    are the poses SceneGraph's query reports in the diagram's default context
    (the independent reference), on welded bodies with offsets, on the world
    body, on the robot at its default positions."""
    from crobots_drake.collision.reduced_scene import _PlantPoses

    if which.startswith("tree"):
        diagram, plant, scene_graph, robot = random_tree(int(which[-1]))
        # A default configuration away from zero, set on the plant itself.
        lower, upper = _robot_position_limits(plant, robot)
        plant.SetDefaultPositions(robot, 0.5 * (lower + upper) + 0.3 * (upper - lower) * 0.5)
    else:
        diagram, plant, scene_graph, robot = lead_robot_scene(which)
    inspector = scene_graph.model_inspector()
    poses = _PlantPoses.of(plant=plant, inspector=inspector)
    assert poses is not None
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    ids = inspector.GetAllGeometryIds()
    assert len(ids) > 3
    moved = 0
    for gid in ids:
        X = poses.GetPoseInWorld(gid)
        assert X.IsNearlyEqualTo(query.GetPoseInWorld(gid), 1e-12), inspector.GetName(gid)
        moved += not X.IsExactlyIdentity()
    assert moved >= len(ids) - 1


def test_geometry_of_another_source_takes_the_diagrams_poses():
    """Geometry SceneGraph holds on a frame the plant does not own (registered
    by another source) has no pose in the plant's context: the copy then
    takes every pose from the diagram's context, and still answers like the
    user's SceneGraph."""
    from pydrake.geometry import Box, FramePoseVector, GeometryFrame, GeometryInstance, ProximityProperties
    from pydrake.math import RigidTransform
    from pydrake.systems.primitives import ConstantValueSource
    from pydrake.common.value import AbstractValue
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.multibody.parsing import Parser
    from pydrake.systems.framework import DiagramBuilder
    from crobots_drake.collision.reduced_scene import _PlantPoses

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    robot = Parser(plant).AddModelsFromString(ARM_URDF, "urdf")[0]
    plant.WeldFrames(plant.world_frame(), plant.GetBodyByName("base_link", robot).body_frame())
    plant.Finalize()
    source = scene_graph.RegisterSource("other")
    frame = scene_graph.RegisterFrame(source, GeometryFrame("other_frame"))
    instance = GeometryInstance(RigidTransform(), Box(0.1, 0.1, 0.1), "other_box")
    instance.set_proximity_properties(ProximityProperties())
    gid = scene_graph.RegisterGeometry(source, frame, instance)
    X_WF = RigidTransform([0.45, 0.0, 0.3])
    poses = FramePoseVector()
    poses.set_value(frame, X_WF)
    src = builder.AddSystem(ConstantValueSource(AbstractValue.Make(poses)))
    builder.Connect(src.get_output_port(), scene_graph.get_source_pose_port(source))
    diagram = builder.Build()
    assert _PlantPoses.of(plant=plant, inspector=scene_graph.model_inspector()) is None
    checker = CertifiedChecker(diagram=diagram, robot_model_instance=robot)
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(context))
    assert query.GetPoseInWorld(gid).IsExactlyEqualTo(X_WF)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(-2.0, 2.0, size=plant.num_positions())
        expected = reference_clearance(diagram, plant, scene_graph, robot, q)
        assert checker.clearance(q).distance == pytest.approx(expected, abs=1e-12)
