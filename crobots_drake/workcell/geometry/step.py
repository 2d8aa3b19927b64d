"""STEP and IGES assemblies as work-cell obstacles: one named part per solid.

A cell from CAD is one STEP (``.step``/``.stp``) or IGES (``.iges``/``.igs``)
assembly. :func:`read_cad_assembly` reads it once, in a child process running
OpenCascade (:mod:`.cad_child`: a crash or a parse error of a broken file is
a one-line :class:`WorkcellError` naming the file and what the reader said,
with the entity number where OpenCascade gives one), and caches the result:
one OBJ per solid in metres, named after its STEP instance or product label
(made unique: ``bolt``, ``bolt_2``...) with its colour, under a key of the
file's bytes and the tessellation tolerance. A cached load runs no
OpenCascade at all. :func:`select_parts` picks ``parts:``/``exclude:`` by
name (an unknown name lists the known ones); :mod:`.cad_obstacle` makes
each part a body ``<obstacle>/<part>`` with its convex pieces.

Units: OpenCascade converts the file's own length unit (its
``LENGTH_UNIT``/``CONVERSION_BASED_UNIT``, or the IGES global section) to
mm, the document's unit set here; the tessellation's linear deflection is
``tolerance_mm`` in that unit, and the parts come out in metres.
"""

import dataclasses
import hashlib
import json
import os
import re
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from crobots_drake.errors import WorkcellError
from crobots_drake.fileio import atomic_write_text
from crobots_drake.workcell.geometry.cache import _cache_root, _obj_text, _read_capped
from crobots_drake.workcell.geometry.child import run_child, stderr_tail
from crobots_drake.workcell.geometry.reading import PART_SIZE_LIMITS, _resolve_existing, _warn

#: CAD exchange formats read through OpenCascade, by extension.
CAD_EXTENSIONS = {".step": "STEP", ".stp": "STEP", ".iges": "IGES", ".igs": "IGES"}
#: Default tessellation tolerance (mm): the mesh stays within it of the surface.
DEFAULT_TOLERANCE_MM = 0.5
#: Smallest and largest tessellation tolerance accepted (mm).
TOLERANCE_LIMITS_MM = (1e-3, 100.0)
#: Wall time (s) the reader may take on one file before it is stopped.
READ_TIME_LIMIT_S = 1800.0
#: Bump when the meaning of a cached assembly entry changes.
_CAD_CACHE_VERSION = 2
#: OpenCascade's product name of a shape written without a name.
_DEFAULT_PRODUCT = re.compile(r"^Open CASCADE (STEP|IGES) translator")


def is_cad_file(path):
    """True for a STEP or IGES file name (by its extension)."""
    return Path(os.fspath(path)).suffix.lower() in CAD_EXTENSIONS


@dataclasses.dataclass(frozen=True)
class CadPart:
    """One solid of an assembly, tessellated.

    Attributes
    ----------
    name : str
        Its instance or product name in the file, unique in the file.
    color : tuple of 4 float or None
        Its colour r, g, b, a in [0, 1]; None when the file gives none.
    obj : Path
        The cached OBJ of its triangles, vertex coordinates in m.
    triangles : int
        Triangles of the tessellation.
    size : float
        Its largest bounding-box side (m).
    """

    name: str
    color: tuple | None
    obj: Path
    triangles: int
    size: float = float("nan")


@dataclasses.dataclass(frozen=True)
class CadAssembly:
    """What :func:`read_cad_assembly` returns."""

    file: Path
    """The STEP or IGES file."""
    format: str
    """"STEP" or "IGES"."""
    units: tuple
    """The file's own length unit names (e.g. ("INCH",)), as the reader gives them."""
    tolerance_mm: float
    """Tessellation tolerance (mm)."""
    parts: list
    """Its :class:`CadPart` s, in file order."""
    cached: bool = False
    """Read from the cache (no OpenCascade ran)."""
    key: str = ""
    """Its cache key (file bytes, tolerance, reader version)."""

    @property
    def names(self):
        return [p.name for p in self.parts]


def check_tolerance(tolerance_mm):
    """The tolerance as a float (mm) in :data:`TOLERANCE_LIMITS_MM`, else WorkcellError."""
    try:
        value = float(tolerance_mm)
    except (TypeError, ValueError):
        value = float("nan")
    lo, hi = TOLERANCE_LIMITS_MM
    if not (lo <= value <= hi):
        raise WorkcellError(f"tolerance_mm {tolerance_mm!r} must be a length in mm "
                            f"from {lo:g} to {hi:g}")
    return value


def _ocp_version():
    from importlib import metadata
    for dist in ("cadquery-ocp-novtk", "cadquery-ocp"):
        try:
            return f"{dist} {metadata.version(dist)}"
        except metadata.PackageNotFoundError:
            continue
    return None


