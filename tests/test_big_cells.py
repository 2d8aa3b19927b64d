"""Big cells: the checker keeps only the obstacles the robot can come near.

References, independent of the culling code:
* the same check with the culling off (``culling.CULLING = False``, the
  whole cell in the checker's scene): verdict, minimum clearance, every
  label's minimum and certified lower bound identical to 1e-12;
* a hand bound of the test arm (tests/collision_scenes.ARM_URDF): every
  robot point stays within R = 0.2 + 0.5 + |(0.2, 0.015, 0.015)| m of the
  base joint's origin (0, 0, 0.1) (link1 to the shoulder, link2 to the
  elbow, link3's far corner), and a box is kept iff its world AABB comes
  within R + cull distance of that point: counted by hand from the boxes'
  sizes and positions;
* contacts known by construction: a 1.5 m tool tip driven into a box 2 m
  from the base, a 1 mm sheet 0.5 mm above the stretched arm's tip.
"""

import math

import numpy as np
import pytest
from pydrake.geometry import Box, Convex
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import SpatialInertia

from collision_scenes import ARM_URDF, build_scene, checker_of
from crobots_drake.collision import culling

P0 = np.array([0.0, 0.0, 0.1])   # base joint origin (m)
R_ARM = 0.2 + 0.5 + math.sqrt(0.2 ** 2 + 2 * 0.015 ** 2)   # hand reach bound (m)
INFLUENCE = 0.1
CULL = 0.1   # cull distance = influence: the tightest the checker allows

# A fixed motion of the arm: a base swing with shoulder and elbow moves,
# stretching up to the vertical and back (j2 = -pi/2 points link2 up).
TIMES = [0.0, 1.0, 2.0, 3.0, 4.0]
QS = [[-1.0, 0.0, 0.0], [0.0, -0.6, 0.4], [0.6, -math.pi / 2, 0.0], [1.5, -0.3, -0.8], [2.5, 0.2, 0.3]]
LABELS = ["swing", "stretch", "fold", "out"]


def aabb_gap(center, size):
    """Distance (m) from P0 to an axis-aligned box."""
    half = 0.5 * np.asarray(size)
    gap = np.maximum(np.abs(np.asarray(center) - P0) - half, 0.0)
    return float(np.linalg.norm(gap))


def random_boxes(seed, n=100):
    """n boxes (name, size, center) over [-2, 2]^2 x [0, 1.5] m, plus boxes and
    wires exactly at the hand bound R + CULL (kept) and 1 um beyond (dropped)."""
    rng = np.random.default_rng(seed)
    boxes = []
    for k in range(n - 6):
        size = rng.uniform(0.02, 0.2, size=3)
        center = rng.uniform([-2.0, -2.0, 0.0], [2.0, 2.0, 1.5])
        boxes.append((f"box{k}", size, center))
    edge = R_ARM + CULL
    # Cubes on the axes through P0: the AABB gap is exactly the axis offset.
    boxes.append(("at_bound", np.array([0.1, 0.1, 0.1]), P0 + [edge + 0.05, 0, 0]))
    boxes.append(("beyond_bound", np.array([0.1, 0.1, 0.1]), P0 + [0, -(edge + 0.05 + 1e-6), 0]))
    # Long thin wires (1 mm) parallel to y, tangent to the bound.
    boxes.append(("wire_at", np.array([0.001, 4.0, 0.001]), P0 + [-(edge + 0.0005), 0, 0]))
    boxes.append(("wire_beyond", np.array([0.001, 4.0, 0.001]), P0 + [0, 0, edge + 0.0005 + 1e-6]))
    # A 1 mm sheet just inside the bound above the base, and one near the
    # stretched tip (0.5 mm above it: the arm reaches it).
    boxes.append(("sheet_in", np.array([3.0, 3.0, 0.001]), P0 + [0, 0, edge - 0.01]))
    boxes.append(("sheet_tip", np.array([0.3, 0.3, 0.001]), [0.0, 0.0, 1.0 + 0.0005 + 0.0005]))
    return boxes


def scene_of(boxes, urdf=ARM_URDF):
    world = [(name, size, RigidTransform(center)) for name, size, center in boxes]
    return build_scene(urdf, world_boxes=world)


def both_checkers(scene, monkeypatch, **kwargs):
    kwargs = dict(influence_distance=INFLUENCE, cull_distance=CULL, **kwargs)
    culled = checker_of(scene, **kwargs)
    monkeypatch.setattr(culling, "CULLING", False)
    whole = checker_of(scene, **kwargs)
    monkeypatch.setattr(culling, "CULLING", True)
    return culled, whole


