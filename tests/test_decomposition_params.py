"""CoACD's parameters in the cell file, and meshes that are not watertight (issue 17).

References, independent of the code under test: ``coacd.run_coacd``'s own
signature (names and defaults), the arguments as the CoACD child process
receives them (read back from its input file), CoACD's own piece count,
closed-form geometry of hand-built meshes (an open enclosure drawn as
surfaces, a tray beside it, a wall with a window), trimesh's surface
sampling tested against scipy hulls of the written piece files, and the
one-line exit-2 contract of the CLI.
"""

import inspect
import json
import os
import pty
import subprocess
import sys
import time

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from crobots_drake.errors import ConfigError, WorkcellError
from crobots_drake.workcell.geometry import coacd_process
from crobots_drake.workcell.geometry.decompose import DecompositionParams, decompose_mesh
from crobots_drake.workcell.geometry.params import COACD_FIELDS
from crobots_drake.workcell.geometry.repair import repair_mesh, sheet_pieces
from crobots_drake.workcell.geometry.solids import open_box_surface, solid_from_cells
from crobots_drake.workcell.geometry.soundness import surface_deficit
from mesh_helpers import outside_union

TRAY_LINE = "mesh: {file: fixture_tray_mm.stl, scale: 0.001}"


def tray_decomposition(keys):
    """The demo's tray line with ``decomposition: {keys}``."""
    return TRAY_LINE[:-1] + f", decomposition: {{{keys}}}}}"


@pytest.fixture
def fake_coacd(monkeypatch):
    """Replaces the CoACD child by one piece, the input's hull; records the
    arguments the child would have passed to ``coacd.run_coacd``."""
    calls = []

    def run_child(code, argv, *, stderr_path, deadline, on_deadline, tick=None):
        src, dst = argv
        with np.load(src) as data:
            calls.append(json.loads(str(data["params"])))
            v = np.asarray(data["vertices"], dtype=float)
        hull = ConvexHull(v)
        np.savez(dst, n=1, v0=v, f0=hull.simplices.astype(np.int64))
        return 0

    monkeypatch.setattr(coacd_process, "run_child", run_child)
    return calls


# --------------------------------------------------------------------------
# The parameters reach CoACD, keyed by CoACD's own names.


def test_every_parameter_is_a_coacd_argument_and_defaults_are_kept():
    import coacd
    signature = inspect.signature(coacd.run_coacd).parameters
    assert set(COACD_FIELDS) <= set(signature) - {"mesh"}
    args = DecompositionParams().coacd_arguments()
    # crobots' tuned values, unchanged by this change ...
    assert {k: args[k] for k in ("threshold", "preprocess_mode", "preprocess_resolution",
                                 "resolution", "mcts_nodes", "mcts_iterations",
                                 "mcts_max_depth", "merge", "max_convex_hull", "seed")} == {
        "threshold": 0.02, "preprocess_mode": "auto", "preprocess_resolution": 50,
        "resolution": 1000, "mcts_nodes": 10, "mcts_iterations": 60, "mcts_max_depth": 3,
        "merge": False, "max_convex_hull": -1, "seed": 0}
    # ... and CoACD's own defaults for the others (what it used when not passed).
    for name in ("pca", "decimate", "max_ch_vertex", "extrude", "extrude_margin",
                 "apx_mode", "real_metric"):
        assert args[name] == signature[name].default, name