def _cad_key(p, tolerance_mm):
    from crobots_drake.workcell.geometry.cad_child import ANGULAR_DEFLECTION_RAD
    record = {"version": _CAD_CACHE_VERSION,
              "sha256": hashlib.sha256(_read_capped(p)).hexdigest(),
              "format": CAD_EXTENSIONS[p.suffix.lower()],
              "tolerance_mm": repr(float(tolerance_mm)),
              "angular_rad": repr(ANGULAR_DEFLECTION_RAD), "reader": _ocp_version()}
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode()).hexdigest()[:32]


def unique_names(names, fallback):
    """Part names made unique in order: ``a, a_2, a_3``; None/empty -> ``fallback``."""
    out, used = [], set()
    for name in names:
        base = (name or "").strip() or fallback
        if _DEFAULT_PRODUCT.match(base):
            base = fallback
        candidate, k = base, 1
        while candidate in used:
            k += 1
            candidate = f"{base}_{k}"
        used.add(candidate)
        out.append(candidate)
    return out


_ANSI = re.compile(r"\x1b\[[0-9;]*m")


def _reader_messages(log_path):
    """The error lines OpenCascade printed (stars and colours stripped), first 3."""
    try:
        text = Path(log_path).read_text(errors="replace")
    except OSError:
        return []
    out = []
    for line in _ANSI.sub("", text).splitlines():
        line = line.strip().strip("*").strip()
        if re.search(r"\bERR\b|\bFail", line):
            out.append(re.sub(r"^ERR\s+", "", line))
    return out[:3]


class _ReadProgress:
    """Progress of one CAD read on stderr.

    On a terminal a rich progress bar (transient): reading, translating,
    then the solids tessellated out of the total. Otherwise one line when
    reading starts, one when tessellation starts, then one at most every 10 s.
    """

    def __init__(self, label):
        self.label = label
        self.tty = sys.stderr.isatty()
        self.bar = self.task = None
        self.last_line = time.monotonic()
        self.stage = None
        if self.tty:
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress,
                                       TextColumn, TimeElapsedColumn)
            self.bar = Progress(TextColumn("{task.description}"), BarColumn(),
                                MofNCompleteColumn(), TimeElapsedColumn(),
                                console=Console(stderr=True), transient=True)
            self.bar.start()
            self.task = self.bar.add_task(f"reading {label}", total=None)
        else:
            self._line(f"crobots: reading {label}...")

    def _line(self, text):
        if not self.tty:
            sys.stderr.write(text + "\n")
            sys.stderr.flush()

    def update(self, state):
        stage = state.get("stage")
        now = time.monotonic()
        if stage == "transfer" and self.bar is not None and self.stage != stage:
            self.bar.update(self.task, description=f"translating {self.label}")
        elif stage == "tessellate":
            done, total = int(state.get("done", 0)), int(state.get("total", 0))
            if self.stage != stage:
                self._line(f"crobots: tessellating {self.label}: {total} solids")
                self.last_line = now
            elif now - self.last_line > 10.0:
                self._line(f"crobots: tessellating {self.label}: {done}/{total} solids")
                self.last_line = now
            if self.bar is not None:
                self.bar.update(self.task, description=f"tessellating {self.label}",
                                total=total, completed=done)
        self.stage = stage

    def close(self):
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


def _spawn(args, tmp, progress, label):
    """Runs the child on ``args``; (return code, last progress state, stderr tail)."""
    args_path = os.path.join(tmp, "args.json")
    with open(args_path, "w") as f:
        json.dump(args, f)
    code = ("import sys; del sys.path[0]; "
            "from crobots_drake.workcell.geometry.cad_child import _cad_child_main; "
            "_cad_child_main()")
    err_path = os.path.join(tmp, "stderr")

    def tick():
        if progress is not None:
            try:
                progress.update(json.loads(Path(args["progress"]).read_text()))
            except (OSError, ValueError):
                pass

    def too_long():
        return WorkcellError(f"cannot read {label}: the reader took longer than "
                             f"{READ_TIME_LIMIT_S:g} s")
    returncode = run_child(code, [args_path], stderr_path=err_path,
                           deadline=time.monotonic() + READ_TIME_LIMIT_S,
                           on_deadline=too_long, tick=tick)
    try:
        state = json.loads(Path(args["progress"]).read_text())
    except (OSError, ValueError):
        state = {}
    return returncode, state, stderr_tail(err_path)[:300]


def _crash_reason(returncode, stderr_tail):
    if returncode < 0:
        try:
            return f"the OpenCascade reader crashed ({signal.Signals(-returncode).name})"
        except ValueError:
            return f"the OpenCascade reader was killed by signal {-returncode}"
    return f"the reader failed: {stderr_tail or f'exit status {returncode}'}"


