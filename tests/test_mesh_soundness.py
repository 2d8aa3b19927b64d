"""The collision pieces of a CAD mesh must contain the CAD triangles (issue 11).

References used here are independent of the code under test: hand-built
meshes with analytic distances (a plate with a round port), Drake's own
convex hulls of the registered shapes, trimesh's surface sampling, and exact
values of a hand-made gap between two boxes.
"""

import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from pydrake.geometry import Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from crobots_drake.errors import WorkcellError
# decompose_mod: the module whose _run_coacd the decomposition calls (tests patch it).
from crobots_drake.workcell.geometry import decompose as decompose_mod
from crobots_drake.workcell.geometry.coacd_process import _BudgetExhausted
from crobots_drake.workcell.geometry.decompose import DecompositionParams, decompose_mesh
from crobots_drake.workcell.geometry.obstacle import register_mesh_obstacle
from crobots_drake.workcell.geometry.reading import MAX_MESH_FILE_BYTES, load_mesh
from crobots_drake.workcell.geometry.soundness import _DEFICIT_TOL, pad_pieces, surface_deficit
from mesh_helpers import l_prism, outside_union

REFERENCE = Path(os.environ.get("CROBOTS_REFERENCE_FILES",
                                "/work/shared/reference-files"))
MESHES = Path(__file__).resolve().parent.parent / "workcells" / "meshes"
WORKCELLS_DEMO = MESHES.parent / "demo"


def hole_plate(*, side=0.2, thickness=0.01, radius=0.0335, n=64):
    """A square plate (m), x, y in [-side/2, side/2], z in [0, thickness],
    with a round through port of radius ``radius`` on the z axis (a regular
    n-gon inscribed in the circle). Returns (vertices, faces), outward."""
    theta = 2 * np.pi * np.arange(n) / n
    c, s = np.cos(theta), np.sin(theta)
    inner = radius * np.column_stack([c, s])
    outer = (side / 2) * np.column_stack([c, s]) / np.maximum(np.abs(c), np.abs(s))[:, None]
    v = np.array([(x, y, z) for z in (0.0, thickness) for ring in (inner, outer)
                  for x, y in ring])
    i0, o0, i1, o1 = 0, n, 2 * n, 3 * n
    f = []
    for k in range(n):
        j = (k + 1) % n
        f += [(i1 + k, o1 + k, o1 + j), (i1 + k, o1 + j, i1 + j)]   # top, +z
        f += [(i0 + k, o0 + j, o0 + k), (i0 + k, i0 + j, o0 + j)]   # bottom, -z
        f += [(o0 + k, o0 + j, o1 + j), (o0 + k, o1 + j, o1 + k)]   # outer wall
        f += [(i0 + k, i1 + j, i0 + j), (i0 + k, i1 + k, i1 + j)]   # port wall
    return v, np.array(f)


def port_distance(p_GQ, *, radius=0.0335, n=64):
    """Exact distance (m) from points (k, 3) inside the port, at mid-thickness,
    to the plate's surface: the nearest of the n wall facets (at distance
    radius cos(pi/n) from the axis; the foot point lies on the facet for
    points within the inscribed circle)."""
    phi = 2 * np.pi * (np.arange(n) + 0.5) / n           # facet normals
    u = np.column_stack([np.cos(phi), np.sin(phi)])
    return radius * np.cos(np.pi / n) - (np.asarray(p_GQ)[:, :2] @ u.T).max(axis=1)


def drake_hulls(scene_graph, ids):
    """Each registered Convex's hull as plane equations (m, 4), from Drake."""
    inspector = scene_graph.model_inspector()
    hulls = []
    for gid in ids:
        hull = inspector.GetShape(gid).GetConvexHull()
        v = np.array([hull.vertex(i) for i in range(hull.num_vertices())])
        hulls.append(ConvexHull(v).equations)
    return hulls


def dense_surface(mesh, n, seed):
    """n area-uniform points of a mesh's surface (trimesh, seeded) + vertices."""
    points, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return np.vstack([points, mesh.vertices])


