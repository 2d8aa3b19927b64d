"""Benchmark: certified check cost and load time of big cells (10, 100, 1,000 obstacles).

The cell: ``workcells/demo`` (its robot, table, fixtures, fence, floor and
its program) plus N random boxes (3-15 cm) scattered over a 12 m x 12 m hall
around the robot (``big_cell_boxes``): about 5 % of them near the arm (within
0.3 m of the ball its reach bound allows, but >= 2 cm from the robot's swept
volume so the program stays free), the rest anywhere in the hall, most of
them far out of reach. The program is the demo's, unchanged. With
``--layout dense`` every box is in the robot's own corner instead
(``scripts/bench_collision.py``'s layout: uniform over
[-0.7, 1.4] x [-1.4, 1.4] x [0.05, 1.6] m, >= 2 cm from the sweep), so
nearly all are kept: then only Drake's broad phase keeps the cost down.

Measured, per N, medians of interleaved repeats in one run:

* load: ``open_session`` (the cell file read, the plant and scene built, the
  checker and its reduced scene built);
* check: ``check_planned``'s ``timings["collision_check"]`` (the certified
  sweep and the certified minimum search, what ``crobots check`` runs), with
  the obstacle culling on (default) and off
  (``crobots_drake.collision.culling.CULLING = False``, the whole cell in the
  checker's scene);
* the ratios of the check time at N to that at 10.

``--load-ab`` instead times the load of the largest cell only, with and
without its two load measures (the reduced scene's default poses from the
plant's own context instead of a context of the whole diagram, and the
cyclic GC paused while ``open_session`` runs), interleaved in one process,
and prints both medians and their ratio: the machine's load swings 2x
between runs, a ratio within one run does not.

Run:
    python scripts/bench_big_cells.py [--repeats 5] [--sizes 10 100 1000]
    python scripts/bench_big_cells.py --load-ab [--repeats 9] [--sizes 1000]
"""

import argparse
import math
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from crobots_drake.pipeline import check_planned, open_session, plan

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "workcells" / "demo"
NEAR_FRACTION = 0.05
BOX_MARGIN = 0.02  # m between a near box and the swept robot


def swept_points(session, cycle, n_times=1500):
    """Points (M, 3) m covering the robot's collision geometry along the cycle,
    with a radius (m) each point's ball must be grown by to cover the geometry."""
    scene = session.scene
    plant, inspector = scene.plant, scene.scene_graph.model_inspector()
    ctx = plant.CreateDefaultContext()
    local = []
    for b in plant.GetBodyIndices(scene.robot_instance):
        body = plant.get_body(b)
        for gid in plant.GetCollisionGeometriesForBody(body):
            shape, X_BG = inspector.GetShape(gid), inspector.GetPoseInFrame(gid)
            r, length = shape.radius(), shape.length()  # the demo robot's shapes are cylinders
            n = max(2, math.ceil(length / r) + 1)
            z = np.linspace(-0.5 * length, 0.5 * length, n)
            pts = X_BG.multiply(np.stack([0 * z, 0 * z, z]))
            local.append((body.body_frame(), pts, math.hypot(r, 0.5 * length / (n - 1))))
    qs = cycle.sample(np.linspace(0.0, cycle.duration, n_times))[0]
    out = []
    for q in qs:
        plant.SetPositions(ctx, scene.robot_instance, q)
        for frame, pts, rad in local:
            out.append((plant.CalcPointsPositions(ctx, frame, pts, plant.world_frame()).T, rad))
    return np.vstack([p for p, _ in out]), max(rad for _, rad in out)


def big_cell_boxes(*, n, points, radius, reach, rng, hall=6.0, dense=False):
    """n boxes (size (3,), p_WO (3,)) m: NEAR_FRACTION of them within 0.3 m of
    the reach ball (centre 0, radius ``reach``), all >= BOX_MARGIN from the swept
    points (grown by ``radius``), the others uniformly in the hall."""
    from scipy.spatial import cKDTree
    tree = cKDTree(points)
    n_near = max(1, round(NEAR_FRACTION * n))
    boxes = []
    while len(boxes) < n:
        size = rng.uniform(0.03, 0.15, size=3)
        if dense:
            p = rng.uniform([-0.7, -1.4, 0.05], [1.4, 1.4, 1.6])
        elif len(boxes) < n_near:
            u = rng.normal(size=3)
            p = u / np.linalg.norm(u) * rng.uniform(0.3, reach + 0.3)
            p[2] = abs(p[2]) + 0.05
        else:
            p = rng.uniform([-hall, -hall, 0.05], [hall, hall, 3.0])
        if tree.query(p)[0] - radius - 0.5 * np.linalg.norm(size) > BOX_MARGIN:
            boxes.append((size, p))
    return boxes


def append_boxes(workcell_yaml, boxes):
    """Appends ``boxes`` [(size (3,) m, centre (3,) m), ...] as obstacles
    ``rbox<k>`` to the ``obstacles:`` list of a workcell.yaml (also
    scripts/bench_collision.py's)."""
    lines = workcell_yaml.read_text().splitlines()
    start = lines.index("obstacles:")
    end = next(k for k in range(start + 1, len(lines))
               if lines[k] and not lines[k].startswith((" ", "#")))
    extra = []
    for k, (size, p) in enumerate(boxes):
        extra += [f"  - name: rbox{k}",
                  f"    box: {{size: [{size[0]:.4f}, {size[1]:.4f}, {size[2]:.4f}]}}",
                  f"    X_WO: {{translation: [{p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}]}}"]
    lines[end:end] = extra
    workcell_yaml.write_text("\n".join(lines) + "\n")


