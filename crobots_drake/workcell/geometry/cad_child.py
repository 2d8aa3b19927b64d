"""The OpenCascade side of STEP/IGES import, run in a child process.

OpenCascade (``cadquery-ocp``'s ``OCP``) can crash the interpreter on a
malformed file (a 2-D point where a 3-D one is expected is a segmentation
fault in 8.0), and prints its messages on the C++ standard output. So
:mod:`.step` runs this module's :func:`_cad_child_main` in a child process
(``python -c``) whose file descriptor 1 goes to a log file: a crash or a
parse error becomes a one-line error naming the file (exit 2), never a
traceback or a dead process.

The child reads the file through XCAF (``STEPCAFControl_Reader`` or
``IGESCAFControl_Reader``, names and colours on), the document's length unit
set to mm (OpenCascade converts the file's own unit, read from the file, to
it), walks the assembly tree (references, their locations composed), makes
each solid a part named after its instance or product label, tessellates it
(``BRepMesh_IncrementalMesh``, linear deflection = ``tolerance_mm``) and
writes the triangles in metres to an ``.npz``. Progress (solids tessellated)
goes to a small JSON file the parent polls.
"""

import json
import os
import sys

import numpy as np

#: Angular deflection of the tessellation (rad): with the linear deflection,
#: the mesh follows a curved face closely at every size.
ANGULAR_DEFLECTION_RAD = 0.5


def _write_json(path, value):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(value, f)
    os.replace(tmp, path)


def _silence_and_log(log_path):
    """Sends C++ stdout (OpenCascade's messages) to ``log_path``."""
    sys.stdout.flush()
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.dup2(fd, 1)
    os.close(fd)


def _label_name(label):
    from OCP.TDataStd import TDataStd_Name
    attr = TDataStd_Name()
    if label.FindAttribute(TDataStd_Name.GetID_s(), attr):
        text = attr.Get().ToExtString().strip()
        # OpenCascade names an unnamed instance after its label path "=>[0:1:1:2]".
        if text and not text.startswith("=>"):
            return text
    return None


def _label_color(color_tool, label, shape=None):
    """(r, g, b, a) of a label (surface, then generic colour), else None."""
    from OCP.Quantity import Quantity_ColorRGBA, Quantity_TypeOfColor
    from OCP.XCAFDoc import XCAFDoc_ColorTool, XCAFDoc_ColorType
    rgba = Quantity_ColorRGBA()
    for kind in (XCAFDoc_ColorType.XCAFDoc_ColorSurf, XCAFDoc_ColorType.XCAFDoc_ColorGen):
        found = (XCAFDoc_ColorTool.GetColor_s(label, kind, rgba) if label is not None
                 else color_tool.GetColor(shape, kind, rgba))
        if found:
            # A STEP file's COLOUR_RGB is sRGB, as a CAD program shows it and
            # as Drake's illustration colours are; OpenCascade keeps linear RGB.
            r, g, b = rgba.GetRGB().Values(Quantity_TypeOfColor.Quantity_TOC_sRGB)
            return (float(r), float(g), float(b), float(rgba.Alpha()))
    return None


