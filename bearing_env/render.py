"""Matplotlib rendering of a formation (imported lazily by the env).

Leaders are red triangles, followers blue discs with trails, targets hollow circles and sensing
edges grey lines. 3-D formations are drawn in their x–y projection.
"""
from __future__ import annotations

import numpy as np


class Renderer:
    """Draws one world; ``rgb_array`` returns an (H, W, 3) uint8 image, ``human`` shows a window."""

    def __init__(self, scenario, mode: str, trail: int = 200, size_px: int = 480):
        import matplotlib
        from matplotlib.figure import Figure

        self.scenario, self.mode, self.trail = scenario, mode, trail
        if mode == "human":
            import matplotlib.pyplot as plt

            self._plt = plt
            self.fig = plt.figure(figsize=(size_px / 80, size_px / 80), dpi=80)
            if not matplotlib.get_backend().lower().endswith("agg"):
                plt.ion()
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg

            self.fig = Figure(figsize=(size_px / 80, size_px / 80), dpi=80)
            FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_subplot(1, 1, 1)
        self.history: list[np.ndarray] = []

    def clear(self) -> None:
        self.history.clear()

    def draw(self, p: np.ndarray, target: np.ndarray, t: float):
        s, ax = self.scenario, self.ax
        self.history = (self.history + [p[:, :2].copy()])[-self.trail:]
        ax.clear()
        for i, j in s.edges:
            ax.plot(*np.stack([p[i, :2], p[j, :2]]).T, color="0.75", lw=1, zorder=1)
        trail = np.stack(self.history)
        for i in range(s.n_l, s.n):
            ax.plot(trail[:, i, 0], trail[:, i, 1], color="tab:blue", lw=0.8, alpha=0.5)
        ax.scatter(target[:, 0], target[:, 1], s=90, facecolors="none", edgecolors="k", zorder=2,
                   label="target")
        ax.scatter(p[: s.n_l, 0], p[: s.n_l, 1], marker="^", s=80, color="tab:red", zorder=3, label="leader")
        ax.scatter(p[s.n_l:, 0], p[s.n_l:, 1], s=50, color="tab:blue", zorder=3, label="follower")
        centre = target[:, :2].mean(axis=0)
        half = 1.2 * max(np.abs(target[:, :2] - centre).max(), np.abs(p[:, :2] - centre).max(), 1.0)
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_aspect("equal")
        ax.set_title(f"{s.name}   t = {t:.2f} s")
        ax.legend(loc="upper right", fontsize=7)
        if self.mode == "human":
            self.fig.canvas.draw_idle()
            self._plt.pause(1e-3)
            return None
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        if self.mode == "human":
            self._plt.close(self.fig)