def _run_reader(p, fmt, tolerance_mm, tmp):
    """The child's result dict and arrays, or a WorkcellError naming the file.

    After a crash while translating, the file is translated once more root
    by root (:func:`~.cad_child.diagnose_transfer`) to name the root entity
    the reader crashes on.
    """
    args = {"path": str(p), "kind": fmt.lower(), "tolerance_mm": tolerance_mm,
            "out": os.path.join(tmp, "out.npz"), "log": os.path.join(tmp, "reader.log"),
            "progress": os.path.join(tmp, "progress.json")}
    label = f"{fmt} file {p}"
    progress = _ReadProgress(f"{p.name} ({fmt})")
    try:
        returncode, state, tail = _spawn(args, tmp, progress, label)
    finally:
        progress.close()
    messages = _reader_messages(args["log"])
    if returncode != 0 or not os.path.exists(args["out"]):
        why = _crash_reason(returncode, tail)
        stage = state.get("stage")
        where = {"transfer": " while translating its entities to shapes",
                 "tessellate": " while tessellating its solids"}.get(stage, "")
        if stage == "transfer":
            diagnose = dict(args, diagnose=True, log=os.path.join(tmp, "diagnose.log"),
                            progress=os.path.join(tmp, "diagnose.json"))
            code2, state2, _ = _spawn(diagnose, tmp, None, label)
            if code2 != 0 and state2.get("stage") == "diagnose":
                where = (f" while translating root entity #{state2['entity']}"
                         f" ({state2.get('type') or 'unknown type'})")
        detail = f"; it said: {'; '.join(messages)}" if messages else ""
        raise WorkcellError(f"cannot read {label}: {why}{where}{detail}")
    with np.load(args["out"]) as data:
        info = json.loads(str(data["info"]))
        parts = [(np.asarray(data[f"v{k}"], dtype=float), np.asarray(data[f"f{k}"]))
                 for k in range(len(info.get("names", [])))]
    info["messages"] = messages
    return info, parts


def _error_of(p, fmt, info):
    """The one-line error of a failed read (reader status, entity, messages)."""
    said = info.get("messages", []) + info.get("failures", [])
    detail = f": {'; '.join(dict.fromkeys(said))}" if said else ""
    if info.get("stage") == "read":
        return (f"cannot read {fmt} file {p}: the {fmt} reader returned "
                f"{info.get('reader_status')}{detail}")
    if info.get("stage") == "roots":
        return (f"{fmt} file {p} has no shape to use as an obstacle: none of its "
                f"{info.get('entities', 0)} entities is a solid, shell or face{detail}")
    return f"cannot read {fmt} file {p}: its entities did not translate to shapes{detail}"


def _read_entry(entry, key):
    try:
        manifest = json.loads((entry / "manifest.json").read_text())
        if manifest.get("key") != key:
            return None
        parts = [CadPart(name=d["name"], color=None if d["color"] is None else tuple(d["color"]),
                         obj=entry / d["obj"], triangles=int(d["triangles"]),
                         size=float(d["size_m"]))
                 for d in manifest["parts"]]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if not all(part.obj.is_file() for part in parts):
        return None
    return manifest, parts


