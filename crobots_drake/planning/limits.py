"""Joint limits of a timed move: validation, labels, and the exact uniform slow-down.

Step 4 of :mod:`crobots_drake.planning.timing` (see its module docstring for
the method): :func:`sample_scales` gives, per sample, the smallest slow-down
``k`` such that ``q(t / k)`` is within ``(1 - margin)`` of every velocity,
acceleration and torque limit there (velocity scales by ``1/k``, acceleration
by ``1/k²``, torque as ``τ_dyn / k² − τ_g``), in closed form.
"""

import math

import numpy as np
from pydrake.multibody.tree import JointIndex

from crobots_drake.errors import LimitError, TimingError

__all__ = ["joint_label", "gravity_limit", "limit_vector", "sample_scales"]


def joint_label(plant, i):
    """'joint i' or 'joint i (name)' for generalized position index i."""
    if plant is not None:
        try:
            for j in range(plant.num_joints()):
                joint = plant.get_joint(JointIndex(j))
                if joint.num_positions() > 0 and (
                        joint.position_start() <= i
                        < joint.position_start() + joint.num_positions()):
                    return f"joint {i} ({joint.name()})"
        except Exception:  # pragma: no cover - label is cosmetic only
            pass
    return f"joint {i}"


def gravity_limit(plant, j, needed, limit, where):
    """The LimitError of joint j needing ``needed`` > ``limit`` (N·m or N) to hold still."""
    label = joint_label(plant, j)
    fraction = float(needed / limit)
    return LimitError(
        f"{label}: holding the robot against gravity{where} needs {needed:.6g} N·m (or N), "
        f"{fraction:.3f} of its effort limit {limit:.6g} (payload too heavy for the robot?)",
        joint=label, fraction=fraction)


def limit_vector(name, value, dof, unit, plant):
    """Validate a limit (scalar or (dof,)) into a positive finite (dof,) array."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TimingError(f"{name} must be a number or a sequence of {dof} numbers "
                          f"({unit}), got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(dof, float(arr))
    if arr.shape != (dof,):
        raise TimingError(f"{name} has shape {arr.shape}, expected ({dof},) "
                          f"(one limit per joint, {unit})")
    for i, x in enumerate(arr):
        if not (math.isfinite(x) and x > 0.0):
            raise TimingError(f"{name}[{i}] = {x} for {joint_label(plant, i)}: "
                              f"limits must be positive and finite ({unit})")
    return arr



def sample_scales(*, qds, qdds, v_lim, a_lim, tau_lim=None, tau_dyn=None, tau_c=None,
                   margin=0.0, plant=None, tcp_speed=None, tcp_lim=None):
    """Per sample, the smallest k such that q(t/k) is within (1-margin)·limit there.

    Velocity scales by 1/k, acceleration by 1/k², torque as τ_dyn/k² + C
    (with C = −τ_g). Arrays are (n, dof); returns shape (n,) (values may be < 1).
    ``tcp_speed`` (n,) m/s and ``tcp_lim`` (m/s): the TCP's linear speed and
    its limit (:mod:`~crobots_drake.planning.tcp_speed`), a velocity (1/k).
    """
    f = 1.0 - margin
    k = np.max(np.abs(qds) / (f * v_lim), axis=1)
    if tcp_lim is not None:
        k = np.maximum(k, np.asarray(tcp_speed, float) / (f * tcp_lim))
    k = np.maximum(k, np.sqrt(np.max(np.abs(qdds) / (f * a_lim), axis=1)))
    if tau_lim is not None:
        lim = np.broadcast_to(tau_lim, tau_c.shape)
        gap = np.abs(tau_c)
        # Use the reduced limit where gravity leaves room for it, else the full one.
        eff = np.where(gap < f * lim, f * lim, lim)
        over = gap > lim * (1.0 + 1e-12)
        if np.any(over):
            r, j = np.argwhere(over)[0]
            raise gravity_limit(plant, j, gap[r, j], lim[r, j], " on the path")
        # Largest w = 1/k² with |τ_dyn·w + C| <= eff, per sample and joint.
        with np.errstate(divide="ignore", invalid="ignore"):
            w_up = np.where(tau_dyn > 0.0, (eff - tau_c) / tau_dyn, np.inf)
            w_lo = np.where(tau_dyn < 0.0, (eff + tau_c) / (-tau_dyn), np.inf)
        w = np.min(np.minimum(w_up, w_lo), axis=1)
        if not np.all(w > 1e-12):
            r = int(np.argmin(w))
            j = int(np.argmin(np.minimum(w_up, w_lo)[r]))
            raise LimitError(
                f"{joint_label(plant, j)}: tau_max[{j}] = {lim[r, j]:.6g} leaves no "
                f"torque to move against gravity ({gap[r, j]:.6g} N·m or N, "
                f"{gap[r, j] / lim[r, j]:.3f} of the limit)",
                joint=joint_label(plant, j), fraction=float(gap[r, j] / lim[r, j]))
        k = np.maximum(k, 1.0 / np.sqrt(w))
    return k