# --------------------------------------------------------------------------
# The deficit bound against hand-made pieces.


def _box_part(lo, hi):
    box = trimesh.creation.box(bounds=[lo, hi])
    return np.asarray(box.vertices), np.asarray(box.faces)


def test_deficit_of_a_gap_between_two_boxes_is_exact():
    # A unit cube covered by two boxes with a 20 mm gap at x in (0.5, 0.52):
    # the surface point farthest (through the planes) from both is x = 0.51,
    # 10 mm from each.
    cube = trimesh.creation.box(bounds=[[0, 0, 0], [1, 1, 1]])
    parts = [_box_part([0, 0, 0], [0.5, 1, 1]), _box_part([0.52, 0, 0], [1, 1, 1])]
    deficit, pad = surface_deficit(cube.triangles, parts)
    assert deficit == pytest.approx(0.01, abs=_DEFICIT_TOL)
    assert 0.01 <= pad <= 0.01 + _DEFICIT_TOL + 2e-9
    padded = pad_pieces(parts, pad)
    hulls = [ConvexHull(v).equations for v, _ in padded]
    assert outside_union(dense_surface(cube, 20000, seed=1), hulls) <= 1e-9
    # Without the pad the same samples are up to 10 mm outside.
    raw = [ConvexHull(v).equations for v, _ in parts]
    assert outside_union(dense_surface(cube, 20000, seed=1), raw) > 0.009


def test_deficit_of_pieces_inside_the_surface():
    # A piece shrunk 1 mm inside a 0.3 m cube would hide a contact up to 1 mm
    # deep; through the planes the corners are 1 mm out (Euclidean sqrt(3) mm).
    cube = trimesh.creation.box(bounds=[[0, 0, 0], [0.3, 0.3, 0.3]])
    parts = [_box_part([0.001] * 3, [0.299] * 3)]
    deficit, pad = surface_deficit(cube.triangles, parts)
    assert deficit == pytest.approx(0.001, abs=1e-12)
    assert 0.001 <= pad <= 0.001 + 2e-9
    (v, _), = pad_pieces(parts, pad)
    np.testing.assert_allclose([v.min(0), v.max(0)], [[0] * 3, [0.3] * 3], atol=2e-9)


def test_deficit_is_zero_for_exactly_covering_pieces():
    cube = trimesh.creation.box(bounds=[[0, 0, 0], [1, 1, 1]])
    parts = [_box_part([0, 0, 0], [0.37, 1, 1]), _box_part([0.37, 0, 0], [1, 1, 1])]
    deficit, pad = surface_deficit(cube.triangles, parts)
    assert deficit <= 1e-12 and pad <= 2e-9  # the cut at x = 0.37 is exact


# --------------------------------------------------------------------------
# A plate with a 67 mm port: the key test of item 1.


@pytest.fixture(scope="module")
def port_world(tmp_path_factory):
    """The port plate (drawn in mm) registered with a free sphere probe."""
    folder = tmp_path_factory.mktemp("port")
    v, f = hole_plate()
    path = folder / "port_plate_mm.stl"
    trimesh.Trimesh(v * 1000.0, f, process=False).export(path)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    # Two CoACD runs (threshold 0.02, then 0.01) and a budget that lets both
    # finish on a loaded machine, so that the outcome does not depend on it.
    obstacle = register_mesh_obstacle(
        plant=plant, body=plant.world_body(), name="port", X_BG=RigidTransform(),
        path=path, scale=0.001, cache_dir=folder / "cache",
        params=DecompositionParams(max_refinements=1), time_budget_s=600.0)
    probe = plant.AddRigidBody("probe", SpatialInertia.SolidSphereWithMass(1.0, 0.02))
    plant.RegisterCollisionGeometry(probe, RigidTransform(), Sphere(0.02), "probe",
                                    CoulombFriction(0.5, 0.5))
    plant.Finalize()
    diagram = builder.Build()
    return dict(diagram=diagram, plant=plant, scene_graph=scene_graph, probe=probe,
                obstacle=obstacle, mesh=trimesh.Trimesh(v, f, process=False))


