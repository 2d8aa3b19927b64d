"""Identifiers of the robot languages: their rules and reserved words, as data.

Every name an export writes into a robot program (module, program and
function names, point and speed data) goes through :func:`make_identifier`,
so a program or point named ``end``, ``if`` or ``PTP`` never produces
``DEF end()`` or ``MODULE if``.

Sources (the languages' manuals):

- RAPID: ABB, *Technical reference manual - RAPID kernel*, "Identifiers" and
  "Reserved words": a letter, then letters, digits or ``_``; at most 32
  characters; case does not matter.
- KRL: KUKA, *KUKA System Software 8.x, Operating and programming
  instructions for system integrators*, "Names" and "Keywords": at most 24
  characters of letters, digits, ``_`` and ``$``, not starting with a digit
  (``$`` starts the controller's system variables, so crobots never writes
  it); case does not matter.
- URScript: Universal Robots, *The URScript Programming Language*, "Numbers,
  Variables, and Types", "Flow of Control", "Special keywords", "Function",
  "Scoping rules", "Threads": Python-like names (a letter or ``_``, then
  letters, digits or ``_``); the keywords below.

Each language also reserves the names of the predefined data types,
instructions and data the exported file itself uses (``main``, ``tool0``,
``MoveAbsJ``, ``E6AXIS``, ``movej``, ``sleep``, ...), so a user name cannot
shadow them. crobots writes identifiers that start with a letter in every
language, and compares case-insensitively everywhere (URScript is
case-sensitive, so this only refuses more).
"""

import dataclasses
import re

RAPID_RESERVED = (
    "ALIAS", "AND", "BACKWARD", "CASE", "CONNECT", "CONST", "DEFAULT", "DIV", "DO",
    "ELSE", "ELSEIF", "ENDFOR", "ENDFUNC", "ENDIF", "ENDMODULE", "ENDPROC", "ENDRECORD",
    "ENDTEST", "ENDTRAP", "ENDWHILE", "ERROR", "EXIT", "FALSE", "FOR", "FROM", "FUNC",
    "GOTO", "IF", "INOUT", "LOCAL", "MOD", "MODULE", "NOSTEPIN", "NOT", "NOVIEW", "OR",
    "PERS", "PROC", "RAISE", "READONLY", "RECORD", "RETRY", "RETURN", "STEP",
    "SYSMODULE", "TASK", "TEST", "THEN", "TO", "TRAP", "TRUE", "TRYNEXT", "UNDO", "VAR",
    "VIEWONLY", "WHILE", "WITH", "XOR",
)
# Predefined names an exported RAPID module uses.
RAPID_USED = ("main", "MoveAbsJ", "MoveJ", "MoveL", "WaitTime", "InPos", "jointtarget",
              "robtarget", "speeddata", "zonedata", "tooldata", "loaddata", "confdata",
              "tool0", "wobj0", "load0", "fine", "z1", "num", "bool", "string", "SetDO",
              "Reset", "WaitDI", "MaxTime", "TimeFlag", "GripLoad", "WObj", "vmax",
              "crb_timed_out",
              *(f"v{v}" for v in (5, 10, 20, 30, 40, 50, 60, 80, 100, 150, 200, 300, 400,
                                  500, 600, 800, 1000, 1500, 2000, 2500, 3000, 4000, 5000,
                                  6000, 7000)))

