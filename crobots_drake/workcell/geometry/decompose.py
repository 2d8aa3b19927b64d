"""Sound convex pieces of a CAD mesh: CoACD, pad, measure, refine, cache.

Drake treats a ``Mesh``/``Convex`` collision shape as its convex hull, so a
non-convex part is cut into convex pieces by CoACD (in a child process with a
time budget, :mod:`.coacd_process`); the pieces are padded so that their union
contains every CAD triangle (:mod:`.soundness`); pieces that stand out of the
surface by more than ``max_excess`` are refined (CoACD again with a halved
concavity threshold) while the budget lasts. The result is cached on disk
(:mod:`.cache`) with its load report (:class:`.report.MeshReport`). A mesh
that is not watertight is repaired first and, still open, decomposed per
connected component (:mod:`.repair`); so is a watertight mesh of separate
solids (a cavity, nested shells, stays whole). The parameters
(:class:`DecompositionParams`) and the default time budget live in
:mod:`.params` and are re-exported here.
"""

import contextlib
import dataclasses
import json
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from crobots_drake.errors import WorkcellError
from crobots_drake.fileio import atomic_write_text
from crobots_drake.workcell.geometry.cache import (_cache_key, _cache_root, _obj_text,
                                                   _read_manifest, _visual_obj)
from crobots_drake.workcell.geometry.coacd_process import (_BudgetExhausted, _Progress,
                                                           _run_coacd)
from crobots_drake.workcell.geometry.params import (
    BUDGET_ENV, DEFAULT_TIME_BUDGET_S, DecompositionParams, default_time_budget)
from crobots_drake.workcell.geometry.reading import (_check_scale, _load, _one_line,
                                                     _resolve_existing, _warn)
from crobots_drake.workcell.geometry.repair import components, repair_mesh, sheet_pieces
from crobots_drake.workcell.geometry.report import MeshReport
from crobots_drake.workcell.geometry.solids import _is_solid, is_convex
from crobots_drake.workcell.geometry.soundness import (_SurfaceDistance, _oriented_hull,
                                                       pad_pieces, pieces_excess,
                                                       surface_deficit)

@dataclasses.dataclass(frozen=True)
class ConvexDecomposition:
    """What :func:`decompose_mesh` returns: the piece files and the report."""

    pieces: list
    """OBJ files (m), one per padded convex piece."""
    report: MeshReport


def _hull_part(mesh):
    vertices = np.asarray(mesh.vertices, dtype=float)
    return [_oriented_hull(vertices)]


def _sound_pieces(mesh, parts, distance):
    """(padded parts, deficit, pad, excess) of raw convex parts of a mesh."""
    deficit, pad = surface_deficit(mesh.triangles, parts)
    padded = pad_pieces(parts, pad)
    return padded, deficit, pad, pieces_excess(padded, distance)


