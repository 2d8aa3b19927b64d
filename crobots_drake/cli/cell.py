"""The commands on a work cell: check, show, run, simulate, verify, export."""

import json
import math
import sys

from crobots_drake.cli.common import (
    add_cell_arguments, add_meshcat_arguments, finite_float, positive_int, usage_error)
from crobots_drake.errors import EXIT_FAILED, EXIT_OK


def _print_check_table(report):
    print(f"{'instruction':28s} {'t0 (s)':>8s} {'dur (s)':>8s} {'clearance (mm)':>15s}  verdict")
    for i in report.instructions:
        clearance = (f"{i.min_clearance * 1000:15.2f}" if math.isfinite(i.min_clearance)
                     else f"{'-':>15s}")
        if i.collision is not None:
            verdict = (f"CONTACT {i.collision.bodies[0]} vs {i.collision.bodies[1]} at "
                       f"t={i.collision.time:.3f} s")
        elif i.error:
            verdict = f"FAILED {i.error}"
        else:
            verdict = "ok"
        print(f"{i.label[:28]:28s} {i.t_start:8.3f} {i.duration:8.3f} {clearance}  {verdict}")
    for line in report.detail_lines():   # TCP speeds of the movels, the I/O at its times
        print(line)
    print(report.summary_line())


def _cmd_check(args):
    from crobots_drake.pipeline import check
    from crobots_drake.report import write_junit
    report = check(args.workcell, args.program, clearance_tolerance=args.tolerance)
    if args.junit:
        write_junit(args.junit, [report])
    if args.json:
        print(report.to_json())
    else:
        _print_check_table(report)
    return EXIT_OK if report.ok else EXIT_FAILED


def _cmd_show(args):
    from crobots_drake.playback import show
    show(workcell=args.workcell, host=args.host, port=args.port, html=args.html)
    if args.html:
        print(f"wrote {args.html}")
    return EXIT_OK


def _cmd_run(args):
    from crobots_drake.playback import run
    report = run(workcell=args.workcell, program=args.program, host=args.host,
                 port=args.port, html=args.html, clearance_tolerance=args.tolerance)
    if args.html:
        print(f"wrote {args.html}")
    return EXIT_OK if report.ok else EXIT_FAILED


def _cmd_export(args):
    from crobots_drake.pipeline import check_planned, export_checked, open_session, plan
    from crobots_drake.pipeline.export import validate_export_options
    # Bad options are refused before the (slow) load and check.
    validate_export_options(format=args.format, units=args.units, sampled_dt=args.sampled)
    session = open_session(workcell=args.workcell, program=args.program)
    planned = plan(session)
    report = check_planned(session, planned)
    paths = export_checked(session, planned, report, format=args.format, path=args.output,
                           units=args.units, sampled_dt=args.sampled, force=args.force)
    if not report.ok:
        sys.stderr.write(f"crobots: warning: FORCED export of an unverified program: "
                         f"{report.summary_line()}\n")
    from crobots_drake.pipeline.export import speed_notes
    for note in speed_notes(session, planned.cycle, args.format):
        sys.stderr.write(f"crobots: note: {note}\n")
    for p in paths:
        print(f"wrote {p}")
    return EXIT_OK


def _controller_overrides(args):
    """The controller flags' values by name, None where not given (the
    library merges them: control.config.controller_with_overrides)."""
    from crobots_drake.control.config import OVERRIDE_KEYS
    values = {name: getattr(args, name) for name in OVERRIDE_KEYS}
    values["friction_known"] = values["friction_known"] or None   # store_true
    return values


