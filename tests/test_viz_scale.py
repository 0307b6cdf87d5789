"""Figures at any N (issue 13): above MAX_TRAJECTORIES drones the overview and the animation
draw an evenly spaced sample over a density image of all drones, and say so on the figure."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest
import xarray as xr
from matplotlib.collections import LineCollection
from matplotlib.image import AxesImage
from matplotlib.text import Text

from skyflock.config import dump_toml, load_scenario
from skyflock.viz.sample import (
    DENSITY_RECORDS,
    MAX_TRAJECTORIES,
    TRAJECTORY_RECORDS,
    count_text,
    density,
    evenly_spaced,
    sample_note,
)


def crowd(n: int, n_t: int = 4, seed: int = 0) -> xr.Dataset:
    """A Trajectory-shaped Dataset of ``n`` drones drifting for ``n_t`` records (1 s apart)
    in the tiny preset's arena, scaled for N; a tenth of them inactive at the end."""
    side = 200.0 * (n / 12) ** 0.5
    sc = load_scenario("tiny", [f"swarm.count={n}", f"arena.size={side}",
                                f"swarm.extent={side / 2}"])  # fmt: skip
    rng = np.random.default_rng(seed)
    start = rng.uniform(-side / 4, side / 4, (n, 2))
    vel = np.broadcast_to(rng.normal(0, 1, (n, 2)) + np.array([2.0, 0.5]), (n_t, n, 2)).copy()
    pos = start + np.arange(n_t)[:, None, None] * vel
    active = np.ones((n_t, n), bool)
    active[-1, : n // 10] = False
    zeros = np.zeros(n_t, np.int64)
    return xr.Dataset(
        {
            "pos": (("time", "agent", "axis"), pos),
            "vel": (("time", "agent", "axis"), vel),
            "active": (("time", "agent"), active),
            "collision_steps": ("time", zeros),
            "collision_events": ("time", zeros),
            "neighbors_in_range": ("time", np.ones(n_t)),
            "link_success": ("time", np.ones(n_t)),
        },
        coords={"time": np.arange(n_t, dtype=float), "agent": np.arange(n), "axis": ["x", "y"]},
        attrs={"scenario": dump_toml(sc), "steps_per_record": 100},
    )


def texts(fig) -> list[str]:
    return [t.get_text() for t in fig.findobj(Text)]


def trajectories(ax, n_records: int) -> np.ndarray:
    """The drawn trajectories (drones, segments, 2, 2) in m, from the one time-coloured
    line collection of the overview's first axes (a path per interval between two drawn
    records: every drone's segment there, each two points and a NaN row)."""
    (lines,) = [
        c for c in ax.collections if isinstance(c, LineCollection) and c.get_array() is not None
    ]
    seg = np.asarray([p.vertices for p in lines.get_paths()])  # (intervals, 3 drones, 2)
    through = min(n_records, TRAJECTORY_RECORDS)
    assert seg.shape[0] == through - 1 == lines.get_array().shape[0]
    rows = seg.reshape(through - 1, -1, 3, 2)
    assert np.isnan(rows[:, :, 2]).all() and np.isfinite(rows[:, :, :2]).all()
    return rows[:, :, :2].transpose(1, 0, 2, 3)


def test_the_sample_is_every_drone_up_to_the_threshold_then_evenly_spaced():
    np.testing.assert_array_equal(evenly_spaced(MAX_TRAJECTORIES), np.arange(MAX_TRAJECTORIES))
    n = 1_000_000
    got = evenly_spaced(n)
    assert got.size == MAX_TRAJECTORIES
    assert got[0] == 0 and got[-1] == n - 1
    np.testing.assert_array_equal(got, np.linspace(0, n - 1, MAX_TRAJECTORIES).round())
    assert np.all(np.diff(got) > 0)
    gaps = np.diff(got)
    assert gaps.max() - gaps.min() <= 1  # evenly spaced: every (N - 1)/(K - 1)-th drone
    np.testing.assert_array_equal(got, evenly_spaced(n))  # the same drones every time


def test_the_note_names_the_counts():
    assert sample_note(1_000_000, 500) == (
        "trajectories of 500 of 1 000 000 drones; density of all"
    )
    assert sample_note(100, 100) == ""
    assert count_text(1234567) == "1 234 567" and count_text(12) == "12"


def test_density_counts_every_position_once():
    rng = np.random.default_rng(3)
    xy = rng.uniform(-50, 150, (7, 300, 2))  # some outside the box: counted at its edge
    lo, hi = np.array([0.0, 0.0]), np.array([100.0, 100.0])
    counts = density(xy, lo, hi, bins=10)
    assert counts.shape == (10, 10) and counts.sum() == 7 * 300
    one = density(np.array([[15.0, 72.0]]), lo, hi, bins=10)
    assert one[7, 1] == 1  # indexed [y, x]


def test_a_small_swarm_draws_every_trajectory_without_a_note():
    from skyflock.viz.overview import overview

    n = 40
    traj = crowd(n)
    fig = overview(traj)
    ax = fig.axes[0]
    drawn = trajectories(ax, 4)
    assert len(drawn) == n
    np.testing.assert_allclose(drawn[:, :, 0], traj.pos.values[:-1].transpose(1, 0, 2))
    assert not [im for im in ax.get_children() if isinstance(im, AxesImage)]
    assert not [t for t in texts(fig) if "density of all" in t]
    plt.close(fig)


@pytest.mark.parametrize("n_t", [4, DENSITY_RECORDS + 7])
def test_a_large_swarm_draws_the_sample_over_the_density_of_all(n_t):
    from skyflock.viz.overview import overview

    n = 3 * MAX_TRAJECTORIES + 1
    traj = crowd(n, n_t)
    fig = overview(traj)
    ax = fig.axes[0]
    drawn = trajectories(ax, n_t)
    assert len(drawn) == MAX_TRAJECTORIES
    through = evenly_spaced(n_t, TRAJECTORY_RECORDS)
    np.testing.assert_allclose(drawn[:, :, 1], traj.pos.values[through[1:]][:, evenly_spaced(n)]
                               .transpose(1, 0, 2))  # fmt: skip
    note = f"trajectories and final velocities of {MAX_TRAJECTORIES} of {count_text(n)} drones"
    assert f"{note}; density of all" in texts(fig)
    (image,) = [im for im in ax.get_children() if isinstance(im, AxesImage)]
    records = min(n_t, DENSITY_RECORDS)
    assert int(np.ma.filled(image.get_array(), 0).sum()) == n * records
    assert any("summed over" in ax_.get_ylabel() for ax_ in fig.axes)  # its colour bar
    plt.close(fig)


def test_the_animation_of_a_large_swarm_says_what_it_draws(tmp_path, monkeypatch):
    from skyflock.viz import animate as module

    figures = []
    monkeypatch.setattr(module.plt, "close", figures.append)  # keep the figure to inspect it
    n, n_t = 2 * MAX_TRAJECTORIES + 3, 5
    module.animate(crowd(n, n_t), tmp_path / "run.gif", links=True, max_frames=3)
    (fig,) = figures
    ax = fig.axes[0]
    note = f"headings and links of {MAX_TRAJECTORIES} of {count_text(n)} drones; density of all"
    assert note in texts(fig)
    (arrows,) = [c for c in ax.collections if type(c).__name__ == "Quiver"]
    assert len(arrows.get_offsets()) == MAX_TRAJECTORIES
    (image,) = [im for im in ax.get_children() if isinstance(im, AxesImage)]
    assert int(np.ma.filled(image.get_array(), 0).sum()) == n  # the last frame: every drone
    assert (tmp_path / "run.gif").stat().st_size > 0
    matplotlib.pyplot.close(fig)


def test_the_animation_of_a_small_swarm_draws_every_drone(tmp_path, monkeypatch):
    from skyflock.viz import animate as module

    figures = []
    monkeypatch.setattr(module.plt, "close", figures.append)
    module.animate(crowd(30, 3), tmp_path / "run.gif", max_frames=3)
    (fig,) = figures
    ax = fig.axes[0]
    (arrows,) = [c for c in ax.collections if type(c).__name__ == "Quiver"]
    assert len(arrows.get_offsets()) == 30
    assert not [im for im in ax.get_children() if isinstance(im, AxesImage)]
    assert not [t for t in texts(fig) if "density of all" in t]
    matplotlib.pyplot.close(fig)
