"""``render_mode="rgb_array"``: frames of one swarm as (H, W, 3) uint8 arrays, drawn as
``skyflock animate`` draws a frame (the arena and obstacles, drones as heading arrows,
inactive drones as grey crosses, the target as a red star, a clock), horizontal plane."""

from __future__ import annotations

import numpy as np

RENDER_MODES = ["rgb_array"]


def check_render_mode(mode):
    from skyflock.errors import ConfigError

    if mode is not None and mode not in RENDER_MODES:
        raise ConfigError("render_mode", mode, f"None or one of {RENDER_MODES}")
    return mode


class Painter:
    """One figure per environment, its artists moved frame after frame."""

    def __init__(self, sc, pixels: int = 480):
        import matplotlib

        matplotlib.use("Agg")
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        from skyflock.viz.overview import draw_environment

        self.sc = sc
        self.fig = Figure(figsize=(pixels / 100, pixels / 100), dpi=100)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.ax = self.fig.add_axes((0.1, 0.08, 0.86, 0.86))
        draw_environment(ax, sc)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        self.arrows = None
        self.landed = ax.scatter([], [], marker="x", color="gray")
        self.target = ax.plot([], [], marker="*", ms=14, color="red", ls="")[0]
        box = {"facecolor": "white", "alpha": 0.8, "edgecolor": "none"}
        self.clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=10,
                             bbox=box)  # fmt: skip
        ax.set_title(f"{sc.swarm.count} drones, skyflock.envs", fontsize=10)

    def frame(self, pos, vel, active, t: float, target=None) -> np.ndarray:
        """(H, W, 3) uint8 of positions and velocities (N, D) at time t (s)."""
        from skyflock.viz.animate import view_box

        xy, v = pos[:, :2], np.where(active[:, None], vel[:, :2], 0.0)
        lo, hi = view_box(xy[None], None if target is None else target[None, :2], self.sc)
        pad = 0.05 * (hi - lo).max() + 1.0
        self.ax.set_xlim(lo[0] - pad, hi[0] + pad)
        self.ax.set_ylim(lo[1] - pad, hi[1] + pad)
        scale = 0.04 * (hi - lo).max() / max(np.linalg.norm(v, axis=-1).max(), 1e-9)
        if self.arrows is not None:
            self.arrows.remove()
        self.arrows = self.ax.quiver(xy[:, 0], xy[:, 1], v[:, 0], v[:, 1], color="black",
                                     angles="xy", scale_units="xy", scale=1 / scale,
                                     width=0.004)  # fmt: skip
        self.landed.set_offsets(xy[~active] if (~active).any() else np.empty((0, 2)))
        if target is not None:
            self.target.set_data([target[0]], [target[1]])
        self.clock.set_text(f"t = {t:.1f} s")
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba())[..., :3].copy()
