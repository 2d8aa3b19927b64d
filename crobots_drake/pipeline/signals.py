"""The digital I/O of a planned cycle at its times, for the reports.

Every ``set_output`` and ``wait_input`` instruction of the cycle becomes a
:class:`~crobots_drake.report.SignalEvent` at the time its segment starts
(the sum of the durations before it, s), with the signal's number and
controller name from the cell's ``outputs:`` / ``inputs:``. A wait_input's
timeout is its segment's duration: the verified cycle waits that long at most.
"""

from crobots_drake.report import SignalEvent

__all__ = ["signal_events"]


def signal_events(cycle, cell):
    """SignalEvents (list, cycle order) of a Cycle's set_output / wait_input segments.

    Parameters
    ----------
    cycle : planning.cycle.Cycle
    cell : workcell.config.WorkcellConfig
        Its ``outputs`` and ``inputs`` (name -> SignalConfig).
    """
    events = []
    for seg in cycle.segments:
        ins = seg.instruction
        if ins.kind not in ("set_output", "wait_input"):
            continue
        name, value = ins.signal
        group = cell.outputs if ins.kind == "set_output" else cell.inputs
        declared = group[name]
        events.append(SignalEvent(
            kind=ins.kind, index=ins.index, instruction=ins.label, name=name,
            value=bool(value), number=int(declared.number),
            controller_name=declared.controller_name or name, time=float(seg.t_start),
            timeout=float(ins.wait) if ins.kind == "wait_input" else None))
    return events
