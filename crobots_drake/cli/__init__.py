"""The ``crobots`` command line: parses, calls the library, prints.

Exit statuses (every command):

- 0: success (the program is safe, the point is reachable, the file is written);
- 1: the check ran and failed (collision, unreachable point, limit exceeded);
- 2: bad input (unknown key, missing file, NaN, reversed limit, ...), with a
  one-line message on stderr and nothing written;
- 3: an internal error (a bug in crobots_drake, never the user's input):
  "internal error", the exception's one-line summary and how to get the
  traceback (``CROBOTS_DEBUG=1``).

The status comes from the exception's class (:mod:`crobots_drake.errors`),
never from where it was raised. Output cut short by its reader
(``crobots verify | head``) ends the command quietly.

The commands live in :mod:`~crobots_drake.cli.robot` (create, ik),
:mod:`~crobots_drake.cli.cell` (check, show, run, simulate, verify, export) and
:mod:`~crobots_drake.cli.teach` (teach, home); they import only
:mod:`~crobots_drake.cli.common`, never this module.
"""

import os
import sys
import warnings

import numpy as np

from crobots_drake.cli import cell, importer, robot, robot_info, sweep, teach
from crobots_drake.cli.common import Parser
from crobots_drake.errors import (
    EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERNAL, EXIT_OK, CrobotsError)


def build_parser():
    parser = Parser(
        prog="crobots",
        description="Plan, simulate and verify robot work cells offline (Drake).")
    parser.add_argument("--version", action="version", version=f"crobots_drake {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    robot.register(sub)    # create, ik
    robot_info.register(sub)   # robot-info
    cell.register(sub)     # check, show, run, simulate, verify, export
    teach.register(sub)    # teach, home
    importer.register(sub)   # import
    sweep.register(sub)    # sweep
    return parser


def _version():
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("crobots_drake")
    except PackageNotFoundError:   # Run from a source tree that is not installed.
        from crobots_drake import __version__
        return __version__


def _check_no_nul(argv):
    from crobots_drake.errors import ConfigError
    for k, arg in enumerate(argv, start=1):
        if "\0" in arg:
            raise ConfigError(f"argument {k} {arg!r} contains a NUL byte")


def _quiet_stdout():
    """After a broken pipe: point stdout at /dev/null so the exit flush is silent."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):   # stdout without a file descriptor (captured).
        pass


def main(argv=None):
    """The ``crobots`` command; returns its exit status (0, 1, 2 or 3; 130 on Ctrl-C)."""
    try:
        try:
            with warnings.catch_warnings(), np.errstate(all="ignore"):
                # NumPy's floating-point RuntimeWarnings (an overflow on absurd
                # input) are not for users: the input is refused or the result
                # judged on its own. crobots' own warnings stay visible.
                warnings.simplefilter("ignore", RuntimeWarning)
                status = _main(sys.argv[1:] if argv is None else list(argv))
        except SystemExit as e:   # argparse: --help, --version or a usage error
            status = e.code if isinstance(e.code, int) else (
                EXIT_OK if e.code is None else EXIT_BAD_INPUT)
        sys.stdout.flush()
        return status
    except BrokenPipeError:
        # The reader went away (`crobots verify | head`): stop quietly, and
        # say so by the status (the output is incomplete).
        _quiet_stdout()
        return EXIT_FAILED


def _main(argv):
    try:
        _check_no_nul(argv)
    except CrobotsError as e:
        sys.stderr.write(f"crobots: error: {e}\n")
        return EXIT_BAD_INPUT
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except BrokenPipeError:
        raise
    except CrobotsError as e:
        # The class decides the status: bad input 2, a failed check 1.
        message = str(e).replace("\n", " ")
        word = "failed" if e.exit_status == EXIT_FAILED else "error"
        sys.stderr.write(f"crobots: {word}: {message}\n")
        return e.exit_status
    except OSError as e:
        # A path the user gave that cannot be read or written.
        where = f": {e.filename}" if getattr(e, "filename", None) else ""
        sys.stderr.write(f"crobots: error: {e.strerror or e}{where}\n")
        return EXIT_BAD_INPUT
    except Exception as e:  # noqa: BLE001 - a bug in crobots, never disguised as bad input
        if os.environ.get("CROBOTS_DEBUG"):
            raise
        first = (str(e).strip().splitlines() or [""])[0]
        sys.stderr.write(f"crobots: internal error: {type(e).__name__}: {first} (a bug in "
                         "crobots_drake; run with CROBOTS_DEBUG=1 for the traceback)\n")
        return EXIT_INTERNAL
    except KeyboardInterrupt:
        sys.stderr.write("crobots: interrupted\n")
        return 130


if __name__ == "__main__":
    sys.exit(main())
