"""The run overview figure: trajectories coloured by time, order parameters, distances.

Above viz.sample.MAX_TRAJECTORIES drones the trajectories are a sample over a density image
of all drones (the rule is in ``skyflock.viz.sample``), and a caption says so. The figure is
drawn from an ``OverviewData`` (``viz.figure_data``), which ``skyflock run`` gathers as it
writes the trajectory and draws in a second process (``viz.drawer``).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection

from skyflock.viz.figure_data import OverviewData, overview_data
from skyflock.viz.sample import DENSITY_BINS, count_text, sample_note
from skyflock.viz.style import styled

if TYPE_CHECKING:
    from skyflock.record import Trajectory

# the panels' places in the figure (fractions of its 13 x 8.5 in), room left for every tick
# label, axis label and title of a 6-digit axis (matplotlib writes larger ones as x 10^k)
MARGINS = {"left": 0.075, "right": 0.945, "bottom": 0.07, "top": 0.92, "wspace": 0.28,
           "hspace": 0.35}  # fmt: skip
# a colour bar's width and its gap to what is left of it, of the trajectories' panel's width;
# the density bar (above MAX_TRAJECTORIES) is made first, so the time bar goes in its gap
COLORBAR, DENSITY_BAR = {"fraction": 0.07, "pad": 0.03}, {"fraction": 0.07, "pad": 0.15}
DPI = 110  # of overview.png
# the order parameters' legend entries and axis labels (the figure's only mathtext)
LEGEND = (r"$\varphi_{corr}$ (velocity correlation)", r"$\varphi_{vel}$ (mean speed)")
LABELS = (r"$\varphi_{corr}$", r"$\varphi_{vel}$ (m/s)")


def overview(traj: Trajectory, path: str | Path | None = None):
    """Draw the overview of a trajectory; save it to ``path`` when given. Returns the
    figure."""
    return draw_overview(overview_data(traj), path)


@styled
def draw_overview(data: OverviewData, path: str | Path | None = None):
    """Draw the overview from its data; save it to ``path`` when given. Returns the figure."""
    sc = data.sc
    fig = plt.figure(figsize=(13, 8.5))  # a fixed layout: a layout engine doubled the cost
    grid = fig.add_gridspec(3, 2, width_ratios=[1.15, 1], **MARGINS)
    ax_xy = fig.add_subplot(grid[:, 0])
    _trajectories(ax_xy, data, sc)
    ax_order = fig.add_subplot(grid[0, 1])
    t = data.times
    ax_order.plot(t, data.phi_corr, label=LEGEND[0])
    ax_order.set_ylabel(LABELS[0])
    ax_speed = ax_order.twinx()
    ax_speed.plot(t, data.phi_vel, color="tab:orange", label=LEGEND[1])
    ax_speed.set_ylabel(LABELS[1])
    lines = ax_order.get_lines() + ax_speed.get_lines()
    ax_speed.set_ylim(0, 1.35 * max(float(np.nanmax(data.phi_vel)), 1e-9))
    ax_order.set_ylim(-0.05, 1.35)
    ax_order.legend(lines, [ln.get_label() for ln in lines], loc="upper left", ncols=2,
                    fontsize=9)  # fmt: skip
    ax_order.set_title("Order parameters")
    ax_order.grid(alpha=0.3)
    ax_dist = fig.add_subplot(grid[1, 1], sharex=ax_order)
    ax_dist.plot(t, data.min_distance, label="minimum pair")
    ax_dist.plot(t, data.nn_mean, label="mean nearest neighbour")
    ax_dist.axhline(sc.vehicle.collision_distance, color="red", ls="--",
                    label=f"collision ({sc.vehicle.collision_distance:g} m)")  # fmt: skip
    ax_dist.set_ylabel("distance (m)")
    top = np.nanmax(data.nn_mean) if np.isfinite(data.nn_mean).any() else 10.0
    ax_dist.set_ylim(0, 1.8 * max(top, sc.vehicle.collision_distance))  # room for the legend
    ax_dist.legend(loc="upper right", ncols=2, fontsize=9)
    ax_dist.grid(alpha=0.3)
    _fleet(fig.add_subplot(grid[2, 1], sharex=ax_order), data)
    every = round(sc.run.record_interval / sc.run.dt)  # sc may be plain data (viz.drawer)
    complete = data.times.shape[0] == round(sc.run.duration / sc.run.dt) // every + 1
    part = "" if complete else f" (incomplete: to t = {float(data.times[-1]):g} s)"
    fig.suptitle(
        f"skyflock: {count_text(sc.swarm.count)} drones, {sc.controller.name}, "
        f"delay {sc.comms.delay:g} s, range {sc.comms.range:g} m, seed {sc.run.seed}{part}"
    )
    if path is not None:
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
    return fig


def _fleet(ax, data: OverviewData) -> None:
    """Active drones over time, and the mean battery energy left when there is a battery."""
    t = data.times
    ax.plot(t, data.n_active, color="tab:green", label="active drones")
    ax.set_ylim(0, 1.1 * data.agents)
    ax.set_ylabel("active drones")
    ax.set_xlabel("time (s)")
    lines = ax.get_lines()
    if data.battery_kj is not None:
        ax_energy = ax.twinx()
        ax_energy.plot(t, data.battery_kj, color="tab:purple", label="mean energy left (active)")
        ax_energy.set_ylabel("energy (kJ)")
        ax_energy.set_ylim(bottom=0)
        lines += ax_energy.get_lines()
    ax.legend(lines, [ln.get_label() for ln in lines], loc="lower left", fontsize=9)
    ax.set_title("Fleet")
    ax.grid(alpha=0.3)


def warm_up() -> None:
    """Do what the first overview of a process does once, before its data are known: build
    the mathtext parser and lay out the figure's mathtext (cached by text, font and dpi),
    load its fonts and the PNG writer (a drawing process, ``viz.drawer``, calls this while
    the run goes). Call it under the figure's rc settings (``viz.style.FONTS``)."""
    from io import BytesIO

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3, 2), dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for label in LEGEND:
        ax.plot([0, 1], label=label)
    ax.legend(fontsize=9)
    ax.set_ylabel(LABELS[0])
    ax.set_xlabel(LABELS[1])
    ax.set_title("t")
    fig.savefig(BytesIO(), format="png", dpi=DPI)


