"""KRL values: lines of a file, aggregates, declarations and the ``.dat``.

Used by :mod:`crobots_drake.importers.krl` (the statements of ``DEF``).
Positions (``E6POS``/``POS``: X, Y, Z mm, A, B, C deg, S, T), axis targets
(``E6AXIS``/``AXIS``: A1..A6 deg or mm, E1..E6), ``FRAME`` and ``BOOL``
are read; a declaration of another type is kept as ``other`` (listed in a
note; a statement using it is refused).
"""

import dataclasses
import math
import re

from crobots_drake.importers.program_text import SourceText

IDENT = r"[A-Za-z_$][A-Za-z0-9_$]*"
_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
POS_TYPES = ("E6POS", "POS")
AXIS_TYPES = ("E6AXIS", "AXIS")
READ_TYPES = (*POS_TYPES, *AXIS_TYPES, "FRAME", "LOAD", "BOOL")
POSE_KEYS = ("X", "Y", "Z", "A", "B", "C")
AXIS_KEYS = tuple(f"A{i}" for i in range(1, 7))
EXTERNAL_KEYS = tuple(f"E{i}" for i in range(1, 7))
APPROXIMATIONS = ("C_PTP", "C_DIS", "C_VEL", "C_ORI")
REFUSED_MOTIONS = {"PTP_REL", "LIN_REL", "CIRC", "CIRC_REL", "SPLINE", "ENDSPLINE", "SPL",
                    "SLIN", "SCIRC", "SPTP", "PTP_SPLINE", "ASYPTP", "ASYCONT"}
CONTROL_WORDS = {"LOOP", "ENDLOOP", "FOR", "ENDFOR", "WHILE", "ENDWHILE", "REPEAT", "UNTIL",
            "IF", "ELSE", "ENDIF", "SWITCH", "CASE", "DEFAULT", "ENDSWITCH", "GOTO", "HALT",
            "EXIT", "RETURN", "RESUME", "BRAKE", "INTERRUPT", "TRIGGER", "PULSE", "CONTINUE",
            "ANIN", "ANOUT", "DEFFCT", "ENDFCT", "SIGNAL", "STRUC", "ENUM"}
TIMEOUT_COMMENT = re.compile(r"\btimeout\s+([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*s\b", re.I)
#: The INI fold's standard stop-message interrupt (spaces removed, upper case).
STOPMESS = ("GLOBALINTERRUPTDECL3WHEN$STOPMESS==TRUEDOIR_STOPM()", "INTERRUPTON3")


@dataclasses.dataclass
class KrlValue:
    """A declared or inline value: a position, an axis target, a frame or a BOOL."""
    kind: str      # pos | axis | frame | bool | other
    dtype: str     # E6POS, POS, E6AXIS, AXIS, FRAME, BOOL (or the declared type)
    name: str      # as spelt (an inline one: "line<n>")
    fields: dict   # upper-case component -> float / str / dict; bool: {"VALUE": bool}
    file: str
    line: int

    def where(self):
        return f"{self.file}:{self.line}"


class KrlFile(SourceText):
    """Lines of one KRL file: code and comment split, errors name file:line."""

    def lines(self):
        """(line number, code, comment) of each line with code, ``&`` headers skipped."""
        out = []
        for number, raw in enumerate(self.text.lstrip("\ufeff").splitlines(), start=1):
            code, comment = self._split(raw, number)
            code = code.strip()
            if code.startswith("&") and not out:
                continue
            if code:
                out.append((number, code, comment))
        return out

    def _split(self, raw, number):
        return self.split_comment(raw, number, marker=";", quotes="\"'",
                                  unterminated="unterminated string or character literal")


def krl_number(text, file, line, what):
    t = text.strip()
    m = re.fullmatch(r"'([BH])([0-9A-Fa-f]+)'", t)
    if m:
        try:
            return float(int(m.group(2), 2 if m.group(1).upper() == "B" else 16))
        except ValueError:
            file.fail(line, f"{what}: {t} is not a {'binary' if m.group(1) == 'B' else 'hex'} "
                      "literal")
    if not _NUMBER.fullmatch(t):
        file.fail(line, f"{what}: {t!r} is not a number (only literal values are read)")
    value = float(t)
    if not math.isfinite(value):
        file.fail(line, f"{what}: {t!r} is not a finite number")
    return value