def _decompose(mesh, params, *, label, time_budget_s, progress):
    """Padded pieces of a non-convex mesh and what to report about them."""
    start = time.monotonic()
    deadline = start + time_budget_s
    distance = _SurfaceDistance(mesh)
    best = None          # (padded parts, deficit, pad, excess, threshold)
    runs = 0
    exhausted = False
    failure = None
    threshold = params.threshold
    for _ in range(params.max_refinements + 1):
        if time.monotonic() >= deadline:
            exhausted = True
            break
        progress.set(f"CoACD run {runs + 1}, threshold {threshold:g},")
        try:
            parts = _run_coacd(mesh, params, threshold, deadline=deadline,
                               progress=progress)
        except _BudgetExhausted:
            exhausted = True
            break
        except (RuntimeError, OSError) as exc:
            failure = _one_line(exc)
            break
        runs += 1
        if parts:
            progress.set("measuring the pieces,")
            candidate = (*_sound_pieces(mesh, parts, distance), threshold)
            if best is None or candidate[3] < best[3]:
                best = candidate
            if best[3] <= params.max_excess:
                break
        threshold /= 2.0
    warnings = []
    if best is None:
        parts = _hull_part(mesh)
        best = (parts, 0.0, 0.0, pieces_excess(parts, distance), None)
        method = "hull"
        why = (f"CoACD failed ({failure})" if failure else
               "CoACD gave no pieces" if runs else
               f"its decomposition ran out of the {time_budget_s:g} s time budget")
        warnings.append(
            f"{label}: {why}; using its convex hull (can only add false "
            f"collisions, never hide one; it stands up to {1e3 * best[3]:.1f} mm "
            f"outside the part)")
    else:
        method = "coacd"
    padded, deficit, pad, excess, kept = best
    target_met = excess <= params.max_excess
    if method == "coacd" and not target_met:
        why = (f"the {time_budget_s:g} s time budget ran out" if exhausted else
               f"CoACD failed ({failure})" if failure else
               f"after {runs} CoACD run{'s' if runs != 1 else ''}")
        warnings.append(
            f"{label}: its convex pieces stand up to {1e3 * excess:.1f} mm outside "
            f"the part (target {1e3 * params.max_excess:g} mm; {why}); expect "
            f"false collisions up to that distance")
    info = dict(method=method, deficit=deficit, pad=pad, excess=excess,
                threshold=kept, runs=runs, seconds=time.monotonic() - start,
                target_met=target_met, budget_exhausted=exhausted and not target_met)
    return padded, info, warnings


class _Unsigned:
    """Unsigned distance (m) to a surface that need not be closed (an open sheet)."""

    def __init__(self, mesh):
        self.distance = _SurfaceDistance(mesh)

    def signed(self, points):
        return np.abs(self.distance.signed(points))


def _separate_solids(mesh):
    """The connected components of a watertight mesh that holds several
    separate solids (bolts, brackets and a plate in one STL), else None.

    Separate: each component closed with a positive volume (its normals
    outward) and none within another's bounding box. Anything else -- one
    component, a component turned inside out (the inner wall of a hollow
    part), one box within another (possibly a shell inside a shell) -- is
    decomposed whole, so that a cavity stays a cavity; per component, the
    inner wall would fill it. Separate solids are decomposed one by one by
    :func:`_decompose_components` (a convex one is its own piece, no CoACD).
    """
    parts = components(mesh)
    if len(parts) < 2:
        return None
    for part in parts:
        if not part.is_watertight or not part.volume > 0:
            return None
    bounds = np.array([part.bounds for part in parts])   # (k, 2, 3)
    lo, hi = bounds[:, 0], bounds[:, 1]
    for k in range(len(parts)):   # a row at a time: O(k) memory for many parts
        within = np.all((lo >= lo[k]) & (hi <= hi[k]), axis=1)
        within[k] = False
        if within.any():
            return None
    return parts


