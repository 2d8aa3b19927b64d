"""Big cells: keep only the obstacles the robot can come near.

A cell of a thousand parts mostly holds parts the robot can never reach.
The checker's private scene (:mod:`~crobots_drake.collision.reduced_scene`)
then holds only the cell geometry that can come within the *cull distance*
D (m, at least the influence distance) of the robot in some configuration;
the rest is dropped from it once, when the checker is built.

The bound (computed once, configuration-free)
---------------------------------------------
:func:`robot_balls` returns balls whose union holds every robot collision
point P in every configuration (revolute joints at any angle, prismatic ones
within their limits):

* for each *root* joint j (a robot joint whose parent body no robot joint
  moves; the private scene welds that parent at its default pose too), the
  ball centred at the origin F_o of j's parent frame with radius
  travel_j + R_j, where R_j = ``KinematicTree.reach_from_origin(j)`` bounds
  |p_MP| for every geometry point P outboard of j in every configuration (M
  j's child frame) and travel_j bounds |p_FM| (0 for a revolute joint): by
  the triangle inequality |p_FP| <= |p_FM| + |p_MP|;
* for each robot body no robot joint moves (the base), a ball around its
  shapes' extreme points (:func:`~crobots_drake.collision.reach._shape_extreme_points`)
  at their default poses.

Every other proximity geometry G gets its world axis-aligned box
[lo, hi] from the same extreme points at its (fixed) world pose, which
contain the shape (plus the pad of round shapes). G is dropped iff, for
every ball (c, r), dist(c, [lo, hi]) - r > D.

Why a dropped geometry cannot matter (the triangle inequality): for any
robot point P (in some ball (c, r): |P - c| <= r) and any point Q of G (in
its box: |Q - c| >= dist(c, [lo, hi])),

    |P - Q| >= |Q - c| - |P - c| >= dist(c, [lo, hi]) - r > D,

so the robot and G are separated by more than D in every configuration:
their signed distance is > D, and Drake's
``ComputeSignedDistancePairwiseClosestPoints(max_distance)`` reports no pair
with a distance above ``max_distance``. Hence a query with max_distance <= D
returns exactly the same pairs on the culled scene as on the whole one; the
checker sends a query with a larger max_distance (rare: the search's first
query of a label where nothing came within the influence distance, the
unbounded clearance of a still pose) to the culled scene when it needs only
the minimum and that minimum is <= D (then every dropped pair, being > D,
cannot change it), and otherwise to the whole scene, built on first need.
The verdict, every clearance and every certified bound are therefore
identical with and without culling (``CULLING = False`` switches it off,
for the tests and the benchmark).
"""

from __future__ import annotations

import numpy as np

from crobots_drake.collision.reach import (
    _joint_travel,
    _shape_extreme_points,
    joint_frames,
    symmetric_about_fixed_axes,
)
from crobots_drake.errors import WorkcellError

__all__ = ["CULLING", "DEFAULT_CULL_DISTANCE", "geometry_boxes", "near_robot", "robot_balls", "whole_scene_ids"]

#: Module-level switch: False keeps the whole cell in the checker's scene
#: (every checker built while it is False).
CULLING = True

#: Default cull distance (m): obstacles that never come within it of the
#: robot are dropped (at least the influence distance is used).
DEFAULT_CULL_DISTANCE = 0.5

# Rounding slack (m) added to the cull distance: a box within 1 nm of the
# limit is kept.
_SLACK = 1e-9


