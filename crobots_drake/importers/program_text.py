"""The program.yaml text an importer writes: points and instructions with comments.

Shared by every language's importer: each gives its points (world-frame
``xyz`` m and ``quat`` w, x, y, z, or ``joints`` by the robot's joint names
with a unit suffix) and its instructions, each with a comment saying where
it came from; this module prints them as a program crobots reads back
(:func:`crobots_drake.program.load_program`).
"""

import dataclasses
import json

from crobots_drake.errors import ProgramError


class SourceText:
    """A controller file's text and path; :meth:`fail` is the importers' one
    way to refuse it (exit 2, ``file:line: message``)."""

    def __init__(self, text, path):
        self.path = str(path)
        self.text = text

    def fail(self, line, message):
        raise ProgramError(f"{self.path}:{line}: {message}")

    def split_comment(self, raw, number, *, marker, quotes, unterminated):
        """``(code, comment)`` of one line: split at the first ``marker`` outside
        a string quoted by one of ``quotes``; an open string is refused with
        the message ``unterminated``."""
        quote = None
        for k, ch in enumerate(raw):
            if quote:
                if ch == quote:
                    quote = None
            elif ch in quotes:
                quote = ch
            elif ch == marker:
                return raw[:k], raw[k + 1:]
        if quote:
            self.fail(number, unterminated)
        return raw, ""


@dataclasses.dataclass
class ImportedPoint:
    """One point: ``fields`` is the program's point mapping (xyz/quat or joints)."""
    name: str
    fields: dict
    comment: str = ""
    line: int | None = None   # its line in the controller program (for messages)


@dataclasses.dataclass
class ImportedInstruction:
    """One instruction: ``fields`` is the program's instruction mapping."""
    fields: dict
    comment: str = ""
    line: int | None = None   # its line in the controller program (for messages)


@dataclasses.dataclass
class ImportedProgram:
    """What an importer read: name, header comment lines, points, instructions."""
    name: str
    header: list
    points: list
    instructions: list
    notes: list = dataclasses.field(default_factory=list)   # lines for stderr


def _flow(value):
    """A YAML flow value: numbers exactly (repr), mappings and lists inline."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_flow(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_flow(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(float(value))
    if isinstance(value, str):
        return json.dumps(value)
    return str(value)


#: Keys a YAML 1.1 reader takes for a bool or null: a point of that name is quoted.
_YAML_WORDS = {"y", "yes", "n", "no", "true", "false", "on", "off", "null", "~"}


def _key(name):
    return json.dumps(name) if name.lower() in _YAML_WORDS else name


def program_text(program):
    """The program.yaml text of an :class:`ImportedProgram`."""
    lines = [f"# {line}" for line in program.header]
    lines.append(f"name: {_flow(program.name)}")
    lines.append("points:" if program.points else "points: {}")
    for pt in program.points:
        tail = f"   # {pt.comment}" if pt.comment else ""
        lines.append(f"  {_key(pt.name)}: {_flow(pt.fields)}{tail}")
    lines.append("instructions:")
    for ins in program.instructions:
        items = list(ins.fields.items())
        tail = f"   # {ins.comment}" if ins.comment else ""
        key, value = items[0]
        lines.append(f"  - {key}: {_flow(value)}" + ("" if len(items) > 1 else tail))
        for k, (key, value) in enumerate(items[1:], start=1):
            lines.append(f"    {key}: {_flow(value)}" + (tail if k == len(items) - 1 else ""))
    return "\n".join(lines) + "\n"


__all__ = ["ImportedInstruction", "ImportedPoint", "ImportedProgram", "SourceText",
           "program_text"]
