"""Reading CAD mesh files into triangle meshes in metres.

STL, OBJ, glTF/GLB, PLY and OFF through trimesh, DXF through ezdxf (3DFACE,
MESH, POLYFACE/POLYMESH, also inside block INSERTs). A file is checked before
it is read (regular file, size cap :data:`MAX_MESH_FILE_BYTES`, extension);
the loaded part must have a plausible size (:data:`PART_SIZE_LIMITS`, usually
a missing ``scale``); a DXF whose ``$INSUNITS`` disagrees with ``scale`` gets
a warning. Loading merges vertices, drops degenerate faces and makes the
winding consistent (outward on closed bodies). Also the one-line warning and
error helpers the other modules of the package share.
"""

import math
import os
import stat
import sys
from pathlib import Path

import numpy as np

from crobots_drake.errors import WorkcellError

#: Extensions read through trimesh.
_TRIMESH_EXTENSIONS = (".obj", ".stl", ".gltf", ".glb", ".ply", ".off")
#: Extensions read through ezdxf.
_DXF_EXTENSIONS = (".dxf",)
SUPPORTED_EXTENSIONS = _TRIMESH_EXTENSIONS + _DXF_EXTENSIONS

#: Largest mesh file read (bytes); larger ones are refused before reading.
MAX_MESH_FILE_BYTES = 512 * 2 ** 20
#: Smallest and largest plausible part (m, largest bounding-box side): outside
#: this range a part is refused as a unit mistake (a file drawn in mm loaded
#: without ``scale: 0.001`` is 1000 times too large).
PART_SIZE_LIMITS = (1e-4, 50.0)


def _warn(message):
    """Writes one warning line on stderr (the CLI's ``crobots: warning:``)."""
    sys.stderr.write(f"crobots: warning: {message}\n")
    sys.stderr.flush()


def _one_line(exc):
    """An exception's message cut to its first line (for one-line errors)."""
    text = str(exc).strip().splitlines()
    return (text[0] if text else type(exc).__name__)[:300]


def _check_scale(scale):
    try:
        value = float(scale)
    except (TypeError, ValueError):
        raise WorkcellError(f"mesh scale must be a number, got {scale!r}") from None
    if not math.isfinite(value) or value <= 0.0:
        raise WorkcellError(
            f"mesh scale must be positive and finite (file units to m), got {scale!r}")
    return value


def _resolve_existing(path, extensions=SUPPORTED_EXTENSIONS):
    """The absolute Path of a mesh file that may be read.

    Checked with ``os.stat`` before anything reads it: it exists, is a regular
    file (not a device such as /dev/zero, a FIFO or a folder), is at most
    :data:`MAX_MESH_FILE_BYTES` long and has one of ``extensions``.
    """
    p = Path(os.path.expanduser(os.fspath(path))).absolute()
    try:
        info = os.stat(p)
    except FileNotFoundError:
        raise WorkcellError(f"no such mesh file: {p}") from None
    except OSError as exc:
        raise WorkcellError(f"cannot read mesh file {p}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(info.st_mode):
        kind = ("a folder" if stat.S_ISDIR(info.st_mode) else
                "a FIFO" if stat.S_ISFIFO(info.st_mode) else
                "a device" if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode)
                else "a socket")
        raise WorkcellError(f"mesh file {p} is not a regular file (it is {kind})")
    if info.st_size > MAX_MESH_FILE_BYTES:
        raise WorkcellError(
            f"mesh file {p} is {info.st_size / 2 ** 20:.0f} MiB, larger than the "
            f"{MAX_MESH_FILE_BYTES / 2 ** 20:.0f} MiB limit; decimate it in CAD")
    ext = p.suffix.lower()
    if ext not in extensions:
        raise WorkcellError(
            f"unsupported mesh file extension {p.suffix!r} of {p} "
            f"(supported: {', '.join(extensions)})")
    return p


def _read_capped(p):
    """The bytes of a checked mesh file, never more than the size cap."""
    try:
        with open(p, "rb") as f:
            data = f.read(MAX_MESH_FILE_BYTES + 1)
    except OSError as exc:
        raise WorkcellError(f"cannot read mesh file {p}: {exc.strerror or exc}") from None
    if len(data) > MAX_MESH_FILE_BYTES:  # it grew since the check
        raise WorkcellError(f"mesh file {p} is larger than the "
                            f"{MAX_MESH_FILE_BYTES / 2 ** 20:.0f} MiB limit")
    return data