def _decompose_components(mesh, params, *, label, time_budget_s, progress, parts=None):
    """Padded pieces of a mesh that is not watertight, or of separate solids
    (:func:`_separate_solids`), one connected component at a time (see
    :mod:`.repair`); what to report about them. ``parts``: the mesh's
    components when already split (:func:`_separate_solids`' list).

    A closed component is decomposed as a whole mesh would be (convex: its
    own piece; else CoACD within a share of the remaining budget in
    proportion to its triangles, its hull when that runs out); an open
    surface gets :func:`sheet_pieces`. Each component's pieces are padded
    against its own triangles, so their union contains every triangle.
    """
    start = time.monotonic()
    deadline = start + time_budget_s
    parts_of = components(mesh) if parts is None else parts
    closed = [c.is_watertight and _is_solid(np.asarray(c.vertices)) for c in parts_of]
    convex = [shut and is_convex(c) for c, shut in zip(parts_of, closed)]
    # Triangles still to go through CoACD: the budget is shared in their proportion.
    left = sum(len(c.faces) for c, shut, cvx in zip(parts_of, closed, convex)
               if shut and not cvx)
    padded, summaries, warnings = [], [], []
    total = dict(deficit=0.0, pad=0.0, excess=0.0, runs=0, exhausted=False, met=True)
    thresholds = []
    late = []      # components reached after the budget ran out (1-based)
    for k, (part, shut, cvx) in enumerate(zip(parts_of, closed, convex)):
        tag = f"{label} component {k + 1}/{len(parts_of)}"
        progress.set(f"component {k + 1}/{len(parts_of)},")
        begun = time.monotonic()
        if cvx:
            pieces, info = [(np.asarray(part.vertices), np.asarray(part.faces))], dict(
                method="convex", deficit=0.0, pad=0.0, excess=0.0, threshold=None,
                runs=0, target_met=True, budget_exhausted=False)
        elif shut and begun >= deadline:
            # The mesh's budget is spent: the hull, without starting CoACD
            # (a child process each: many small parts would overrun it).
            # Its excess is not measured (0.4 s a part, more than CoACD was
            # allowed): bounded by the hull's diagonal, which no point of
            # the hull can be farther than from the part's surface inside it.
            left -= len(part.faces)
            pieces = _hull_part(part)
            lo, hi = np.asarray(part.bounds)
            excess = float(np.linalg.norm(hi - lo))
            info = dict(method="hull", deficit=0.0, pad=0.0, excess=excess, threshold=None,
                        runs=0, target_met=excess <= params.max_excess,
                        budget_exhausted=True)
            late.append(k + 1)
        elif shut:
            share = max(deadline - begun, 0.0) * len(part.faces) / max(left, 1)
            left -= len(part.faces)
            pieces, info, more = _decompose(part, params, label=tag,
                                            time_budget_s=max(share, 1e-3),
                                            progress=progress)
            warnings += more
        else:
            raw = sheet_pieces(part, max_excess=params.max_excess)
            pieces, deficit, pad, excess = _sound_pieces(part, raw, _Unsigned(part))
            info = dict(method="sheet", deficit=deficit, pad=pad, excess=excess,
                        threshold=None, runs=0, target_met=excess <= params.max_excess,
                        budget_exhausted=False)
            if not info["target_met"]:
                warnings.append(
                    f"{tag}: its slabs stand up to {1e3 * excess:.1f} mm outside the "
                    f"open surface (target {1e3 * params.max_excess:g} mm); expect "
                    f"false collisions up to that distance")
        padded += pieces
        for key in ("deficit", "pad", "excess"):
            total[key] = max(total[key], info[key])
        total["runs"] += info["runs"]
        total["exhausted"] |= info["budget_exhausted"]
        total["met"] &= info["target_met"]
        if info["threshold"] is not None:
            thresholds.append(info["threshold"])
        summaries.append(dict(triangles=len(part.faces), closed=bool(shut),
                              method=info["method"], pieces=len(pieces),
                              seconds=time.monotonic() - begun))
    if late:
        shown = ", ".join(map(str, late[:5])) + (", ..." if len(late) > 5 else "")
        warnings.append(
            f"{label}: the {time_budget_s:g} s time budget ran out before {len(late)} of its "
            f"{len(parts_of)} components (components {shown}); their convex hulls stand in "
            f"(can only add false collisions, never hide one; each stands out of its part "
            f"by at most its own size, not measured)")
    info = dict(method="components", deficit=total["deficit"], pad=total["pad"],
                excess=total["excess"], threshold=min(thresholds) if thresholds else None,
                runs=total["runs"], seconds=time.monotonic() - start,
                target_met=total["met"], budget_exhausted=total["exhausted"])
    return padded, info, warnings, tuple(summaries)


