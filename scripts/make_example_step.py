"""Writes the example STEP assembly of workcells/step_cell/, or a large one for benchmarks.

Built with OpenCascade itself (``OCP``, cadquery-ocp): no copied CAD file.
Drawn in mm, in the cell's world frame (the robot's base at the origin), so
the cell places the assembly at the identity.

    cell_mm.step      table      box 500 x 1100 x 400 mm, top at z = 400 mm
                      tray_pick  tray 200 x 150 x 100 mm on the table at
                                 (700, -350) mm with an open-top pocket
                                 120 x 90 x 70 mm deep -- non-convex
                      tray_place the same tray at (700, 350) mm
                      fence      panel 30 x 2000 x 1400 mm behind the robot
                      post       guard post, cylinder r 40 mm, 1200 mm tall

``--parts N`` writes instead N small parts (boxes and cylinders, 40-80 mm, in
a grid 150 mm apart, each named ``part_<k>`` and coloured) for
scripts/bench_step.py.

Usage:
    python scripts/make_example_step.py [--out FILE]
    python scripts/make_example_step.py --parts 1000 --out /tmp/cell_1000.step
"""

import argparse
import datetime
from pathlib import Path

import numpy as np

from crobots_drake.workcell.geometry.cad_write import (box_mm, cut, cylinder_mm,
                                                       write_cad_assembly)

REPO = Path(__file__).resolve().parent.parent
#: Header time of the generated files (no clock time in the committed file).
TIME_STAMP = datetime.datetime(2026, 1, 1, 0, 0, 0)


def tray_mm(centre_xy, z0):
    """Tray 200 x 150 x 100 mm with a 120 x 90 x 70 mm pocket, base at z0 (mm)."""
    cx, cy = centre_xy
    block = box_mm((200, 150, 100), (cx - 100, cy - 75, z0))
    pocket = box_mm((120, 90, 80), (cx - 60, cy - 45, z0 + 30))  # through the top
    return cut(block, pocket)


def example_parts():
    """[(name, solid, rgb)] of the example cell (mm)."""
    return [
        ("table", box_mm((500, 1100, 400), (500, -550, 0)), (0.55, 0.40, 0.25)),
        ("tray_pick", tray_mm((700, -350), 400), (0.20, 0.45, 0.80)),
        ("tray_place", tray_mm((700, 350), 400), (0.20, 0.70, 0.35)),
        ("fence", box_mm((30, 2000, 1400), (-765, -1000, 0)), (0.90, 0.80, 0.10)),
        ("post", cylinder_mm(40, 1200, (-400, 700, 0)), (0.85, 0.30, 0.20)),
    ]


def many_parts(n, seed=0):
    """[(name, solid, rgb)] of ``n`` small boxes and cylinders in a grid (mm)."""
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n)))
    out = []
    for k in range(n):
        i, j = divmod(k, side)
        corner = (1000 + 150 * i, -0.5 * 150 * side + 150 * j, 0.0)
        size = rng.uniform(40, 80, size=3)
        if k % 4 == 3:
            solid = cylinder_mm(size[0] / 2, size[2], (corner[0] + 40, corner[1] + 40, 0.0))
        else:
            solid = box_mm(size, corner)
        out.append((f"part_{k}", solid, tuple(rng.uniform(0.2, 0.9, size=3))))
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None,
                        help="output file (default: workcells/step_cell/cell_mm.step)")
    parser.add_argument("--parts", type=int, default=None,
                        help="write N small parts instead of the example cell")
    parser.add_argument("--unit", default="MM", help="the file's length unit (MM, INCH...)")
    args = parser.parse_args(argv)
    if args.parts is not None:
        if args.parts < 1:
            parser.error("--parts must be at least 1")
        parts = many_parts(args.parts)
        out = args.out or Path(f"cell_{args.parts}.step")
    else:
        parts = example_parts()
        out = args.out or REPO / "workcells" / "step_cell" / "cell_mm.step"
    out.parent.mkdir(parents=True, exist_ok=True)
    write_cad_assembly(out, parts, unit=args.unit, time_stamp=TIME_STAMP)
    print(f"{out}: {len(parts)} parts, {out.stat().st_size} bytes")


if __name__ == "__main__":
    main()