def aggregate(text, file, line, what):
    """``{[TYPE:] KEY value, ...}`` -> (type or "", {KEY: float | str | (type, dict)})."""
    tokens = re.findall(r"'[^']*'|\"[^\"]*\"|[{},:]|[^\s{},:]+", text)
    pos = 0

    def agg():
        nonlocal pos
        if pos >= len(tokens) or tokens[pos] != "{":
            file.fail(line, f"{what}: expected an aggregate {{...}}, got {text.strip()[:40]!r}")
        pos += 1
        dtype = ""
        if pos + 1 < len(tokens) and tokens[pos + 1] == ":":
            dtype = tokens[pos].upper()
            pos += 2
        fields = {}
        while pos < len(tokens) and tokens[pos] != "}":
            key = tokens[pos].upper()
            if not re.fullmatch(r"[A-Z_][A-Z0-9_]*", key):
                file.fail(line, f"{what}: {tokens[pos]!r} is not a component name")
            pos += 1
            if pos >= len(tokens):
                file.fail(line, f"{what}: value ends early")
            if tokens[pos] == "{":
                value = agg()
            else:
                value = tokens[pos]
                pos += 1
                if value.startswith("#") or value.upper() in ("TRUE", "FALSE"):
                    value = value.upper()
                else:
                    value = krl_number(value, file, line, f"{what} {key}")
            if key in fields:
                file.fail(line, f"{what}: component {key} given twice")
            fields[key] = value
            if pos < len(tokens) and tokens[pos] == ",":
                pos += 1
        if pos >= len(tokens):
            file.fail(line, f"{what}: missing '}}'")
        pos += 1
        return dtype, fields

    value = agg()
    if pos != len(tokens):
        file.fail(line, f"{what}: unexpected {' '.join(tokens[pos:])!r} after the aggregate")
    return value


def typed_value(dtype, fields, *, name, file, line, what):
    """A :class:`KrlValue` of an aggregate of ``dtype`` ("" = by its components)."""
    keys = set(fields)
    if not dtype:
        dtype = ("E6AXIS" if keys & set(AXIS_KEYS[:1]) and "X" not in keys else
                 "E6POS" if keys & set(POSE_KEYS) else "")
    if dtype in AXIS_TYPES:
        kind, need = "axis", AXIS_KEYS
        allowed = set(AXIS_KEYS) | set(EXTERNAL_KEYS)
    elif dtype in POS_TYPES:
        kind, need = "pos", POSE_KEYS
        allowed = set(POSE_KEYS) | {"S", "T"} | set(EXTERNAL_KEYS)
    elif dtype == "FRAME":
        kind, need, allowed = "frame", POSE_KEYS, set(POSE_KEYS)
    else:
        file.fail(line, f"{what}: the aggregate's type {dtype or '(none)'} is not read "
                  f"(read: {', '.join(READ_TYPES[:-2])})")
    missing = [k for k in need if k not in keys]
    if missing:
        file.fail(line, f"{what}: {dtype} without {', '.join(missing)} (a partial target takes "
                  "the missing components from the current position: give all of "
                  f"{', '.join(need)})")
    extra = sorted(keys - allowed)
    if extra:
        file.fail(line, f"{what}: {dtype} has no component {', '.join(extra)}")
    for k, v in fields.items():
        if not isinstance(v, float):
            file.fail(line, f"{what}: component {k} {v!r} is not a number")
    return KrlValue(kind, dtype, name, dict(fields), file.path, line)


_DECL = re.compile(rf"^(?:GLOBAL\s+)?(?:DECL\s+)?(?:GLOBAL\s+)?(?:CONST\s+)?({IDENT})\s+"
                   rf"({IDENT})\s*(\[[^\]]*\])?\s*(?:=\s*(.*))?$", re.I | re.S)
_KEYWORDS_NOT_TYPES = {"DEF", "END", "DEFDAT", "ENDDAT", "PTP", "LIN", "WAIT", "BAS", "IF",
                       "INTERRUPT", "GLOBAL", "HALT", "ENDIF", "DEFFCT", *REFUSED_MOTIONS,
                       *CONTROL_WORDS}