def decompose_mesh(*, path, scale=1.0, cache_dir=None, params=None, tol=1e-6,
                   time_budget_s=DEFAULT_TIME_BUDGET_S, name=None, live_progress=True,
                   visual_copy=True, source=None):
    """Sound convex pieces of a mesh file, decomposed once and cached on disk.

    A convex mesh (see :func:`is_convex`) is its own single piece. Otherwise
    CoACD cuts it into convex pieces, in a child process killed when
    ``time_budget_s`` runs out; the pieces are padded (see
    :func:`surface_deficit`, :func:`pad_pieces`) so that their union
    contains every triangle of the mesh, and while they stand more than
    ``params.max_excess`` outside the mesh, CoACD runs again with half the
    threshold (at most ``params.max_refinements`` times, within the same
    budget); the run with the smallest excess is kept. When no run finishes
    in time, the mesh's convex hull is the one piece (a safe
    over-approximation), with a warning on stderr naming the part; so is a
    missed excess target. Progress goes to stderr (see :class:`_Progress`).

    A mesh that is not watertight is repaired first (:func:`repair_mesh`:
    vertices merged, winding fixed, small holes filled); if it is still
    open, each connected component is decomposed on its own (a closed one
    as above, within a share of the budget in proportion to its triangles;
    an open surface by :func:`sheet_pieces`), each padded against its own
    triangles. The report's ``repair`` and ``components`` say which.

    The pieces are cached under a key of the file's bytes, ``scale`` and
    ``params`` (see the module docstring): a second call reads the files and
    runs no decomposition, and repeats the warnings. An entry cut short by
    its budget is recomputed by a call with a larger budget.

    Parameters
    ----------
    path : str or os.PathLike
        The mesh file (any format :func:`load_mesh` reads).
    scale : float
        File units to metres (0.001 for mm).
    cache_dir : str or os.PathLike or None
        Cache folder; None for :func:`default_cache_dir`.
    params : DecompositionParams or None
        CoACD parameters; None for the defaults.
    tol : float
        Relative tolerance of the convexity test (dimensionless).
    time_budget_s : float
        Wall-time budget (s) of the decomposition, refinements included.
    name : str or None
        The part's name in messages (default: the file name).
    live_progress : bool
        Show rich's live progress on a terminal (False: lines only, for
        decompositions running side by side).
    visual_copy : bool
        Also cache the metre-scale OBJ copy of the mesh (False for a file
        that is one already, such as a STEP part's).
    source : str or None
        The file named in messages beside ``name`` (default: the mesh file's
        name; a STEP part's: the STEP file's).

    Returns
    -------
    ConvexDecomposition
        The piece OBJ files (m) and the :class:`MeshReport`.

    Raises
    ------
    WorkcellError
        Everything :func:`load_mesh` raises; a flat mesh; an unwritable
        cache folder; a bad ``params`` or ``time_budget_s``.
    """
    params = DecompositionParams() if params is None else params
    if not isinstance(params, DecompositionParams):
        raise WorkcellError(f"params must be a DecompositionParams, got {params!r}")
    if (not isinstance(time_budget_s, (int, float)) or isinstance(time_budget_s, bool)
            or not math.isfinite(time_budget_s) or time_budget_s <= 0):
        raise WorkcellError(
            f"decomposition time_budget_s must be a positive number of seconds, "
            f"got {time_budget_s!r}")
    scale = _check_scale(scale)
    p = _resolve_existing(path)
    label = f"{name} ({source or p.name})" if name else (source or p.name)
    root = _cache_root(cache_dir)
    key = _cache_key(p, scale, params, tol)
    entry = root / f"pieces-{key}"
    found = _read_manifest(entry, key)
    if found is not None:
        pieces, manifest = found
        # The entry may have been made for another obstacle using the same file.
        old_label = manifest.get("label", label)
        report = MeshReport.from_dict(
            manifest["report"], cached=True, name=name or p.name,
            warnings=tuple(w.replace(old_label, label, 1)
                           for w in manifest["report"]["warnings"]))
        if not (report.budget_exhausted and time_budget_s > report.time_budget_s):
            for message in report.warnings:
                _warn(message)
            return ConvexDecomposition(pieces=pieces, report=report)

    _, load_warnings, mesh = _visual_obj(p, scale, root) if visual_copy else (None, [], None)
    if mesh is None:
        mesh, load_warnings = _load(p, scale)
    for message in load_warnings:
        _warn(message)
    if not _is_solid(np.asarray(mesh.vertices)):
        raise WorkcellError(f"mesh file {p} is flat (no volume); it cannot be "
                            "a collision obstacle")
    repaired = repair_mesh(mesh) if not is_convex(mesh, tol) else None
    split = ()
    if repaired is None or (repaired.watertight and is_convex(repaired.mesh, tol)):
        parts = [(np.asarray(m.vertices), np.asarray(m.faces))
                 for m in [mesh if repaired is None else repaired.mesh]]
        info = dict(method="convex", deficit=0.0, pad=0.0, excess=0.0,
                    threshold=None, runs=0, seconds=0.0, target_met=True,
                    budget_exhausted=False)
        warnings = []
    else:
        progress = _Progress(label, len(mesh.faces), live=live_progress)
        try:
            solids = _separate_solids(repaired.mesh) if repaired.watertight else None
            if repaired.watertight and solids is None:
                parts, info, warnings = _decompose(repaired.mesh, params, label=label,
                                                   time_budget_s=time_budget_s,
                                                   progress=progress)
            else:
                parts, info, warnings, split = _decompose_components(
                    repaired.mesh, params, label=label, time_budget_s=time_budget_s,
                    progress=progress, parts=solids)
        finally:
            progress.close()
        for message in warnings:
            _warn(message)
    report = MeshReport(name=name or p.name, file=str(p), triangles=len(mesh.faces),
                        pieces=len(parts), time_budget_s=float(time_budget_s),
                        max_excess=params.max_excess,
                        warnings=tuple(load_warnings + warnings),
                        repair="" if repaired is None else repaired.describe(),
                        components=split,
                        coacd={} if repaired is None else dataclasses.asdict(params),
                        **info)
    if info["method"] != "convex" and sys.stderr.isatty():
        sys.stderr.write(f"crobots: {report.summary_line()} "
                         f"({report.seconds:.1f} s)\n")

    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-pieces-{key}-", dir=root))
    try:
        names = []
        for k, (vertices, faces) in enumerate(parts):
            piece_name = f"piece{k:03d}.obj"
            (tmp / piece_name).write_text(_obj_text(vertices, faces, digits=17))
            names.append(piece_name)
        manifest = {"key": key, "source": str(p), "scale": scale,
                    "params": dataclasses.asdict(params), "pieces": names,
                    "label": label, "report": report.to_dict()}
        atomic_write_text(tmp / "manifest.json", json.dumps(manifest, indent=1))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it 0700
        if entry.exists():  # an incomplete or superseded entry
            shutil.rmtree(entry, ignore_errors=True)
        try:
            os.replace(tmp, entry)
        except OSError:
            # Another process finished the same entry first: use its result.
            found = _read_manifest(entry, key)
            if found is None:
                raise
            return ConvexDecomposition(pieces=found[0], report=report)
    except OSError as exc:
        raise WorkcellError(f"cannot write mesh cache entry {entry}: {exc}") from None
    finally:
        with contextlib.suppress(OSError):
            if tmp.exists():
                shutil.rmtree(tmp)
    return ConvexDecomposition(pieces=[entry / n for n in names], report=report)


def convex_pieces(*, path, scale=1.0, cache_dir=None, params=None, tol=1e-6,
                  time_budget_s=DEFAULT_TIME_BUDGET_S, name=None):
    """The piece OBJ files (m) of :func:`decompose_mesh` (same arguments)."""
    return decompose_mesh(path=path, scale=scale, cache_dir=cache_dir, params=params,
                          tol=tol, time_budget_s=time_budget_s, name=name).pieces


__all__ = ["BUDGET_ENV", "DEFAULT_TIME_BUDGET_S", "ConvexDecomposition", "DecompositionParams",
           "convex_pieces", "decompose_mesh", "default_time_budget"]