def test_cell_parameters_reach_the_coacd_child(make_cell, tmp_path, fake_coacd):
    from crobots_drake.workcell.scene import MakeScene
    cell = make_cell("demo", workcell=[(TRAY_LINE, tray_decomposition(
        "threshold: 0.04, resolution: 500, mcts_iterations: 20, mcts_max_depth: 2, "
        "mcts_nodes: 7, preprocess_resolution: 30, seed: 7, merge: true, "
        "max_convex_hull: 5, max_refinements: 0, decimate: true, max_ch_vertex: 32"))])
    scene = MakeScene(workcell=cell, cache_dir=tmp_path / "cache")
    tray = [c for c in fake_coacd if c["seed"] == 7]
    assert len(tray) == 1          # max_refinements: 0 -> one run
    assert tray[0] == {**DecompositionParams().coacd_arguments(),
                       "threshold": 0.04, "resolution": 500, "mcts_iterations": 20,
                       "mcts_max_depth": 2, "mcts_nodes": 7, "preprocess_resolution": 30,
                       "seed": 7, "merge": True, "max_convex_hull": 5, "decimate": True,
                       "max_ch_vertex": 32}
    # The u-channel keeps the defaults.
    assert [c for c in fake_coacd if c["seed"] != 7] and all(
        c["threshold"] in (0.02, 0.01, 0.005) and c["resolution"] == 1000
        for c in fake_coacd if c["seed"] != 7)
    # The load report (summary.json's "meshes") carries them.
    report = {m.name: m for m in scene.meshes}["tray"].to_dict()
    assert report["coacd"]["threshold"] == 0.04 and report["coacd"]["seed"] == 7
    assert report["coacd"]["max_refinements"] == 0 and report["repair"] == "watertight as read"


def test_a_changed_parameter_decomposes_again(tmp_path, fake_coacd):
    path = os.path.join(os.path.dirname(__file__), "..", "workcells", "meshes",
                        "fixture_tray_mm.stl")
    first = decompose_mesh(path=path, scale=1e-3, cache_dir=tmp_path,
                           params=DecompositionParams(max_refinements=0))
    again = decompose_mesh(path=path, scale=1e-3, cache_dir=tmp_path,
                           params=DecompositionParams(max_refinements=0))
    assert len(fake_coacd) == 1 and again.report.cached and not first.report.cached
    for change in ({"seed": 1}, {"mcts_iterations": 61}, {"apx_mode": "box"},
                   {"extrude": True}):
        result = decompose_mesh(path=path, scale=1e-3, cache_dir=tmp_path,
                                params=DecompositionParams(max_refinements=0, **change))
        assert not result.report.cached, change
    assert len(fake_coacd) == 5


MESHES = os.path.join(os.path.dirname(__file__), "..", "workcells", "meshes")


def test_max_convex_hull_bounds_the_pieces_coacd_makes(tmp_path):
    # Real CoACD: without the bound the tray is cut into more pieces.
    path = os.path.join(MESHES, "fixture_tray_mm.stl")
    free = decompose_mesh(path=path, scale=1e-3, cache_dir=tmp_path, time_budget_s=120,
                          params=DecompositionParams(max_refinements=0))
    bounded = decompose_mesh(path=path, scale=1e-3, cache_dir=tmp_path, time_budget_s=120,
                             params=DecompositionParams(max_refinements=0, merge=True,
                                                        max_convex_hull=3))
    assert free.report.method == bounded.report.method == "coacd"
    assert free.report.pieces > 3 >= bounded.report.pieces >= 1
    assert bounded.report.coacd["max_convex_hull"] == 3
    # Padding keeps the bounded pieces sound: every CAD triangle is inside.
    mesh = trimesh.load(path, force="mesh")
    points = np.vstack([trimesh.sample.sample_surface(mesh, 4000, seed=3)[0],
                        mesh.vertices]) * 1e-3
    assert outside_union(points, piece_hulls(bounded.pieces)) <= 1e-9


# --------------------------------------------------------------------------
# Bad values: exit 2 naming the file, the line and the key.