def draw_environment(ax, sc) -> None:
    """The arena boundary (or periodic box) and the obstacles, in the horizontal plane."""
    if sc.arena.shape in ("square", "periodic"):
        h = sc.arena.size / 2
        style = "-" if sc.arena.shape == "square" else ":"
        ax.plot([-h, h, h, -h, -h], [-h, -h, h, h, -h], color="gray", lw=1.5, ls=style,
                label="arena" if sc.arena.shape == "square" else "periodic box")  # fmt: skip
    elif sc.arena.shape == "circle":
        ax.add_patch(plt.Circle((0, 0), sc.arena.size / 2, fill=False, color="gray", lw=1.5))
    for k, ob in enumerate(sc.arena.obstacles):
        ax.add_patch(plt.Circle(ob.centre[:2], ob.radius, color="dimgray", alpha=0.5,
                                label="obstacle" if k == 0 else None))  # fmt: skip


def _trajectories(ax, data: OverviewData, sc) -> None:
    """Trajectories coloured by time and final velocities of every drone, or above
    viz.sample.MAX_TRAJECTORIES of its evenly spaced sample over the density of all drones,
    with a caption that says so. A trajectory runs straight between at most
    TRAJECTORY_RECORDS evenly spaced records."""
    t = data.times
    norm = plt.Normalize(t[0], t[-1])
    if data.density is not None:
        _density(ax, *data.density)
    pos = data.paths  # straight segments between these records
    # one path per interval between two of these records, holding that interval's segment of
    # every drone (NaN rows part them; they share its colour): (R - 1) paths, not (R - 1) K
    n_r, n_k = pos.shape[:2]
    gap = np.full((n_r - 1, n_k, 1, 2), np.nan)
    seg = np.concatenate([pos[:-1, :, None], pos[1:, :, None], gap], axis=2)
    lc = LineCollection(seg.reshape(n_r - 1, 3 * n_k, 2), cmap="viridis", norm=norm,
                        linewidths=0.5, alpha=0.5)  # fmt: skip
    lc.set_array(data.path_times[1:])
    ax.add_collection(lc)
    last, vel = data.last_pos, data.last_vel
    ax.quiver(last[:, 0], last[:, 1], vel[:, 0], vel[:, 1], color="black", zorder=3,
              angles="xy", scale_units="inches", scale=25, width=0.003,
              label="final position and velocity")  # fmt: skip
    draw_environment(ax, sc)
    if data.target is not None and sc.mission.kind != "target":
        path = data.target
        ax.plot(path[:, 0], path[:, 1], color="red", lw=1.5, ls="--", label="target path")
        ax.plot(*path[-1, :2], marker="*", ms=14, color="red", ls="", label="target at the end")
    elif sc.mission.kind == "target":
        ax.plot(*sc.mission.target[:2], marker="*", ms=14, color="red", ls="", label="target")
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Trajectories (colour: time)")
    ax.legend(loc="upper right", fontsize=9)
    plt.colorbar(plt.cm.ScalarMappable(norm=norm, cmap="viridis"), ax=ax, label="time (s)",
                 **COLORBAR)  # fmt: skip
    note = sample_note(data.agents, data.shown, "trajectories and final velocities")
    if note:
        caption(ax, note)


def caption(ax, text: str) -> None:
    """A note at the foot of an axes (what a sampled figure leaves out)."""
    ax.text(0.01, 0.01, text, transform=ax.transAxes, fontsize=9, va="bottom", zorder=5,
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})  # fmt: skip


def density_image(ax, counts: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Draw drones per bin (bins_y, bins_x) over the box [lo, hi] (m) in half-transparent
    grey (0 to the largest count), empty bins left blank; returns the image."""
    return ax.imshow(np.ma.masked_equal(counts, 0), origin="lower", cmap="Greys", alpha=0.6,
                     extent=(lo[0], hi[0], lo[1], hi[1]), interpolation="nearest", zorder=0,
                     vmin=0, vmax=max(int(counts.max()), 1))  # fmt: skip


def _density(ax, counts: np.ndarray, lo: np.ndarray, hi: np.ndarray, records: int) -> None:
    """The density of every drone summed over ``records`` records (``viz.figure_data``),
    with its colour bar."""
    image = density_image(ax, counts, lo, hi)
    side = (hi - lo) / DENSITY_BINS
    plt.colorbar(image, ax=ax, **DENSITY_BAR, label=f"drones per {side[0]:.3g} m x {side[1]:.3g} "
                 f"m bin, summed over {records} records")  # fmt: skip