KRL_RESERVED = (
    "AND", "ANIN", "ANOUT", "B_AND", "B_EXOR", "B_NOT", "B_OR", "BOOL", "BRAKE",
    "C_DIS", "C_ORI", "C_PTP", "C_VEL", "CASE", "CAST_FROM", "CAST_TO", "CHAR", "CIRC",
    "CIRC_REL", "CONST", "CONTINUE", "DECL", "DEF", "DEFAULT", "DEFDAT", "DEFFCT",
    "DELAY", "DO", "ELSE", "END", "ENDDAT", "ENDFCT", "ENDFOR", "ENDIF", "ENDLOOP",
    "ENDSWITCH", "ENDWHILE", "ENUM", "EXIT", "EXOR", "EXT", "EXTFCT", "FALSE", "FOR",
    "GLOBAL", "GOTO", "HALT", "IF", "IMPORT", "INT", "INTERRUPT", "IS", "LIN",
    "LIN_REL", "LOOP", "MAXIMUM", "MINIMUM", "NOT", "OR", "PRIO", "PTP", "PTP_REL",
    "PUBLIC", "REAL", "REPEAT", "RESUME", "RETURN", "SEC", "SIGNAL", "STRUC", "SWITCH",
    "THEN", "TO", "TRIGGER", "TRUE", "UNTIL", "WAIT", "WHEN", "WHILE",
    # KSS 8 spline and motion keywords
    "SPLINE", "ENDSPLINE", "PTP_SPLINE", "ENDPTP_SPLINE", "SPL", "SLIN", "SCIRC", "SPTP",
    "TIME_BLOCK", "CONST_VEL", "ON", "OFF", "IN", "OUT", "DISTANCE", "PATH", "ONSTART",
)
# Predefined types an exported KRL pair uses (and the common position types).
KRL_USED = ("E6AXIS", "AXIS", "E6POS", "POS", "FRAME", "LOAD", "BAS", "INITMOV")

URSCRIPT_RESERVED = (
    "and", "or", "xor", "not", "True", "False", "def", "end", "if", "elif", "else",
    "while", "for", "in", "return", "break", "continue", "halt", "thread", "run",
    "join", "kill", "global", "local", "enter_critical", "exit_critical",
)
# Built-in functions an exported URScript program calls.
URSCRIPT_USED = ("movej", "movel", "sleep", "set_tcp", "set_payload", "set_digital_out",
                 "get_digital_in", "sync", "get_steptime", "p", "crb_t")


@dataclasses.dataclass(frozen=True)
class LanguageRules:
    """Identifier rules of one robot language."""
    name: str            # "rapid", "krl", "urscript"
    max_length: int      # characters
    reserved: tuple      # keywords
    used: tuple          # predefined names the exported file uses

    def is_reserved(self, name):
        """True if ``name`` is a keyword or a predefined name (any case)."""
        return name.lower() in self._lower

    @property
    def _lower(self):
        return {w.lower() for w in (*self.reserved, *self.used)}

    def is_valid(self, name):
        """True if ``name`` is an identifier crobots may write in this language."""
        return (bool(_IDENT.fullmatch(name)) and len(name) <= self.max_length
                and not self.is_reserved(name))


_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*")

LANGUAGES = {
    "rapid": LanguageRules("rapid", 32, RAPID_RESERVED, RAPID_USED),
    "krl": LanguageRules("krl", 24, KRL_RESERVED, KRL_USED),
    "urscript": LanguageRules("urscript", 255, URSCRIPT_RESERVED, URSCRIPT_USED),
}


def make_identifier(name, *, language, prefix="", taken=(), lead="P"):
    """A valid, unreserved identifier of ``language`` for ``name``, not in ``taken``.

    Characters outside ``[A-Za-z0-9_]`` become ``_``; a name that does not
    start with a letter gets ``lead`` in front; the name is cut to the
    language's length; a reserved word gets a trailing ``_``; a clash with
    ``taken`` (compared case-insensitively) gets ``_2``, ``_3``, ...

    Parameters
    ----------
    name : str
    language : str
        ``"rapid"``, ``"krl"`` or ``"urscript"``.
    prefix : str
        Written before the name (e.g. ``"jt_"``).
    taken : iterable of str
        Identifiers already used in the file.
    """
    rules = LANGUAGES[language]
    base = prefix + re.sub(r"[^A-Za-z0-9_]", "_", str(name))
    if not base or not base[0].isalpha():
        base = lead + base
    base = base[:rules.max_length]
    if rules.is_reserved(base):
        base = base[:rules.max_length - 1] + "_"
    taken = {t.lower() for t in taken}
    candidate, k = base, 2
    while candidate.lower() in taken or rules.is_reserved(candidate):
        suffix = f"_{k}"
        candidate = base[:rules.max_length - len(suffix)] + suffix
        k += 1
    return candidate


__all__ = ["LANGUAGES", "LanguageRules", "make_identifier", "RAPID_RESERVED",
           "KRL_RESERVED", "URSCRIPT_RESERVED"]
