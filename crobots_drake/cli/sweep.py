"""``crobots sweep``: a cell's verification over a grid of payloads, speeds, gains."""

from crobots_drake.cli.common import add_cell_arguments, positive_int


def _cmd_sweep(args):
    from crobots_drake.pipeline.sweep import choose_backend, parse_over, run_sweep
    from crobots_drake.pipeline.sweep_outputs import write_sweep
    from crobots_drake.pipeline.verify import check_report_folder
    over = parse_over(args.over)          # bad input first, before any work
    choose_backend(args.backend, args.address)
    check_report_folder(args.out)
    result = run_sweep(workcell=args.workcell, program=args.program, over=over,
                       workers=args.jobs, backend=args.backend, address=args.address,
                       payload_name=args.payload)
    paths = write_sweep(args.out, result.rows, result.parameters)
    for r in result.rows:
        params = " ".join(f"{n}={r[n]:g}" for n in result.parameters)
        t = "-" if r["cycle_time_s"] is None else f"{r['cycle_time_s']:.3f} s"
        c = "-" if r["min_clearance_m"] is None else f"{r['min_clearance_m'] * 1000:.1f} mm"
        line = f"{r['case']:4d}  {params}  {r['verdict']:6s}  cycle {t}, clearance {c}"
        if r["reason"]:
            line += f"; {r['reason']}"
        print(line)
    counts = {v: sum(r["verdict"] == v for r in result.rows) for v in ("safe", "unsafe", "error")}
    print(f"{len(result.rows)} cases on {result.backend} ({result.workers} workers) in "
          f"{result.wall_time:.1f} s: " + ", ".join(f"{n} {v}" for v, n in counts.items()))
    for p in paths:
        print(f"wrote {p}")
    return result.exit_status


def register(sub):
    """Adds ``sweep`` to the subcommands."""
    p = sub.add_parser(
        "sweep", help="verify a cell over a grid of payloads, speed overrides and gains "
                      "(Ray, or a process pool; exit 0 all safe, 1 any not, 2 bad input)")
    add_cell_arguments(p)
    p.add_argument("--over", nargs="+", required=True, metavar="NAME=SPEC",
                   help="a parameter and its values: name=a:b:n (n values a..b) or "
                        "name=v1,v2,...; names: payload (kg), speed (factor on every "
                        "speed override, (0, 1]), tcp_speed_scale (factor), wn (rad/s, "
                        "every joint), ki (1/s³); the cases are the product")
    p.add_argument("--payload", default=None, metavar="NAME",
                   help="payload=... is the mass (kg) of the cell's payload NAME (any "
                        "robot; its inertia scaled with it) instead of a spec robot's "
                        "payload point mass")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for sweep.csv, sweep.json and sweep.png")
    p.add_argument("--jobs", type=positive_int, default=2,
                   help="worker processes (pool) or CPUs (local Ray); default 2")
    p.add_argument("--backend", choices=("ray", "pool"), default=None,
                   help="default: ray when installed, else a process pool")
    p.add_argument("--address", default=None, metavar="ADDR",
                   help="an existing Ray cluster: auto, or ray://HOST:10001")
    p.set_defaults(func=_cmd_sweep)
