"""Shared fixtures of the work cell / program / check / playback tests.

Kept deliberately small:

- ``WORKCELLS``: the folder of the example cells (``workcells/``);
- ``demo_scene`` (session): the demo cell's Scene, built once (about 0.1 s
  with a warm mesh cache, a few s on the first run: CoACD);
- ``make_cell`` (function): copies an example cell into ``tmp_path`` and
  edits its ``workcell.yaml`` / ``program.yaml`` text, for error cases;
- ``sg_clearance``: an *independent* clearance reference, a plain SceneGraph
  signed-distance query of a scene's own diagram (not the certified
  checker's private copy of the scene).
"""

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

WORKCELLS = Path(__file__).resolve().parents[1] / "workcells"
# Every example cell (a folder of workcells/ with a workcell.yaml), and those
# whose program is expected to fail its check.
EXAMPLE_CELLS = sorted(p.parent.name for p in WORKCELLS.glob("*/workcell.yaml"))
UNSAFE_CELLS = ("collision",)


@pytest.fixture(scope="session")
def demo_scene():
    """The demo cell (workcells/demo) as a built Scene; do not mutate it."""
    from crobots_drake.workcell.scene import MakeScene
    return MakeScene(workcell=WORKCELLS / "demo")


@pytest.fixture
def make_cell(tmp_path):
    """``make_cell(name, workcell=[(old, new), ...], program=[...], yaml=None)``.

    Copies ``workcells/<name>`` to ``tmp_path/<name>`` and applies the text
    replacements (each ``old`` must occur in the file, so a stale edit fails
    loudly); ``yaml`` replaces workcell.yaml's whole text. Returns the folder.
    """
    def make(name, *, workcell=(), program=(), yaml=None, folder=None):
        dst = tmp_path / (folder or name)
        shutil.copytree(WORKCELLS / name, dst)
        for filename, edits in (("workcell.yaml", workcell), ("program.yaml", program)):
            path = dst / filename
            text = path.read_text()
            for old, new in edits:
                assert old in text, f"{old!r} not in {filename}"
                text = text.replace(old, new)
            path.write_text(text)
        if yaml is not None:
            (dst / "workcell.yaml").write_text(yaml)
        return dst
    return make


def _sg_clearance(scene, q, *, self_collision=True):
    """Min signed distance (m) over unfiltered robot pairs at q (dof,).

    Returns (distance, robot body name, other body name); other = the
    obstacle (body) name. Uses the scene's own diagram and SceneGraph.
    """
    plant, sg = scene.plant, scene.scene_graph
    context = scene.diagram.CreateDefaultContext()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(context), scene.robot_instance,
                       np.asarray(q, float))
    query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(context))
    inspector = query.inspector()

    def body(gid):
        return plant.GetBodyFromFrameId(inspector.GetFrameId(gid))

    best = (math.inf, None, None)
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(math.inf):
        a, b = body(pair.id_A), body(pair.id_B)
        a_robot = a.model_instance() == scene.robot_instance
        b_robot = b.model_instance() == scene.robot_instance
        if not (a_robot or b_robot) or (a_robot and b_robot and not self_collision):
            continue
        if not a_robot:
            a, b = b, a
        if pair.distance < best[0]:
            best = (pair.distance, a.name(), b.name())
    return best


@pytest.fixture(scope="session")
def sg_clearance():
    """``sg_clearance(scene, q) -> (distance_m, robot_body, other_body)``."""
    return _sg_clearance


CROBOTS = shutil.which("crobots")


def crobots(*args, cwd=None, timeout=900):
    """Runs the installed console script; returns the CompletedProcess (text)."""
    assert CROBOTS is not None, "the crobots console script is not installed"
    return subprocess.run([CROBOTS, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd)


def assert_one_line_error(proc, status=2):
    """The CLI's bad-input contract: exit status, one stderr line, no traceback."""
    assert proc.returncode == status, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    err = without_progress(proc.stderr).strip()
    assert len(err.splitlines()) == 1, err
    return err


def without_progress(stderr):
    """stderr without the progress lines a cold cache prints (decomposition,
    STEP/IGES reading and tessellation)."""
    return "\n".join(line for line in stderr.splitlines()
                     if not line.startswith(("crobots: decomposing ", "crobots: reading ",
                                             "crobots: tessellating ")))


def drake_tcp(scene, qs):
    """[(R_WTcp (3, 3), p_WTcp (3,) m)] at each joint vector of qs: Drake's own
    ``tcp`` frame of the scene's plant in the world, the reference the
    package's kinematics are tested against."""
    plant = scene.plant
    context = plant.CreateDefaultContext()
    frame = plant.GetFrameByName("tcp", scene.robot_instance)
    out = []
    for q in qs:
        plant.SetPositions(context, scene.robot_instance, np.asarray(q, float))
        X = frame.CalcPoseInWorld(context)
        out.append((X.rotation().matrix(), X.translation()))
    return out


def drake_tcp_W(scene, q):
    """(R_WTcp, p_WTcp) of one joint vector q: :func:`drake_tcp`."""
    return drake_tcp(scene, [q])[0]
