"""A Python child process for work that may hang or crash (CoACD, OpenCascade).

:func:`run_child` runs ``python -c CODE ARGS...`` with this checkout's
``crobots_drake`` first on its path, its stderr to a file, polls it every
0.1 s (calling ``tick`` meanwhile) and kills it at a deadline: a crash or a
hang in native code then costs the child, never the caller.
"""

import os
import subprocess
import sys
import time
from pathlib import Path

_POLL_S = 0.1


def child_env():
    """The environment of a child: this process's, with the folder holding
    the ``crobots_drake`` package first on ``PYTHONPATH``."""
    import crobots_drake
    env = dict(os.environ)
    package_root = str(Path(crobots_drake.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join(
        [package_root] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    return env


def run_child(code, argv, *, stderr_path, deadline, on_deadline, tick=None):
    """Runs ``python -c code *argv`` to its end; returns its exit status.

    Parameters
    ----------
    stderr_path : str
        The child's stderr goes to this file.
    deadline : float
        ``time.monotonic()`` at which the child is killed and
        ``on_deadline()`` (an exception) is raised.
    tick : callable, optional
        Called every 0.1 s while the child runs (progress).
    """
    with open(stderr_path, "wb") as err_file:
        proc = subprocess.Popen([sys.executable, "-c", code, *argv],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=err_file, env=child_env())
        try:
            while True:
                try:
                    proc.wait(timeout=_POLL_S)
                    break
                except subprocess.TimeoutExpired:
                    if time.monotonic() >= deadline:
                        raise on_deadline() from None
                    if tick is not None:
                        tick()
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    return proc.returncode


def stderr_tail(path):
    """The last line of a child's stderr file ("" when empty)."""
    lines = Path(path).read_text(errors="replace").strip().splitlines()
    return lines[-1] if lines else ""


__all__ = ["child_env", "run_child", "stderr_tail"]
