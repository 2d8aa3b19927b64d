"""The session: a work cell, its scene and its checker, built once.

Every command (check, run, simulate, verify, export, teach, home) starts
with :func:`open_session` and then runs the stages of
:mod:`crobots_drake.pipeline` on it. A session is constant once built
(pinocchio's Model): the stages never write into it. The checker's private
scratch Context lives inside the checker (like Drake's CollisionChecker), so a
session must not be used from two threads at once.
"""

import contextlib
import dataclasses
import gc
import math
from pathlib import Path

from crobots_drake.errors import ConfigError

#: The checker's influence distance (m): pairs farther apart are culled by the
#: broad phase and the advancement uses this as the clearance lower bound.
INFLUENCE_DISTANCE = 0.1


@dataclasses.dataclass(frozen=True)
class Session:
    """A loaded cell (and its program file, when there is one).

    Attributes
    ----------
    workcell : workcell.config.Workcell
    scene : workcell.scene.Scene
    checker : collision.CertifiedChecker
    program_path : Path
        The program file (program.yaml or a thesis teach file); it may not
        exist yet (teach creates it).
    program_file : program.ProgramFile or None
        The loaded program; None when the file does not exist (teach) or
        was not asked for (home, show).
    """
    workcell: object
    scene: object
    checker: object
    program_path: Path
    program_file: object = None
    # The checkers of the program's load scenes (workcell.loads), built on
    # first use by :meth:`checker_for` with this checker's tolerance.
    load_checkers: dict = dataclasses.field(default_factory=dict, compare=False, repr=False)

    def checker_for(self, tool="default", payload=None, *, where=""):
        """The certified checker of the load scene of ``tool`` and ``payload``
        (:func:`crobots_drake.workcell.loads.scene_for_load`); the session's
        own for the robot's own tool and no payload."""
        from crobots_drake.workcell.loads import scene_for_load
        scene = scene_for_load(self.scene, tool=tool, payload=payload, where=where)
        if scene is self.scene:
            return self.checker
        key = scene.load
        if key not in self.load_checkers:
            self.load_checkers[key] = make_checker(
                scene=scene, clearance_tolerance=self.checker.clearance_tolerance)
        return self.load_checkers[key]

    @property
    def name(self):
        """The cell's name (its ``name:``, else its folder's name)."""
        return self.scene.name

    @property
    def program_name(self):
        """The program's ``name:``, else its file's stem."""
        pf = self.program_file
        if pf is not None and pf.config.name:
            return pf.config.name
        return self.program_path.stem if self.program_path else "program"

    @property
    def clearance_tolerance(self):
        """Clearance (m) below which the motion counts as a collision."""
        return self.checker.clearance_tolerance


def default_program_path(workcell):
    """The ``program.yaml`` beside a work cell (a folder, its yaml, or a Workcell)."""
    if hasattr(workcell, "folder"):
        return workcell.folder / "program.yaml"
    p = Path(workcell)
    return (p if p.is_dir() else p.parent) / "program.yaml"


def make_checker(*, scene, clearance_tolerance=None):
    """The certified checker of a scene (the cell's tolerance unless given, m)."""
    from crobots_drake.collision import CertifiedChecker
    check = scene.config.check
    tol = check.clearance_tolerance if clearance_tolerance is None else clearance_tolerance
    try:
        tol = float(tol)
    except (TypeError, ValueError):
        tol = math.nan
    if not (math.isfinite(tol) and tol >= 0.0):
        raise ConfigError(f"clearance tolerance {clearance_tolerance!r} must be >= 0 (m)")
    return CertifiedChecker(
        robot_model_instance=scene.robot_instance, diagram=scene.diagram,
        clearance_tolerance=tol, self_collision=check.self_collision,
        influence_distance=max(INFLUENCE_DISTANCE, tol + 0.05))


def _load_program(path, cell, load):
    """A program.yaml / teach file, or a controller program (RAPID .mod, URScript
    .script, ... : crobots_drake.importers.IMPORTERS) imported in memory for
    ``cell``; the importer's notes go to stderr."""
    import sys
    from crobots_drake.importers import is_controller_program, load_imported_program
    if not is_controller_program(path):
        return load(path)
    program_file, notes = load_imported_program(path=path, workcell=cell)
    for note in notes:
        sys.stderr.write(f"crobots: note: {note}\n")
    return program_file


def open_session(*, workcell, program=None, load_program=True, require_program=True,
                 clearance_tolerance=None, meshcat=None):
    """Loads a cell, its robot, (its program,) its scene and its checker.

    Parameters
    ----------
    workcell : path or workcell.config.Workcell
        A work cell folder or its ``workcell.yaml``.
    program : path, optional
        ``program.yaml``, a thesis teach file or a controller program (RAPID
        ``.mod``, URScript ``.script``, ...: any suffix of
        :data:`crobots_drake.importers.IMPORTERS`), which is imported for
        this cell in memory; default the cell's ``program.yaml``.
    load_program : bool
        Load the program file (False: only the cell, e.g. ``home``).
    require_program : bool
        A missing program file is an error (False: teach creates it).
    clearance_tolerance : float, optional
        Clearance (m); default the cell's ``check.clearance_tolerance``.
    meshcat : pydrake.geometry.Meshcat, optional
        Draw the scene into this Meshcat.

    Raises
    ------
    BadInputError
        A malformed cell or program, naming the file, line and key. The
        cell's errors come first (the robot file is read before the
        program), the slow scene (convex decomposition) last.
    """
    with paused_gc():
        return _open_session(workcell=workcell, program=program, load_program=load_program,
                             require_program=require_program,
                             clearance_tolerance=clearance_tolerance, meshcat=meshcat)


@contextlib.contextmanager
def paused_gc():
    """Python's cyclic garbage collector off inside (restored on exit).

    Loading a cell makes hundreds of thousands of small Python objects (the
    YAML's nodes and values, Drake's bodies, shapes and poses), nearly all
    freed by reference counting; with the collector on, their allocation
    triggers full collections that traverse the whole heap again and again.
    Measured on the 1,000-box cell of scripts/bench_big_cells.py: the cell
    file 0.59 s -> 0.30 s, the scene 1.33 s -> 1.09 s (medians of 5). What
    the load leaves in cycles is collected after it, as usual.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _open_session(*, workcell, program, load_program, require_program, clearance_tolerance,
                  meshcat):
    from crobots_drake.program import load_program as load
    from crobots_drake.workcell.config import load_workcell
    from crobots_drake.workcell.scene import MakeScene, load_robot_model
    cell = workcell if hasattr(workcell, "config") else load_workcell(workcell)
    robot_model = load_robot_model(cell)
    from crobots_drake.workcell.loads import check_tools
    check_tools(cell, robot_model)
    path = Path(program) if program is not None else default_program_path(cell)
    if path.is_dir():
        path = path / "program.yaml"
    program_file = None
    if load_program and (require_program or path.exists()):
        program_file = _load_program(path, cell, load)
    scene = MakeScene(workcell=cell, meshcat=meshcat, robot_model=robot_model)
    checker = make_checker(scene=scene, clearance_tolerance=clearance_tolerance)
    return Session(workcell=cell, scene=scene, checker=checker, program_path=path,
                   program_file=program_file)


__all__ = ["Session", "open_session", "make_checker", "default_program_path",
           "INFLUENCE_DISTANCE"]
