"""Drawing the analytic walker as a stick figure (for ``render``); geometry only.

Two panels: a side view (down-slope x against height, the slope drawn tilted by its
angle) and a front view (lateral y against height). The last step's hip path is drawn as
a line and the walker at the end of the step as a stick figure (stance leg, swing leg,
hip axle, stance-foot toe and arch pins when present).

matplotlib is imported lazily here, so that importing the env never pays for it. The
``rgb_array`` path draws on an Agg canvas owned by the renderer (no pyplot, no global
state); the ``human`` path opens a pyplot figure and, when the backend has no display
(Agg), draws into it silently.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from toe_env.analytic import dynamics as dyn


def walker_points(y: np.ndarray, par: np.ndarray, pivot: np.ndarray, pivot_world: np.ndarray,
                  offsets: np.ndarray) -> dict[str, np.ndarray]:
    """Slope-frame positions [m] of the drawn points for one state.

    ``pivot`` is the stance pivot in the foot frame, ``pivot_world`` its slope-frame
    position; ``offsets`` the (3, 3) foot-frame offsets of heel, toe tip and arch pin tip
    (NaN row when retracted).
    """
    y = np.asarray(y, dtype=float)
    p = np.asarray(pivot, dtype=float)
    base = np.asarray(pivot_world, dtype=float)
    hip = base + dyn.hip_state(y, par, p)[0]
    swing = base + dyn.swing_state(y, par, p)[0]
    heel = base + dyn.body_point(y, par, p, np.zeros(3))[0]
    k = par[dyn.P_K]
    # The hip mass sits at the middle of the axle; the legs' tops are k to either side,
    # along the axle: the foot frame's y axis rolled by alpha (MODEL.md's R(alpha)).
    al = y[2]
    axle = np.array([0.0, math.cos(al), -math.sin(al)])
    pts = {"hip": hip, "swing_foot": swing, "stance_heel": heel,
           "stance_top": hip + k * axle, "swing_top": hip - k * axle}
    for name, row in (("toe", 1), ("arch", 2)):
        if not math.isnan(offsets[row, 0]):
            pts[name] = base + dyn.body_point(y, par, p, offsets[row])[0]
    return pts


def _to_world(points: np.ndarray, slope: float) -> np.ndarray:
    """Slope frame (x down-slope, y, z normal) to a drawing frame with z vertical."""
    c, s = math.cos(slope), math.sin(slope)
    out = np.empty_like(points)
    out[..., 0] = points[..., 0] * c + points[..., 2] * s
    out[..., 1] = points[..., 1]
    out[..., 2] = -points[..., 0] * s + points[..., 2] * c
    return out


class WalkerRenderer:
    """Draws frames of the walker; owns its matplotlib figure."""

    def __init__(self, mode: str, width: int = 640, height: int = 360):
        self.mode = mode
        self.width = int(width)
        self.height = int(height)
        # matplotlib's figure, canvas and (side, front) axes, made at the first draw
        self._fig: Any = None
        self._canvas: Any = None
        self._axes: Any = None

    def _figure(self):
        if self._fig is not None:
            return self._fig
        dpi = 80
        size = (self.width / dpi, self.height / dpi)
        if self.mode == "human":
            import matplotlib.pyplot as plt

            self._fig = plt.figure(figsize=size, dpi=dpi)
            self._canvas = self._fig.canvas
            if getattr(type(self._canvas), "required_interactive_framework", None):
                self._fig.show()
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self._fig = Figure(figsize=size, dpi=dpi)
            self._canvas = FigureCanvasAgg(self._fig)
        self._axes = self._fig.subplots(1, 2, gridspec_kw={"width_ratios": [2.2, 1.0]})
        return self._fig

    def draw(self, frames: list[dict[str, np.ndarray]], hip_path: np.ndarray, slope: float,
             title: str) -> np.ndarray | None:
        """Draw the hip path (slope frame, (n, 3)) and the stick figure of ``frames[-1]``
        (earlier frames faint). Returns an RGB uint8 array (H, W, 3) in rgb_array mode."""
        self._figure()
        side, front = self._axes
        for ax in (side, front):
            ax.clear()
        path = _to_world(np.asarray(hip_path, dtype=float).reshape(-1, 3), slope)
        wf = [{k: _to_world(v, slope) for k, v in f.items()} for f in frames]
        xs = np.concatenate([path[:, 0]] + [np.array([p[0] for p in f.values()]) for f in wf])
        x0, x1 = float(np.min(xs)) - 0.3, float(np.max(xs)) + 0.3
        # The slope line through the stance heel of the first frame.
        ground = np.array([[-10.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
        g = _to_world(ground, slope)
        side.plot(g[:, 0], g[:, 2], color="0.5", lw=1)
        side.plot(path[:, 0], path[:, 2], color="tab:blue", lw=1, alpha=0.6)
        front.axhline(0.0, color="0.5", lw=1)
        front.plot(path[:, 1], path[:, 2], color="tab:blue", lw=1, alpha=0.6)
        for i, f in enumerate(wf):
            last = i == len(wf) - 1
            alpha = 1.0 if last else 0.25
            for a, b, col in (("stance_heel", "stance_top", "tab:red"),
                              ("swing_top", "swing_foot", "tab:green"),
                              ("stance_top", "swing_top", "k")):
                seg = np.array([f[a], f[b]])
                side.plot(seg[:, 0], seg[:, 2], color=col, lw=2 if last else 1, alpha=alpha)
                front.plot(seg[:, 1], seg[:, 2], color=col, lw=2 if last else 1, alpha=alpha)
            for name, col in (("toe", "tab:orange"), ("arch", "tab:purple")):
                if name in f:
                    seg = np.array([f["stance_heel"], f[name]])
                    side.plot(seg[:, 0], seg[:, 2], color=col, lw=2, alpha=alpha)
                    front.plot(seg[:, 1], seg[:, 2], color=col, lw=2, alpha=alpha)
            if last:
                side.plot(f["hip"][0], f["hip"][2], "ko", ms=6)
                front.plot(f["hip"][1], f["hip"][2], "ko", ms=6)
        top = 1.3
        side.set_xlim(x0, x1)
        side.set_ylim(-0.4 - abs(x1) * math.sin(abs(slope)), top)
        side.set_aspect("equal", adjustable="box")
        side.set_title(title, fontsize=9)
        side.set_xlabel("down-slope [m]")
        side.set_ylabel("height [m]")
        front.set_xlim(-1.2, 1.2)
        front.set_ylim(-0.1, top)
        front.set_aspect("equal", adjustable="box")
        front.set_xlabel("lateral [m]")
        self._canvas.draw()
        if self.mode == "human":
            self._canvas.flush_events()
            return None
        buf = np.asarray(self._canvas.buffer_rgba())
        return np.ascontiguousarray(buf[:, :, :3], dtype=np.uint8)

    def close(self) -> None:
        if self._fig is not None and self.mode == "human":
            import matplotlib.pyplot as plt

            plt.close(self._fig)
        self._fig = None
        self._canvas = None
        self._axes = None
