"""Plots of an analytic walk: Fig. 9-style traces and a Fig. 8-style 3D stick diagram.

Angles are drawn in the paper's convention: the paper's stance angle is that of the
*virtual* stance leg from the current pivot to the hip (its eq. (10) makes theta and phi
jump by the angle between the heel and toe lines at a toe contact), while this package's
theta is the physical leg's angle and does not jump. :func:`paper_angles` converts.
"""

from __future__ import annotations

import math

import numpy as np

from . import dynamics as dyn
from .integrator import rotate_foot_vector


def paper_angles(y: np.ndarray, pivot: np.ndarray, params_l: float) -> tuple[float, float]:
    """(theta, phi) in the paper's convention for a state with the given pivot."""
    delta = math.atan2(pivot[0], params_l - pivot[2])
    return y[0] + delta, y[1] + delta


def world_points(walker, walk):
    """Slope-frame positions of stance heel, hip and swing foot for every recorded sample.

    Returns ``(t, heel, hip, swing, step_index)``; t is cumulative [s]. Coordinates are
    un-mirrored (odd steps have y flipped back)."""
    ts, heels, hips, swings, idx = [], [], [], [], []
    H = np.zeros(3)
    t0 = 0.0
    for i, step in enumerate(walk.steps):
        m = np.array([1.0, 1.0 if i % 2 == 0 else -1.0, 1.0])
        tr = step.trajectory
        if tr is None:
            raise ValueError("the walk was not recorded: use walk(..., record=True)")
        for t, y, p, pw in zip(tr.t, tr.y, tr.pivot, tr.pivot_world, strict=True):
            r2, _ = dyn.hip_state(y, walker.par, p)
            r3, _ = dyn.swing_state(y, walker.par, p)
            heel = pw + rotate_foot_vector(y, -p)
            ts.append(t0 + t)
            heels.append(H + m * heel)
            hips.append(H + m * (pw + r2))
            swings.append(H + m * (pw + r3))
            idx.append(i)
        if not step.fell:
            H = H + m * step.heel_offset
        t0 += step.duration
    return (np.array(ts), np.array(heels), np.array(hips), np.array(swings), np.array(idx))


def contacts_text(per_step, most: int = 8) -> str:
    """The pins that touched on each step, as a title reads them: ``heel only, toe,
    toe+arch`` (the first ``most`` steps, then "..."), not a Python list of tuples."""
    words = ["+".join(c) if c else "heel only" for c in per_step]
    return ", ".join(words[:most]) + (", ..." if len(words) > most else "")


def plot_walk(walker, walk, path: str) -> None:
    """Write a PNG: angle and rate traces (paper's convention) and a 3D stick diagram."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    l = walker.params.l
    t_all, ang, rate = [], [], []
    t0 = 0.0
    for step in walk.steps:
        tr = step.trajectory
        for t, y, p in zip(tr.t, tr.y, tr.pivot, strict=True):
            th, ph = paper_angles(y, p, l)
            t_all.append(t0 + t)
            ang.append((th, ph, y[2]))
            rate.append((y[3], y[4], y[5]))
        t_all.append(np.nan)  # break the line at the strike
        ang.append((np.nan,) * 3)
        rate.append((np.nan,) * 3)
        t0 += step.duration
    t_arr, ang_arr, rate_arr = np.array(t_all), np.array(ang), np.array(rate)

    fig = plt.figure(figsize=(11, 8.5))
    ax1 = fig.add_subplot(2, 2, 1)
    ax2 = fig.add_subplot(2, 2, 2)
    for j, (name, style) in enumerate(((r"$\theta$ stance", "-"), (r"$\phi$ swing", "--"),
                                       (r"$\alpha$ sway", ":"))):
        ax1.plot(t_arr * 1000, ang_arr[:, j], style, label=name)
        ax2.plot(t_arr * 1000, rate_arr[:, j], style, label=name.replace("$ ", r"}$ ").replace(
            r"$\theta", r"$\dot{\theta").replace(r"$\phi", r"$\dot{\phi").replace(
            r"$\alpha", r"$\dot{\alpha"))
    t0 = 0.0
    for step in walk.steps:
        for ev in step.events:
            for ax in (ax1, ax2):
                ax.axvline((t0 + ev.time) * 1000, color="0.7", lw=0.8)
        t0 += step.duration
    ax1.set(xlabel="time [ms]", ylabel="angle [rad]", title="angles (paper's convention)")
    ax2.set(xlabel="time [ms]", ylabel="angular velocity [rad/s]", title="angular velocities")
    ax1.legend(fontsize=8)
    ax2.legend(fontsize=8)

    ts, heel, hip, swing, _ = world_points(walker, walk)
    ax3 = fig.add_subplot(2, 1, 2, projection="3d")
    stride = max(1, len(ts) // 40)
    for j in range(0, len(ts), stride):
        ax3.plot(*zip(heel[j], hip[j], strict=True), color="tab:blue", lw=0.8, alpha=0.7)
        ax3.plot(*zip(hip[j], swing[j], strict=True), color="tab:orange", lw=0.8, alpha=0.7)
    ax3.plot(hip[:, 0], hip[:, 1], hip[:, 2], color="k", lw=1.5, label="hip path")
    ax3.set(xlabel="x down slope [m]", ylabel="y [m]", zlabel="z [m]")
    ax3.legend(fontsize=8)
    end = f"fell ({walk.fall_reason})" if walk.fell else "walking"
    fig.suptitle(f"slope {math.degrees(walker.slope):.2f} deg; {walk.n_steps} step(s), {end}; "
                 f"contacts per step: {contacts_text([s.contacts for s in walk.steps])}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
