"""Animation of a recorded run: drones with their headings, optional communication links,
the target, the arena and obstacles, and a clock. GIF needs nothing extra (Pillow, which
matplotlib ships with); MP4 needs ffmpeg on the PATH.

Above viz.sample.MAX_TRAJECTORIES drones, the headings (and links) are those of an evenly
spaced sample, over a density image of all drones in each frame; a caption says so.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib import animation
from matplotlib.collections import LineCollection

from skyflock.errors import ConfigError
from skyflock.geometry.neighbors import pairs_within
from skyflock.record import Trajectory, scenario_of
from skyflock.viz.overview import caption, density_image, draw_environment
from skyflock.viz.sample import count_text, density, evenly_spaced, sample_note
from skyflock.viz.style import styled


def frame_indices(n_records: int, max_frames: int) -> np.ndarray:
    """Record indices to draw: all of them, or ``max_frames`` evenly spaced (first and last)."""
    return evenly_spaced(n_records, max_frames)


def view_box(pos: np.ndarray, target: np.ndarray | None, sc) -> tuple[np.ndarray, np.ndarray]:
    """Corners (m) of the region to show: every drone position (T, N, 2) and the target path,
    widened to the arena when the arena is at most 4 times the flock's extent."""
    lo, hi = pos.min(axis=(0, 1)), pos.max(axis=(0, 1))
    if target is not None:
        lo, hi = np.minimum(lo, target.min(axis=0)), np.maximum(hi, target.max(axis=0))
    if sc.arena.shape != "none" and sc.arena.size <= 4 * max((hi - lo).max(), 1.0):
        h = sc.arena.size / 2
        lo, hi = np.minimum(lo, -h), np.maximum(hi, h)
    return lo, hi


def arena_in_view(sc, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Whether the arena boundary lies inside the box [lo, hi] (m)."""
    h = sc.arena.size / 2
    return sc.arena.shape != "none" and bool(np.all(lo <= -h) and np.all(hi >= h))


@styled
def animate(traj: Trajectory, path: str | Path, links: bool = False, fps: int = 10,
            max_frames: int = 200) -> Path:  # fmt: skip
    """Write the animation to ``path`` (.gif or .mp4); returns the path."""
    path = Path(path)
    if path.suffix not in (".gif", ".mp4"):
        raise ConfigError("--format", path.suffix, "gif or mp4")
    if path.suffix == ".mp4" and not animation.writers.is_available("ffmpeg"):
        raise ConfigError("--format", "mp4", "gif (ffmpeg is not installed for mp4)")
    sc = scenario_of(traj)
    every = traj.pos.values[..., :2]
    drawn = evenly_spaced(traj.sizes["agent"])  # the drones drawn one by one
    pos, vel = every[:, drawn], traj.vel.values[:, drawn, :2]
    act = traj.active.values[:, drawn]
    times = traj.time.values
    frames = frame_indices(len(times), max_frames)
    fig, ax = plt.subplots(figsize=(7, 7))
    draw_environment(ax, sc)
    lo, hi = view_box(every, traj["target"].values[:, :2] if "target" in traj else None, sc)
    pad = 0.05 * (hi - lo).max() + 1.0
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    edges = LineCollection([], colors="tab:blue", linewidths=0.4, alpha=0.35)
    ax.add_collection(edges)
    scale = 0.04 * (hi - lo).max() / max(np.linalg.norm(vel, axis=-1).max(), 1e-9)
    arrows = ax.quiver(pos[0, :, 0], pos[0, :, 1], vel[0, :, 0], vel[0, :, 1], color="black",
                       angles="xy", scale_units="xy", scale=1 / scale, width=0.004)  # fmt: skip
    landed = ax.scatter([], [], marker="x", color="gray",
                        label="inactive" if not act.all() else None)  # fmt: skip
    target = ax.plot([], [], marker="*", ms=16, color="red", ls="",
                     label="target" if "target" in traj else None)[0]  # fmt: skip
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=12,
                    bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})  # fmt: skip
    ax.set_title(f"{count_text(sc.swarm.count)} drones, {sc.controller.name}")
    crowd = None
    if drawn.size < traj.sizes["agent"]:  # the density of all drones in each frame
        counts = {k: density(every[k], lo, hi) for k in frames}
        crowd = density_image(ax, np.max(list(counts.values()), axis=0), lo, hi)
        fig.colorbar(crowd, ax=ax, shrink=0.7, label="drones per bin")
        caption(ax, sample_note(traj.sizes["agent"], drawn.size,
                                "headings and links" if links else "headings"))  # fmt: skip
    shown = [(h, lab) for h, lab in zip(*ax.get_legend_handles_labels(), strict=True)
             if lab not in ("arena", "periodic box") or arena_in_view(sc, lo, hi)]  # fmt: skip
    if shown:
        ax.legend(*zip(*shown, strict=True), loc="upper right", fontsize=9)

    def draw(k: int):
        if crowd is not None:
            crowd.set_data(np.ma.masked_equal(counts[k], 0))
        live = act[k]
        arrows.set_offsets(pos[k])
        arrows.set_UVC(np.where(live, vel[k, :, 0], 0.0), np.where(live, vel[k, :, 1], 0.0))
        landed.set_offsets(pos[k][~live] if (~live).any() else np.empty((0, 2)))
        if links:
            idx = np.flatnonzero(live)
            ii, jj, _ = pairs_within(np.ascontiguousarray(pos[k][idx]), np.ones(idx.size, bool),
                                     sc.comms.range, sc.arena.period)  # fmt: skip
            edges.set_segments(np.stack([pos[k][idx[ii]], pos[k][idx[jj]]], axis=1))
        if "target" in traj:
            target.set_data([traj["target"].values[k, 0]], [traj["target"].values[k, 1]])
        clock.set_text(f"t = {times[k]:.1f} s")
        return arrows, landed, edges, target, clock

    movie = animation.FuncAnimation(fig, draw, frames=frames, blit=False)
    writer = animation.PillowWriter(fps=fps) if path.suffix == ".gif" else \
        animation.FFMpegWriter(fps=fps)  # fmt: skip
    movie.save(path, writer=writer, dpi=90)
    plt.close(fig)
    return path
