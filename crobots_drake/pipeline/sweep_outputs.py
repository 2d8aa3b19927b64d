"""The files of ``crobots sweep``: ``sweep.csv``, ``sweep.json`` and ``sweep.png``.

``sweep.csv`` and ``sweep.json`` hold the same rows: ``case`` (0-based, grid
order), the parameters (in ``--over`` order), then
:data:`~crobots_drake.pipeline.sweep.RESULT_COLUMNS` (units in the names:
``_s`` seconds, ``_m`` metres; fractions of the limits; tracking error in
rad, or m for a prismatic joint). A value not reached is an empty CSV field
and a JSON null. ``sweep.png`` is the verdict map: the first parameter on x,
the second on y, one panel per value of the others, each cell coloured by
its verdict and labelled with its cycle time. Every file is written
atomically (:mod:`crobots_drake.fileio`), all rendered before any is written.
"""

import csv
import io
import itertools
import json
import math
from pathlib import Path

from crobots_drake.fileio import atomic_write_bytes, atomic_write_text
from crobots_drake.pipeline.sweep import RESULT_COLUMNS

VERDICT_COLOURS = {"safe": "#3a9d4a", "unsafe": "#d0342c", "error": "#8c8c8c"}


def columns(parameters):
    """The column names of a sweep of ``parameters``."""
    return ["case", *parameters, *RESULT_COLUMNS]


def csv_text(rows, parameters):
    """The rows as CSV text (floats with repr's 17 digits: they read back exact)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = columns(parameters)
    w.writerow(names)
    for row in rows:
        w.writerow(["" if row.get(c) is None else
                    (repr(float(row[c])) if isinstance(row[c], float) else row[c])
                    for c in names])
    return buf.getvalue()


def json_text(rows, parameters):
    """The rows as a JSON list of dicts (the keys in column order)."""
    names = columns(parameters)
    return json.dumps([{c: row.get(c) for c in names} for row in rows], indent=2) + "\n"


def _label(name, value):
    return f"{name}={value:g}"


def verdict_png(rows, parameters):
    """The verdict map as PNG bytes (see the module docstring)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    def values(name):
        return sorted({r[name] for r in rows})
    x_name = parameters[0]
    y_name = parameters[1] if len(parameters) > 1 else None
    rest = parameters[2:]
    xs = values(x_name)
    ys = values(y_name) if y_name else [None]
    panels = list(itertools.product(*[values(n) for n in rest])) or [()]
    ncols = min(len(panels), 3)
    nrows = math.ceil(len(panels) / ncols)
    fig, axes = plt.subplots(nrows, ncols, squeeze=False,
                             figsize=(max(4.0, 0.6 * len(xs) + 2.0) * ncols,
                                      max(3.0, 0.5 * len(ys) + 2.0) * nrows))
    by_key = {(r[x_name], r[y_name] if y_name else None,
               tuple(r[n] for n in rest)): r for r in rows}
    for k, panel in enumerate(panels):
        ax = axes[k // ncols][k % ncols]
        for i, x in enumerate(xs):
            for j, y in enumerate(ys):
                r = by_key.get((x, y, panel))
                if r is None:
                    continue
                ax.add_patch(plt.Rectangle((i - 0.5, j - 0.5), 1, 1, edgecolor="white",
                                           facecolor=VERDICT_COLOURS[r["verdict"]]))
                t = r.get("cycle_time_s")
                ax.text(i, j, "-" if t is None else f"{t:.2f} s", ha="center", va="center",
                        fontsize=7, color="white")
        ax.set_xlim(-0.5, len(xs) - 0.5)
        ax.set_ylim(-0.5, len(ys) - 0.5)
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
        ax.set_yticks(range(len(ys)), ["" if y is None else f"{y:g}" for y in ys])
        ax.set_xlabel(x_name)
        if y_name:
            ax.set_ylabel(y_name)
        ax.set_title(", ".join(_label(n, v) for n, v in zip(rest, panel)) or "verdict",
                     fontsize=9)
    for k in range(len(panels), nrows * ncols):
        axes[k // ncols][k % ncols].axis("off")
    fig.legend(handles=[Patch(color=c, label=v) for v, c in VERDICT_COLOURS.items()],
               loc="lower center", ncol=len(VERDICT_COLOURS), fontsize=8)
    fig.suptitle("crobots sweep: verdict (label: cycle time)", fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 0.94))
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def write_sweep(out, rows, parameters):
    """Writes sweep.csv, sweep.json and sweep.png into ``out``; returns the paths."""
    out = Path(out)
    files = {"sweep.csv": csv_text(rows, parameters),
             "sweep.json": json_text(rows, parameters),
             "sweep.png": verdict_png(rows, parameters)}
    paths = []
    for name, data in files.items():
        path = out / name
        if isinstance(data, bytes):
            atomic_write_bytes(path, data)
        else:
            atomic_write_text(path, data)
        paths.append(path)
    return paths


__all__ = ["columns", "csv_text", "json_text", "verdict_png", "write_sweep"]
