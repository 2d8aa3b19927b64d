"""Tests of STEP/IGES obstacles (crobots_drake.workcell.geometry.step).

The files are written by OpenCascade itself (cad_write, BRepPrimAPI_MakeBox
and MakeCylinder), so the references are independent of the reader: the
boxes' dimensions and the cylinder's radius as given to OpenCascade, the
names and sRGB colours written, the inch (25.4 mm) of a file written in
inches (its text is checked too), and for the certified check the same box
given as a ``box:`` primitive (Drake's analytic Box).
"""

import re

import numpy as np
import pytest
import trimesh

pytest.importorskip("OCP")

from crobots_drake.collision import CertifiedChecker  # noqa: E402
from crobots_drake.errors import WorkcellError  # noqa: E402
from crobots_drake.workcell.geometry.cad_write import (  # noqa: E402
    box_mm, cut, cylinder_mm, write_cad_assembly)
from crobots_drake.workcell.geometry.step import (  # noqa: E402
    read_cad_assembly, select_parts, unique_names)
from crobots_drake.workcell.scene import MakeScene  # noqa: E402

from conftest import assert_one_line_error, crobots  # noqa: E402

BOX_MM = (100.0, 200.0, 300.0)
ASSEMBLY = [("table", box_mm((500, 400, 20)), (0.55, 0.40, 0.25)),
            ("bolt", cylinder_mm(5, 30, (100, 0, 20)), (1.0, 0.0, 0.0)),
            ("bolt", cylinder_mm(5, 30, (200, 0, 20)), None),
            ("", box_mm((50, 50, 50), (300, 100, 20)), (0.0, 0.0, 1.0))]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The CAD files of the tests (written once) and a cache folder."""
    root = tmp_path_factory.mktemp("step")
    out = {"root": root, "cache": root / "cache"}
    out["box"] = write_cad_assembly(root / "box.step", [("box", box_mm(BOX_MM), None)])
    out["assembly"] = write_cad_assembly(root / "assembly.stp", ASSEMBLY)
    out["inch"] = write_cad_assembly(root / "inch.step",
                                     [("block", box_mm((25.4, 50.8, 76.2)), None)], unit="INCH")
    out["iges"] = write_cad_assembly(root / "parts.igs", ASSEMBLY[:2])
    return out


def _mesh(part):
    return trimesh.load(part.obj, force="mesh", process=False)


def test_a_box_written_in_mm_reads_back_in_metres(files):
    assembly = read_cad_assembly(path=files["box"], cache_dir=files["cache"])
    assert assembly.format == "STEP" and assembly.units == ("millimetre",)
    (part,) = assembly.parts
    mesh = _mesh(part)
    size_m = 1e-3 * np.array(BOX_MM)
    # Every vertex is a corner of the 0.1 x 0.2 x 0.3 m box, all 8 are there.
    corners = {tuple(c) for c in np.round(mesh.vertices / size_m, 9)}
    assert corners == {(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)}
    np.testing.assert_allclose(mesh.bounds, [[0, 0, 0], size_m], atol=1e-12)
    merged = trimesh.Trimesh(mesh.vertices, mesh.faces)  # merge the faces' own vertices
    assert merged.is_watertight
    assert merged.volume == pytest.approx(np.prod(size_m), rel=1e-9)  # outward winding: > 0
    assert part.triangles == 12


def test_an_assembly_keeps_its_names_and_colours(files):
    assembly = read_cad_assembly(path=files["assembly"], cache_dir=files["cache"])
    # Repeated names are numbered, an unnamed solid takes the file's name.
    assert assembly.names == ["table", "bolt", "bolt_2", "assembly"]
    colors = [part.color for part in assembly.parts]
    for (_, _, rgb), color in zip(ASSEMBLY, colors):
        if rgb is None:
            assert color is None
        else:
            np.testing.assert_allclose(color, (*rgb, 1.0), atol=1e-6)
    # Each part where it was drawn: the second bolt's axis at x = 200 mm.
    bolt2 = _mesh(assembly.parts[2])
    np.testing.assert_allclose(bolt2.bounds[:, 2], [0.020, 0.050], atol=1e-12)
    np.testing.assert_allclose(bolt2.bounds.mean(axis=0)[:2], [0.200, 0.0], atol=1e-4)


def test_unique_names_numbers_repeats_in_order():
    assert unique_names(["a", "a", None, "a_2", "a"], fallback="f") == \
        ["a", "a_2", "f", "a_2_2", "a_3"]
    assert unique_names(["Open CASCADE STEP translator 8.0 1"], fallback="f") == ["f"]


def test_parts_and_exclude_select_by_name(files):
    assembly = read_cad_assembly(path=files["assembly"], cache_dir=files["cache"])
    assert [p.name for p in select_parts(assembly, parts=["bolt_2", "table"])] == \
        ["table", "bolt_2"]  # file order
    assert [p.name for p in select_parts(assembly, exclude=["bolt", "bolt_2"])] == \
        ["table", "assembly"]
    assert [p.name for p in select_parts(assembly, parts=["bolt", "table"],
                                         exclude=["table"])] == ["bolt"]
    with pytest.raises(WorkcellError, match=r"unknown part 'screw' of assembly\.stp; its "
                                            r"parts are: table, bolt, bolt_2, assembly"):
        select_parts(assembly, parts=["screw"])
    with pytest.raises(WorkcellError, match="no part of assembly.stp is left"):
        select_parts(assembly, parts=["table"], exclude=["table"])


def test_a_step_file_in_inches_is_scaled_by_its_unit(files):
    text = files["inch"].read_text()
    # The file itself is in inches: the unit, and the 3 in side as "3.".
    assert re.search(r"CONVERSION_BASED_UNIT\('INCH'", text)
    assert re.search(r"CARTESIAN_POINT\('',\(0\.,0\.,3\.\)\)", text)
    assembly = read_cad_assembly(path=files["inch"], cache_dir=files["cache"])
    assert assembly.units == ("INCH",)
    mesh = _mesh(assembly.parts[0])
    np.testing.assert_allclose(mesh.bounds, [[0, 0, 0], [0.0254, 0.0508, 0.0762]],
                               atol=1e-12)


def test_an_iges_file_in_inches_is_scaled_by_its_unit(files):
    path = write_cad_assembly(files["root"] / "inch.iges",
                              [("block", box_mm((25.4, 50.8, 76.2)), None)], unit="INCH")
    assert re.search(r",4HINCH,", path.read_text())     # the global section's unit
    assembly = read_cad_assembly(path=path, cache_dir=files["cache"])
    assert assembly.units == ("INCH",)
    np.testing.assert_allclose(_mesh(assembly.parts[0]).bounds,
                               [[0, 0, 0], [0.0254, 0.0508, 0.0762]], atol=1e-9)


@pytest.mark.parametrize("tolerance_mm", [0.05, 0.5, 2.0])
def test_a_cylinder_tessellation_stays_within_the_tolerance(files, tolerance_mm):
    r_mm, h_mm = 50.0, 100.0
    path = files["root"] / "cylinder.step"
    if not path.exists():
        write_cad_assembly(path, [("cylinder", cylinder_mm(r_mm, h_mm), None)])
    (part,) = read_cad_assembly(path=path, tolerance_mm=tolerance_mm,
                                cache_dir=files["cache"]).parts
    mesh = _mesh(part)
    r, h, tol = 1e-3 * r_mm, 1e-3 * h_mm, 1e-3 * tolerance_mm
    # Vertices lie on the true surface (side or caps).
    rho = np.hypot(mesh.vertices[:, 0], mesh.vertices[:, 1])
    z = mesh.vertices[:, 2]
    on_side = np.abs(rho - r) < 1e-9
    on_caps = (np.abs(z) < 1e-12) | (np.abs(z - h) < 1e-12)
    assert np.all(on_side | on_caps)
    # Points sampled on every triangle: their distance to the true surface
    # (a point inside: to the side r - rho or to a cap) is at most tol.
    rng = np.random.default_rng(7)
    w = rng.dirichlet(np.ones(3), size=64)                        # (64, 3)
    points = np.einsum("sk,tkd->tsd", w, mesh.triangles).reshape(-1, 3)
    mids = mesh.triangles.mean(axis=1)
    points = np.vstack([points, mids, 0.5 * (mesh.triangles[:, 0] + mesh.triangles[:, 1])])
    rho = np.hypot(points[:, 0], points[:, 1])
    assert np.all(rho <= r + 1e-9)                                # chords lie inside
    depth = np.minimum(r - rho, np.minimum(points[:, 2], h - points[:, 2]))
    assert depth.max() <= tol + 1e-9
    # The tolerance is what limits it (not a far finer mesh): the worst chord
    # sags at least a tenth of the tolerance, or the angular limit (0.5 rad)
    # governs: sagitta r (1 - cos 0.25).
    assert depth.max() >= min(0.1 * tol, 0.5 * r * (1 - np.cos(0.25)))


def test_an_iges_file_reads_its_solids(files):
    assembly = read_cad_assembly(path=files["iges"], cache_dir=files["cache"])
    assert assembly.format == "IGES"
    assert assembly.names == ["table", "bolt"]
    np.testing.assert_allclose(assembly.parts[0].color, (0.55, 0.40, 0.25, 1.0), atol=1e-6)
    mesh = _mesh(assembly.parts[0])
    np.testing.assert_allclose(mesh.bounds, [[0, 0, 0], [0.5, 0.4, 0.02]], atol=1e-9)
    bolt = trimesh.Trimesh(*(lambda m: (m.vertices, m.faces))(_mesh(assembly.parts[1])))
    # A tessellated cylinder's volume is a little less than pi r^2 h.
    assert bolt.volume == pytest.approx(np.pi * 0.005 ** 2 * 0.030, rel=0.02)
    assert bolt.volume < np.pi * 0.005 ** 2 * 0.030


def test_a_second_read_comes_from_the_cache(files, capfd):
    first = read_cad_assembly(path=files["box"], tolerance_mm=0.25, cache_dir=files["cache"])
    err = capfd.readouterr().err        # progress lines (stderr is not a terminal here)
    assert err.splitlines() == ["crobots: reading box.step (STEP)...",
                                "crobots: tessellating box.step (STEP): 1 solids"]
    again = read_cad_assembly(path=files["box"], tolerance_mm=0.25, cache_dir=files["cache"])
    assert again.cached and not first.cached
    assert [p.obj for p in again.parts] == [p.obj for p in first.parts]
    assert capfd.readouterr().err == ""       # no reader ran: no progress line


def _broken(files, name, data):
    path = files["root"] / name
    path.write_bytes(data)
    return path


def test_broken_files_are_one_line_errors_naming_the_file(files):
    good = files["box"].read_bytes()
    truncated = _broken(files, "truncated.step", good[:len(good) // 2])
    with pytest.raises(WorkcellError, match=r"cannot read STEP file .*truncated\.step: the "
                                            r"STEP reader returned IFSelect_RetFail: .*Line \d+"):
        read_cad_assembly(path=truncated, cache_dir=files["cache"])
    garbage = _broken(files, "garbage.stp",
                      np.random.default_rng(3).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    with pytest.raises(WorkcellError, match=r"cannot read STEP file .*garbage\.stp"):
        read_cad_assembly(path=garbage, cache_dir=files["cache"])
    empty = _broken(files, "no_solid.step", re.sub(
        rb"DATA;.*ENDSEC;", b"DATA;\n#1 = CARTESIAN_POINT('',(0.,0.,0.));\nENDSEC;",
        good, flags=re.S))
    with pytest.raises(WorkcellError, match=r"STEP file .*no_solid\.step has no shape to use "
                                            r"as an obstacle: none of its 1 entities"):
        read_cad_assembly(path=empty, cache_dir=files["cache"])


def test_a_reader_crash_is_an_error_naming_the_root_entity(files):
    # A 2-D point where the box's geometry needs a 3-D one: OpenCascade 8.0
    # crashes on it (SIGSEGV); the child dies, not the test.
    text = files["box"].read_text()
    points = re.findall(r"^(#\d+) = CARTESIAN_POINT\('',\(([^)]*)\)\);$", text, flags=re.M)
    number, _ = [p for p in points if p[1].count(",") == 2][2]
    bad = re.sub(rf"^{number} = CARTESIAN_POINT\('',\([^)]*\)\);$",
                 f"{number} = CARTESIAN_POINT('',(0.,0.));", text, flags=re.M)
    path = _broken(files, "flat_point.step", bad.encode())
    with pytest.raises(WorkcellError, match=r"cannot read STEP file .*flat_point\.step") as e:
        read_cad_assembly(path=path, cache_dir=files["cache"])
    if "crashed" in str(e.value):
        assert re.search(r"root entity #\d+ \(StepBasic_ProductDefinition\)", str(e.value))


# --------------------------------------------------------------------------- #
# In a cell: bodies per part, the certified check, the CLI.
# --------------------------------------------------------------------------- #
CELL = """\
name: step_test
robot:
  spec:
    configuration: revolute
    dimensions: {{base_height: 0.5, link1: 0.5, link2: 0.45}}
  tool: {{p_WristTcp: [0, 0, 0.10], mass: 0.2}}
