"""Matplotlib rendering of a formation (imported lazily by the envs; video export: ``bearing_env.video``).

Leaders are red triangles, followers blue discs with trails and their env names, targets hollow
circles, sensing edges grey lines; 3-D formations get a 3-D axes. The artists are built once and
updated in place; a 2-D frame restores a cached background and redraws only the moving artists
(blitting), re-framing the view (a full redraw) only when the formation leaves it. ``rgb_array``
returns an (H, W, 3) uint8 image; ``human`` shows a window, and says once if the backend cannot.
"""

from __future__ import annotations

import warnings

import numpy as np


class Renderer:
    """Draws one world of a scenario; see the module docstring."""

    def __init__(self, scenario, mode: str = "rgb_array", trail: int = 200, size_px: int = 480):
        import matplotlib
        from matplotlib.figure import Figure

        self.scenario, self.mode, self.trail = scenario, mode, int(trail)
        self.d3 = scenario.d == 3
        inches = size_px / 80
        if mode == "human":
            import matplotlib.pyplot as plt

            self._plt = plt
            self.fig = plt.figure(figsize=(inches, inches), dpi=80)
            if matplotlib.get_backend().lower().endswith("agg"):
                warnings.warn(
                    f"render_mode='human' needs an interactive matplotlib backend; the current one "
                    f"({matplotlib.get_backend()}) shows nothing. Use render_mode='rgb_array' and "
                    "bearing_env.video.save_video, or set MPLBACKEND.",
                    RuntimeWarning,
                    stacklevel=4,
                )
            else:
                plt.ion()
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg

            self.fig = Figure(figsize=(inches, inches), dpi=80)
            FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_subplot(1, 1, 1, projection="3d" if self.d3 else None)
        self._build()
        self.clear()

    def _build(self) -> None:
        s, ax = self.scenario, self.ax
        dims = 3 if self.d3 else 2
        empty = [[] for _ in range(dims)]
        if self.d3:
            from mpl_toolkits.mplot3d.art3d import Line3DCollection as Lines
        else:
            from matplotlib.collections import LineCollection as Lines
        self._edge_index = np.asarray(s.edges)
        self._edges = Lines([], colors="0.75", linewidths=1, zorder=1)
        self._trails = Lines([], colors="tab:blue", linewidths=0.8, alpha=0.5)
        for c in (self._edges, self._trails):
            ax.add_collection(c)
        self._target = ax.plot(*empty, "o", ms=10, mfc="none", mec="k", zorder=2, label="target")[0]
        self._leaders = ax.plot(*empty, "^", ms=9, color="tab:red", zorder=3, label="leader")[0]
        self._followers = ax.plot(*empty, "o", ms=7, color="tab:blue", zorder=3, label="follower")[0]
        # agent ids as mathtext markers (paths cached once; a Text artist costs ~4 ms a frame)
        self._labels = [
            ax.plot(
                *empty,
                ls="none",
                marker=f"${i}$",
                ms=7 + 3 * (i > 9),
                color="k",
                zorder=4,
                label="i: follower_i" if i == s.n_l else None,
            )[0]
            for i in range(s.n_l, s.n)
        ]
        if self.d3:
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            ax.set_zlabel("z (m)")
        else:
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            ax.set_aspect("equal")
        self._title = ax.set_title(s.name)
        ax.legend(loc="upper right", fontsize=7)
        if self.d3:  # the panes and grid are most of a 3-D frame's cost
            ax.grid(False)
            for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
                axis.pane.set_visible(False)
        self._moving = [
            self._edges,
            self._trails,
            self._target,
            self._leaders,
            self._followers,
            *self._labels,
            self._title,
        ]
        for a in self._moving:
            a.set_animated(True)
        self._view = None  # (centre, half) of the current frame
        self._fixed = False  # fix_view: one view for every frame
        self._background = None

    def clear(self) -> None:
        self._history = np.zeros((self.trail, self.scenario.n, self.scenario.d))
        self._count = 0
        self._view, self._fixed, self._background = None, False, None

    def fix_view(self, points: np.ndarray) -> None:
        """Hold one view for every later frame: the box around ``points`` (k, d) with a margin (a video
        of a whole episode keeps its axes)."""
        lo, hi = points.min(axis=0), points.max(axis=0)
        self._set_view((lo + hi) / 2, 0.55 * max(float((hi - lo).max()), 1.0))
        self._fixed = True

    def _frame(self, p, target) -> bool:
        """Choose a view that holds the formation; True when it changed (a full redraw)."""
        if self._fixed:
            return False
        pts = np.concatenate([p, target])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        if self._view is not None:
            centre, half = self._view
            if np.all(lo >= centre - half) and np.all(hi <= centre + half):
                return False
        self._set_view((lo + hi) / 2, 0.75 * max(float((hi - lo).max()), 2.0))  # margin: the view moves rarely
        return True

    def _set_view(self, centre, half) -> None:
        self._view, self._background = (centre, half), None
        ax = self.ax
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        if self.d3:
            ax.set_zlim(centre[2] - half, centre[2] + half)

    def draw(self, p: np.ndarray, target: np.ndarray, t: float, note: str = ""):
        """Update the artists to positions ``p`` (n, d) and targets (n, d) at time ``t``; ``note``
        follows the time in the title (a video's last frames: the outcome)."""
        s = self.scenario
        self._history = np.roll(self._history, -1, axis=0)
        self._history[-1] = p
        self._count = min(self._count + 1, self.trail)
        trail = self._history[-self._count :]
        self._edges.set_segments(p[self._edge_index])  # (edges, 2, d)
        self._trails.set_segments(list(np.swapaxes(trail[:, s.n_l :], 0, 1)))  # one polyline per follower
        self._set(self._target, target)
        self._set(self._leaders, p[: s.n_l])
        self._set(self._followers, p[s.n_l :])
        self._title.set_text(f"{s.name}   t = {t:.2f} s" + (f"   {note}" if note else ""))
        self._title.set_color("tab:red" if note.startswith(("diverged", "collision")) else "k")
        reframed = self._frame(p, target)
        shift = np.zeros(s.d)
        shift[:2] = 0.06 * self._view[1]  # ids up and right of their disc
        for f, label in enumerate(self._labels):
            self._set(label, (p[s.n_l + f] + shift)[None])
        canvas = self.fig.canvas
        if reframed or self._background is None:
            canvas.draw()  # axes, ticks and legend without the animated artists (3-D: fixes the projection)
            self._background = canvas.copy_from_bbox(self.fig.bbox)
        canvas.restore_region(self._background)
        for a in self._moving:
            if self.d3 and hasattr(a, "do_3d_projection"):
                a.do_3d_projection()
            self.fig.draw_artist(a)
        canvas.blit(self.fig.bbox)
        if self.mode == "human":
            canvas.flush_events()
            self._plt.pause(1e-3)
            return None
        return np.asarray(canvas.buffer_rgba())[..., :3].copy()

    def _set(self, line, points) -> None:
        """Move a Line2D / Line3D to ``points`` (k, d)."""
        if self.d3:
            line.set_data_3d(*points.T)
        else:
            line.set_data(*points.T)

    def close(self) -> None:
        if self.mode == "human":
            self._plt.close(self.fig)