def _sphere_distance(world, p_WP):
    context = world["diagram"].CreateDefaultContext()
    plant_context = world["plant"].GetMyContextFromRoot(context)
    world["plant"].SetFreeBodyPose(plant_context, world["probe"], RigidTransform(p_WP))
    query = world["scene_graph"].get_query_output_port().Eval(
        world["scene_graph"].GetMyContextFromRoot(context))
    return min(p.distance for p in
               query.ComputeSignedDistancePairwiseClosestPoints(max_distance=1.0))


@pytest.mark.slow
def test_port_probe_is_never_farther_than_the_cad_and_excess_is_reported(port_world):
    report = port_world["obstacle"].report
    assert report.method == "coacd" and report.pieces == len(
        port_world["obstacle"].collision_ids)
    # A 20 mm sphere in the port at mid-thickness, seeded offsets from the axis.
    rng = np.random.default_rng(11)
    rho = 0.010 * np.sqrt(rng.random(40))
    phi = 2 * np.pi * rng.random(40)
    p_WP = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), np.full(40, 0.005)])
    true = port_distance(p_WP) - 0.02                       # analytic, m
    drake = np.array([_sphere_distance(port_world, p) for p in p_WP])
    # Sound: Drake's distance to the pieces never exceeds the CAD distance.
    assert np.all(drake <= true + 1e-9), (drake - true).max()
    # The false-collision margin is at most the reported excess (the excess
    # is sampled: allow 0.1 mm of sampling error).
    assert np.max(true - drake) <= report.excess + 1e-4
    # The pieces no longer bridge the port by 2.5 mm (CoACD's first run did):
    # refinement brought the intrusion to about the 1 mm target.
    assert np.max(true - drake) <= 1.5e-3
    assert report.runs == 2
    assert report.excess <= 1.5e-3
    # Above the plate (clear of the port) the distance is the analytic gap.
    for x, y, z in [(0.07, 0.07, 0.04), (-0.06, 0.05, 0.031)]:
        d = _sphere_distance(port_world, [x, y, z])
        assert d <= (z - 0.01 - 0.02) + 1e-9
        assert d >= (z - 0.01 - 0.02) - report.excess - 1e-4


@pytest.mark.slow
def test_port_pieces_contain_every_cad_triangle(port_world):
    world = port_world
    hulls = drake_hulls(world["scene_graph"], world["obstacle"].collision_ids)
    points = dense_surface(world["mesh"], 100_000, seed=5)
    assert outside_union(points, hulls) <= 1e-9
    report = world["obstacle"].report
    assert 0.0 <= report.deficit <= report.pad <= report.deficit + _DEFICIT_TOL + 2e-9


# --------------------------------------------------------------------------
# The real plate from trimesh's repository (mm, 1252 faces).


@pytest.mark.slow
@pytest.mark.skipif(not (REFERENCE / "plate_holes.STL").is_file(),
                    reason="reference file plate_holes.STL not available")
def test_real_plate_pieces_contain_the_cad_surface():
    # Default cache: CoACD takes ~20 s on the first load only. One CoACD run
    # (no refinement) keeps this test's first run short.
    params = DecompositionParams(max_refinements=0)
    path = REFERENCE / "plate_holes.STL"
    decomposition = decompose_mesh(path=path, scale=0.001, params=params, name="plate")
    report = decomposition.report
    hulls = []
    for piece in decomposition.pieces:
        v = np.loadtxt([line[2:] for line in piece.read_text().splitlines()
                        if line.startswith("v ")])
        hulls.append(ConvexHull(v).equations)
    cad = trimesh.load(path)
    cad.apply_scale(0.001)
    points = dense_surface(cad, 100_000, seed=3)
    assert outside_union(points, hulls) <= 1e-9
    # CoACD's raw pieces fall inside this surface (about 0.025 mm): the pad
    # is what makes the pieces contain it.
    assert report.deficit > 1e-5
    assert report.deficit <= report.pad <= report.deficit + _DEFICIT_TOL + 2e-9
    # The pieces bridge the 6.9 mm holes: reported, with a warning.
    assert report.excess > 2e-3 and not report.target_met
    assert any("stand up to" in w and "plate" in w for w in report.warnings)


