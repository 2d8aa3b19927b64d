"""Writing STEP and IGES assemblies with OpenCascade (example cells, tests).

:func:`write_cad_assembly` writes named, coloured solids as one XCAF
document (``STEPCAFControl_Writer`` / ``IGESCAFControl_Writer``) in a length
unit of choice, atomically. The solids are built with OpenCascade's
primitives (:func:`box_mm`, :func:`cylinder_mm`, :func:`cut`), lengths in mm
as in a CAD program. Needs ``OCP`` (cadquery-ocp); imported lazily.
"""

import os
import re
from pathlib import Path

from crobots_drake.fileio import commit, litter_path

#: Length units the writers take (OpenCascade's names) -> m.
WRITE_UNITS = {"MM": 1e-3, "CM": 1e-2, "M": 1.0, "INCH": 0.0254, "FT": 0.3048}


def _quiet():
    """OpenCascade's default messenger prints only failures (on stdout)."""
    from OCP.Message import Message, Message_Gravity
    for printer in Message.DefaultMessenger_s().Printers():
        printer.SetTraceLevel(Message_Gravity.Message_Fail)


def _gp(xyz):
    from OCP.gp import gp_Pnt
    return gp_Pnt(*(float(v) for v in xyz))


def box_mm(size, corner=(0.0, 0.0, 0.0)):
    """A box solid: ``size`` (dx, dy, dz) mm from its min ``corner`` (mm)."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    return BRepPrimAPI_MakeBox(_gp(corner), *(float(v) for v in size)).Shape()


def cylinder_mm(radius, height, base=(0.0, 0.0, 0.0)):
    """A cylinder solid along +z from its ``base`` centre (mm)."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeCylinder
    from OCP.gp import gp_Ax2, gp_Dir
    return BRepPrimAPI_MakeCylinder(gp_Ax2(_gp(base), gp_Dir(0, 0, 1)),
                                    float(radius), float(height)).Shape()


def cut(shape, tool):
    """``shape`` minus ``tool`` (a boolean cut): a pocket, a hole."""
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut
    op = BRepAlgoAPI_Cut(shape, tool)
    op.Build()
    if not op.IsDone():
        raise ValueError("the boolean cut failed")
    return op.Shape()


def _fix_time_stamp(path, ext, time_stamp):
    """Replaces the writer's clock time in the file header by ``time_stamp``
    (a datetime), so that regenerating a file gives the same bytes."""
    data = path.read_bytes()
    if ext in (".step", ".stp"):
        data = re.sub(rb"(FILE_NAME\('[^']*',')[0-9T:-]+(')",
                      lambda m: m.group(1) + time_stamp.strftime("%Y-%m-%dT%H:%M:%S").encode()
                      + m.group(2), data, count=1)
    else:  # the IGES global section's two 15H dates, same width
        data = re.sub(rb"15H[0-9]{8}\.[0-9]{6}",
                      b"15H" + time_stamp.strftime("%Y%m%d.%H%M%S").encode(), data, count=2)
    path.write_bytes(data)


def write_cad_assembly(path, parts, *, unit="MM", time_stamp=None):
    """Writes named, coloured solids as a STEP (.step/.stp) or IGES (.iges/.igs) file.

    Parameters
    ----------
    path : str or os.PathLike
        The file; its extension picks the format. Written atomically.
    parts : list of (str, TopoDS_Shape, (r, g, b) or None)
        Each solid's name, shape (coordinates in mm) and colour (sRGB, each
        in [0, 1], as a CAD program and Drake show it).
    unit : str
        The file's length unit, a key of :data:`WRITE_UNITS`; coordinates
        are converted from mm to it.
    time_stamp : datetime.datetime or None
        The time written in the header; None for now. (OpenCascade 8.0 may
        still order the colour styles differently from one run to the next.)

    Returns
    -------
    Path
    """
    _quiet()
    from OCP.Interface import Interface_Static
    from OCP.Quantity import Quantity_Color, Quantity_TOC_sRGB
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFDoc import XCAFDoc_ColorType, XCAFDoc_DocumentTool

    if unit not in WRITE_UNITS:
        raise ValueError(f"unit {unit!r}: expected one of {', '.join(WRITE_UNITS)}")
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in (".step", ".stp", ".iges", ".igs"):
        raise ValueError(f"{path}: expected a .step/.stp or .iges/.igs file")
    doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
    XCAFDoc_DocumentTool.SetLengthUnit_s(doc, 1e-3)  # the shapes are in mm
    shape_tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    color_tool = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    for name, shape, rgb in parts:
        label = shape_tool.AddShape(shape, False)
        TDataStd_Name.Set_s(label, TCollection_ExtendedString(str(name)))
        if rgb is not None:
            color_tool.SetColor(label, Quantity_Color(*(float(c) for c in rgb[:3]),
                                                      Quantity_TOC_sRGB),
                                XCAFDoc_ColorType.XCAFDoc_ColorSurf)
    tmp = litter_path(path, "tmp")
    tmp_file = tmp.with_name(tmp.name + ext)  # the writers pick the format by name
    try:
        if ext in (".step", ".stp"):
            from OCP.STEPCAFControl import STEPCAFControl_Writer
            from OCP.STEPControl import STEPControl_StepModelType
            writer = STEPCAFControl_Writer()  # registers the write.step.* statics
            Interface_Static.SetCVal_s("write.step.unit", unit)
            writer.SetNameMode(True)
            writer.SetColorMode(True)
            if not writer.Transfer(doc, STEPControl_StepModelType.STEPControl_AsIs):
                raise ValueError(f"{path}: the STEP writer could not translate the parts")
            ok = writer.Write(str(tmp_file)).name == "IFSelect_RetDone"
        else:
            from OCP.IGESCAFControl import IGESCAFControl_Writer
            from OCP.IGESControl import IGESControl_Controller
            IGESControl_Controller.Init_s()
            Interface_Static.SetCVal_s("write.iges.unit", unit)
            Interface_Static.SetIVal_s("write.iges.brep.mode", 1)  # solids (MSBO)
            writer = IGESCAFControl_Writer()
            writer.SetNameMode(True)
            writer.SetColorMode(True)
            if not writer.Transfer(doc):
                raise ValueError(f"{path}: the IGES writer could not translate the parts")
            ok = writer.Write(str(tmp_file))
        if not ok:
            raise OSError(f"cannot write {path}")
        if time_stamp is not None:
            _fix_time_stamp(tmp_file, ext, time_stamp)
        os.replace(tmp_file, tmp)
        commit(tmp, path)
    finally:
        for leftover in (tmp_file, tmp):
            if leftover.exists():
                leftover.unlink()
    return path