def _solids(doc):
    """[(name or None, colour or None, located TopoDS_Solid or faces shape)].

    Walks the free shapes of the document: an assembly's components are
    visited with their locations composed; each solid of a simple shape is
    one entry. A simple shape without solids but with faces (a surface
    model, common in IGES) is one entry of its faces.
    """
    from OCP.collections import Sequence_TDF_Label
    from OCP.TDF import TDF_Label
    from OCP.TopAbs import TopAbs_FACE, TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.XCAFDoc import XCAFDoc_DocumentTool, XCAFDoc_ShapeTool

    shape_tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    color_tool = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    out = []

    def visit(label, location, name, color, depth):
        if depth > 64:
            return
        if XCAFDoc_ShapeTool.IsReference_s(label):
            referred = TDF_Label()
            XCAFDoc_ShapeTool.GetReferredShape_s(label, referred)
            here = location.Multiplied(XCAFDoc_ShapeTool.GetLocation_s(label))
            visit(referred, here, _label_name(label) or name,
                  _label_color(color_tool, label) or color, depth + 1)
            return
        own_name = name or _label_name(label)
        own_color = color or _label_color(color_tool, label)
        if XCAFDoc_ShapeTool.IsAssembly_s(label):
            components = Sequence_TDF_Label()
            XCAFDoc_ShapeTool.GetComponents_s(label, components, False)
            for i in range(1, components.Length() + 1):
                # A component's own name wins over the assembly's.
                visit(components.Value(i), location, None, own_color, depth + 1)
            return
        shape = XCAFDoc_ShapeTool.GetShape_s(label)
        if shape.IsNull():
            return
        if not location.IsIdentity():
            shape = shape.Moved(location)
        explorer = TopExp_Explorer(shape, TopAbs_SOLID)
        found = False
        while explorer.More():
            solid = explorer.Current()
            out.append((own_name, _label_color(color_tool, None, solid) or own_color,
                        solid))
            found = True
            explorer.Next()
        if not found and TopExp_Explorer(shape, TopAbs_FACE).More():
            out.append((own_name, own_color, shape))

    free = Sequence_TDF_Label()
    shape_tool.GetFreeShapes(free)
    for i in range(1, free.Length() + 1):
        visit(free.Value(i), TopLoc_Location(), None, None, 0)
    return out


def _triangles_mm(shape, tolerance_mm):
    """(vertices (V, 3) mm, faces (F, 3)) of a shape's tessellation, outward."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    BRepMesh_IncrementalMesh(shape, tolerance_mm, False, ANGULAR_DEFLECTION_RAD, False)
    vertices, faces, base = [], [], 0
    explorer = TopExp_Explorer(shape, TopAbs_FACE)
    while explorer.More():
        face = TopoDS.Face(explorer.Current())
        explorer.Next()
        location = TopLoc_Location()
        poly = BRep_Tool.Triangulation_s(face, location)
        if poly is None or poly.NbTriangles() == 0:
            continue
        trsf = location.Transformation()
        nodes = []
        for i in range(1, poly.NbNodes() + 1):
            p = poly.Node(i).Transformed(trsf)
            nodes.append((p.X(), p.Y(), p.Z()))
        tris = np.array([poly.Triangle(i).Get() for i in range(1, poly.NbTriangles() + 1)],
                        dtype=np.int64) - 1
        if face.Orientation() == TopAbs_REVERSED:
            tris = tris[:, ::-1]
        vertices.append(np.asarray(nodes, dtype=float))
        faces.append(tris + base)
        base += len(nodes)
    if not faces:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    return np.concatenate(vertices), np.concatenate(faces)


def _xs(reader):
    """The XSControl_Reader of a CAF reader (STEP wraps one, IGES is one)."""
    return reader.Reader() if hasattr(reader, "Reader") else reader


def _file_units(kind, reader):
    """The file's own length unit names (informative), [] when unknown."""
    try:
        if kind == "step":
            from OCP.collections import Sequence_TCollection_AsciiString as Names
            lengths, angles, solid_angles = Names(), Names(), Names()
            reader.Reader().FileUnits(lengths, angles, solid_angles)
            return sorted({lengths.Value(i).ToCString()
                           for i in range(1, lengths.Length() + 1)})
        model = reader.IGESModel()
        if model is not None:
            return [model.GlobalSection().UnitName().ToCString()]
    except Exception:  # the unit names are only reported, never used
        pass
    return []


def _parse_failures(kind, reader):
    """['entity #n: message', ...] of the reader's check list (fails only)."""
    out = []
    try:
        checks = _xs(reader).WS().ModelCheckList(False)
        checks.Start()
        while checks.More() and len(out) < 3:
            check = checks.Value()
            if check.HasFailed():
                number = checks.Number()
                text = check.CFail(1, True)
                if number > 0:
                    out.append(f"entity #{number}: {text}")
                elif "NOT AVAILABLE" not in text:  # "DATA NOT AVAILABLE FOR CHECK"
                    out.append(text)
            checks.Next()
    except Exception:
        pass
    return out


