"""Robot programs in a controller's language read into crobots programs.

``IMPORTERS`` maps a file suffix to the function reading that language
(``read(text, *, path, cell) -> ImportedProgram``); :func:`import_program`
picks it by the file's suffix, reads the file and returns the program.yaml
text and the notes for stderr. RAPID (``.mod``, ``.modx``) is read today;
KRL and URScript are added by registering their suffixes.
"""

from pathlib import Path

from crobots_drake.errors import ProgramError
from crobots_drake.importers.program_text import program_text


def _rapid(text, *, path, cell):
    from crobots_drake.importers.rapid_program import rapid_program
    return rapid_program(text, path=path, cell=cell)


#: File suffix (lower case) -> reader of that language.
IMPORTERS = {".mod": _rapid, ".modx": _rapid}
IMPORTERS[".src"] = lambda text, **kw: __import__("crobots_drake.importers.krl_program").importers.krl_program.krl_program(text, **kw)  # noqa: E501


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
    from crobots_drake.fileio import read_capped
    from crobots_drake.workcell.config import load_workcell
    path = Path(path)
    reader = IMPORTERS.get(path.suffix.lower())
    if reader is None:
        raise ProgramError(f"{path}: unknown program language {path.suffix!r}; "
                           f"import reads {', '.join(sorted(IMPORTERS))}")
    text = read_capped(path, what="robot program", error=ProgramError)
    cell = load_workcell(workcell)
    program = reader(text, path=path, cell=cell)
    return program_text(program), list(program.notes)


__all__ = ["IMPORTERS", "import_program"]
