"""Benchmark: loading a 1,000-part STEP cell, cold (empty cache) and cached.

Writes an assembly of N small solids (scripts/make_example_step.py --parts
N: boxes and cylinders, 40-80 mm) and a cell holding it as one obstacle
(the demo's revolute arm), then times, each run in a fresh process:

- ``read``: :func:`read_cad_assembly` (OpenCascade in its child process:
  parse, translate, tessellate; cached: the file's hash and the manifest);
- ``scene``: the whole :func:`MakeScene` of the cell (read, each part's
  convex pieces, the plant with N bodies), i.e. the cell's load time.

Cold runs start from an empty cache folder; cached runs reuse the last
one. Prints the median of each (s) and the cold/cached ratio.

Usage: python scripts/bench_step.py [--parts 1000] [--cold 3] [--cached 5] [--work DIR]
"""

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

CELL = """\
name: step_bench
robot:
  spec:
    configuration: revolute
    dimensions: {base_height: 0.5, link1: 0.5, link2: 0.45}
  tool: {p_WristTcp: [0, 0, 0.10], mass: 0.2}
obstacles:
  - name: parts
    mesh: {file: cell.step, tolerance_mm: 0.5}
"""

_ONE_RUN = """
import json, sys, time
what, cell, cache = sys.argv[1:4]
from crobots_drake.workcell.geometry.step import read_cad_assembly
from crobots_drake.workcell.scene import MakeScene
t0 = time.perf_counter()          # imports (pydrake: ~2 s) excluded
if what == "read":
    n = len(read_cad_assembly(path=cell + "/cell.step", cache_dir=cache).parts)
else:
    scene = MakeScene(workcell=cell, cache_dir=cache)
    n = scene.plant.num_bodies()
print(json.dumps({"seconds": time.perf_counter() - t0, "n": n}))
"""


def _run(what, cell, cache):
    """{"seconds", "n"} of one ``what`` in a fresh process (imports excluded)."""
    proc = subprocess.run([sys.executable, "-c", _ONE_RUN, what, str(cell), str(cache)],
                          capture_output=True, text=True, cwd=REPO)
    if proc.returncode != 0:
        raise SystemExit(f"bench_step: {what} failed: {proc.stderr.strip()[-500:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--parts", type=int, default=1000, help="solids in the assembly")
    parser.add_argument("--cold", type=int, default=3, help="cold runs of each measure")
    parser.add_argument("--cached", type=int, default=5, help="cached runs of each measure")
    parser.add_argument("--work", type=Path, default=None,
                        help="folder for the cell and caches (default: a temporary one)")
    args = parser.parse_args(argv)
    work = args.work or Path(tempfile.mkdtemp(prefix="crobots-bench-step-"))
    cell = work / "cell"
    cell.mkdir(parents=True, exist_ok=True)
    (cell / "workcell.yaml").write_text(CELL)
    step = cell / "cell.step"
    if not step.exists():
        t0 = time.perf_counter()
        subprocess.run([sys.executable, str(REPO / "scripts" / "make_example_step.py"),
                        "--parts", str(args.parts), "--out", str(step)], check=True,
                       stdout=subprocess.DEVNULL)
        print(f"wrote {step} ({step.stat().st_size / 2 ** 20:.1f} MiB) in "
              f"{time.perf_counter() - t0:.1f} s")
    results = {}
    for what in ("read", "scene"):
        cold = []
        for k in range(args.cold):
            cache = work / f"cache-{what}"
            shutil.rmtree(cache, ignore_errors=True)
            r = _run(what, cell, cache)
            cold.append(r["seconds"])
            print(f"  {what} cold run {k + 1}: {r['seconds']:.2f} s ({r['n']} parts/bodies)",
                  flush=True)
        cached = [_run(what, cell, work / f"cache-{what}")["seconds"]
                  for _ in range(args.cached)]
        results[what] = (statistics.median(cold), statistics.median(cached))
    print(f"STEP {args.parts} parts ({step.stat().st_size / 2 ** 20:.1f} MiB), medians of "
          f"{args.cold} cold / {args.cached} cached runs:")
    for what, (cold, cached) in results.items():
        print(f"  {what:6s} cold {cold:7.2f} s   cached {cached:6.3f} s   "
              f"ratio {cold / cached:6.0f}x")
    if args.work is None:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