@pytest.mark.parametrize("keys, match", [
    ("threshold: -0.1", r"threshold.*\(0, 1\]"),
    ("threshold: 2", r"threshold.*\(0, 1\]"),
    ("threshold: .nan", r"threshold"),
    ("resolution: 0", r"resolution.*a positive integer"),
    ("mcts_iterations: -3", r"mcts_iterations.*a positive integer"),
    ("seed: -1", r"seed.*integer >= 0"),
    ("max_ch_vertex: 2", r"max_ch_vertex.*integer >= 4"),
    ("extrude_margin: -0.01", r"extrude_margin.*>= 0"),
    ("max_refinements: -1", r"max_refinements.*integer >= 0"),
    ("preprocess_mode: sometimes", r"preprocess_mode.*auto, on, off"),
    ("apx_mode: sphere", r"apx_mode.*ch, box"),
    ("max_convex_hull: 0", r"max_convex_hull.*-1"),
    ("max_convex_hull: 3", r"max_convex_hull.*needs merge: true"),
    ("thresold: 0.05", r"thresold"),
    ("resolution: 1.5", r"resolution"),
])
def test_bad_parameter_names_file_line_and_key(make_cell, keys, match):
    from crobots_drake.workcell.config import load_workcell
    cell = make_cell("demo", workcell=[(TRAY_LINE, tray_decomposition(keys))])
    line = next(i for i, text in enumerate((cell / "workcell.yaml").read_text().splitlines(), 1)
                if "fixture_tray_mm.stl" in text)
    with pytest.raises(ConfigError, match=match) as info:
        load_workcell(cell)
    assert f"workcell.yaml:{line}" in str(info.value)
    assert keys.split(":")[0] in str(info.value)


def test_cli_bad_parameter_exits_2_with_one_line(make_cell):
    from conftest import assert_one_line_error, crobots
    cell = make_cell("demo", workcell=[(TRAY_LINE, tray_decomposition("resolution: -5"))])
    err = assert_one_line_error(crobots("check", cell, "--junit", cell / "out" / "j.xml"))
    assert "workcell.yaml:" in err and "resolution" in err and "-5" in err


def test_api_misuse_of_params_is_refused():
    with pytest.raises(WorkcellError, match="mcts_nodes"):
        DecompositionParams(mcts_nodes=0)
    with pytest.raises(WorkcellError, match="needs merge"):
        DecompositionParams(max_convex_hull=4)


# --------------------------------------------------------------------------
# Meshes that are not watertight.


def piece_hulls(paths):
    """Plane equations (m, 4) of each piece file's hull (trimesh reads, scipy hulls)."""
    return [ConvexHull(trimesh.load(str(p), force="mesh").vertices).equations
            for p in paths]


def inside_any(point, hulls, margin):
    """Whether a point (3,) lies within ``margin`` (m) of some hull."""
    return any((eq[:, :3] @ point + eq[:, 3]).max() <= margin for eq in hulls)


def write_stl(path, vertices, faces):
    trimesh.Trimesh(vertices, faces, process=False).export(path)
    return path


def timed_decomposition(folder, name, vertices_mm, faces, *, budget_s):
    """A mesh in mm written as ``folder/<name>_mm.stl`` and decomposed (scale
    1e-3, a fresh cache, ``budget_s``): (vertices (m), faces, result,
    elapsed s)."""
    path = write_stl(folder / f"{name}_mm.stl", vertices_mm, faces)
    start = time.monotonic()
    result = decompose_mesh(path=path, scale=1e-3, cache_dir=folder / "cache",
                            time_budget_s=budget_s, name=name)
    return vertices_mm * 1e-3, faces, result, time.monotonic() - start


def tray_solid():
    """A 200 x 150 x 100 mm block with a 140 x 90 x 60 mm pocket (vertices in mm)."""
    filled = np.ones((3, 3, 2), dtype=bool)
    filled[1, 1, 1] = False
    v, q = solid_from_cells(xs=[0, 30, 170, 200], ys=[0, 30, 120, 150], zs=[0, 40, 100],
                            filled=filled)
    return v, np.vstack([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])


def sample_cad(vertices_m, faces, n=6000, seed=11):
    mesh = trimesh.Trimesh(vertices_m, faces, process=False)
    points, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return mesh, np.vstack([points, vertices_m])


@pytest.fixture(scope="module")
def open_enclosure(tmp_path_factory):
    """A 600 x 400 x 500 mm enclosure drawn as surfaces, its top open, decomposed
    with a 20 s budget (the issue saw 128-170 s on such a part)."""
    v, f = open_box_surface(size=[600, 400, 500], divisions=8)
    return timed_decomposition(tmp_path_factory.mktemp("open"), "enclosure", v, f,
                               budget_s=20.0)