def _add_controller_arguments(p):
    g = p.add_argument_group("controller (overrides the cell's controller: section)")
    g.add_argument("--wn", type=finite_float, nargs="+", metavar="RAD_S",
                   help="natural frequency per joint (rad/s): Kp = wn², Kv = 2 ζ wn")
    g.add_argument("--zeta", type=finite_float, nargs="+", help="damping ratio (default 1)")
    g.add_argument("--kp", type=finite_float, nargs="+", metavar="1/S2",
                   help="proportional gain per joint (1/s²)")
    g.add_argument("--kv", type=finite_float, nargs="+", metavar="1/S",
                   help="derivative gain per joint (1/s)")
    g.add_argument("--ki", type=finite_float, nargs="+", metavar="1/S3",
                   help="integral gain per joint (1/s³); needs Ki < Kv Kp (eq 64); "
                        "without --kp/--wn it changes the cell's gains")
    g.add_argument("--relay", type=finite_float, nargs="+", metavar="NM",
                   help="relay torque per joint (N·m or N)")
    g.add_argument("--band", type=finite_float, nargs="+", metavar="RAD",
                   help="relay dead band per joint (rad or m; default 0.034)")
    g.add_argument("--sampling-period", type=finite_float, metavar="S",
                   help="state sampling period (s); 0 = continuous")
    g.add_argument("--controller-period", type=finite_float, metavar="S",
                   help="torque hold period (s); 0 = continuous")
    g.add_argument("--payload-estimate", type=finite_float, metavar="KG",
                   help="payload mass the controller assumes (kg)")
    g.add_argument("--wet", type=finite_float, nargs="+", metavar="NMS",
                   help="plant viscous friction per joint (N·m·s/rad)")
    g.add_argument("--dry", type=finite_float, nargs="+", metavar="NM",
                   help="plant Coulomb friction per joint (N·m)")
    g.add_argument("--friction-known", action="store_true",
                   help="the controller compensates the plant friction")
    g.add_argument("--max-error", type=finite_float, nargs="+", metavar="RAD",
                   help="fail when a joint's simulated tracking error exceeds this "
                        "(rad or m; 1 value or one per joint; default the cell's "
                        "controller.max_tracking_error, else 0.05 rad / 0.005 m)")


def _cmd_simulate(args):
    from crobots_drake.pipeline import check_planned, open_session, plan
    from crobots_drake.pipeline.outputs import validate_outputs
    from crobots_drake.pipeline.simulate import (
        controller_config, resolve_controller, simulate_program)
    validate_outputs(out=args.out, html=args.html)   # before any work
    session = open_session(workcell=args.workcell, program=args.program)
    config, overridden = controller_config(session, _controller_overrides(args))
    resolve_controller(session=session, config=config, overridden=overridden)  # fail fast
    planned = plan(session)
    checked = check_planned(session, planned)
    if not planned.ok:
        print(checked.summary_line())
        return EXIT_FAILED
    report = simulate_program(session=session, cycle=planned.cycle, config=config,
                              out=args.out, html=args.html, planned=checked,
                              overridden=overridden)
    for note in report.warnings:
        sys.stderr.write(f"crobots: warning: {note}\n")
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    else:
        if report.metrics:
            print(f"{'joint':10s} {'max |e|':>10s} {'rms e':>10s} {'overshoot':>10s} "
                  f"{'settle (s)':>10s} {'peak τ/limit':>12s} {'saturated (s)':>13s}")
            for name, m in report.metrics.items():
                settle = "-" if m["settling_time"] is None else f"{m['settling_time']:.3f}"
                print(f"{name:10s} {m['max_error']:10.3g} {m['rms_error']:10.3g} "
                      f"{m['overshoot']:10.3g} {settle:>10s} {m['peak_torque_fraction']:12.3f} "
                      f"{m['saturated_time']:13.3f}")
        print(report.summary_line())
        for f in report.files:
            print(f"wrote {f}")
    return EXIT_OK if report.ok else EXIT_FAILED


def _cmd_verify(args):
    from crobots_drake.pipeline.verify import print_summary, verify, verify_all
    if args.all is not None:
        if args.workcell is not None:
            raise usage_error("give --all FOLDER or WORKCELL, not both")
        rows = verify_all(folder=args.all, out=args.out, workers=args.jobs,
                          backend=args.backend, address=args.address)
        width = max(len(str(r[0])) for r in rows)
        for cell, status, line in rows:
            print(f"{str(cell):{width}s}  exit {status}  {line}")
        return max(status for _, status, _ in rows)
    result = verify(workcell=args.workcell, program=args.program, out=args.out,
                    progress=sys.stderr.isatty())
    print_summary(result)
    return result.exit_status


