"""CertifiedChecker: the certified clearance of one robot in one scene.

The argument (conservative advancement) is in the package's docstring
(:mod:`crobots_drake.collision`): the sweep of :meth:`CertifiedChecker.check_trajectory`
measures the clearance d(t) on the private scene
(:mod:`~crobots_drake.collision.reduced_scene`), and advances to the largest
t' whose displacement bound (the reach, :mod:`~crobots_drake.collision.reach`,
times the joint travel allowed by the speed bounds,
:mod:`~crobots_drake.collision.bounds`) is d(t) - tol; each label's minimum is
then read out by the certified search (:mod:`~crobots_drake.collision.search`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.trajectories import PiecewisePolynomial

from crobots_drake.collision import culling
from crobots_drake.collision.bounds import trajectory_speed_bounds
from crobots_drake.collision.reach import (
    KinematicTree,
    PairRates,
    body_rates,
    compute_joint_reach,
    robot_joints,
    symmetric_about_fixed_axes,
)
from crobots_drake.collision.reduced_scene import build_reduced_scene
from crobots_drake.collision.results import Clearance, ClearanceEvent, TrajectoryCheck
from crobots_drake.collision.search import MinimumSearch
from crobots_drake.errors import ConfigError, ProgramError, WorkcellError

__all__ = ["CertifiedChecker"]


def _find_subsystem(diagram, cls):
    found = [s for s in diagram.GetSystems() if isinstance(s, cls)]
    if len(found) != 1:
        raise ConfigError(
            f"the diagram '{diagram.get_name()}' holds {len(found)} {cls.__name__} systems; "
            "pass plant= and scene_graph= explicitly"
        )
    return found[0]


class CertifiedChecker:
    """Certified clearance checker of one robot in one scene.

    Built once per scene; it owns a private scratch Context of the diagram
    (like Drake's CollisionChecker), so one instance must not be used from two
    threads at once. Positions of model instances other than the robot keep
    their default values.

    Parameters
    ----------
    robot_model_instance : ModelInstanceIndex
        The robot (revolute/prismatic joints). Its geometry, and the geometry
        of any body outboard of its joints (a tool welded to the flange), is
        "robot"; everything else is the work cell.
    diagram : Diagram, optional
        A diagram holding a MultibodyPlant connected to a SceneGraph. The plant
        and scene graph are found in it unless given.
    plant, scene_graph : optional
        Without ``diagram``, both are required: the plant's geometry poses are
        then fed to a standalone SceneGraph context (slower).
    clearance_tolerance : float
        Clearance (m) below which the motion counts as a collision; >= 0.
    self_collision : bool
        Check robot-vs-robot pairs (those not filtered in SceneGraph).
    ignored_body_pairs : iterable of (str, str)
        Extra body-name pairs to ignore, on top of the collision filters
        declared in SceneGraph (prefer declaring filters in SceneGraph).
    influence_distance : float
        ``max_distance`` (m) of the trajectory queries; pairs farther apart are
        culled by the broad phase and the advancement uses this value as the
        clearance lower bound. Must exceed the tolerance.
    resolution : float
        A clearance in [tol, tol + resolution) is reported as a contact (m);
        > 0, guarantees termination.
    min_clearance_accuracy : float
        Accuracy (m) of the certified minimum-clearance search (> 0): the
        minimum reported for a label is at most this much above the true
        minimum over the label.
    penetration_accuracy : float
        For a penetration (a negative minimum) the accuracy is the larger of
        ``min_clearance_accuracy`` and this fraction of the depth, in [0, 1).
    readout_queries : int
        Most signed-distance queries (>= 2) the certified search may spend on
        one label without contact; when it runs out, the label's
        ``lower_bound`` says how far the true minimum may lie below the
        reported one.
    penetration_queries : int
        The same for the deepest-penetration search of a label with a
        contact (>= 2). Fewer by default: a query in deep penetration runs
        the penetration algorithm (EPA) on every overlapping pair of convex
        pieces and can cost far more than a clearance query.
    """

    def __init__(
        self,
        *,
        robot_model_instance,
        diagram=None,
        plant=None,
        scene_graph=None,
        clearance_tolerance=1e-3,
        self_collision=True,
        ignored_body_pairs=(),
        influence_distance=0.1,
        resolution=1e-6,
        min_clearance_accuracy=5e-4,
        penetration_accuracy=0.1,
        readout_queries=1000,
        penetration_queries=50,
        cull_distance=None,
    ):
        if not (math.isfinite(clearance_tolerance) and clearance_tolerance >= 0):
            raise ConfigError(f"clearance_tolerance={clearance_tolerance!r} must be finite and >= 0 (m)")
        if not (resolution > 0 and math.isfinite(resolution)):
            raise ConfigError(f"resolution={resolution!r} must be finite and > 0 (m)")
        if not influence_distance > clearance_tolerance + resolution:
            raise ConfigError(
                f"influence_distance={influence_distance!r} must exceed "
                f"clearance_tolerance + resolution ({clearance_tolerance + resolution} m)"
            )
        if not (min_clearance_accuracy > 0 and math.isfinite(min_clearance_accuracy)):
            raise ConfigError(f"min_clearance_accuracy={min_clearance_accuracy!r} must be finite and > 0 (m)")
        if not 0.0 <= penetration_accuracy < 1.0:
            raise ConfigError(f"penetration_accuracy={penetration_accuracy!r} must be in [0, 1)")
        for key, value in (("readout_queries", readout_queries), ("penetration_queries", penetration_queries)):
            if int(value) != value or value < 2:
                raise ConfigError(f"{key}={value!r} must be an integer >= 2")
        if diagram is not None:
            plant = plant if plant is not None else _find_subsystem(diagram, MultibodyPlant)
            scene_graph = scene_graph if scene_graph is not None else _find_subsystem(diagram, SceneGraph)
        elif plant is None or scene_graph is None:
            raise ConfigError("CertifiedChecker needs diagram= or both plant= and scene_graph=")
        if not plant.is_finalized():
            raise ConfigError("CertifiedChecker: the MultibodyPlant must be finalized")
        if not isinstance(robot_model_instance, ModelInstanceIndex):
            raise ConfigError(f"robot_model_instance={robot_model_instance!r} is not a ModelInstanceIndex")
        self._tol = float(clearance_tolerance)
        self._resolution = float(resolution)
        self._influence = float(influence_distance)
        self._self_collision = bool(self_collision)
        self._accuracy = float(min_clearance_accuracy)
        self._penetration_accuracy = float(penetration_accuracy)
        self._readout_queries = int(readout_queries)
        self._penetration_queries = int(penetration_queries)
        if cull_distance is None:
            cull_distance = culling.DEFAULT_CULL_DISTANCE
        if not (cull_distance >= 0 and math.isfinite(cull_distance)):
            raise ConfigError(f"cull_distance={cull_distance!r} must be finite and >= 0 (m)")
        self._cull_distance = max(float(cull_distance), self._influence)

        self._reach = compute_joint_reach(
            plant=plant, scene_graph=scene_graph, model_instance=robot_model_instance
        )
        self._dof = self._reach.size
        joints = robot_joints(plant, robot_model_instance)
        self._joint_names = tuple(j.name() for j in joints)

        # The private scene the queries run on (its contexts are this
        # checker's scratch).
        tree = KinematicTree(plant, scene_graph.model_inspector())

        def build(cull):
            return build_reduced_scene(plant=plant, scene_graph=scene_graph, diagram=diagram,
                                       robot_model_instance=robot_model_instance, tree=tree,
                                       robot_joints=joints, cull_distance=cull)

        scene = self._scene = build(self._cull_distance if culling.CULLING else None)
        # The whole scene, for a query the culled one cannot answer (built
        # on first need, :meth:`_whole`).
        self._build_whole = (lambda: build(None)) if scene.culled else None
        self._whole = None
        self.num_whole_queries = 0
        self._ignored = set()
        for a, b in ignored_body_pairs:
            self._ignored.add((a, b))
            self._ignored.add((b, a))
        self._robot_geometry = scene.robot_geometry
        self._names = dict(scene.names)  # grows with the whole scene's own geometry
        self._q_full = np.zeros(scene.plant.num_positions())
        self.num_queries = 0
        # Keyed by GeometryId.get_value(): hashing pybind ids is slow in the
        # search's inner loop.
        self._gid = {g.get_value(): g for g in self._names}
        # Per-pair Lipschitz rates of the certified minimum search.
        rates = body_rates(tree=tree, joints=joints,
                           body_of_geometry={g.get_value(): b for g, b in scene.robot_geometry.items()})
        symmetric = symmetric_about_fixed_axes(
            plant=scene.plant, context=scene.plant_context, query=scene.query_port.Eval(scene.sg_context),
            joints=scene.joints, moving=rates)
        self._pair_rates = PairRates(body_rates=rates, symmetric=symmetric, reach=self._reach)
        self._search = MinimumSearch(reach=self._reach, pair_rates=self._pair_rates, accuracy=self.accuracy,
                                     influence=self._influence)

    # ------------------------------------------------------------------ #
    @property
    def reach(self):
        """Per-joint reach bound r_i, shape (dof,) (m/rad or m/m); a copy."""
        return self._reach.copy()

    @property
    def joint_names(self):
        """Robot joint names in position order, tuple of length dof."""
        return self._joint_names

    @property
    def clearance_tolerance(self):
        """Clearance tolerance (m)."""
        return self._tol

    @property
    def cull_distance(self):
        """Distance (m) within which cell geometry is kept in the checker's scene
        (:mod:`~crobots_drake.collision.culling`)."""
        return self._cull_distance

    @property
    def obstacles_considered(self):
        """(cell obstacles in the checker's scene, cell obstacles), a pair of int:
        the others can never come within :attr:`cull_distance` of the robot."""
        return self._scene.considered

    @property
    def obstacle_names_considered(self):
        """The names of the cell obstacles in the checker's scene, a frozenset of str."""
        scene = self._scene
        return frozenset(n for g, n in scene.names.items() if g not in scene.robot_geometry)

    @property
    def influence_distance(self):
        """``max_distance`` (m) of the sweep's queries."""
        return self._influence

    def accuracy(self, distance):
        """Accuracy (m) the certified search reaches for a minimum ``distance`` (m).

        ``min_clearance_accuracy`` for a clearance, the larger of it and
        ``penetration_accuracy`` times the depth for a penetration.
        """
        if not math.isfinite(distance) or distance >= 0.0:
            return self._accuracy
        return max(self._accuracy, self._penetration_accuracy * -distance)

    def _validate_q(self, q):
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.size != self._dof or not np.all(np.isfinite(q)):
            raise ProgramError(f"configuration {q!r} must be {self._dof} finite joint values (rad or m)")
        return q

    def _query(self, q, max_distance, pairs_out=None):
        """Minimum over checked pairs: (distance (m), robot GeometryId, other GeometryId).

        With ``pairs_out`` (a dict), also stores the distance of every checked
        pair reported, keyed ``(robot GeometryId, other GeometryId)`` by their
        ``get_value()`` (a robot-robot pair: the smaller value first, so one
        pair always has one key).
        """
        self.num_queries += 1
        if self._build_whole is not None and max_distance > self._cull_distance:
            # The culled scene lacks pairs farther than the cull distance.
            if pairs_out is None:
                found = self._query_pairs(self._pairs(self._scene, q, max_distance), None, None)
                if found[0] <= self._cull_distance:
                    return found  # every pair left out is farther
            self.num_whole_queries += 1
            whole, ids = self._whole_scene()
            return self._query_pairs(self._pairs(whole, q, max_distance), pairs_out, ids)
        return self._query_pairs(self._pairs(self._scene, q, max_distance), pairs_out, None)

    def _pairs(self, scene, q, max_distance):
        """Drake's signed distance pairs of configuration q in ``scene`` within ``max_distance`` (m)."""
        self._q_full[scene.q_index] = q
        scene.plant.SetPositions(scene.plant_context, self._q_full)
        query = scene.query_port.Eval(scene.sg_context)
        try:
            return query.ComputeSignedDistancePairwiseClosestPoints(max_distance)
        except RuntimeError as exc:  # unsupported shape pair, from Drake
            raise WorkcellError(f"signed distance query failed: {exc}") from None

    def _whole_scene(self):
        """(the whole ReducedScene, {its GeometryId: the culled scene's one}), built
        once (:func:`~crobots_drake.collision.culling.whole_scene_ids`)."""
        if self._whole is None:
            whole = self._build_whole()
            ids, names, symmetric = culling.whole_scene_ids(culled=self._scene, whole=whole)
            self._names.update(names)
            self._gid.update({g.get_value(): g for g in names})
            self._pair_rates.symmetric.update(symmetric)
            self._whole = (whole, ids)
        return self._whole

    def _query_pairs(self, pairs, pairs_out, ids):
        """The minimum of :meth:`_query` over Drake's ``pairs``; ``ids`` translates
        the whole scene's GeometryIds (None: the culled scene's own)."""
        robot = self._robot_geometry
        best, best_a, best_b = math.inf, None, None
        for pair in pairs:
            d = pair.distance
            if d >= best and pairs_out is None:
                continue
            a, b = pair.id_A, pair.id_B
            if ids is not None:
                a, b = ids.get(a, a), ids.get(b, b)
            a_in, b_in = a in robot, b in robot
            if not (a_in or b_in):
                continue
            if a_in and b_in and not self._self_collision:
                continue
            if not a_in:
                a, b = b, a
            if self._ignored and (self._names[a], self._names[b]) in self._ignored:
                continue
            if pairs_out is not None:
                key = (a.get_value(), b.get_value())
                if a_in and b_in and key[1] < key[0]:  # one key per robot-robot pair
                    key = (key[1], key[0])
                pairs_out[key] = d
                if d >= best:
                    continue
            best, best_a, best_b = d, a, b
        return best, best_a, best_b

    def clearance(self, q, *, max_distance=math.inf):
        """Minimum signed distance of configuration ``q``.

        Parameters
        ----------
        q : array_like, shape (dof,)
            Robot joint positions (rad or m).
        max_distance : float
            Pairs farther than this (m) are not computed (broad-phase culling).

        Returns
        -------
        Clearance
            ``(distance_m, body_a_name, body_b_name)``; negative distance is
            penetration depth; ``(inf, None, None)`` if nothing is within
            ``max_distance``. Robot-vs-world and (if enabled) robot-vs-robot
            pairs, minus those filtered in SceneGraph.
        """
        d, a, b = self._query(self._validate_q(q), float(max_distance))
        if a is None:
            return Clearance(math.inf, None, None)
        return Clearance(float(d), self._names[a], self._names[b])

    # ------------------------------------------------------------------ #
    def check_path(self, *, times, qs, labels=None, stop_at_first_contact=False, refine_minimum=True):
        """Certify a piecewise-linear joint path (exact, no velocity bound needed).

        Parameters
        ----------
        times : array_like, shape (N,)
            Strictly increasing knot times (s), N >= 2.
        qs : array_like, shape (N, dof)
            Joint positions at the knots (rad or m), one row per knot (toppra
            layout). The motion between knots is the linear interpolation.
        labels : sequence of str, length N - 1, optional
            Instruction label of each piece (knot k to k + 1).
        stop_at_first_contact, refine_minimum : bool
            See :meth:`check_trajectory`.

        Returns
        -------
        TrajectoryCheck
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        qs = np.asarray(qs, dtype=float)
        if times.size < 2 or not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
            raise ProgramError("check_path: times must be >= 2 finite, strictly increasing values (s)")
        if qs.ndim != 2 or qs.shape != (times.size, self._dof) or not np.all(np.isfinite(qs)):
            raise ProgramError(
                f"check_path: qs has shape {qs.shape}, expected (N, dof) = ({times.size}, {self._dof}), finite"
            )
        segments = None
        if labels is not None:
            labels = list(labels)
            if len(labels) != times.size - 1:
                raise ProgramError(
                    f"check_path: {len(labels)} labels for {times.size - 1} pieces (need N - 1)"
                )
            segments = [(times[k], lab) for k, lab in enumerate(labels) if k == 0 or lab != labels[k - 1]]
        traj = PiecewisePolynomial.FirstOrderHold(times, qs.T)
        return self.check_trajectory(
            trajectory=traj,
            segments=segments,
            stop_at_first_contact=stop_at_first_contact,
            refine_minimum=refine_minimum,
        )

    def check_trajectory(
        self,
        *,
        trajectory=None,
        q_of_t=None,
        qd_max=None,
        qd_knots=None,
        t0=None,
        t1=None,
        segments=None,
        stop_at_first_contact=False,
        refine_minimum=True,
    ):
        """Certify a joint trajectory by conservative advancement.

        Give either ``trajectory`` (a Drake PiecewisePolynomial with dof rows,
        i.e. values are (dof, 1) columns; its per-segment maximum joint speed is
        computed exactly from the polynomial coefficients), or ``q_of_t`` (a
        callable t (s) -> q (dof,)) together with ``qd_max``.

        Parameters
        ----------
        trajectory : PiecewisePolynomial, optional
            q(t), rows = robot joints in position order.
        q_of_t : callable, optional
            q(t) -> array (dof,) (rad or m); requires ``qd_max``.
        qd_max : array_like, shape (dof,) or (K, dof), optional
            Bounds on |qd_i(t)| over [t0, t1] (rad/s or m/s), or, with
            ``qd_knots``, one row per span [qd_knots[k], qd_knots[k+1]]. The
            certificate is only as good as this bound. With ``trajectory``,
            overrides the exact per-segment bounds.
        qd_knots : array_like, shape (K+1,), optional
            Strictly increasing span boundaries (s) of a (K, dof) ``qd_max``;
            they must cover [t0, t1].
        t0, t1 : float, optional
            Interval to check (s); default the trajectory's time span
            (required with ``q_of_t``).
        segments : sequence of (float, str), optional
            (start time (s), label) pairs, increasing start times; a label
            holds from its start to the next start (or t1). Times before the
            first start belong to the first label.
        stop_at_first_contact : bool
            Stop at the first contact. Otherwise, after a contact the sweep
            jumps to the start of the next label, so each label reports its
            first contact and the sweep terminates.
        refine_minimum : bool
            Find each label's minimum clearance with a certified search (see
            Notes), then polish it by a bounded 1-D minimisation (Brent)
            around the best point. The collision certificate does not depend
            on it; the accuracy of the reported minima does. Ignored (raw
            sweep minima, no lower bounds) with ``stop_at_first_contact``.

        Returns
        -------
        TrajectoryCheck

        Notes
        -----
        The certified minimum search (:mod:`crobots_drake.collision.search`
        states its argument): the clearance is 1-Lipschitz in the robot's
        displacement bound, so between two measured instants it is bounded
        below; a branch and bound over the sweep's own samples splits the
        interval with the smallest bound until that bound is within
        :meth:`accuracy` of the smallest measured value U, so the true minimum
        lies in [U - accuracy, U]. A label without contact is searched over
        its whole span (so a minimum farther than the influence distance is
        found too); a label with a contact from its first contact to its end,
        for the deepest penetration. At most ``readout_queries`` per label
        (``penetration_queries`` for a label with a contact); when they run
        out, the label's ``lower_bound`` is what was certified.
        """
        eval_q, knots, speed = trajectory_speed_bounds(trajectory=trajectory, q_of_t=q_of_t, qd_max=qd_max,
                                                       qd_knots=qd_knots, dof=self._dof)
        if t0 is None:
            t0 = knots[0] if trajectory is not None else None
        if t1 is None:
            t1 = knots[-1] if trajectory is not None else None
        if t0 is None or t1 is None:
            raise ProgramError("check_trajectory: t0 and t1 (s) are required with q_of_t")
        t0, t1 = float(t0), float(t1)
        if not (math.isfinite(t0) and math.isfinite(t1) and t1 >= t0):
            raise ProgramError(f"check_trajectory: need finite t0 <= t1, got t0={t0}, t1={t1} (s)")
        if trajectory is not None and (t0 < knots[0] - 1e-12 or t1 > knots[-1] + 1e-12):
            raise ProgramError(
                f"check_trajectory: [{t0}, {t1}] s is outside the trajectory's span "
                f"[{knots[0]}, {knots[-1]}] s"
            )
        if qd_knots is not None:
            if t0 < knots[0] - 1e-12 or t1 > knots[-1] + 1e-12:
                raise ProgramError(
                    f"check_trajectory: [{t0}, {t1}] s is outside qd_knots [{knots[0]}, {knots[-1]}] s")
            # Rounding only (<= 1e-12 s): the end spans' bounds cover it.
            knots = knots.copy()
            knots[0], knots[-1] = min(knots[0], t0), max(knots[-1], t1)
        starts, names = self._segments(segments, t0, t1)
        lipschitz = speed @ self._reach  # (K,) m/s: bound on any point's speed per knot span

        q_start = self.num_queries
        tol, res, infl = self._tol, self._resolution, self._influence
        readout = refine_minimum and not stop_at_first_contact
        samples = []  # (t, d, ida, idb)
        contacts = {}  # label index -> ClearanceEvent
        boundaries = list(starts[1:]) + [t1]  # sweep always lands on these
        t = t0
        seg = 0  # label index of t
        while True:
            while seg + 1 < len(starts) and t >= starts[seg + 1]:
                seg += 1
            reported = {} if readout else None
            d, ga, gb = self._query(self._validate_eval(eval_q(t), t), infl, reported)
            samples.append((t, d, ga, gb, reported))
            if d < tol + res:
                hit = [seg]
                if seg > 0 and t == starts[seg]:
                    hit.insert(0, seg - 1)  # also the motion that led here
                for s in hit:
                    if s not in contacts:
                        contacts[s] = self._event(t, d, ga, gb, names[s])
                if stop_at_first_contact or seg + 1 >= len(starts):
                    break
                t = starts[seg + 1]
                continue
            if t >= t1:
                break
            budget = (min(d, infl) - tol) * (1.0 - 1e-12)
            t_next = self._advance(t, budget, boundaries[seg], knots, lipschitz)
            if not t_next > t:
                raise ProgramError(
                    f"check_trajectory: at t={t} s the joint speed bound is too large to advance"
                )
            t = t_next

        # Per-label minima.
        per_label = {}
        if readout:
            ends = list(starts[1:]) + [t1]
            for s in range(len(starts)):
                # Before a contact the sweep certified d >= tol; from it on,
                # search for the deepest point.
                ta = contacts[s].time if s in contacts else starts[s]
                seeds = [(ts, reported, infl) for ts, _, _, _, reported in samples if ta <= ts <= ends[s]]
                budget = self._penetration_queries if s in contacts else self._readout_queries
                event = self._certified_minimum(eval_q=eval_q, knots=knots, speed=speed, ta=ta,
                                                tb=ends[s], seeds=seeds, label=names[s], budget=budget)
                if s in contacts:
                    event = dataclasses.replace(event, lower_bound=min(event.lower_bound, tol))
                per_label[names[s]] = event
        else:
            best_index = {}
            for k, (ts, d, ga, gb, _) in enumerate(samples):
                labs = [self._label_index(starts, ts)]
                if labs[0] > 0 and ts == starts[labs[0]]:
                    labs.insert(0, labs[0] - 1)
                for s in labs:
                    if s not in best_index or d < samples[best_index[s]][1]:
                        best_index[s] = k
            for s, k in best_index.items():
                ts, d, ga, gb, _ = samples[k]
                per_label[names[s]] = self._event(ts, d, ga, gb, names[s])
        ordered = sorted(contacts.values(), key=lambda e: e.time)
        overall = min(per_label.values(), key=lambda e: e.distance)
        bounds = [e.lower_bound for e in per_label.values()]
        if any(b is None for b in bounds):
            # Without the search only the sweep's certificate stands: d >= tol
            # up to the first contact, nothing after it.
            lower_bound = tol if not contacts else -math.inf
        else:
            lower_bound = min(bounds)
        return TrajectoryCheck(
            ok=not contacts and overall.distance >= tol,
            tolerance=tol,
            min_clearance=overall,
            first_contact=ordered[0] if ordered else None,
            contacts=tuple(ordered),
            per_label=per_label,
            num_queries=self.num_queries - q_start,
            t0=t0,
            t1=t1,
            lower_bound=lower_bound,
        )

    # ------------------------------------------------------------------ #
    def _validate_eval(self, q, t):
        q = np.asarray(q, dtype=float).reshape(-1)
        # One reduction: the sum is finite iff every entry is (inf - inf = nan).
        if q.size != self._dof or not math.isfinite(q.sum()):
            raise ProgramError(f"q(t={t} s) = {q!r} is not {self._dof} finite joint values")
        return q

    def _event(self, t, d, ga, gb, label):
        if ga is None:
            return ClearanceEvent(float(t), math.inf, None, None, label)
        return ClearanceEvent(float(t), float(d), self._names[ga], self._names[gb], label)

    @staticmethod
    def _label_index(starts, t):
        return max(0, int(np.searchsorted(starts, t, side="right")) - 1)

    @staticmethod
    def _segments(segments, t0, t1):
        if segments is None:
            return [t0], [None]
        segments = list(segments)
        if not segments:
            raise ProgramError("check_trajectory: segments is empty")
        starts = [float(s) for s, _ in segments]
        names = [lab for _, lab in segments]
        if any(b <= a for a, b in zip(starts, starts[1:])) or not all(map(math.isfinite, starts)):
            raise ProgramError(f"check_trajectory: segment start times {starts} must increase (s)")
        # Keep labels that overlap [t0, t1]; the first one starts at t0.
        n = len(starts)
        ends = starts[1:] + [math.inf]
        # Labels whose interval [start, next start) overlaps [t0, t1).
        keep = [k for k in range(n) if starts[k] < t1 and ends[k] > t0]
        if not keep:  # t0 == t1, or every label starts after t1
            keep = [max(0, int(np.searchsorted(starts, t0, side="right")) - 1)]
        starts = [starts[k] for k in keep]
        starts[0] = t0  # times before the first start belong to the first label
        names = [names[k] for k in keep]
        return starts, names

    @staticmethod
    def _advance(t, budget, t_cap, knots, lipschitz):
        """Largest t' <= t_cap with sum over spans of lipschitz * dt <= budget (m)."""
        k = max(0, min(int(np.searchsorted(knots, t, side="right")) - 1, lipschitz.size - 1))
        while True:
            span_end = min(knots[k + 1], t_cap)
            need = lipschitz[k] * (span_end - t)
            if need <= budget:
                budget -= need
                t = span_end
                if t >= t_cap or k + 1 >= lipschitz.size:
                    return t_cap if t >= t_cap else t
                k += 1
            else:
                return t + budget / lipschitz[k]

    def _certified_minimum(self, *, eval_q, knots, speed, ta, tb, seeds, label, budget):
        """The ClearanceEvent of the certified minimum over [ta, tb] (s), with
        its ``lower_bound``; see :class:`~crobots_drake.collision.search.MinimumSearch`."""

        def query(t, max_distance, pairs_out=None):
            return self._query(self._validate_eval(eval_q(t), t), max_distance, pairs_out)

        found = self._search.run(query=query, knots=knots, speed=speed, ta=ta, tb=tb, seeds=seeds, budget=budget)
        if found.geometry_a is None:  # nothing within any max_distance: nothing to hit
            return ClearanceEvent(found.time, math.inf, None, None, label, found.lower_bound)
        event = self._event(found.time, found.distance, self._gid[found.geometry_a], self._gid[found.geometry_b],
                            label)
        return dataclasses.replace(event, lower_bound=found.lower_bound)