def read_cad(*, path, kind, tolerance_mm, progress=None):
    """Reads a STEP or IGES file into parts (in this process; see module doc).

    Returns
    -------
    dict
        ``status`` ("ok" or "error"), ``message`` (error), ``units`` (the
        file's length unit names), ``parts``: list of ``(name, rgba or None,
        vertices (V, 3) m, faces (F, 3))``.
    """
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    if kind == "step":
        from OCP.STEPCAFControl import STEPCAFControl_Reader as Reader
    else:
        from OCP.IGESCAFControl import IGESCAFControl_Reader as Reader
    reader = Reader()
    reader.SetNameMode(True)
    reader.SetColorMode(True)
    status = reader.ReadFile(str(path))
    if status != IFSelect_ReturnStatus.IFSelect_RetDone:
        return {"status": "error", "stage": "read", "reader_status": status.name,
                "failures": _parse_failures(kind, reader)}
    units = _file_units(kind, reader)
    failures = _parse_failures(kind, reader)
    roots = int(reader.NbRootsForTransfer())
    model = _xs(reader).Model()
    entities = int(model.NbEntities()) if model is not None else 0
    if roots == 0:
        return {"status": "error", "stage": "roots", "entities": entities,
                "failures": failures, "units": units}
    if progress:
        progress({"stage": "transfer", "roots": roots})
    doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
    XCAFDoc_DocumentTool.SetLengthUnit_s(doc, 0.001)  # shapes in mm
    if not reader.Transfer(doc):
        return {"status": "error", "stage": "transfer", "entities": entities,
                "failures": failures, "units": units}
    solids = _solids(doc)
    parts = []
    for k, (name, color, shape) in enumerate(solids):
        if progress and (k % 20 == 0 or k + 1 == len(solids)):
            progress({"stage": "tessellate", "done": k, "total": len(solids)})
        vertices, faces = _triangles_mm(shape, tolerance_mm)
        if len(faces):
            parts.append((name, color, 1e-3 * vertices, faces))
    return {"status": "ok", "units": units, "failures": failures, "parts": parts,
            "solids": len(solids)}


def diagnose_transfer(*, path, kind, progress):
    """Translates a file root by root (no XCAF), reporting each root's entity
    number through ``progress`` before translating it: run after a crash, the
    last report names the entity the reader crashed on."""
    if kind == "step":
        from OCP.STEPControl import STEPControl_Reader as Reader
    else:
        from OCP.IGESControl import IGESControl_Reader as Reader
    reader = Reader()
    reader.ReadFile(str(path))
    model = reader.Model()
    # Interface_InterfaceModel.Number of a wrapped handle gives 0 in OCP 8.0;
    # while the wrappers are alive, pybind11 gives the same wrapper for the
    # same C++ entity, so they are found by identity.
    alive = [model.Value(i) for i in range(1, model.NbEntities() + 1)] if model else []
    numbers = {id(entity): i for i, entity in enumerate(alive, start=1)}
    for i in range(1, reader.NbRootsForTransfer() + 1):
        entity = reader.RootForTransfer(i)
        progress({"stage": "diagnose", "root": i, "entity": numbers.get(id(entity), 0),
                  "type": entity.DynamicType().Name() if entity is not None else ""})
        reader.TransferRoot(i)
    return {"status": "ok"}


def _cad_child_main():
    """Entry point: ``<args.json>`` on argv (path, kind, tolerance_mm, out, log, progress)."""
    with open(sys.argv[1]) as f:
        args = json.load(f)
    _silence_and_log(args["log"])

    def progress(state):
        _write_json(args["progress"], state)

    if args.get("diagnose"):
        result = diagnose_transfer(path=args["path"], kind=args["kind"], progress=progress)
    else:
        result = read_cad(path=args["path"], kind=args["kind"],
                          tolerance_mm=float(args["tolerance_mm"]), progress=progress)
    arrays = {}
    info = {k: v for k, v in result.items() if k != "parts"}
    if result["status"] == "ok":
        info["names"] = [p[0] for p in result["parts"]]
        info["colors"] = [p[1] for p in result["parts"]]
        for k, (_, _, vertices, faces) in enumerate(result["parts"]):
            arrays[f"v{k}"] = vertices
            arrays[f"f{k}"] = faces
    tmp = args["out"] + ".tmp.npz"
    np.savez(tmp, info=json.dumps(info), **arrays)
    os.replace(tmp, args["out"])