def make_cell(*, tmp, boxes):
    """The demo cell copied to a new folder under tmp with ``boxes`` appended."""
    folder = Path(tempfile.mkdtemp(dir=tmp))
    shutil.rmtree(folder)
    shutil.copytree(DEMO, folder)
    append_boxes(folder / "workcell.yaml", boxes)
    return folder


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def load_ab(folder, repeats):
    """Median open_session times (s) of ``folder`` without ("before") and
    with ("after") the load measures, interleaved; see the module docstring."""
    import contextlib
    import gc
    import crobots_drake.collision.reduced_scene as reduced_scene
    import crobots_drake.pipeline.session as session_module
    paused_gc, plant_poses = session_module.paused_gc, reduced_scene._PlantPoses.of
    times = {"before": [], "after": []}
    open_session(workcell=folder)   # warm: imports, caches
    try:
        for _ in range(repeats):
            for label in times:
                after = label == "after"
                session_module.paused_gc = paused_gc if after else contextlib.nullcontext
                reduced_scene._PlantPoses.of = (plant_poses if after else
                                                classmethod(lambda cls, **kw: None))
                dt, session = timed(lambda: open_session(workcell=folder))
                times[label].append(dt)
                del session
                gc.collect()
    finally:
        session_module.paused_gc, reduced_scene._PlantPoses.of = paused_gc, plant_poses
    return {label: statistics.median(t) for label, t in times.items()}, times


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="interleaved repeats per timing (median)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 100, 1000])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--no-off", action="store_true", help="skip the culling-off timings")
    parser.add_argument("--layout", choices=("hall", "dense"), default="hall",
                        help="boxes over a 12 m hall (default) or all in the robot's corner")
    parser.add_argument("--load-ab", action="store_true",
                        help="only the largest cell's load, before/after its load measures")
    args = parser.parse_args()
    try:
        from crobots_drake.collision import culling
    except ImportError:
        culling = None

    base = open_session(workcell=DEMO)
    base_planned = plan(base)
    points, radius = swept_points(base, base_planned.cycle)
    reach = float(np.max(np.linalg.norm(points, axis=1))) + radius
    rng = np.random.default_rng(args.seed)
    rows = []
    if args.load_ab:
        n = max(args.sizes)
        with tempfile.TemporaryDirectory() as tmp:
            folder = make_cell(tmp=tmp, boxes=big_cell_boxes(n=n, points=points, radius=radius,
                                                             reach=reach, rng=rng,
                                                             dense=args.layout == "dense"))
            med, times = load_ab(folder, args.repeats)
        print(f"load (open_session) of the demo cell + {n} boxes ({args.layout}), medians of "
              f"{args.repeats} interleaved")
        for label in ("before", "after"):
            print(f"  {label:6s} {med[label]:.3f} s  (runs: "
                  f"{', '.join(f'{t:.2f}' for t in times[label])})")
        print(f"  after / before {med['after'] / med['before']:.2f}")
        return
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            folder = make_cell(tmp=tmp, boxes=big_cell_boxes(n=n, points=points, radius=radius,
                                                             reach=reach, rng=rng,
                                                             dense=args.layout == "dense"))
            t_load, t_on, t_off = [], [], []
            for _ in range(args.repeats):
                dt, session = timed(lambda: open_session(workcell=folder))
                t_load.append(dt)
                planned = plan(session)
                report = check_planned(session, planned)
                t_on.append(report.timings["collision_check"])
                ok, dmin, nq = report.ok, report.min_clearance, report.num_queries
                if culling is not None and not args.no_off:
                    culling.CULLING = False
                    try:
                        s_off = open_session(workcell=folder)
                        r_off = check_planned(s_off, plan(s_off))
                    finally:
                        culling.CULLING = True
                    t_off.append(r_off.timings["collision_check"])
                    assert r_off.ok == ok and abs(r_off.min_clearance - dmin) <= 1e-12, (r_off.min_clearance, dmin)
            kept = getattr(session.checker, "obstacles_considered", None)
            rows.append(dict(n=n, load=statistics.median(t_load), on=statistics.median(t_on),
                             off=statistics.median(t_off) if t_off else math.nan, ok=ok, dmin=dmin, q=nq,
                             kept=kept))
    print(f"certified check of the demo program in the demo cell + N random boxes ({args.layout}); "
          f"medians of {args.repeats}")
    print(f"{'N':>5s} {'load (s)':>9s} {'check (ms)':>10s} {'ratio':>6s} {'no cull (ms)':>12s} {'ratio':>6s} "
          f"{'queries':>7s} {'considered':>12s} verdict, min clearance")
    r10 = rows[0]
    for r in rows:
        kept = f"{r['kept'][0]} of {r['kept'][1]}" if r["kept"] else "-"
        print(f"{r['n']:5d} {r['load']:9.3f} {r['on'] * 1e3:10.1f} {r['on'] / r10['on']:6.2f} "
              f"{r['off'] * 1e3:12.1f} {r['off'] / r10['off']:6.2f} {r['q']:7d} {kept:>12s} "
              f"{'free' if r['ok'] else 'CONTACT'}, {r['dmin'] * 1e3:.3f} mm")


if __name__ == "__main__":
    main()