def test_open_enclosure_is_covered_by_slabs_quickly(open_enclosure):
    v, f, result, elapsed = open_enclosure
    report = result.report
    assert elapsed < 20.0 and not report.budget_exhausted
    assert report.method == "components" and report.runs == 0    # CoACD never ran
    assert "not watertight" in report.repair and "left open" in report.repair
    assert [(c["closed"], c["method"]) for c in report.components] == [(False, "sheet")]
    assert report.pieces == 5                                   # one slab per wall
    assert report.target_met and report.excess <= report.max_excess
    assert "per component: 0 closed, 1 open" in report.summary_line()


def test_open_enclosure_pieces_contain_every_cad_triangle(open_enclosure):
    v, f, result, _ = open_enclosure
    # The package's certified check, on the pieces as written ...
    pieces = [(np.asarray(m.vertices), np.asarray(m.faces))
              for m in (trimesh.load(str(p), force="mesh") for p in result.pieces)]
    deficit, pad = surface_deficit(v[f], pieces)
    assert deficit <= 1e-9 and pad <= 1e-8
    # ... and an independent one: sampled CAD points inside scipy's hulls.
    _, points = sample_cad(v, f)
    assert outside_union(points, piece_hulls(result.pieces)) <= 1e-9


def test_open_enclosure_stays_open(open_enclosure):
    # The robot can reach in: its inside is free, unlike the convex hull
    # the budget fallback gave before (a closed 600 x 400 x 500 mm block).
    v, f, result, _ = open_enclosure
    hulls = piece_hulls(result.pieces)
    for p in ([0.3, 0.2, 0.25], [0.3, 0.2, 0.49], [0.05, 0.05, 0.45], [0.55, 0.35, 0.05]):
        assert not inside_any(np.array(p), hulls, margin=0.0), p
    # 2 mm inside a wall is free too; 0.1 mm from it is covered (the slab).
    assert not inside_any(np.array([0.002, 0.2, 0.25]), hulls, margin=0.0)
    assert inside_any(np.array([0.0001, 0.2, 0.25]), hulls, margin=0.0)


@pytest.fixture(scope="module")
def two_parts(tmp_path_factory):
    """A closed tray and, 100 mm beside it, an open 300 x 200 x 250 mm box: one
    mesh of two disjoint parts, not watertight."""
    folder = tmp_path_factory.mktemp("two")
    v1, f1 = tray_solid()
    v2, f2 = open_box_surface(size=[300, 200, 250], divisions=6)
    v = np.vstack([v1, v2 + [300.0, 0.0, 0.0]])
    f = np.vstack([f1, f2 + len(v1)])
    return timed_decomposition(folder, "parts", v, f, budget_s=40.0)


def test_two_parts_are_decomposed_apart(two_parts):
    v, f, result, elapsed = two_parts
    report = result.report
    assert elapsed < 40.0 + 10.0    # budget + loading and measuring, on a loaded machine
    assert report.method == "components"
    methods = sorted((c["closed"], c["method"]) for c in report.components)
    assert methods == [(False, "sheet"), (True, "coacd")]
    assert report.pieces == sum(c["pieces"] for c in report.components)
    closed = next(c for c in report.components if c["closed"])
    assert closed["triangles"] == len(tray_solid()[1]) and closed["pieces"] >= 2


def test_two_parts_pieces_contain_every_cad_triangle_and_keep_the_gaps(two_parts):
    v, f, result, _ = two_parts
    pieces = [(np.asarray(m.vertices), np.asarray(m.faces))
              for m in (trimesh.load(str(p), force="mesh") for p in result.pieces)]
    assert surface_deficit(v[f], pieces)[0] <= 1e-9
    _, points = sample_cad(v, f)
    hulls = piece_hulls(result.pieces)
    assert outside_union(points, hulls) <= 1e-9
    # Free space: the tray's pocket, the open box's inside, and the 100 mm gap
    # between the parts (one hull of the whole mesh would fill all three).
    for p in ([0.1, 0.075, 0.08], [0.45, 0.1, 0.15], [0.25, 0.075, 0.05]):
        assert not inside_any(np.array(p), hulls, margin=0.0), p


