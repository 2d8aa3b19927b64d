"""``crobots import FILE --cell WORKCELL -o program.yaml``: a controller program read in.

The language comes from the file's suffix (:data:`crobots_drake.importers.IMPORTERS`:
RAPID ``.mod``/``.modx``, KRL ``.src`` (+ ``.dat``), URScript ``.script``/``.urscript``). The program is
written atomically; on bad input (exit 2, file:line and the construct)
nothing is written and an existing output file is left as it was. Notes
(zones and blends treated as stops, joint speeds read as a fraction of the
limits, ignored messages) go to stderr. ``crobots check CELL FILE`` (and
verify, run, simulate, export) reads the same files directly.
"""

import sys

from crobots_drake.errors import EXIT_OK


def _cmd_import(args):
    from crobots_drake.fileio import atomic_write_text
    from crobots_drake.importers import import_program
    text, notes = import_program(path=args.file, workcell=args.cell)
    for note in notes:
        sys.stderr.write(f"crobots: note: {note}\n")
    atomic_write_text(args.output, text)
    print(f"wrote {args.output}")
    return EXIT_OK


def register(sub):
    """Adds ``import`` to the ``crobots`` subcommands."""
    p = sub.add_parser("import", help="read a controller program (ABB RAPID .mod, KUKA KRL "
                       ".src, URScript .script) into a crobots program for a work cell")
    p.add_argument("file", help="the controller program (.mod, .modx, .src with its .dat, "
                   ".script, .urscript)")
    p.add_argument("--cell", required=True, metavar="WORKCELL",
                   help="the work cell (folder or workcell.yaml) whose robot runs it")
    p.add_argument("-o", "--output", required=True, metavar="PROGRAM",
                   help="the program.yaml to write")
    p.set_defaults(func=_cmd_import)
