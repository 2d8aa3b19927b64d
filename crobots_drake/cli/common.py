"""What every ``crobots`` command shares: the parser class, number types, arguments."""

import argparse
import math
import re
import sys

from crobots_drake.errors import EXIT_BAD_INPUT, ConfigError
from crobots_drake.viewer import MESHCAT_PORTS

# Every form float() reads, so that `--point 0.7 -3.5e-1 0.75` is three numbers
# (argparse's own pattern takes only -3 and -.5 for numbers, the rest for options).
_NEGATIVE_NUMBER = re.compile(
    r"^-(\d+\.?\d*(e[+-]?\d+)?|\.\d+(e[+-]?\d+)?|inf|infinity|nan)$", re.IGNORECASE)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors, exit status 2 and negative numbers in any form."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def finite_float(text):
    from crobots_drake.fileio import MAX_MAGNITUDE
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    if abs(value) > MAX_MAGNITUDE:
        raise argparse.ArgumentTypeError(
            f"{text!r} is beyond ±{MAX_MAGNITUDE:g}: not a plausible value (units are m, "
            "kg, s, rad)")
    return value


def port(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not MESHCAT_PORTS[0] <= value <= MESHCAT_PORTS[1]:
        raise argparse.ArgumentTypeError(
            f"port {value} is outside {MESHCAT_PORTS[0]}..{MESHCAT_PORTS[1]} (ports below "
            "1024 need root)")
    return value


def positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def add_meshcat_arguments(p):
    p.add_argument("--host", default="127.0.0.1",
                   help="address the Meshcat server listens on (default 127.0.0.1; "
                        "'*' listens on every interface)")
    p.add_argument("--port", type=port, default=None,
                   help=f"Meshcat port, {MESHCAT_PORTS[0]}..{MESHCAT_PORTS[1]} (default: "
                        "the first free one from 7000)")
    p.add_argument("--html", metavar="FILE", default=None,
                   help="write a self-contained HTML page instead of serving")


def add_cell_arguments(p):
    p.add_argument("workcell", metavar="WORKCELL",
                   help="work cell folder or its workcell.yaml")
    p.add_argument("program", metavar="PROGRAM", nargs="?", default=None,
                   help="program.yaml, a thesis teach file, or a controller program "
                        "(RAPID .mod, URScript .script, ...) imported for the cell "
                        "(default: the cell's program.yaml)")


def usage_error(message):
    """A command-line usage mistake (bad input, exit 2)."""
    return ConfigError(message)