# --------------------------------------------------------------------------
# Winding


def _mixed_winding_l_prism(tmp_path):
    """An L-shaped prism (m), half its faces flipped (seeded), as OBJ."""
    v, tris = l_prism()
    flip = np.random.default_rng(0).random(len(tris)) < 0.5
    tris[flip] = tris[flip][:, ::-1]
    path = tmp_path / "l_mixed.obj"
    path.write_text("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in v)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in tris))
    return path, trimesh.Trimesh(v, tris, process=False)


def test_load_mesh_makes_mixed_winding_consistent(tmp_path):
    path, raw = _mixed_winding_l_prism(tmp_path)
    assert not raw.is_winding_consistent  # the input really is mixed
    m = load_mesh(path=path)
    assert m.is_watertight and m.is_winding_consistent
    assert m.volume == pytest.approx(3 * 0.1 * 0.1 * 0.05, rel=1e-12)  # outward


@pytest.mark.slow
def test_mixed_winding_decomposes_without_remeshing(tmp_path, capfd):
    # Mixed winding sent CoACD into its voxel remesh: 28 triangles became 934,
    # the surface grew by 1.1 mm and it took 33 s. Fixed winding: 2 pieces.
    path, _ = _mixed_winding_l_prism(tmp_path)
    t0 = time.perf_counter()
    decomposition = decompose_mesh(path=path, cache_dir=tmp_path / "c")
    elapsed = time.perf_counter() - t0
    report = decomposition.report
    points = np.vstack([load_mesh(path=p).vertices for p in decomposition.pieces])
    np.testing.assert_allclose([points.min(0), points.max(0)],
                               [[0, 0, 0], [0.2, 0.2, 0.05]], atol=report.pad + 1e-9)
    assert report.excess <= 1e-3 and report.pieces <= 4
    assert elapsed < 30.0  # s; under 5 s measured on an idle machine
    err = capfd.readouterr().err
    assert "crobots: decomposing l_mixed.obj (28 triangles)...\n" in err


# --------------------------------------------------------------------------
# Time budget


@pytest.mark.slow
def test_time_budget_falls_back_to_the_hull_with_a_warning(tmp_path, capfd):
    # The remeshing preprocess makes CoACD take 30-60 s on the tray; with a
    # 2 s budget the child is killed and the hull stands in.
    params = DecompositionParams(preprocess_mode="on")
    path = MESHES / "fixture_tray_mm.stl"
    t0 = time.perf_counter()
    decomposition = decompose_mesh(path=path, scale=0.001, cache_dir=tmp_path,
                                   params=params, time_budget_s=2.0, name="tray")
    elapsed = time.perf_counter() - t0
    assert elapsed < 2.0 + 6.0  # budget + measuring the hull's excess, loaded machine
    report = decomposition.report
    assert report.method == "hull" and report.pieces == 1 and report.budget_exhausted
    (piece,) = decomposition.pieces
    v = load_mesh(path=piece).vertices
    np.testing.assert_allclose([v.min(0), v.max(0)],
                               [[-0.1, -0.075, 0.0], [0.1, 0.075, 0.1]], atol=1e-9)
    # The hull fills the 120 x 90 x 70 mm pocket: it stands 45 mm out of the
    # pocket's floor and walls at the pocket's centre (the wall, 45 mm away).
    assert report.excess == pytest.approx(0.045, abs=2e-3)
    err = capfd.readouterr().err
    warnings = [line for line in err.splitlines() if line.startswith("crobots: warning:")]
    assert len(warnings) == 1
    assert "tray (fixture_tray_mm.stl)" in warnings[0]
    assert "2 s time budget" in warnings[0] and "convex hull" in warnings[0]
    # The same budget reuses the cached hull (and repeats the warning) ...
    t0 = time.perf_counter()
    again = decompose_mesh(path=path, scale=0.001, cache_dir=tmp_path, params=params,
                           time_budget_s=2.0, name="tray")
    assert time.perf_counter() - t0 < 1.0 and again.report.cached
    assert again.pieces == decomposition.pieces
    assert "2 s time budget" in capfd.readouterr().err


def test_a_larger_budget_recomputes_an_exhausted_entry(tmp_path, monkeypatch):
    calls = []

    def slow(mesh, params, threshold, *, deadline, progress):
        calls.append(threshold)
        raise _BudgetExhausted()

    monkeypatch.setattr(decompose_mod, "_run_coacd", slow)
    path = MESHES / "u_channel.obj"
    first = decompose_mesh(path=path, cache_dir=tmp_path, time_budget_s=1.0)
    assert first.report.method == "hull" and len(calls) == 1
    decompose_mesh(path=path, cache_dir=tmp_path, time_budget_s=1.0)
    assert len(calls) == 1          # same budget: cached
    decompose_mesh(path=path, cache_dir=tmp_path, time_budget_s=5.0)
    assert len(calls) == 2          # larger budget: tried again


@pytest.mark.parametrize("budget", [0, -1, float("nan"), "60"])
def test_bad_time_budget(tmp_path, budget):
    with pytest.raises(WorkcellError, match="time_budget_s must be a positive"):
        decompose_mesh(path=MESHES / "u_channel.obj", cache_dir=tmp_path,
                       time_budget_s=budget)


def test_workcell_decomposition_keys(make_cell, tmp_path):
    from crobots_drake.workcell.config import load_workcell
    cell = make_cell("demo", workcell=[(
        "mesh: {file: fixture_tray_mm.stl, scale: 0.001}",
        "mesh: {file: fixture_tray_mm.stl, scale: 0.001, "
        "decomposition: {time_budget_s: 30, max_excess: 0.002}}")])
    config = load_workcell(cell).config
    (tray,) = [o for o in config.obstacles if o.mesh is not None
               and o.mesh.file == "fixture_tray_mm.stl"]
    assert tray.mesh.decomposition.time_budget_s == 30.0
    assert tray.mesh.decomposition.max_excess == 0.002
    bad = make_cell("demo", folder="bad", workcell=[(
        "mesh: {file: fixture_tray_mm.stl, scale: 0.001}",
        "mesh: {file: fixture_tray_mm.stl, scale: 0.001, "
        "decomposition: {time_budget_s: -5}}")])
    with pytest.raises(WorkcellError,
                       match=r"workcell\.yaml:\d+.*decomposition.*time_budget_s.*positive"):
        load_workcell(bad)


# --------------------------------------------------------------------------
# DXF units, implausible sizes, unreadable files


@pytest.mark.skipif(not (REFERENCE / "ezdxf_uncommon.dxf").is_file(),
                    reason="reference file ezdxf_uncommon.dxf not available")
def test_dxf_insunits_warning(capfd):
    path = REFERENCE / "ezdxf_uncommon.dxf"   # $INSUNITS 1 = inches
    load_mesh(path=path, scale=0.0254)
    assert "warning" not in capfd.readouterr().err
    m = load_mesh(path=path, scale=0.001)
    (line,) = capfd.readouterr().err.splitlines()
    assert line.startswith("crobots: warning: mesh file ")
    assert str(path) in line and "$INSUNITS 1 (Inches)" in line
    assert "scale 0.0254" in line and "scale 0.001" in line
    assert np.max(m.extents) == pytest.approx(0.42898344 / 25.4, rel=1e-6)


def test_dxf_without_insunits_is_silent(tmp_path, capfd):
    import ezdxf
    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 0
    doc.modelspace().add_3dface([(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    doc.saveas(tmp_path / "unitless.dxf")
    load_mesh(path=tmp_path / "unitless.dxf", scale=0.001)
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize("scale, match", [
    (1.0, r"enclosure_door_mm\.dxf is 600 m across at scale 1, implausibly large"
          r".*did you mean scale: 0\.001\?"),
    (1e-7, r"enclosure_door_mm\.dxf is 0\.06 mm across at scale 1e-07, implausibly "
           r"small.*did you mean scale: 0\.0001\?"),
])
def test_implausible_part_size_is_refused(scale, match):
    with pytest.raises(WorkcellError, match=match):
        load_mesh(path=MESHES / "enclosure_door_mm.dxf", scale=scale)


def test_cli_mm_mesh_without_scale_exits_2(make_cell):
    cell = make_cell("demo", workcell=[(
        "mesh: {file: fixture_tray_mm.stl, scale: 0.001}",
        "mesh: {file: fixture_tray_mm.stl}")])
    out = cell / "out"
    r = subprocess.run(["crobots", "check", str(cell), "--junit", str(out / "j.xml")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert "workcell.yaml:" in line and "mesh" in line
    assert "200 m across at scale 1" in line and "did you mean scale: 0.001?" in line
    assert not out.exists()


def test_fifo_device_and_huge_mesh_files_are_refused_unread(tmp_path):
    fifo = tmp_path / "pipe.stl"
    os.mkfifo(fifo)
    t0 = time.perf_counter()
    with pytest.raises(WorkcellError, match=r"pipe\.stl is not a regular file \(it is a FIFO\)"):
        load_mesh(path=fifo)
    with pytest.raises(WorkcellError, match=r"^mesh file /dev/zero is not a regular "
                                            r"file \(it is a device\)$"):
        decompose_mesh(path="/dev/zero", cache_dir=tmp_path / "c")
    with pytest.raises(WorkcellError, match=r"is not a regular file \(it is a folder\)"):
        load_mesh(path=tmp_path)
    huge = tmp_path / "huge.stl"
    with open(huge, "wb") as f:       # sparse: no disk space used
        f.truncate(MAX_MESH_FILE_BYTES + 1)
    with pytest.raises(WorkcellError, match=r"huge\.stl is 512 MiB, larger than the "
                                            r"512 MiB limit"):
        load_mesh(path=huge)
    assert time.perf_counter() - t0 < 2.0  # none of them was read


def test_cli_mesh_file_dev_zero_exits_2(make_cell):
    cell = make_cell("demo", workcell=[(
        "mesh: {file: fixture_tray_mm.stl, scale: 0.001}",
        "mesh: {file: /dev/zero, scale: 0.001}")])
    r = subprocess.run(["crobots", "check", str(cell)], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 2
    (line,) = r.stderr.strip().splitlines()
    assert "workcell.yaml:" in line and "/dev/zero is not a regular file" in line


# --------------------------------------------------------------------------
# Corrupted STL files: exit 2 naming the file, or a bounded decomposition.


@pytest.mark.slow
def test_fuzz_corrupted_stl(tmp_path):
    good = (MESHES / "fixture_tray_mm.stl").read_bytes()  # binary, 92 triangles
    rng = np.random.default_rng(2024)
    cases = []
    for k in range(5):                           # one flipped byte each
        data = bytearray(good)
        i = int(rng.integers(80, len(good)))
        data[i] ^= 1 << int(rng.integers(0, 8))
        cases.append((f"flip{k}.stl", bytes(data)))
    for k, cut in enumerate(rng.integers(84, len(good), 2)):
        cases.append((f"cut{k}.stl", good[:int(cut)]))
    outcomes = []
    for name, data in cases:
        path = tmp_path / name
        path.write_bytes(data)
        t0 = time.perf_counter()
        try:
            decomposition = decompose_mesh(path=path, scale=0.001,
                                           cache_dir=tmp_path / "cache",
                                           time_budget_s=4.0, name=name)
        except WorkcellError as e:
            assert name in str(e) and "\n" not in str(e)
            outcomes.append("refused")
            continue
        elapsed = time.perf_counter() - t0
        assert elapsed < 4.0 + 15.0, (name, elapsed)  # budget + load and measure
        # Whatever came out contains the corrupted mesh's surface.
        mesh = load_mesh(path=path, scale=0.001)
        hulls = [ConvexHull(load_mesh(path=p).vertices).equations
                 for p in decomposition.pieces]
        assert outside_union(dense_surface(mesh, 5000, seed=0), hulls) <= 1e-6
        outcomes.append(decomposition.report.method)
    assert len(outcomes) == len(cases)
    assert "refused" in outcomes  # the truncations at least


# --------------------------------------------------------------------------
# The load report reaches the scene and `crobots verify`'s summary.json.


@pytest.mark.slow
def test_load_report_in_scene_and_verify_summary(demo_scene, tmp_path):
    import json
    from crobots_drake.pipeline.verify import verify
    reports = {r.name: r for r in demo_scene.meshes}
    mesh_obstacles = [o.name for o in demo_scene.config.obstacles if o.mesh is not None]
    assert sorted(reports) == sorted(mesh_obstacles)
    plant = demo_scene.plant
    for name, r in reports.items():
        # As many pieces as Drake holds collision geometries for the body.
        assert r.pieces == len(plant.GetCollisionGeometriesForBody(plant.GetBodyByName(name)))
        assert 0.0 <= r.deficit <= r.pad < 1e-4 and r.excess <= r.max_excess
    result = verify(workcell=WORKCELLS_DEMO, out=tmp_path / "report", replay=False,
                    plots=False)
    summary = json.loads((tmp_path / "report" / "summary.json").read_text())
    by_name = {m["name"]: m for m in summary["meshes"]}
    assert sorted(by_name) == sorted(mesh_obstacles)
    for name, m in by_name.items():
        assert m["pad_mm"] == pytest.approx(1e3 * reports[name].pad, rel=1e-9)
        assert m["excess_mm"] == pytest.approx(1e3 * reports[name].excess, rel=1e-9)
        assert m["deficit_mm"] <= m["pad_mm"] and m["target_met"]
    assert result.exit_status == 0


# --------------------------------------------------------------------------
# Watertight meshes of several components


def _write_stl(tmp_path, name, *meshes):
    path = tmp_path / name
    trimesh.util.concatenate(list(meshes)).export(path)
    return path


def _box_mesh(size, centre):
    return trimesh.creation.box(extents=size, transform=trimesh.transformations.translation_matrix(centre))


def test_separate_solids_in_one_file_are_decomposed_one_by_one(tmp_path):
    """Three boxes and an L bracket, 0.3 m apart, in one watertight STL: each
    component is decomposed alone, so every box is its own exact piece (no
    CoACD run for them), nothing bridges the gaps, and every CAD triangle is
    inside the pieces' union (surface_deficit, the independent measure)."""
    L = trimesh.Trimesh(*l_prism())
    assert L.is_watertight and L.volume == pytest.approx(0.2 * 0.2 * 0.05 * 0.75)
    boxes = [_box_mesh([0.1, 0.1, 0.1], [0.5, 0.0, 0.05]),
             _box_mesh([0.1, 0.2, 0.05], [-0.5, 0.0, 0.025]),
             _box_mesh([0.05, 0.05, 0.3], [0.0, 0.6, 0.15])]
    mesh = trimesh.util.concatenate(boxes + [L])
    assert mesh.is_watertight and len(mesh.split(only_watertight=False)) == 4
    path = _write_stl(tmp_path, "parts.stl", mesh)
    decomposition = decompose_mesh(path=path, cache_dir=tmp_path / "c")
    report = decomposition.report
    assert report.method == "components", report
    assert [c["closed"] for c in report.components] == [True] * 4
    methods = sorted(c["method"] for c in report.components)
    assert methods.count("convex") == 3                     # the boxes: no CoACD
    pieces = [load_mesh(path=p) for p in decomposition.pieces]
    # Each box is one piece equal to it (to the padding).
    for box in boxes:
        match = [p for p in pieces if np.allclose(p.bounds, box.bounds, atol=report.pad + 1e-9)]
        assert len(match) == 1, box.bounds
    # No piece spans two components: every piece's box lies within one
    # component's box, give or take the padding and the reported excess
    # (CoACD's pieces of the L stand out of it by micrometres).
    comps = mesh.split(only_watertight=False)
    slack = report.pad + report.excess + 1e-9
    assert slack < 1e-3
    for p in pieces:
        assert any(np.all(p.bounds[0] >= c.bounds[0] - slack)
                   and np.all(p.bounds[1] <= c.bounds[1] + slack)
                   for c in comps), p.bounds
    pieces_vf = [(np.asarray(p.vertices), np.asarray(p.faces)) for p in pieces]
    deficit, _ = surface_deficit(mesh.triangles, pieces_vf)
    assert deficit <= _DEFICIT_TOL


def test_a_hollow_part_keeps_its_cavity(tmp_path):
    """A 0.4 m box with 20 mm walls, drawn as its outer skin and its inner
    skin turned inward (how CAD exports a hollow part: watertight, two
    components). Decomposed per component, the inner skin would fill the
    cavity: such a mesh is not separate solids, and goes to CoACD whole (as
    before; on this box CoACD runs out of its budget and the hull is used,
    a known over-approximation noted in the README)."""
    outer = _box_mesh([0.4, 0.4, 0.4], [0, 0, 0.2])
    inner = _box_mesh([0.36, 0.36, 0.36], [0, 0, 0.2])
    inner.invert()
    mesh = trimesh.util.concatenate([outer, inner])
    assert mesh.is_watertight and mesh.volume == pytest.approx(0.4 ** 3 - 0.36 ** 3)
    from crobots_drake.workcell.geometry.decompose import _separate_solids
    assert _separate_solids(mesh) is None
    # Two separate boxes are separate solids; a box inside a box's bounds is not.
    assert len(_separate_solids(trimesh.util.concatenate(
        [_box_mesh([0.1] * 3, [0, 0, 0]), _box_mesh([0.1] * 3, [1, 0, 0])]))) == 2
    assert _separate_solids(trimesh.util.concatenate(
        [_box_mesh([1.0] * 3, [0, 0, 0]), _box_mesh([0.1] * 3, [0, 0, 0.7])])) is not None
    assert _separate_solids(trimesh.util.concatenate(
        [_box_mesh([1.0] * 3, [0, 0, 0]), _box_mesh([0.1] * 3, [0, 0, 0])])) is None


def test_many_separate_parts_keep_to_the_time_budget(tmp_path, capfd):
    """40 separate non-convex parts (L prisms) in one STL with a 1 s budget:
    once the budget is spent the remaining parts take their hulls without
    starting CoACD, so the whole decomposition stays near its budget; one
    warning names how many; every CAD triangle is inside the pieces."""
    L = trimesh.Trimesh(*l_prism())
    parts = [L.copy().apply_translation([0.5 * (k % 8), 0.5 * (k // 8), 0]) for k in range(40)]
    mesh = trimesh.util.concatenate(parts)
    path = _write_stl(tmp_path, "many.stl", mesh)
    t0 = time.perf_counter()
    decomposition = decompose_mesh(path=path, cache_dir=tmp_path / "c", time_budget_s=1.0)
    elapsed = time.perf_counter() - t0
    report = decomposition.report
    assert report.method == "components" and len(report.components) == 40
    late = [c for c in report.components if c["method"] == "hull"]
    assert late and report.budget_exhausted
    assert elapsed < 10.0, elapsed   # s; 1.4 s measured (18.7 s when each late part was measured)
    err = capfd.readouterr().err
    assert "time budget ran out before" in err and "of its 40 components" in err
    pieces = [(np.asarray(m.vertices), np.asarray(m.faces))
              for m in (load_mesh(path=p) for p in decomposition.pieces)]
    deficit, _ = surface_deficit(mesh.triangles, pieces)
    assert deficit <= _DEFICIT_TOL