def register(sub):
    """Adds check, show, run, simulate, verify and export to the subcommands."""
    p = sub.add_parser(
        "check", help="verify a program: reachable, within limits, collision-free "
                      "(exit 0 ok, 1 failed, 2 bad input)")
    add_cell_arguments(p)
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--junit", metavar="FILE", help="write JUnit XML, one test case "
                   "per instruction")
    p.add_argument("--tolerance", type=finite_float, default=None, metavar="M",
                   help="clearance (m) below which motion counts as a collision; "
                        "default the cell's check.clearance_tolerance (0.001)")
    p.set_defaults(func=_cmd_check)

    p = sub.add_parser("show", help="open the work cell in Meshcat at its home pose")
    p.add_argument("workcell", metavar="WORKCELL",
                   help="work cell folder or its workcell.yaml")
    add_meshcat_arguments(p)
    p.set_defaults(func=_cmd_show)

    p = sub.add_parser("run", help="play the checked cycle back in Meshcat (Run Cycle)")
    add_cell_arguments(p)
    add_meshcat_arguments(p)
    p.add_argument("--tolerance", type=finite_float, default=None, metavar="M",
                   help="clearance tolerance (m); default the cell's")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("simulate", help="simulate the digital controller along the program "
                                        "and check the simulated motion")
    add_cell_arguments(p)
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write simulation.csv, tracking_error.png, torque.png, "
                        "simulation.json here")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--html", metavar="FILE", default=None,
                   help="write a replay with the planned and simulated TCP paths")
    _add_controller_arguments(p)
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser("verify", help="the whole verification of a program and its "
                                      "report (default: the built-in demo cell)")
    p.add_argument("workcell", metavar="WORKCELL", nargs="?", default=None,
                   help="work cell folder or its workcell.yaml (default: the demo cell)")
    p.add_argument("program", metavar="PROGRAM", nargs="?", default=None,
                   help="program.yaml, a teach file or a controller program (.mod, "
                        ".script, ...) imported for the cell (default: the cell's "
                        "program.yaml)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="report folder (default crobots-report/<cell>)")
    p.add_argument("--all", metavar="FOLDER", default=None,
                   help="verify every cell in FOLDER, one line per cell")
    p.add_argument("--jobs", type=positive_int, default=2,
                   help="worker processes for --all (default 2)")
    p.add_argument("--backend", choices=("pool", "ray"), default=None,
                   help="--all on a process pool (default) or on Ray "
                        "(pip install 'crobots_drake[ray]')")
    p.add_argument("--address", default=None, metavar="ADDR",
                   help="--all on an existing Ray cluster: auto, or ray://HOST:10001")
    p.set_defaults(func=_cmd_verify)

    from crobots_drake.export import FORMATS
    p = sub.add_parser("export", help="export the verified program as point arrays "
                                      "for robot controllers and CAD")
    add_cell_arguments(p)
    p.add_argument("--format", required=True, choices=FORMATS,
                   help="csv, json (points; --sampled for the trajectory), teach "
                        "(thesis point file), rapid (ABB), krl (KUKA .src/.dat), "
                        "urscript (UR), dxf (TCP paths for AutoCAD)")
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="file to write")
    p.add_argument("--sampled", type=finite_float, default=None, metavar="DT",
                   help="csv/json: the timed trajectory (t, q, q̇, TCP) every DT s")
    p.add_argument("--units", default="m,rad",
                   help="csv/json/dxf units: m,rad (default), mm,deg, m,deg, mm,rad")
    p.add_argument("--force", action="store_true",
                   help="export even if the program fails verification (the file's "
                        "header says so)")
    p.set_defaults(func=_cmd_export)