def test_a_small_hole_is_filled_and_the_part_is_convex_again(tmp_path):
    box = trimesh.creation.box(extents=[0.3, 0.2, 0.1])
    box = box.subdivide().subdivide()              # 192 triangles
    faces = np.delete(np.asarray(box.faces), 5, axis=0)   # one dropped triangle
    path = write_stl(tmp_path / "box.stl", np.asarray(box.vertices), faces)
    result = decompose_mesh(path=path, cache_dir=tmp_path / "cache", time_budget_s=10)
    report = result.report
    assert report.method == "convex" and report.pieces == 1
    assert report.repair == "filled 1 hole; watertight" and not report.components
    piece = trimesh.load(str(result.pieces[0]), force="mesh")
    assert piece.volume == pytest.approx(0.3 * 0.2 * 0.1, rel=1e-6)   # float32 STL


def test_repair_leaves_a_large_opening_open():
    v, f = open_box_surface(size=[0.6, 0.4, 0.5], divisions=1)   # the top: one quad
    repair = repair_mesh(trimesh.Trimesh(v, f))
    assert repair.filled == 0 and repair.left_open == 1 and not repair.watertight


def test_sheet_slabs_do_not_bridge_a_window():
    # A 300 x 300 mm wall (z = 0) of 3 x 3 cells, the centre cell a window.
    xs = np.linspace(0.0, 0.3, 4)
    vertices = np.array([(x, y, 0.0) for y in xs for x in xs])
    faces = []
    for j in range(3):
        for i in range(3):
            if (i, j) == (1, 1):
                continue
            a, b, c, d = 4 * j + i, 4 * j + i + 1, 4 * (j + 1) + i + 1, 4 * (j + 1) + i
            faces += [(a, b, c), (a, c, d)]
    wall = trimesh.Trimesh(vertices, np.array(faces), process=False)
    slabs = sheet_pieces(wall, max_excess=1e-3)
    hulls = [ConvexHull(v).equations for v, _ in slabs]
    assert not inside_any(np.array([0.15, 0.15, 0.0]), hulls, margin=0.0)   # the window
    points, _ = trimesh.sample.sample_surface(wall, 3000, seed=5)
    assert outside_union(np.vstack([points, vertices]), hulls) <= 1e-12
    # Each slab is 0.5 mm thick (max_excess / 4 either side).
    for v, _ in slabs:
        assert np.ptp(v[:, 2]) == pytest.approx(0.5e-3, abs=1e-12)
    assert 2 <= len(slabs) <= 8


# --------------------------------------------------------------------------
# Progress: a bar on a terminal, the plain lines (or none) otherwise.

_PROGRESS_CHILD = """
from crobots_drake.workcell.geometry.progress import ItemsProgress
import time
p = ItemsProgress("demo meshes", 3, unit="meshes", lines=False)
for name in ("tray", "channel", "fence"):
    p.current(name)
    time.sleep(0.3)
    p.step()
p.close()
q = ItemsProgress("x", 3, lines=False)
live = q.live_items
q.close()   # (rich sends stdout to the terminal while a bar is up)
print("live_items", live)
"""


def _run_child(on_tty):
    env = dict(os.environ, COLUMNS="100", TERM="xterm")
    if not on_tty:
        r = subprocess.run([sys.executable, "-c", _PROGRESS_CHILD], capture_output=True,
                           text=True, env=env, timeout=60)
        return r.stdout, r.stderr
    primary, secondary = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-c", _PROGRESS_CHILD], stdout=subprocess.PIPE,
                            stderr=secondary, env=env)
    os.close(secondary)
    chunks = []
    while True:
        try:
            data = os.read(primary, 4096)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    out, _ = proc.communicate(timeout=60)
    os.close(primary)
    return out.decode(), b"".join(chunks).decode(errors="replace")


def test_progress_bar_on_a_terminal_only():
    out, err = _run_child(on_tty=True)
    assert "decomposing demo meshes" in err and "/3" in err
    assert "live_items False" in out            # a bar is up: no second live display
    out, err = _run_child(on_tty=False)
    assert err == ""                             # a CI log gets the meshes' own lines only
    assert "live_items True" in out