def declaration(file, line, code, values, notes):
    """Reads one declaration into ``values``; False if ``code`` is not one."""
    m = _DECL.match(code)
    decl = re.match(r"^(GLOBAL\s+)?DECL\b", code, re.I)
    if decl and (not m or m.group(1).upper() in _KEYWORDS_NOT_TYPES):
        file.fail(line, f"{code[:40]}: not read (a DECL of one name, with a literal value "
                  "or none)")
    if not m or m.group(1).upper() in _KEYWORDS_NOT_TYPES:
        return False
    if not decl and m.group(1).upper() not in READ_TYPES:
        return False   # without DECL only the predefined structure types declare
    dtype, ident, index, value = m.group(1).upper(), m.group(2), m.group(3), m.group(4)
    key = ident.lower()
    what = f"DECL {dtype} {ident}"
    if key in values:
        first = values[key]
        file.fail(line, f"{what}: {ident} is declared twice (first at {first.where()}; KRL "
                  "names ignore case)")
    if dtype not in READ_TYPES or index:
        values[key] = KrlValue("other", dtype, ident, {}, file.path, line)
        notes.append(("other", f"{dtype}{'[]' if index else ''} {ident}", file.path, line))
        return True
    if dtype == "BOOL":
        v = (value or "").strip().upper()
        if v not in ("TRUE", "FALSE", ""):
            file.fail(line, f"{what}: value {value.strip()!r} is not TRUE or FALSE")
        values[key] = KrlValue("bool", dtype, ident, {"VALUE": v == "TRUE" if v else None},
                               file.path, line)
        return True
    if value is None:
        values[key] = KrlValue("unset", dtype, ident, {}, file.path, line)
        return True
    if dtype == "LOAD":
        values[key] = KrlValue("load", dtype, ident, load_fields(
            aggregate(value, file, line, what)[1], file, line, what), file.path, line)
        return True
    adtype, fields = aggregate(value, file, line, what)
    if adtype and adtype != dtype:
        file.fail(line, f"{what}: the value is a {adtype} aggregate")
    values[key] = typed_value(dtype, fields, name=ident, file=file, line=line, what=what)
    return True


def load_fields(fields, file, line, what):
    """A KRL LOAD aggregate -> {"M": kg, "CM": {X..C} or None, "J": {X, Y, Z} or None}."""
    extra = sorted(set(fields) - {"M", "CM", "J"})
    if extra or "M" not in fields or not isinstance(fields["M"], float):
        file.fail(line, f"{what}: a load is {{M kg, CM {{X,Y,Z,A,B,C}} mm/deg, J {{X,Y,Z}} "
                  "kg m2}" + (f" (not {', '.join(extra)})" if extra else ""))
    if fields["M"] < 0:
        file.fail(line, f"{what}: the mass {fields['M']:g} kg must be >= 0")
    load = {"M": fields["M"], "CM": None, "J": None}
    for k in ("CM", "J"):
        if k in fields:
            if not isinstance(fields[k], tuple):
                file.fail(line, f"{what}: {k} is an aggregate")
            load[k] = fields[k][1]
    return load


def parse_dat(text, *, path):
    """The declarations of a ``.dat``: (name, {lower name: KrlValue}, notes)."""
    file = KrlFile(text, path)
    values, notes, name, state = {}, [], "", "top"
    for line, code, _comment in file.lines():
        words = code.split()
        head = words[0].upper()
        if head == "DEFDAT":
            if state != "top":
                file.fail(line, "a second DEFDAT")
            name, state = (words[1] if len(words) > 1 else ""), "in"
            continue
        if head == "ENDDAT":
            if state != "in":
                file.fail(line, "ENDDAT without DEFDAT")
            state = "done"
            continue
        if state != "in":
            file.fail(line, f"{words[0]}: outside DEFDAT ... ENDDAT")
        if not declaration(file, line, code, values, notes):
            file.fail(line, f"{words[0]}: only declarations are read in a .dat (not "
                      f"{code[:40]!r})")
    if state == "in":
        file.fail(len(text.splitlines()) or 1, "DEFDAT has no ENDDAT")
    return name, values, notes


__all__ = ["APPROXIMATIONS", "AXIS_KEYS", "CONTROL_WORDS", "EXTERNAL_KEYS", "IDENT", "KrlFile",
           "KrlValue", "POSE_KEYS", "POS_TYPES", "REFUSED_MOTIONS", "STOPMESS", "TIMEOUT_COMMENT",
           "aggregate", "declaration", "krl_number", "load_fields", "parse_dat",
           "typed_value"]
