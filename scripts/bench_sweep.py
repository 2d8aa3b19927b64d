"""Benchmark: a sweep of 24 cases on the local Ray against the process pool.

What is compared
----------------
``crobots sweep workcells/demo --over payload=0.5:3:4 speed=0.5,0.8,1
wn=10,20`` (4 x 3 x 2 = 24 cases: plan, certified check, simulation and its
check per case) through :func:`crobots_drake.pipeline.sweep.run_sweep`, as
the command runs it, on

* ``pool``: a fresh ``ProcessPoolExecutor`` (spawn) of ``--jobs`` workers;
* ``ray``: a fresh local Ray (``ray.init(num_cpus=jobs)``, no dashboard,
  127.0.0.1) started and shut down by the sweep, ``--jobs`` CPUs.

Both are cold each repeat (new worker processes: each imports pydrake and
builds its scenes, one per payload it meets, and its plans, one per
(payload, speed)); that is what one ``crobots sweep`` costs. The start and
shutdown of an empty local Ray are timed separately (``ray_start``). Timings
are medians over interleaved repeats (pool, ray, pool, ...); the rows of the
two backends are compared for equality (bit for bit) on every repeat.

Run::

    nice python3 scripts/bench_sweep.py [--jobs 2] [--repeats 3]
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from crobots_drake.pipeline.sweep import parse_over, ray_available, run_sweep  # noqa: E402

OVER = ["payload=0.5:3:4", "speed=0.5,0.8,1", "wn=10,20"]


def ray_start(jobs):
    import ray
    from crobots_drake.pipeline.sweep import _ray_init
    t = time.perf_counter()
    _ray_init(None, jobs)
    ray.shutdown()
    return time.perf_counter() - t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cell", default=str(ROOT / "workcells" / "demo"))
    args = ap.parse_args(argv)
    over = parse_over(OVER)
    backends = ["pool"] + (["ray"] if ray_available() else [])
    times = {b: [] for b in backends}
    first = {}
    for k in range(args.repeats):
        for b in backends:
            r = run_sweep(workcell=args.cell, over=over, workers=args.jobs, backend=b)
            times[b].append(r.wall_time)
            if b not in first:
                first[b] = r.rows
            assert r.rows == first["pool"], f"{b} rows differ from the pool's"
            verdicts = {v: sum(x["verdict"] == v for x in r.rows)
                        for v in ("safe", "unsafe", "error")}
            print(f"repeat {k}: {b:4s} {len(r.rows)} cases in {r.wall_time:.2f} s "
                  f"({verdicts})", flush=True)
    print(f"\ncell {args.cell}, --over {' '.join(OVER)}, {args.jobs} workers, "
          f"{args.repeats} repeats (medians):")
    med = {b: statistics.median(t) for b, t in times.items()}
    for b in backends:
        print(f"  {b:10s} {med[b]:7.2f} s  ({med[b] / 24:.2f} s per case)")
    if "ray" in med:
        start = statistics.median(ray_start(args.jobs) for _ in range(args.repeats))
        print(f"  ray_start  {start:7.2f} s  (an empty local Ray: init + shutdown)")
        print(f"  ray / pool {med['ray'] / med['pool']:7.2f}")
        print("  rows: identical on both backends (bit for bit)")
    else:
        print("  ray: not installed (pip install 'crobots_drake[ray]'); pool only")


if __name__ == "__main__":
    main()
