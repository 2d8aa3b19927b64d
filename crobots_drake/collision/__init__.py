"""Certified collision checking of joint trajectories (conservative advancement).

A robot program becomes a joint trajectory q(t). Sampling q(t) at a fixed rate
(1 kHz, say) can step over a thin obstacle: a link that moves 10 mm per sample
crosses a 1 mm sheet without any sample touching it. This package proves, for
every instant of [t0, t1], that the robot keeps at least ``clearance_tolerance``
(m) from the work cell and from itself, or reports where it cannot.

The argument (conservative advancement)
---------------------------------------
Let r_i be the *reach* of joint i (:func:`~crobots_drake.collision.reach.compute_joint_reach`): for a
revolute joint, an upper bound on the distance of any collision-geometry point
outboard of joint i from the joint's axis (m); for a prismatic joint r_i = 1
(m/m). Every fixed transform of the tree enters it: joint frames (chains of
FixedOffsetFrames), and a weld's own offset X_FM (what model directives'
``add_weld`` with ``X_PC`` creates), so a tool welded on with an offset is
bounded where it really is. When q moves along any path, the velocity of a
robot point P is v_P = sum_i qd_i * J_i, with |J_i| <= r_i (rotation about axis i moves P at
|qd_i| times its distance from the axis; a slide moves it at |qd_i|). So over
[t, t'] every point moves at most

    delta(t, t') = sum_i r_i * integral_t^t' |qd_i| dt  <=  sum_i r_i * V_i * (t' - t)

where V_i bounds |qd_i| on [t, t']. The same bound holds for the *relative*
motion of two robot links: seen from the frame of their nearest common
ancestor only the joints between them move them, each at most once. So the
signed distance d(t) of every checked pair (robot-world and robot-robot) is
1-Lipschitz in point displacement and

    d(t'') >= d(t) - delta(t, t'')   for all t'' in [t, t'].

The checker measures d(t), and if d(t) >= tol + resolution it advances to the
largest t' with delta(t, t') = d(t) - tol, which certifies d >= tol on the whole
of [t, t']. When d(t) < tol + resolution it reports a contact (``resolution``,
1 um by default, makes the sweep terminate when the clearance approaches the
tolerance; a clearance within ``resolution`` above the tolerance is reported,
never missed). The number of queries is finite: every step is at least
resolution / max_t(sum_i r_i V_i) long.

Velocity bounds V_i come from the trajectory itself: for a Drake
``PiecewisePolynomial`` the exact maximum of |qd_i| on every polynomial segment
(from its coefficients); for a piecewise-linear path (:meth:`CertifiedChecker.check_path`) the
exact |dq_i| / dt of each piece; for an arbitrary callable q(t) the caller
supplies per-joint bounds ``qd_max`` (the certificate holds if
|qd_i(t)| <= qd_max_i on [t0, t1]), one for the whole interval or one per span
of ``qd_knots`` (:mod:`crobots_drake.collision.bounds`).

The read-outs: certified minimum and deepest penetration
---------------------------------------------------------
The same Lipschitz argument bounds the clearance between two measured
instants, so each label's minimum clearance is found by a branch and bound
(Piyavskii-Shubert) over the sweep's own samples, not by sampling: it stops
when the lower bound of every unexplored interval is within 0.5 mm
(``min_clearance_accuracy``) of the smallest clearance measured, so the true
minimum lies in [reported - 0.5 mm, reported], also when nothing came within
the influence distance. After a contact it searches the rest of the label for
the deepest penetration, to within max(0.5 mm, 10 % of the depth). The
bound per pair uses that pair's own rate: only the joints between its two
bodies, each with the reach of those bodies' geometry, and none for a joint
whose fixed axis is a symmetry axis of a round fixed shape (a robot's round
base under its base joint): a clearance that stays flat for a long move (a
link over its own base while the base turns) is then certified in a few
queries. The work is capped (``readout_queries``, ``penetration_queries``
per label); where the cap is reached the certified lower bound is reported
with the minimum. See :mod:`crobots_drake.collision.search` and
:meth:`CertifiedChecker.check_trajectory`.

All of it is relative to Drake's signed distance: exact for boxes, spheres
and convex polytopes (mesh pieces); for curved pairs Drake's GJK is accurate
to ~0.1-0.4 mm (cylinders, capsules) and much worse for ellipsoids (moving two
ellipsoid-bearing shapes rigidly changes their reported distance by
centimetres), which no certificate built on it can beat.

Which Drake query
-----------------
:class:`CertifiedChecker` calls
``QueryObject.ComputeSignedDistancePairwiseClosestPoints(max_distance)``. It
works on any Diagram holding a MultibodyPlant and a SceneGraph
(SceneGraphCollisionChecker needs a ``RobotDiagram``), it returns the bodies
of the closest pair without the distance Jacobians CalcRobotClearance also
computes, and with ``max_distance`` set to the influence distance the broad
phase culls far obstacles. A pair farther than the influence distance is not
reported; the advancement then uses the influence distance as the lower bound
of the clearance, which is still certified.

The query runs on a private copy of the scene (:mod:`~crobots_drake.collision.reduced_scene`):
the robot's bodies, joints and collision geometry, plus every other proximity
geometry *anchored* at its default world pose, with the collision filters of
every robot pair copied from the user's SceneGraph (MultibodyPlant filters
adjacent bodies and bodies welded together, e.g. the robot base and the table
it is bolted to; a filtered pair is never reported). In the user's plant each
obstacle is a body welded to the world, so a query there re-computes the
kinematics of every obstacle and re-fits its (dynamic) geometry in the broad
phase; the copy only moves the robot (measured: ~35-55 us instead of ~80-230 us
per query with 100 boxes, and the cost barely grows with the cell). Model
instances other than the robot are frozen at their default positions.

Big cells (:mod:`~crobots_drake.collision.culling`): the private scene holds
only the cell geometry whose world bounding box comes within the *cull
distance* (default 0.5 m, at least the influence distance) of a ball that
holds the robot in every configuration (the base joint's origin, radius its
reach from :mod:`~crobots_drake.collision.reach`), computed once; by the
triangle inequality the rest is always farther than that distance, so no
query with ``max_distance`` up to it can see it. A farther query that the
culled scene cannot settle goes to the whole scene, built on first need: the
results are identical with and without the culling.

The package, one concept per module
-----------------------------------
- :mod:`~crobots_drake.collision.reach`: the reach bound r_i, per-body reach
  and per-pair rates (``compute_joint_reach``, ``displacement_bound``);
- :mod:`~crobots_drake.collision.bounds`: joint speed bounds V_i of a
  trajectory and the joint travel they allow;
- :mod:`~crobots_drake.collision.reduced_scene`: the checker's private scene;
- :mod:`~crobots_drake.collision.culling`: the robot's reach balls and the
  obstacles that can come near them;
- :mod:`~crobots_drake.collision.checker`: :class:`CertifiedChecker`, the
  conservative advancement sweep;
- :mod:`~crobots_drake.collision.search`: the certified minimum search;
- :mod:`~crobots_drake.collision.results`: ``Clearance``, ``ClearanceEvent``,
  ``TrajectoryCheck``.
"""

from crobots_drake.collision.bounds import segment_speed_bounds
from crobots_drake.collision.checker import CertifiedChecker
from crobots_drake.collision.reach import compute_joint_reach, displacement_bound
from crobots_drake.collision.results import Clearance, ClearanceEvent, TrajectoryCheck

__all__ = [
    "Clearance",
    "ClearanceEvent",
    "TrajectoryCheck",
    "CertifiedChecker",
    "compute_joint_reach",
    "displacement_bound",
    "segment_speed_bounds",
]