obstacles:
{obstacles}
"""
BLOCK_MM = (200.0, 300.0, 250.0)
X_WO = "{translation: [0.6, 0.1, 0.3], rotation: !Rpy {deg: [0, 0, 30]}}"


def _cell(folder, obstacles):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "workcell.yaml").write_text(CELL.format(obstacles=obstacles))
    return folder


@pytest.fixture(scope="module")
def block_scenes(files):
    """The same block as a STEP part (centred on its frame, mm) and as ``box:``."""
    root = files["root"]
    sx, sy, sz = BLOCK_MM
    (root / "cells" / "step").mkdir(parents=True)
    write_cad_assembly(root / "cells" / "step" / "block.step",
                       [("block", box_mm(BLOCK_MM, (-sx / 2, -sy / 2, -sz / 2)), (0.2, 0.5, 0.8))])
    step = _cell(root / "cells" / "step",
                 f"  - name: jig\n    mesh: {{file: block.step}}\n    X_WO: {X_WO}")
    box = _cell(root / "cells" / "box",
                f"  - name: jig\n    box: {{size: [{sx / 1e3}, {sy / 1e3}, {sz / 1e3}]}}\n"
                f"    X_WO: {X_WO}")
    return (MakeScene(workcell=step, cache_dir=files["cache"]),
            MakeScene(workcell=box, cache_dir=files["cache"]))


def test_a_step_part_is_a_body_named_after_the_obstacle_and_part(block_scenes):
    step, _ = block_scenes
    body = step.plant.GetBodyByName("jig/block")
    assert len(step.plant.GetCollisionGeometriesForBody(body)) == 1   # a box: convex
    assert [m.name for m in step.meshes] == ["jig/block"]
    assert step.meshes[0].method == "convex"
    inspector = step.scene_graph.model_inspector()
    from pydrake.geometry import Role
    (visual,) = [g for g in inspector.GetGeometries(step.plant.GetBodyFrameIdOrThrow(
        body.index()), Role.kIllustration)]
    rgba = inspector.GetIllustrationProperties(visual).GetProperty("phong", "diffuse")
    np.testing.assert_allclose([rgba.r(), rgba.g(), rgba.b()], [0.2, 0.5, 0.8], atol=1e-6)


def test_the_certified_check_sees_a_step_box_like_the_box_primitive(block_scenes):
    step, box = block_scenes
    checkers = [CertifiedChecker(robot_model_instance=s.robot_instance, diagram=s.diagram,
                                 clearance_tolerance=1e-3) for s in (step, box)]
    rng = np.random.default_rng(11)
    qs = [np.zeros(3), np.array([0.2, 0.6, 0.9]), np.array([0.1, 1.1, -0.3])]
    qs += list(rng.uniform([-0.6, -0.3, -1.0], [0.6, 1.2, 1.5], size=(3, 3)))
    distances = []
    for q in qs:
        a, b = (c.clearance(q) for c in checkers)
        assert a.distance == pytest.approx(b.distance, abs=1e-6), q
        names = {a.body_a, a.body_b}
        if "jig/block" in names:
            assert {b.body_a, b.body_b} == (names - {"jig/block"}) | {"jig"}
        distances.append(b.distance)
    assert min(distances) < 0.1           # some poses come close to the block


def test_mounted_on_and_allowed_collisions_take_the_obstacle_or_a_part(files):
    folder = files["root"] / "cells" / "allowed"
    folder.mkdir(parents=True)
    write_cad_assembly(folder / "stand.step",
                       [("plate", box_mm((400, 400, 20), (-200, -200, -20)), None),
                        ("rail", box_mm((20, 400, 20), (300, -200, 0)), None)])
    text = CELL.format(obstacles="  - name: stand\n    mesh: {file: stand.step}")
    text = text.replace("obstacles:", "  mounted_on: [stand]\nobstacles:")
    text += "allowed_collisions:\n  - [base_link, stand/rail]\n"
    (folder / "workcell.yaml").write_text(text)
    scene = MakeScene(workcell=folder, cache_dir=files["cache"])
    plant, inspector = scene.plant, scene.scene_graph.model_inspector()
    from crobots_drake.robot.files import root_body
    base = plant.GetCollisionGeometriesForBody(root_body(plant, scene.robot_instance))
    for part in ("stand/plate", "stand/rail"):
        for g in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(part)):
            assert all(inspector.CollisionFiltered(b, g) for b in base)


def test_config_refuses_step_keys_elsewhere_and_scale_on_step(files):
    from crobots_drake.workcell.config import load_workcell
    folder = files["root"] / "cells" / "keys"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "box.step").write_bytes(files["box"].read_bytes())
    from conftest import WORKCELLS
    (folder / "tray.stl").write_bytes((WORKCELLS / "meshes" / "fixture_tray_mm.stl").read_bytes())
    cases = [("{file: tray.stl, scale: 0.001, parts: [a]}", r"mesh\.parts: parts is for a STEP"),
             ("{file: box.step, scale: 0.001}", r"mesh\.scale: a STEP or IGES file gives"),
             ("{file: box.step, tolerance_mm: 0}", r"mesh\.tolerance_mm: tolerance_mm 0"),
             ("{file: box.step, exclude: [a, a]}", r"mesh\.exclude\[1\]: part 'a' is listed")]
    for mesh, message in cases:
        _cell(folder, f"  - name: jig\n    mesh: {mesh}")
        with pytest.raises(WorkcellError, match=r"workcell\.yaml:\d+: .*" + message):
            load_workcell(folder)
    _cell(folder, "  - name: jig\n    mesh: {file: box.step, parts: [box, lid]}")
    with pytest.raises(WorkcellError, match=r"workcell\.yaml:\d+: obstacles\[0\]\.mesh\."
                                            r"parts\[1\]: unknown part 'lid' of box\.step; "
                                            r"its parts are: box"):
        MakeScene(workcell=folder, cache_dir=files["cache"])


@pytest.mark.parametrize("kind", ["truncated", "garbage", "empty"])
def test_the_cli_exits_2_naming_a_broken_step_file(files, kind, tmp_path):
    good = files["box"].read_bytes()
    data = {"truncated": good[: len(good) // 3],
            "garbage": b"\x00\xff" * 999 + b"ISO-10303-21;\nnot a step file\n",
            "empty": b""}[kind]
    folder = _cell(tmp_path / kind, "  - name: jig\n    mesh: {file: cell.step}")
    (folder / "cell.step").write_bytes(data)
    proc = crobots("home", folder)
    err = assert_one_line_error(proc, status=2)
    assert "cell.step" in err and "mesh.file" in err, err
    assert re.search(r"cannot read STEP file|has no shape", err), err


def test_non_convex_parts_are_decomposed_side_by_side_then_read_from_one_index(
        files, monkeypatch, capfd):
    from scipy.spatial import ConvexHull
    folder = files["root"] / "cells" / "trays"
    folder.mkdir(parents=True)

    def tray(x_mm):   # 200 x 150 x 100 mm, an open pocket 120 x 90 x 70 mm deep
        return cut(box_mm((200, 150, 100), (x_mm, 0, 0)),
                   box_mm((120, 90, 80), (x_mm + 40, 30, 30)))

    write_cad_assembly(folder / "trays.step", [("left", tray(0), None),
                                               ("right", tray(300), None)])
    _cell(folder, "  - name: trays\n    mesh: {file: trays.step}\n"
                  "    X_WO: {translation: [0.5, -0.1, 0.0]}")
    monkeypatch.setenv("CROBOTS_DECOMPOSITION_WORKERS", "2")
    cache = files["root"] / "cache-trays"
    scene = MakeScene(workcell=folder, cache_dir=cache)
    err = capfd.readouterr().err
    assert err.count("crobots: decomposing trays/") == 2, err
    reports = {m.name: m for m in scene.meshes}
    assert set(reports) == {"trays/left", "trays/right"}
    plant, inspector = scene.plant, scene.scene_graph.model_inspector()

    def pieces(body):
        return [inspector.GetShape(g).source().path()
                for g in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(body))]

    for name, x0 in (("trays/left", 0.0), ("trays/right", 0.3)):
        report = reports[name]
        assert report.method == "coacd" and report.pieces >= 2 and not report.cached
        assert report.deficit <= report.pad + 1e-12     # the pieces contain the tray
        # The pocket stays open: its centre (35 mm from the floor, 45 mm from
        # the nearest wall) lies outside every piece (part coordinates, m).
        centre = np.array([x0 + 0.100, 0.075, 0.065])
        for path in pieces(name):
            eq = ConvexHull(trimesh.load(path, force="mesh").vertices).equations
            assert np.max(eq[:, :3] @ centre + eq[:, 3]) > 0.02, path
    # Loaded again: every part from the index, the same piece files, nothing decomposed.
    again = MakeScene(workcell=folder, cache_dir=cache)
    assert "decomposing" not in capfd.readouterr().err
    assert all(m.cached for m in again.meshes)
    assert [(m.name, m.pieces) for m in again.meshes] == \
        [(m.name, m.pieces) for m in scene.meshes]
    again_plant = again.plant
    for name in reports:
        assert [again.scene_graph.model_inspector().GetShape(g).source().path()
                for g in again_plant.GetCollisionGeometriesForBody(
                    again_plant.GetBodyByName(name))] == pieces(name)


def test_decompose_false_makes_each_part_its_hull(files):
    folder = files["root"] / "cells" / "hulls"
    folder.mkdir(parents=True)
    (folder / "assembly.stp").write_bytes(files["assembly"].read_bytes())
    _cell(folder, "  - name: kit\n    mesh: {file: assembly.stp, decompose: false, "
                  "exclude: [assembly]}")
    scene = MakeScene(workcell=folder, cache_dir=files["cache"])
    assert [m.name for m in scene.meshes] == ["kit/table", "kit/bolt", "kit/bolt_2"]
    assert {m.method for m in scene.meshes} == {"hull (decompose: false)"}
    assert all(m.file.endswith(f"assembly.stp#{m.name[4:]}") for m in scene.meshes)
    plant = scene.plant
    for m in scene.meshes:
        assert len(plant.GetCollisionGeometriesForBody(plant.GetBodyByName(m.name))) == 1
    with pytest.raises(RuntimeError):
        plant.GetBodyByName("kit/assembly")   # excluded


def test_assembly_instances_compose_their_locations_and_keep_instance_names(files):
    # An XCAF assembly: a "cell" holding a "frame" (at y = 1000 mm) that holds
    # three instances of one "bracket" product at x = 0, 500, 1000 mm; the
    # second instance has a name of its own.
    from OCP.gp import gp_Trsf, gp_Vec
    from OCP.Quantity import Quantity_Color, Quantity_TOC_sRGB
    from OCP.STEPCAFControl import STEPCAFControl_Writer
    from OCP.STEPControl import STEPControl_StepModelType
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDocStd import TDocStd_Document
    from OCP.TopLoc import TopLoc_Location
    from OCP.XCAFDoc import XCAFDoc_ColorType, XCAFDoc_DocumentTool

    def name(label, text):
        TDataStd_Name.Set_s(label, TCollection_ExtendedString(text))

    def moved(x, y):
        t = gp_Trsf()
        t.SetTranslation(gp_Vec(x, y, 0.0))
        return TopLoc_Location(t)

    doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
    XCAFDoc_DocumentTool.SetLengthUnit_s(doc, 1e-3)
    shapes = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    bracket = shapes.AddShape(box_mm((100, 50, 20)), False)
    name(bracket, "bracket")
    XCAFDoc_DocumentTool.ColorTool_s(doc.Main()).SetColor(
        bracket, Quantity_Color(0.1, 0.2, 0.3, Quantity_TOC_sRGB),
        XCAFDoc_ColorType.XCAFDoc_ColorSurf)
    frame = shapes.NewShape()
    name(frame, "frame")
    for k, x in enumerate((0.0, 500.0, 1000.0)):
        component = shapes.AddComponent(frame, bracket, moved(x, 0.0))
        if k == 1:
            name(component, "bracket_left")
    cell = shapes.NewShape()
    name(cell, "cell")
    shapes.AddComponent(cell, frame, moved(0.0, 1000.0))
    shapes.UpdateAssemblies()
    writer = STEPCAFControl_Writer()
    writer.SetNameMode(True)
    writer.SetColorMode(True)
    assert writer.Transfer(doc, STEPControl_StepModelType.STEPControl_AsIs)
    path = files["root"] / "instances.step"
    writer.Write(str(path))

    assembly = read_cad_assembly(path=path, cache_dir=files["cache"])
    assert assembly.names == ["bracket", "bracket_left", "bracket_2"]
    for part, x in zip(assembly.parts, (0.0, 0.5, 1.0)):
        np.testing.assert_allclose(_mesh(part).bounds,
                                   [[x, 1.0, 0.0], [x + 0.1, 1.05, 0.02]], atol=1e-12)
        np.testing.assert_allclose(part.color, (0.1, 0.2, 0.3, 1.0), atol=1e-6)


def test_a_failed_entity_is_warned_about_by_number_also_from_the_cache(files, capfd):
    # The box's first point removed: the entity that refers to it fails the
    # reader's check; the solid is still read.
    text = files["box"].read_text()
    first = re.search(r"^#\d+ = CARTESIAN_POINT\(.*\);\n", text, flags=re.M)
    path = _broken(files, "dangling.step", (text[:first.start()] + text[first.end():]).encode())
    warning = (r"crobots: warning: STEP file .*dangling\.step: the reader reports entity "
               r"#\d+: .+ \(read anyway\)")
    cold = read_cad_assembly(path=path, cache_dir=files["cache"])
    assert re.search(warning, capfd.readouterr().err)
    assert cold.names == ["box"]
    again = read_cad_assembly(path=path, cache_dir=files["cache"])
    assert again.cached and re.search(warning, capfd.readouterr().err)


def test_an_assembly_of_many_parts_shows_one_progress_line_for_its_decomposition(
        files, monkeypatch, capfd):
    folder = files["root"] / "cells" / "many"
    folder.mkdir(parents=True)
    write_cad_assembly(folder / "many.step", [(f"block{k}", box_mm((30, 30, 30), (50 * k, 0, 0)),
                                               None) for k in range(20)])
    _cell(folder, "  - name: many\n    mesh: {file: many.step}")
    monkeypatch.setenv("CROBOTS_DECOMPOSITION_WORKERS", "2")
    capfd.readouterr()
    scene = MakeScene(workcell=folder, cache_dir=files["cache"])
    err = capfd.readouterr().err.splitlines()
    assert "crobots: decomposing many: 20 parts, 2 at a time" in err, err
    assert [m.name for m in scene.meshes] == [f"many/block{k}" for k in range(20)]  # file order
    for k in (0, 19):   # a box: one convex piece
        body = scene.plant.GetBodyByName(f"many/block{k}")
        assert len(scene.plant.GetCollisionGeometriesForBody(body)) == 1


def test_a_part_too_small_for_a_cell_is_refused_naming_the_exclude_that_fixes_it(files):
    path = write_cad_assembly(files["root"] / "shim.step",
                              [("plate", box_mm((100, 100, 10)), None),
                               ("shim", box_mm((0.05, 0.05, 0.05), (10, 10, 10)), None)])
    assembly = read_cad_assembly(path=path, cache_dir=files["cache"])
    assert [p.size for p in assembly.parts] == pytest.approx([0.1, 5e-5], rel=1e-9)
    with pytest.raises(WorkcellError, match=r"part 'shim' of shim\.step is 0\.05 mm across, "
                                            r"outside the 0\.1 mm to 50 m .* exclude: \[shim\]"):
        select_parts(assembly)
    assert [p.name for p in select_parts(assembly, exclude=["shim"])] == ["plate"]