def _triangulate_polygon(points, indices):
    """Triangles (k, 3) of one planar polygon; fan for 3-4 corners, else earcut."""
    n = len(indices)
    if n == 3:
        return [tuple(indices)]
    if n == 4:
        return [(indices[0], indices[1], indices[2]),
                (indices[0], indices[2], indices[3])]
    from ezdxf.math import Vec3
    from ezdxf.math.triangulation import mapbox_earcut_3d
    corners = [Vec3(*points[i]) for i in indices]
    lookup = {tuple(c): i for c, i in zip(corners, indices)}
    try:
        return [tuple(lookup[tuple(v)] for v in tri)
                for tri in mapbox_earcut_3d(corners)]
    except (KeyError, ZeroDivisionError, ValueError):
        return [(indices[0], indices[k], indices[k + 1]) for k in range(1, n - 1)]


class _PolygonSoup:
    """Collects polygons (lists of 3-D points) and triangulates them."""

    def __init__(self):
        self.points = []
        self.triangles = []

    def add_face(self, corners):
        # Drop repeated consecutive corners (a 3DFACE triangle repeats vtx2).
        cleaned = []
        for c in corners:
            c = tuple(float(x) for x in c)
            if not cleaned or c != cleaned[-1]:
                cleaned.append(c)
        if len(cleaned) > 1 and cleaned[0] == cleaned[-1]:
            cleaned.pop()
        if len(cleaned) < 3:
            return
        base = len(self.points)
        self.points.extend(cleaned)
        self.triangles.extend(
            _triangulate_polygon(self.points, list(range(base, base + len(cleaned)))))

    def add_indexed(self, vertices, faces):
        for face in faces:
            self.add_face([vertices[i] for i in face])


def _read_dxf(path):
    """Vertices (V, 3) in file units, faces (F, 3) and ``$INSUNITS`` of a DXF."""
    import ezdxf
    from ezdxf.render import MeshBuilder
    try:
        doc = ezdxf.readfile(str(path))
    except Exception as exc:  # IOError, DXFStructureError, UnicodeDecodeError...
        raise WorkcellError(f"cannot read DXF mesh file {path}: {_one_line(exc)}") from None
    soup = _PolygonSoup()

    def visit(entities, depth):
        for e in entities:
            kind = e.dxftype()
            if kind == "3DFACE":
                soup.add_face(e.wcs_vertices())
            elif kind == "MESH":
                mb = MeshBuilder.from_mesh(e)
                soup.add_indexed(mb.vertices, mb.faces)
            elif kind == "POLYLINE" and (e.is_poly_face_mesh or e.is_polygon_mesh):
                mb = MeshBuilder.from_polyface(e)
                soup.add_indexed(mb.vertices, mb.faces)
            elif kind == "INSERT" and depth < 16:
                visit(e.virtual_entities(), depth + 1)

    try:
        visit(doc.modelspace(), 0)
    except WorkcellError:
        raise
    except Exception as exc:
        raise WorkcellError(f"cannot read DXF mesh file {path}: {_one_line(exc)}") from None
    try:
        units = int(doc.header.get("$INSUNITS", 0))
    except (TypeError, ValueError):
        units = 0
    return (np.asarray(soup.points, dtype=float).reshape(-1, 3),
            np.asarray(soup.triangles, dtype=np.int64).reshape(-1, 3), units)


def _read_trimesh(path):
    """Vertices (V, 3) in file units and faces (F, 3) through trimesh."""
    import trimesh  # lazy: not needed when the cache has the pieces
    try:
        loaded = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:
        raise WorkcellError(f"cannot read mesh file {path}: {_one_line(exc)}") from None
    if isinstance(loaded, trimesh.Scene):  # force="mesh" of an empty scene
        loaded = loaded.to_geometry() if loaded.geometry else trimesh.Trimesh()
    if not isinstance(loaded, trimesh.Trimesh):
        raise WorkcellError(f"mesh file {path} has no faces (it holds a "
                            f"{type(loaded).__name__})")
    return (np.asarray(loaded.vertices, dtype=float).reshape(-1, 3),
            np.asarray(loaded.faces, dtype=np.int64).reshape(-1, 3))