def read_cad_assembly(*, path, tolerance_mm=DEFAULT_TOLERANCE_MM, cache_dir=None):
    """Reads a STEP or IGES assembly into named, tessellated parts (cached).

    Parameters
    ----------
    path : str or os.PathLike
        A ``.step``/``.stp`` or ``.iges``/``.igs`` file.
    tolerance_mm : float
        Tessellation tolerance (mm): the triangles stay within it of the
        true surface (OpenCascade's linear deflection, with an angular one
        of :data:`~.cad_child.ANGULAR_DEFLECTION_RAD`).
    cache_dir : str or os.PathLike or None
        Cache folder; None for the mesh cache's default.

    Returns
    -------
    CadAssembly
        Its parts in file order, each an OBJ in metres with its name and colour.

    Raises
    ------
    WorkcellError
        The file is missing, not a regular file, too large or not STEP/IGES;
        the reader fails (the message names the file and gives the reader's
        status, its parse error with the line, or the entity number of a
        failed entity) or crashes; the file has no solid or face.
    """
    p = Path(os.path.expanduser(os.fspath(path))).absolute()
    fmt = CAD_EXTENSIONS.get(p.suffix.lower())
    if fmt is None:
        raise WorkcellError(f"{p} is not a STEP or IGES file (extensions: "
                            f"{', '.join(CAD_EXTENSIONS)})")
    p = _resolve_existing(p, extensions=tuple(CAD_EXTENSIONS))
    tolerance_mm = check_tolerance(tolerance_mm)
    root = _cache_root(cache_dir)
    key = _cad_key(p, tolerance_mm)
    entry = root / f"cad-{key}"
    found = _read_entry(entry, key)
    if found is not None:
        manifest, parts = found
        for message in manifest.get("warnings", []):
            _warn(message)
        return CadAssembly(file=p, format=fmt, units=tuple(manifest.get("units", ())),
                           tolerance_mm=tolerance_mm, parts=parts, cached=True, key=key)
    with tempfile.TemporaryDirectory(prefix="crobots-cad-") as scratch:
        info, arrays = _run_reader(p, fmt, tolerance_mm, scratch)
    if info.get("status") != "ok":
        raise WorkcellError(_error_of(p, fmt, info))
    if not arrays:
        said = info.get("messages", []) + info.get("failures", [])
        raise WorkcellError(
            f"{fmt} file {p} has no solid (nor any face) to use as an obstacle"
            + (f"; the reader said: {'; '.join(said)}" if said else ""))
    names = unique_names(info["names"], fallback=p.stem)
    warnings = [f"{fmt} file {p}: the reader reports {message} (read anyway)"
                for message in info.get("failures", [])]
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-cad-{key}-", dir=root))
    try:
        records = []
        for k, ((vertices, faces), name, color) in enumerate(zip(arrays, names,
                                                                    info["colors"])):
            obj = f"part{k:04d}.obj"
            (tmp / obj).write_text(_obj_text(vertices, faces, digits=12))
            records.append({"name": name, "color": color, "obj": obj,
                            "triangles": int(len(faces)),
                            "size_m": float(np.ptp(vertices, axis=0).max())})
        atomic_write_text(tmp / "manifest.json", json.dumps(
            {"key": key, "source": str(p), "format": fmt, "units": info.get("units", []),
             "tolerance_mm": tolerance_mm, "warnings": warnings, "parts": records},
            indent=1))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)
        if _read_entry(entry, key) is None:   # else another process finished it first
            if entry.exists():                 # an incomplete entry
                shutil.rmtree(entry, ignore_errors=True)
            try:
                os.replace(tmp, entry)
            except OSError:
                if _read_entry(entry, key) is None:  # not another process's result
                    raise
    except OSError as exc:
        raise WorkcellError(f"cannot write CAD cache entry {entry}: {exc}") from None
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    for message in warnings:
        _warn(message)
    found = _read_entry(entry, key)
    if found is None:
        raise WorkcellError(f"CAD cache entry {entry} was removed while it was written; "
                            "load again")
    manifest, parts = found
    return CadAssembly(file=p, format=fmt, units=tuple(info.get("units", ())),
                       tolerance_mm=tolerance_mm, parts=parts, cached=False, key=key)


def _listing(names, limit=30):
    shown = ", ".join(names[:limit])
    return shown + (f", ... ({len(names)} in all)" if len(names) > limit else "")


def select_parts(assembly, *, parts=None, exclude=(), where=None):
    """The parts of ``assembly`` chosen by name, in file order.

    Parameters
    ----------
    assembly : CadAssembly
    parts : list of str or None
        Names to keep (None: all).
    exclude : list of str
        Names to leave out (after ``parts``).
    where : callable or None
        ``where(key, index)`` -> location prefix of an error ("file:line:
        key"); None for plain messages.

    Raises
    ------
    WorkcellError
        A name the file does not have (the message lists the known ones);
        nothing left to use; a chosen part smaller or larger than
        :data:`~.reading.PART_SIZE_LIMITS` (a 0.05 mm shim: exclude it).
    """
    known = assembly.names
    known_set = set(known)
    for key, names in (("parts", parts or ()), ("exclude", exclude or ())):
        for i, name in enumerate(names):
            if name not in known_set:
                loc = f"{where(key, i)}: " if where else ""
                raise WorkcellError(f"{loc}unknown part {name!r} of {assembly.file.name}; "
                                    f"its parts are: {_listing(known)}")
    keep = set(known if parts is None else parts) - set(exclude or ())
    chosen = [part for part in assembly.parts if part.name in keep]
    lo, hi = PART_SIZE_LIMITS
    for part in chosen:
        if not (lo <= part.size <= hi):
            loc = f"{where('exclude', None)}: " if where else ""
            raise WorkcellError(
                f"{loc}part {part.name!r} of {assembly.file.name} is "
                f"{1e3 * part.size:.4g} mm across, outside the {1e3 * lo:g} mm to "
                f"{hi:g} m of a part in a robot cell; leave it out with "
                f"exclude: [{part.name}]")
    if not chosen:
        loc = f"{where('exclude', None)}: " if where else ""
        raise WorkcellError(f"{loc}no part of {assembly.file.name} is left to use")
    return chosen