def assert_same(a, b):
    assert a.ok == b.ok
    assert a.min_clearance.distance == pytest.approx(b.min_clearance.distance, abs=1e-12)
    assert (a.min_clearance.body_a, a.min_clearance.body_b) == (b.min_clearance.body_a, b.min_clearance.body_b)
    assert a.lower_bound == pytest.approx(b.lower_bound, abs=1e-12)
    assert [c.time for c in a.contacts] == pytest.approx([c.time for c in b.contacts], abs=1e-12)
    assert a.per_label.keys() == b.per_label.keys()
    for key in a.per_label:
        ea, eb = a.per_label[key], b.per_label[key]
        assert ea.distance == pytest.approx(eb.distance, abs=1e-12), key
        assert ea.time == pytest.approx(eb.time, abs=1e-12), key
        assert ea.lower_bound == pytest.approx(eb.lower_bound, abs=1e-12), key
        assert (ea.body_a, ea.body_b) == (eb.body_a, eb.body_b), key


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_culled_check_identical_to_whole_cell(seed, monkeypatch):
    boxes = random_boxes(seed)
    culled, whole = both_checkers(scene_of(boxes), monkeypatch)
    kept = culled.obstacles_considered
    assert kept[1] == whole.obstacles_considered[0] == len(boxes)
    assert kept[0] < len(boxes)
    ra = culled.check_path(times=TIMES, qs=QS, labels=LABELS)
    rb = whole.check_path(times=TIMES, qs=QS, labels=LABELS)
    assert_same(ra, rb)
    # Both routes ran: queries within the cull distance on the culled scene,
    # farther ones of the minimum search on the whole one.
    assert 0 < culled.num_whole_queries < culled.num_queries
    assert whole.num_whole_queries == 0
    # The tip sheet is reached: a contact with it, found with the culling on.
    assert not ra.ok
    assert any("sheet_tip" in (c.body_a, c.body_b) for c in ra.contacts)
    # Still poses, unbounded (the culled scene answers when the nearest
    # obstacle is within the cull distance, the whole one otherwise).
    for q in np.linspace(QS[0], QS[-1], 7):
        ca, cb = culled.clearance(q), whole.clearance(q)
        assert ca.distance == pytest.approx(cb.distance, abs=1e-12)
        assert (ca.body_a, ca.body_b) == (cb.body_a, cb.body_b)


def test_bound_and_count_match_the_hand_bound(monkeypatch):
    boxes = random_boxes(5)
    culled, _ = both_checkers(scene_of(boxes), monkeypatch)
    hand = {name for name, size, center in boxes if aabb_gap(center, size) <= R_ARM + CULL + 1e-12}
    assert culled.obstacle_names_considered == hand
    assert culled.obstacles_considered == (len(hand), len(boxes))
    for name in ("at_bound", "wire_at", "sheet_in", "sheet_tip"):
        assert name in hand
    for name in ("beyond_bound", "wire_beyond"):
        assert name not in hand


def test_dropped_obstacles_never_come_within_the_cull_distance(monkeypatch):
    """The guarantee itself, on the whole cell: at many configurations (any
    joint angles) no dropped box is within the cull distance of the arm."""
    boxes = random_boxes(7)
    culled, whole = both_checkers(scene_of(boxes), monkeypatch)
    dropped = {name for name, _, _ in boxes} - culled.obstacle_names_considered
    assert dropped
    rng = np.random.default_rng(3)
    for q in rng.uniform(-math.pi, math.pi, size=(200, 3)):
        whole._query(q, CULL, pairs := {})
        for (_, b), d in pairs.items():
            assert whole._names[whole._gid[b]] not in dropped or d > CULL


