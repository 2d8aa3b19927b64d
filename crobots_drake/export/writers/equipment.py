"""What the robot-language writers share about tools, loads and Cartesian targets.

Pure functions of a validated :class:`~crobots_drake.export.data.ExportData`:
the tools and (tool, payload) loads a cycle uses, in the order it uses them,
and each row's TCP pose in the base frame.
"""

import numpy as np

from crobots_drake.errors import ExportError
from crobots_drake.export.controller import matrix_of_quat
from crobots_drake.export.data import DEFAULT_TOOL


def tools_in_use(data):
    """The tool names the cycle uses, in first-use order (the start tool first)."""
    names = [DEFAULT_TOOL]
    for ins in data.cycle():
        if ins.tool not in names:
            names.append(ins.tool)
    return names


def loads_in_use(data):
    """The ``(tool, payload or None)`` loads the cycle carries, in first-use order."""
    loads = [(DEFAULT_TOOL, None)]
    for ins in data.cycle():
        load = (ins.tool, ins.payload)
        if load not in loads:
            loads.append(load)
    return loads


def payloads_in_use(data):
    """The payload names the cycle picks up, in first-use order."""
    names = []
    for ins in data.cycle():
        if ins.payload is not None and ins.payload not in names:
            names.append(ins.payload)
    return names


def uses_equipment(data):
    """True when the cycle changes the tool or the payload."""
    return any(ins.kind in ("tool", "payload") for ins in data.cycle())


def require_tools(data, format):
    """``data.tools``, which an oriented robot's or a tool-changing export needs.

    Raises
    ------
    ExportError
        No tools given, or a tool the cycle uses is missing.
    """
    if data.tools is None:
        raise ExportError(
            f"tools: {format} writes Cartesian targets and tool data; ExportData.tools "
            f"must give at least the robot's own tool ({DEFAULT_TOOL!r})")
    for name in tools_in_use(data):
        if name not in data.tools:
            raise ExportError(f"tools: the cycle uses tool {name!r}, which ExportData.tools "
                              f"does not give")
    return data.tools


def tcp_pose(data, row):
    """``(R_BTcp (3, 3), p_BTcp (3,) m)`` of row ``row``'s target."""
    return matrix_of_quat(data.quat_BTcp[row]), np.asarray(data.p_BTcp[row], float)


def turn_bits(q_controller):
    """KUKA Turn: bit i set when axis i + 1 is negative (controller values, (6,))."""
    q = np.asarray(q_controller, float)
    return int(sum(1 << i for i, v in enumerate(q[:6]) if v < 0.0))


__all__ = ["loads_in_use", "payloads_in_use", "require_tools", "tcp_pose", "tools_in_use",
           "turn_bits", "uses_equipment"]
