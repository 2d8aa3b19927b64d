"""Stage 5: export the checked program for a robot controller or CAD.

The export is built from the program as it was checked (its timed cycle and
its check report): nothing is planned or checked again here. An unverified
program is refused unless ``force`` (a forced export says so in its header).
For ``dxf`` the SIMULATED_PATH layer needs the controller simulation's TCP
path: :func:`simulated_path_of` takes it from a simulate stage's report.
"""

import numpy as np

from crobots_drake.errors import ExportError

DXF_SAMPLE_PERIOD = 0.01  # s between planned-path vertices in a DXF


def _flat(text):
    return " ".join(str(text).split())


def simulated_path_of(session, sim, cycle=None):
    """``(p_WTcp (K, 3) m or None, note)`` of a simulate stage's SimulationReport
    (through each instruction's tool when the planned ``cycle`` is given)."""
    if sim is None or sim.result is None:
        why = sim.error if sim is not None else "not simulated"
        return None, f"the controller simulation gave no path ({_flat(why)})"
    result = sim.result
    if cycle is None:
        p_WTcp = session.scene.p_WTcp(result.q)
    else:
        from crobots_drake.workcell.loads import cycle_p_WTcp
        p_WTcp = cycle_p_WTcp(session.scene, cycle, result.ts, result.q)
    step = float(result.ts[1] - result.ts[0]) if len(result.ts) > 1 else 0.0
    note = (f"TCP path of the controller simulation (the cell's controller: section), "
            f"{len(p_WTcp)} samples, {step:g} s apart, t = 0 to {float(result.ts[-1]):g} s; "
            f"{_flat(sim.summary_line())}")
    return p_WTcp, note


def validate_export_options(*, format, units="m,rad", sampled_dt=None):
    """Refuses an unknown format, bad units or a bad period before any work."""
    from crobots_drake.export import FORMATS
    from crobots_drake.export.data import parse_units
    if format not in FORMATS:
        raise ExportError(f"format {format!r}: unknown, expected one of {', '.join(FORMATS)}")
    parse_units(units)
    if sampled_dt is not None and not (np.isfinite(sampled_dt) and sampled_dt > 0):
        raise ExportError(f"--sampled {sampled_dt!r}: the period must be > 0 (s)")


def export_checked(session, planned, report, *, format, path, units="m,rad",
                   sampled_dt=None, force=False, sim=None):
    """Writes a checked program in ``format`` (see :data:`crobots_drake.export.FORMATS`).

    Parameters
    ----------
    session : pipeline.Session
    planned : pipeline.plan.Planned
    report : report.CheckReport
        The planned check of ``planned`` (``ok`` decides ``verified``).
    sim : pipeline.simulate.SimulationReport, optional
        The controller simulation, for the DXF's SIMULATED_PATH; for ``dxf``
        without one the cell's controller is simulated along the cycle.

    Returns
    -------
    list of Path
        The files written (two for ``krl``).

    Raises
    ------
    ExportError
        Refused (unverified, without ``force``), bad options, or a program
        that cannot be planned.
    """
    from crobots_drake.export import export
    from crobots_drake.export.program_data import make_export_data
    validate_export_options(format=format, units=units, sampled_dt=sampled_dt)
    if planned.cycle is None:
        raise ExportError(f"cannot export: the program cannot be planned: {planned.failure}")
    simulated_p_WTcp, simulated_note = None, ""
    if format == "dxf" and (report.ok or force):
        if sim is None:
            from crobots_drake.pipeline.simulate import simulate_program
            sim = simulate_program(session=session, cycle=planned.cycle)
        simulated_p_WTcp, simulated_note = simulated_path_of(session, sim, planned.cycle)
    dt = sampled_dt if sampled_dt is not None else (
        DXF_SAMPLE_PERIOD if format == "dxf" else None)
    data = make_export_data(
        scene=session.scene, cycle=planned.cycle, report=report, sampled_dt=dt,
        simulated_p_WTcp=simulated_p_WTcp, simulated_note=simulated_note,
        source=f"workcell {session.workcell.path}; program {session.program_path}")
    return export(data=data, format=format, path=path, units=units, sampled_dt=sampled_dt,
                  force=force)


#: Formats whose straight lines run at a controller TCP speed.
CONTROLLER_FORMATS = ("rapid", "krl", "urscript")


def speed_notes(session, cycle, format):
    """Lines for stderr: the moves a controller file runs faster than verified.

    A ``movel`` timed only by a fraction of the joint limits (no
    ``tcp_speed_mm_s``) is written with its verified *peak* TCP speed as the
    controller's line speed (RAPID v_tcp, KRL $VEL.CP, URScript v), which
    the controller holds along the whole line: its cycle is shorter than
    the verified one. Giving the movel ``tcp_speed_mm_s`` makes both the same.
    """
    if format not in CONTROLLER_FORMATS or not session.scene.kinematics.has_orientation:
        return []
    lines = [seg.instruction.label for seg in cycle.segments
             if seg.instruction.kind == "movel" and seg.instruction.tcp_speed is None
             and seg.path is not None]
    if not lines:
        return []
    return [f"{format}: movel without tcp_speed_mm_s ({'; '.join(lines)}) written at its "
            "verified peak TCP speed, which the controller holds along the line: the "
            "controller's cycle is shorter than the verified one; give each movel "
            "tcp_speed_mm_s to make them the same"]


__all__ = ["CONTROLLER_FORMATS", "DXF_SAMPLE_PERIOD", "export_checked", "simulated_path_of",
           "speed_notes",
           "validate_export_options"]