def _dxf_units_warning(p, units, scale):
    """A warning when a DXF's ``$INSUNITS`` implies another scale, else None."""
    if not units:
        return None  # 0 = unitless: the file does not say
    try:
        from ezdxf import units as dxf_units
        implied = float(dxf_units.conversion_factor(units, dxf_units.M))
        name = dxf_units.unit_name(units)
    except Exception:  # an unknown unit code: nothing to compare
        return None
    if not (math.isfinite(implied) and implied > 0):
        return None
    if abs(scale / implied - 1.0) <= 1e-6:
        return None
    return (f"mesh file {p}: its header says $INSUNITS {units} ({name}), which "
            f"is scale {implied:.6g} to m, but the cell gives scale {scale:g}; "
            f"the cell's scale is used")


def _size_check(p, mesh, scale):
    """Refuses a part whose size is implausible for a cell (a unit mistake)."""
    size = float(np.max(mesh.extents))
    lo, hi = PART_SIZE_LIMITS
    if size > hi:
        raise WorkcellError(
            f"mesh file {p} is {size:.4g} m across at scale {scale:g}, implausibly "
            f"large for a robot cell (limit {hi:g} m); did you mean scale: "
            f"{scale * 1e-3:g}? (0.001 for a file drawn in mm)")
    if size < lo:
        raise WorkcellError(
            f"mesh file {p} is {1e3 * size:.3g} mm across at scale {scale:g}, "
            f"implausibly small for a robot cell (limit {1e3 * lo:g} mm); did you "
            f"mean scale: {scale * 1e3:g}?")


def _load(p, scale):
    """(mesh in m, warnings) of a checked file; see :func:`load_mesh`."""
    import trimesh  # lazy: not needed when the cache has the pieces
    warnings = []
    if p.suffix.lower() in _DXF_EXTENSIONS:
        vertices, faces, units = _read_dxf(p)
        message = _dxf_units_warning(p, units, scale)
        if message:
            warnings.append(message)
    else:
        vertices, faces = _read_trimesh(p)
    if len(faces) == 0:
        raise WorkcellError(f"mesh file {p} has no faces")
    if not np.all(np.isfinite(vertices)):
        raise WorkcellError(f"mesh file {p} has a NaN or infinite vertex coordinate")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise WorkcellError(f"mesh file {p} has a face index out of range")
    if not np.all(np.isfinite(vertices * scale)):
        raise WorkcellError(f"mesh file {p} has a vertex coordinate too large "
                            f"for scale {scale:g}")
    mesh = trimesh.Trimesh(vertices * scale, faces, process=True)  # merges vertices
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise WorkcellError(f"mesh file {p} has no faces (all are degenerate)")
    _size_check(p, mesh, scale)
    # One winding throughout, outward on every closed body: a DXF export that
    # mixes windings otherwise sends CoACD into its slow, lossy remeshing.
    trimesh.repair.fix_normals(mesh, multibody=True)
    return mesh, warnings


def load_mesh(*, path, scale=1.0):
    """Loads a CAD mesh file into a triangle mesh in metres.

    Parameters
    ----------
    path : str or os.PathLike
        An OBJ, STL, glTF/GLB, PLY or OFF file (read by trimesh; a scene's
        meshes are merged with their transforms applied), or a DXF file
        (read by ezdxf: 3DFACE, MESH and POLYFACE/POLYMESH entities, also
        inside block INSERTs; quads and polygons are triangulated). A DXF
        whose ``$INSUNITS`` disagrees with ``scale`` gets a warning on stderr
        (``scale`` is used).
    scale : float
        File units to metres (0.001 for a file drawn in mm); > 0.

    Returns
    -------
    trimesh.Trimesh
        ``vertices`` (V, 3) in m with duplicates merged, ``faces`` (F, 3)
        vertex indices, degenerate faces removed, winding consistent (and
        outward on closed bodies).

    Raises
    ------
    WorkcellError
        The file is missing ("no such mesh file: <absolute path>"), not a
        regular file, larger than :data:`MAX_MESH_FILE_BYTES`, has an
        unsupported extension, cannot be parsed, has no faces or a non-finite
        vertex; the part is larger or smaller than :data:`PART_SIZE_LIMITS`
        (the message suggests a scale); or ``scale`` is not positive and finite.
    """
    scale = _check_scale(scale)
    mesh, warnings = _load(_resolve_existing(path), scale)
    for message in warnings:
        _warn(message)
    return mesh
