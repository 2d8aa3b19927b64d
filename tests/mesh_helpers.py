"""Shared meshes and independent measures of the mesh tests (not a test module).

``outside_union`` measures containment with plane equations of the pieces'
hulls (scipy's or Drake's), independent of the package's own
``surface_deficit``; ``l_prism`` is the hand-built non-convex part the
decomposition tests cut.
"""

import numpy as np

from crobots_drake.workcell.geometry.solids import solid_from_cells


def outside_union(points, hulls):
    """Largest distance through the planes (m) of points outside every hull (<= 0: inside).

    ``hulls``: each hull's plane equations (m, 4), outward normals first.
    """
    worst = np.full(len(points), np.inf)
    for eq in hulls:
        worst = np.minimum(worst, (points @ eq[:, :3].T + eq[:, 3]).max(axis=1))
    return float(worst.max())


def l_prism():
    """An L-shaped prism, 0.2 x 0.2 x 0.05 m with its 0.1 x 0.1 m corner cut
    away (volume 1.5e-3 m³), outward winding: (vertices (V, 3) m, triangles
    (F, 3))."""
    filled = np.ones((2, 2, 1), dtype=bool)
    filled[1, 1, 0] = False
    v, q = solid_from_cells(xs=[0, 0.1, 0.2], ys=[0, 0.1, 0.2], zs=[0, 0.05],
                            filled=filled)
    return v, np.vstack([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