def robot_balls(*, plant, plant_context, tree, robot_joints, robot_bodies):
    """Balls whose union holds every robot collision point in every configuration.

    Parameters
    ----------
    plant, plant_context
        The user's finalized plant and a context of it at the default
        configuration (fixed bodies at their default poses).
    tree : KinematicTree
        Of ``plant``.
    robot_joints : list of Joint
        The robot's moving joints.
    robot_bodies : set of BodyIndex
        Every robot body (the robot model instance and everything outboard
        of its joints).

    Returns
    -------
    (centres (m, 3) m, radii (m,) m)
    """
    moving = set()
    for joint in robot_joints:
        moving |= tree.subtree(joint.child_body().index())
    centres, radii = [], []
    for joint in robot_joints:
        parent = joint.parent_body()
        if parent.index() in moving:
            continue  # not a root: inside its root's ball
        X_PF, _ = joint_frames(joint)
        X_WF = plant.EvalBodyPoseInWorld(plant_context, parent) @ X_PF
        centres.append(X_WF.translation())
        radii.append(_joint_travel(joint) + tree.reach_from_origin(joint))
    for b in robot_bodies:
        if b in moving:
            continue
        X_WB = plant.EvalBodyPoseInWorld(plant_context, plant.get_body(b))
        for points, pad in tree.geometry[b]:
            p_W = points @ X_WB.rotation().matrix().T + X_WB.translation()
            c = 0.5 * (p_W.min(axis=0) + p_W.max(axis=0))
            centres.append(c)
            radii.append(float(np.max(np.linalg.norm(p_W - c, axis=1))) + pad)
    return np.array(centres, float).reshape(-1, 3), np.array(radii, float)


def geometry_boxes(*, inspector, query, geometry_ids):
    """World axis-aligned boxes of fixed geometries, for :func:`near_robot`.

    Returns (lo (n, 3) m, hi (n, 3) m); an unbounded shape (a half space)
    gets an infinite box (always kept).
    """
    lo = np.empty((len(geometry_ids), 3))
    hi = np.empty((len(geometry_ids), 3))
    for k, gid in enumerate(geometry_ids):
        try:
            points, pad = _shape_extreme_points(inspector.GetShape(gid), query.GetPoseInWorld(gid))
        except WorkcellError:  # no finite extent
            lo[k], hi[k] = -np.inf, np.inf
            continue
        lo[k] = points.min(axis=0) - pad
        hi[k] = points.max(axis=0) + pad
    return lo, hi


def near_robot(*, lo, hi, centres, radii, cull_distance):
    """Which boxes [lo, hi] come within ``cull_distance`` (m) of some ball, (n,) bool.

    Box k is kept iff min over balls (c, r) of dist(c, box) - r <= cull_distance
    (+ 1 nm of rounding slack); see the module docstring for why a box that
    is not kept can never come that close to the robot.
    """
    lo = np.asarray(lo, float)[:, None, :]
    hi = np.asarray(hi, float)[:, None, :]
    c = np.asarray(centres, float)[None, :, :]
    with np.errstate(invalid="ignore"):
        gap = np.maximum(np.maximum(lo - c, c - hi), 0.0)   # (n, m, 3), nan never: lo <= hi
    dist = np.linalg.norm(gap, axis=2) - np.asarray(radii, float)[None, :]
    if dist.shape[1] == 0:
        return np.ones(lo.shape[0], dtype=bool)
    return np.min(dist, axis=1) <= cull_distance + _SLACK


def whole_scene_ids(*, culled, whole):
    """How the whole scene's geometry maps onto a culled one (both ReducedScenes of one plant).

    Returns
    -------
    (ids, names, symmetric)
        ``ids`` {whole GeometryId: culled GeometryId} of every geometry both
        hold (the same user geometry), so per-pair keys stay the culled
        scene's; ``names`` {whole GeometryId: name} of the cell geometry only
        the whole scene holds (GeometryIds are unique across SceneGraphs, so
        these keep their own); ``symmetric`` the
        :func:`~crobots_drake.collision.reach.symmetric_about_fixed_axes`
        masks of those, by ``GeometryId.get_value()``.
    """
    culled_of_user = {u: g for g, u in culled.user_ids.items()}
    ids, names = {}, {}
    for g, u in whole.user_ids.items():
        mine = culled_of_user.get(u)
        if mine is not None:
            ids[g] = mine
        else:
            names[g] = whole.names[g]
    dropped = {g.get_value() for g in names}
    masks = symmetric_about_fixed_axes(
        plant=whole.plant, context=whole.plant_context, query=whole.query_port.Eval(whole.sg_context),
        joints=whole.joints, moving={g.get_value() for g in whole.robot_geometry})
    return ids, names, {k: v for k, v in masks.items() if k in dropped}