def test_long_tool_reaches_a_far_obstacle(monkeypatch):
    from collision_scenes import _box_link
    urdf = ARM_URDF.replace(_box_link("link3", "0.2 0.03 0.03", "0.1 0 0"),
                            _box_link("link3", "1.5 0.03 0.03", "0.75 0 0"))
    assert urdf != ARM_URDF
    # Tool tip at q = 0: x = 0.5 + 1.5 = 2.0 m; a box there, far beyond the
    # arm without its tool (0.9 m + the cull distance).
    far = ("far_box", np.array([0.2, 0.2, 0.2]), np.array([2.0, 0.0, 0.3]))
    hall = [(f"hall{k}", np.array([0.1, 0.1, 0.1]), np.array([5.0 + k, 3.0, 0.5])) for k in range(20)]
    assert aabb_gap(far[2], far[1]) > R_ARM + CULL
    culled, whole = both_checkers(scene_of([far] + hall, urdf), monkeypatch)
    assert "far_box" in culled.obstacle_names_considered
    assert culled.obstacles_considered == (1, 21)
    times, qs = [0.0, 1.0], [[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    ra = culled.check_path(times=times, qs=qs, labels=["reach"])
    rb = whole.check_path(times=times, qs=qs, labels=["reach"])
    assert not ra.ok and ra.first_contact.body_b == "far_box"
    assert_same(ra, rb)


def _tetra_obj(path, corner, size):
    x, y, z = corner
    verts = [(x, y, z), (x + size, y, z), (x, y + size, z), (x, y, z + size)]
    path.write_text("".join(f"v {a} {b} {c}\n" for a, b, c in verts) + "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    return str(path)


def test_mesh_obstacle_pieces(tmp_path, monkeypatch):
    """An obstacle of convex pieces on one body: the near piece is kept (and
    the obstacle counted once), the far pieces are dropped; identical check."""
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, 0.0)
    robot = Parser(plant).AddModelsFromString(ARM_URDF, "urdf")[0]
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link", robot))
    cell = plant.AddModelInstance("cell")
    body = plant.AddRigidBody("fixture", cell, SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1))
    plant.WeldFrames(plant.world_frame(), body.body_frame(), RigidTransform([0.0, 0.0, 0.0]))
    # Near piece: a tetrahedron whose corner sits 5 mm below the stretched
    # arm's tip path (link3 at z = 0.3 +- 0.015, x in [0.5, 0.7] at q = 0).
    pieces = [(0.55, -0.05, 0.2), (3.0, 0.0, 0.0), (0.0, -3.5, 1.0)]
    for k, corner in enumerate(pieces):
        obj = _tetra_obj(tmp_path / f"piece{k}.obj", corner, 0.08)
        plant.RegisterCollisionGeometry(body, RigidTransform(), Convex(obj), f"piece{k}", CoulombFriction())
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform([4.0, 4.0, 0.5]), Box(0.1, 0.1, 0.1),
                                    "far_world_box", CoulombFriction())
    plant.Finalize()
    diagram = builder.Build()
    scene = (diagram, plant, None, robot)
    culled, whole = both_checkers(scene, monkeypatch)
    assert culled.obstacles_considered == (1, 2)
    assert culled.obstacle_names_considered == {"fixture"}
    assert sum(1 for g in culled._scene.names if g not in culled._scene.robot_geometry) == 1
    times, qs = [0.0, 1.0, 2.0], [[-0.8, 0.0, 0.0], [0.3, 0.1, 0.0], [0.8, -0.5, 0.2]]
    ra = culled.check_path(times=times, qs=qs, labels=["a", "b"])
    rb = whole.check_path(times=times, qs=qs, labels=["a", "b"])
    assert_same(ra, rb)
    assert ra.min_clearance.body_b == "fixture"


def test_cull_distance_is_at_least_the_influence(monkeypatch):
    culled = checker_of(scene_of(random_boxes(0)), influence_distance=0.3, cull_distance=0.05)
    assert culled.cull_distance == 0.3
    from crobots_drake.errors import ConfigError
    with pytest.raises(ConfigError):
        checker_of(scene_of(random_boxes(0, n=10)), cull_distance=-1.0)


def test_check_report_names_the_obstacles_considered(tmp_path):
    """The demo cell plus 20 boxes 4-6 m from its robot (whose arm, base
    height 0.5 + links 0.5 + 0.45 + tool 0.1 m, cannot come within 2 m of
    them): 5 of 25 obstacles considered, in the report, its JSON and its
    summary line; the verdict and minimum clearance are the demo's own."""
    import json
    import shutil
    from pathlib import Path

    from crobots_drake.pipeline import check_planned, open_session, plan

    demo = Path(__file__).resolve().parents[1] / "workcells" / "demo"
    folder = tmp_path / "big"
    shutil.copytree(demo, folder)
    lines = (folder / "workcell.yaml").read_text().splitlines()
    start = lines.index("obstacles:")
    end = next(k for k in range(start + 1, len(lines)) if lines[k] and not lines[k].startswith((" ", "#")))
    rng = np.random.default_rng(4)
    extra = []
    for k in range(20):
        angle, radius = rng.uniform(0, 2 * math.pi), rng.uniform(4.0, 6.0)
        extra += [f"  - name: far{k}", "    box: {size: [0.1, 0.1, 0.1]}",
                  f"    X_WO: {{translation: [{radius * math.cos(angle):.4f}, {radius * math.sin(angle):.4f}, 0.5]}}"]
    lines[end:end] = extra
    (folder / "workcell.yaml").write_text("\n".join(lines) + "\n")
    session = open_session(workcell=folder)
    report = check_planned(session, plan(session))
    assert report.obstacles_considered == (5, 25)
    assert "obstacles considered: 5 of 25" in report.summary_line()
    assert json.loads(report.to_json())["obstacles_considered"] == {"kept": 5, "total": 25}
    plain = open_session(workcell=demo)
    base = check_planned(plain, plan(plain))
    assert report.ok == base.ok
    assert report.min_clearance == pytest.approx(base.min_clearance, abs=1e-12)
    assert "obstacles considered" not in base.summary_line()
