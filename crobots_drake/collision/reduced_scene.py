"""The checker's private scene: the robot's bodies and joints, and the cell anchored.

Why: in the user's plant every obstacle is a body welded to the world, so
every query re-computes the kinematics of all of them and re-fits their
(dynamic) geometry in the broad phase: the cost grows with the cell. Here
the robot's bodies and joints are copied (same frames, same geometry) and
every other proximity geometry is *anchored* at its world pose in the user's
default context, so a query only moves the robot's geometry (measured:
~35-55 us instead of ~80-230 us per query with 100 boxes). Collision filters
are copied pair by pair (robot-robot and robot-other) from the user's
SceneGraph, so exactly the same pairs are checked. Model instances other than
the robot are frozen at their default positions. With a ``cull_distance``,
only the cell geometry that can come within it of the robot is copied
(:mod:`~crobots_drake.collision.culling` says why the rest cannot matter).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, Role
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import FixedOffsetFrame, PrismaticJoint, RevoluteJoint, SpatialInertia, WeldJoint
from pydrake.systems.framework import DiagramBuilder

from crobots_drake.collision.culling import geometry_boxes, near_robot, robot_balls
from crobots_drake.collision.reach import joint_frames
from crobots_drake.errors import WorkcellError

__all__ = ["ReducedScene", "build_reduced_scene"]


@dataclasses.dataclass(frozen=True)
class ReducedScene:
    """A private plant + SceneGraph holding only what moves and what it can hit.

    Built by :func:`build_reduced_scene`. Its contexts are scratch (Drake's
    CollisionChecker keeps one the same way): the checker that owns the
    scene sets the positions and evaluates the query port, so one scene must
    not be used from two threads at once.

    Attributes
    ----------
    diagram : Diagram
        The private plant and its SceneGraph.
    root_context : Context
        The diagram's context (scratch).
    plant : MultibodyPlant
        The private plant: the robot's bodies and joints, the cell anchored.
    plant_context, sg_context : Context
        The plant's and the SceneGraph's contexts within ``root_context``.
    query_port : OutputPort
        The SceneGraph's query output port.
    q_index : np.ndarray, shape (dof,), int
        Index in the private plant's positions of each robot joint, in the
        user's position order.
    robot_geometry : dict
        {private GeometryId: index of the user's body it is on}, every robot
        geometry (the robot model instance and any body outboard of its
        joints, e.g. a welded tool).
    names : dict
        {private GeometryId: str}, every proximity geometry: its body's name,
        or for geometry on the world body its own name.
    joints : list of Joint, length dof
        The private plant's robot joints in the user's position order.
    user_ids : dict
        {private GeometryId: the user's GeometryId}, every copied geometry.
    considered : tuple of (int, int)
        (cell obstacles copied, cell obstacles in the user's scene), an
        obstacle being a name of :attr:`names` (a body, or a geometry on
        the world body): a mesh's convex pieces are one obstacle.
    culled : bool
        Whether some cell geometry was left out (``cull_distance``).
    """

    diagram: object
    root_context: object
    plant: object
    plant_context: object
    sg_context: object
    query_port: object
    q_index: np.ndarray
    robot_geometry: dict
    names: dict
    joints: list
    user_ids: dict = dataclasses.field(default_factory=dict)
    considered: tuple = (0, 0)
    culled: bool = False


class _PlantPoses:
    """World poses of geometry in the plant's default context: the one
    method of a QueryObject the copy needs, X_WG = X_WB X_BG for geometry on
    a body B of the plant (its frame F is B's: X_BG = X_FG), X_FG itself on
    the world frame. Made by :meth:`of` only when every geometry's frame is
    the world's or a body's of ``plant`` (Drake's MultibodyPlant registers
    no other frames), so these are the poses SceneGraph would report."""

    def __init__(self, *, plant, plant_context, inspector, bodies):
        self.plant_context = plant_context
        self._plant, self._inspector, self._bodies = plant, inspector, bodies

    @classmethod
    def of(cls, *, plant, inspector):
        world = inspector.world_frame_id()
        bodies = {}
        for frame in {inspector.GetFrameId(g) for g in inspector.GetAllGeometryIds()}:
            if frame == world:
                continue
            body = plant.GetBodyFromFrameId(frame)
            if body is None or plant.GetBodyFrameIdIfExists(body.index()) != frame:
                return None
            bodies[frame] = body
        return cls(plant=plant, plant_context=plant.CreateDefaultContext(),
                   inspector=inspector, bodies=bodies)

    def GetPoseInWorld(self, geometry_id):
        X_FG = self._inspector.GetPoseInFrame(geometry_id)
        body = self._bodies.get(self._inspector.GetFrameId(geometry_id))
        if body is None:
            return X_FG
        return self._plant.EvalBodyPoseInWorld(self.plant_context, body) @ X_FG


def build_reduced_scene(*, plant, scene_graph, diagram, robot_model_instance, tree, robot_joints,
                        cull_distance=None):
    """The private scene of one robot in the user's plant.

    Parameters
    ----------
    plant, scene_graph
        The user's finalized MultibodyPlant and its SceneGraph.
    diagram : Diagram or None
        The user's diagram holding both, whose default context gives every
        geometry's default pose; None: the plant's geometry poses are fed to
        a standalone SceneGraph context.
    robot_model_instance : ModelInstanceIndex
        The robot. Its geometry, and the geometry of any body outboard of its
        joints (a tool welded to the flange), is "robot"; everything else is
        the work cell.
    tree : KinematicTree
        Of ``plant``.
    robot_joints : list of Joint, length dof
        The robot's joints in position order (:func:`~crobots_drake.collision.reach.robot_joints`).
    cull_distance : float or None
        Leave out the cell geometry that cannot come within this distance
        (m) of the robot in any configuration
        (:func:`~crobots_drake.collision.culling.near_robot`); None: copy
        the whole cell.

    Returns
    -------
    ReducedScene

    Raises
    ------
    WorkcellError
        The robot has no collision geometry.
    """
    inspector = scene_graph.model_inspector()
    robot_bodies = set(plant.GetBodyIndices(robot_model_instance))
    for joint in robot_joints:
        robot_bodies.update(tree.outboard_bodies(joint.child_body().index()))
    robot_geometry = set()
    for b in robot_bodies:
        robot_geometry.update(plant.GetCollisionGeometriesForBody(plant.get_body(b)))
    if not robot_geometry:
        raise WorkcellError(
            f"robot '{plant.GetModelInstanceName(robot_model_instance)}' has no collision geometry"
        )
    names = {}
    world = plant.world_body().index()
    for gid in inspector.GetAllGeometryIds():
        body = plant.GetBodyFromFrameId(inspector.GetFrameId(gid))
        if body is None or body.index() == world:
            names[gid] = inspector.GetName(gid)
        else:
            names[gid] = body.name()

    # Default poses of everything: from the plant's default context alone
    # when all the geometry is the plant's (a context of the whole diagram
    # copies SceneGraph's geometry state and engine: 0.25 s of a 1,000-box
    # cell's load, scripts/bench_big_cells.py), else from a context of the
    # user's system.
    query0 = _PlantPoses.of(plant=plant, inspector=inspector)
    if query0 is not None:
        plant_context = query0.plant_context
    elif diagram is not None:
        root = diagram.CreateDefaultContext()
        plant_context = plant.GetMyContextFromRoot(root)
        query0 = scene_graph.get_query_output_port().Eval(scene_graph.GetMyContextFromRoot(root))
    else:
        plant_context = plant.CreateDefaultContext()
        sg_context = scene_graph.CreateDefaultContext()
        scene_graph.get_source_pose_port(plant.get_source_id()).FixValue(
            sg_context, plant.get_geometry_pose_output_port().Eval(plant_context)
        )
        query0 = scene_graph.get_query_output_port().Eval(sg_context)
    others = [g for g in inspector.GetAllGeometryIds(Role.kProximity)
              if g not in robot_geometry and not inspector.IsDeformableGeometry(g)]
    total = len({names[g] for g in others})
    culled = False
    if cull_distance is not None and others:
        centres, radii = robot_balls(plant=plant, plant_context=plant_context, tree=tree,
                                     robot_joints=robot_joints, robot_bodies=robot_bodies)
        lo, hi = geometry_boxes(inspector=inspector, query=query0, geometry_ids=others)
        keep = near_robot(lo=lo, hi=hi, centres=centres, radii=radii, cull_distance=float(cull_distance))
        culled = not keep.all()
        others = [g for g, k in zip(others, keep) if k]
    scene = _copy(plant=plant, inspector=inspector, plant_context=plant_context, query0=query0, tree=tree,
                  robot_bodies=robot_bodies, robot_joints=robot_joints, others=others, names=names)
    return dataclasses.replace(scene, considered=(len({names[g] for g in others}), total), culled=culled)


def _copy(*, plant, inspector, plant_context, query0, tree, robot_bodies, robot_joints, others, names):
    """The ReducedScene: the robot's bodies and joints copied, every other
    proximity geometry anchored at its pose in ``query0``, the collision
    filter of every pair with a robot geometry copied from ``inspector``."""
    builder = DiagramBuilder()
    plant2, sg2 = AddMultibodyPlantSceneGraph(builder, 0.0)
    instance = plant2.AddModelInstance("robot")
    robot_joint_index = {j.index(): k for k, j in enumerate(robot_joints)}

    # Robot bodies, parents first.
    order, stack = [], [plant.world_body().index()]
    while stack:
        b = stack.pop()
        if b in robot_bodies:
            order.append(b)
        stack.extend(j.child_body().index() for j in tree.children.get(b, []))
    new_body = {}
    for k, b in enumerate(order):
        new_body[b] = plant2.AddRigidBody(f"body{k}", instance, SpatialInertia.SolidSphereWithMass(1.0, 0.01))
    new_joints = [None] * len(robot_joints)
    for b in order:
        joint = tree.inboard.get(b)
        child = new_body[b]
        parent_index = joint.parent_body().index() if joint is not None else None
        if joint is not None and joint.index() in robot_joint_index:
            parent = new_body.get(parent_index)
            if parent is None:  # parent is fixed: weld a stand-in at its pose
                parent = plant2.AddRigidBody(f"fixed{b}", instance, SpatialInertia.SolidSphereWithMass(1.0, 0.01))
                plant2.WeldFrames(plant2.world_frame(), parent.body_frame(),
                                  plant.EvalBodyPoseInWorld(plant_context, joint.parent_body()))
            X_PF, X_CM = joint_frames(joint)
            F = plant2.AddFrame(FixedOffsetFrame(f"F{b}", parent.body_frame(), X_PF))
            M = plant2.AddFrame(FixedOffsetFrame(f"M{b}", child.body_frame(), X_CM))
            if joint.type_name() == "revolute":
                new = plant2.AddJoint(RevoluteJoint(f"joint{b}", F, M, joint.revolute_axis()))
            else:
                new = plant2.AddJoint(PrismaticJoint(f"joint{b}", F, M, joint.translation_axis()))
            new_joints[robot_joint_index[joint.index()]] = new
        else:  # fixed relative to its parent in the default configuration
            X_WB = plant.EvalBodyPoseInWorld(plant_context, plant.get_body(b))
            if parent_index in new_body:
                X_WP = plant.EvalBodyPoseInWorld(plant_context, plant.get_body(parent_index))
                plant2.AddJoint(WeldJoint(f"weld{b}", new_body[parent_index].body_frame(), child.body_frame(),
                                          X_WP.inverse() @ X_WB))
            else:
                plant2.WeldFrames(plant2.world_frame(), child.body_frame(), X_WB)

    old_of_new = {}
    new_robot = {}  # new robot GeometryId -> the user's body index it is on
    for b in order:
        for gid in plant.GetCollisionGeometriesForBody(plant.get_body(b)):
            new = plant2.RegisterCollisionGeometry(
                new_body[b], inspector.GetPoseInFrame(gid), inspector.GetShape(gid), f"g{gid.get_value()}",
                inspector.GetProximityProperties(gid))
            old_of_new[new] = gid
            new_robot[new] = b
    for gid in others:
        new = plant2.RegisterCollisionGeometry(
            plant2.world_body(), query0.GetPoseInWorld(gid), inspector.GetShape(gid), f"g{gid.get_value()}",
            inspector.GetProximityProperties(gid))
        old_of_new[new] = gid
    plant2.Finalize()

    # Copy the filter state of every pair that involves the robot.
    new_of_old = {old: new for new, old in old_of_new.items()}
    robot_old = [old_of_new[g] for g in sorted(new_robot, key=lambda g: g.get_value())]
    manager = sg2.collision_filter_manager()
    for i, ga in enumerate(robot_old):
        excluded, allowed = [], []
        for gb in robot_old[i + 1:] + others:
            if inspector.GetFrameId(ga) == inspector.GetFrameId(gb):
                continue  # same frame: never checked by SceneGraph
            (excluded if inspector.CollisionFiltered(ga, gb) else allowed).append(new_of_old[gb])
        mine = GeometrySet(new_of_old[ga])
        declaration = CollisionFilterDeclaration()
        if allowed:
            declaration.AllowBetween(mine, GeometrySet(allowed))
        if excluded:
            declaration.ExcludeBetween(mine, GeometrySet(excluded))
        manager.Apply(declaration)

    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    plant_context2 = plant2.GetMyMutableContextFromRoot(root)
    sg_context2 = sg2.GetMyContextFromRoot(root)
    q_index = np.array([j.position_start() for j in new_joints], dtype=int)
    new_names = {new: names[old] for new, old in old_of_new.items()}
    return ReducedScene(diagram=diagram, root_context=root, plant=plant2, plant_context=plant_context2,
                        sg_context=sg_context2, query_port=sg2.get_query_output_port(), q_index=q_index,
                        robot_geometry=new_robot, names=new_names, joints=new_joints, user_ids=old_of_new)
