"""Robot programs in a controller's language read into crobots programs.

``IMPORTERS`` maps a file suffix to the function reading that language
(``read(text, *, path, cell) -> ImportedProgram``); :func:`import_program`
picks it by the file's suffix, reads the file and returns the program.yaml
text and the notes for stderr. RAPID (``.mod``, ``.modx``), KRL (``.src``
with the ``.dat`` beside it) and URScript (``.script``, ``.urscript``) are
read. :func:`load_imported_program` reads a controller program straight
into a :class:`~crobots_drake.program.ProgramFile` (``crobots check CELL
prog.mod``): nothing is written, and messages name the controller file and
its lines.
"""

from pathlib import Path

from crobots_drake.errors import ProgramError
from crobots_drake.importers.program_text import program_text
from crobots_drake.yaml_config import LineIndex


def _rapid(text, *, path, cell):
    from crobots_drake.importers.rapid_program import rapid_program
    return rapid_program(text, path=path, cell=cell)


def _krl(text, *, path, cell):
    from crobots_drake.importers.krl_program import krl_program
    return krl_program(text, path=path, cell=cell)


def _urscript(text, *, path, cell):
    from crobots_drake.importers.urscript_program import urscript_program
    return urscript_program(text, path=path, cell=cell)


#: File suffix (lower case) -> reader of that language.
IMPORTERS = {".mod": _rapid, ".modx": _rapid, ".src": _krl, ".script": _urscript,
             ".urscript": _urscript}


def is_controller_program(path):
    """True when ``path``'s suffix is a controller language an importer reads."""
    return Path(path).suffix.lower() in IMPORTERS


def import_program(*, path, workcell):
    """Reads the controller program ``path`` for the cell ``workcell``.

    Parameters
    ----------
    path : str or Path
        The program file; its suffix picks the language (``IMPORTERS``).
    workcell : str or Path
        The cell (folder or workcell.yaml): its robot's joints, controller
        convention and base pose ``X_WB`` map the targets.

    Returns
    -------
    (str, list of str)
        The program.yaml text and the notes (for stderr).
    """
    from crobots_drake.workcell.config import load_workcell
    cell = workcell if hasattr(workcell, "config") else load_workcell(workcell)
    program = _read(Path(path), cell)
    return program_text(program), list(program.notes)


def _read(path, cell):
    from crobots_drake.fileio import read_capped
    reader = IMPORTERS.get(path.suffix.lower())
    if reader is None and path.suffix.lower() == ".dat":
        raise ProgramError(f"{path}: a KRL .dat holds the data of its .src: import "
                           f"{path.with_suffix('.src').name}, which reads the .dat beside it")
    if reader is None:
        raise ProgramError(f"{path}: unknown program language {path.suffix!r}; "
                           f"import reads {', '.join(sorted(IMPORTERS))}")
    if not path.is_file():
        raise ProgramError(f"{path}: no such program file")
    text = read_capped(path, what="robot program", error=ProgramError)
    return reader(text, path=path, cell=cell)


class SourceLines(LineIndex):
    """The lines of an imported program's points and instructions in the
    controller file (a :class:`~crobots_drake.yaml_config.LineIndex`)."""

    def __init__(self, filename, program):
        super().__init__(filename, None)
        for pt in program.points:
            if pt.line is not None:
                self._lines[("points", pt.name)] = pt.line
        for k, ins in enumerate(program.instructions):
            if ins.line is not None:
                self._lines[("instructions", k)] = ins.line


def load_imported_program(*, path, workcell):
    """A controller program read as a crobots program, in memory.

    Parameters
    ----------
    path : str or Path
        The controller program (a suffix of ``IMPORTERS``).
    workcell : workcell.config.Workcell
        The loaded cell the program is mapped onto.

    Returns
    -------
    (program.ProgramFile, list of str)
        The program (its messages name ``path`` and the controller file's
        lines) and the importer's notes (for stderr).
    """
    import dataclasses
    from crobots_drake.program import load_program_text
    path = Path(path)
    program = _read(path, workcell)
    loaded = load_program_text(program_text(program), path=path)
    return (dataclasses.replace(loaded, lines=SourceLines(str(path), program)),
            list(program.notes))


__all__ = ["IMPORTERS", "SourceLines", "import_program", "is_controller_program",
           "load_imported_program"]
