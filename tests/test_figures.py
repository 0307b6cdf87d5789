"""Image tests: figures against committed baselines, with a tolerance.

Each test draws a figure from fixed inputs (seeded runs, or the CSV data of a quick
experiment run kept in tests/figures/data) and compares it with tests/figures/baseline/NAME.png
by RMS difference (matplotlib.testing.compare). After an intended change of a figure,
regenerate the baselines and look at them before committing:

    SKYFLOCK_REGEN_BASELINES=1 .venv/bin/python -m pytest tests/test_figures.py

(``make baselines`` does the same.) A failing comparison leaves NAME-failed-diff.png next to
the drawn image in pytest's tmp directory.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.testing.compare import compare_images

from skyflock import simulate

HERE = Path(__file__).parent / "figures"
BASELINE, DATA = HERE / "baseline", HERE / "data"
TOLERANCE = 3.0  # RMS over 0-255 channel values
REGEN = bool(os.environ.get("SKYFLOCK_REGEN_BASELINES"))


def check_image(drawn: Path, name: str, tol: float = TOLERANCE) -> None:
    baseline = BASELINE / f"{name}.png"
    if REGEN:
        BASELINE.mkdir(parents=True, exist_ok=True)
        shutil.copy(drawn, baseline)
        return
    assert baseline.exists(), f"no baseline {baseline}: see this module's docstring"
    err = compare_images(str(baseline), str(drawn), tol)
    assert err is None, err


def save(fig, tmp_path: Path, name: str) -> Path:
    path = tmp_path / f"{name}.png"
    fig.savefig(path, dpi=72)
    plt.close(fig)
    return path


def labelled(fig) -> bool:
    """Every axes that shows data has a y label and an x label of its own, of an axes it
    shares x with (stacked panels, twins), or categorical tick labels; colour bars count."""

    def has_x(ax) -> bool:
        if ax.get_xlabel() or getattr(ax, "_colorbar", None) is not None:
            return True
        if any(other.get_xlabel() for other in ax.get_shared_x_axes().get_siblings(ax)):
            return True
        ticks = [t.get_text() for t in ax.get_xticklabels()]
        return bool(ticks) and not any(t.replace(".", "").replace("−", "").isdigit()
                                       for t in ticks)  # fmt: skip

    shown = [ax for ax in fig.axes if ax.axison and (ax.lines or ax.collections or ax.patches)]
    return bool(shown) and all(ax.get_ylabel() and has_x(ax) for ax in shown)


@pytest.fixture(scope="module")
def tiny_target():
    return simulate("tiny", ['mission.kind="target"', "mission.target=[60.0, 40.0]",
                             "mission.radius=15", "mission.slowdown=30"])  # fmt: skip


def test_overview_image(tiny_target, tmp_path):
    from skyflock.viz.overview import overview

    fig = overview(tiny_target)
    assert labelled(fig)
    check_image(save(fig, tmp_path, "overview"), "overview")


def test_animation_last_frame_image(tiny_target, tmp_path):
    from PIL import Image

    from skyflock.viz.animate import animate

    gif = animate(tiny_target, tmp_path / "run.gif", links=True, max_frames=5)
    with Image.open(gif) as movie:
        assert movie.n_frames == 5
        movie.seek(movie.n_frames - 1)
        movie.convert("RGB").save(tmp_path / "last_frame.png")
    check_image(tmp_path / "last_frame.png", "animation_last_frame")


def legend_labels(fig) -> set[str]:
    return {t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().texts}


def test_fig2_image(tmp_path):
    from skyflock.experiments import fig2

    fig = fig2.plot(pd.read_csv(DATA / "fig2_runs.csv"))
    assert labelled(fig)
    check_image(save(fig, tmp_path, "fig2"), "fig2")


def test_fig2_legends_name_only_what_is_drawn():
    """A legend entry for runs without a flock, or for medians beyond the run, appears only
    when the data have such runs (the old figure listed ALOHA curves that had no points)."""
    from skyflock.experiments import fig2

    data = pd.read_csv(DATA / "fig2_runs.csv")
    flock = data.assign(status="ok", arrival_s=data.arrival_s.fillna(300.0), arrived=True)
    labels = legend_labels(fig2.plot(flock))
    assert not any("without a flock" in t or "never arrived" in t for t in labels)
    broken = flock.copy()
    broken.loc[broken.index[0], "status"] = "collapsed"
    assert any("without a flock" in t for t in legend_labels(fig2.plot(broken)))
    lost = data.assign(status=["collapsed" if a == "olfati_saber" else "ok"
                               for a in data.algorithm])  # fmt: skip
    for ax in fig2.plot(lost).axes:  # a curve with no flock run gets no legend entry
        named = [ln for ln in ax.lines if not ln.get_label().startswith("_")]
        assert all(len(ln.get_xdata()) for ln in named)
        assert not any("olfati_saber" in ln.get_label() for ln in named if ax.get_title()
                       .startswith(("N = 100", "σ_out")))  # fmt: skip
    plt.close("all")


def test_fig3_image(tmp_path):
    from skyflock.experiments import fig3

    fig = fig3.plot(pd.read_csv(DATA / "fig3_flight.csv"), pd.read_csv(DATA / "fig3_runs.csv"),
                    True)  # fmt: skip
    assert labelled(fig)
    check_image(save(fig, tmp_path, "fig3"), "fig3")


def test_weights_image(tmp_path):
    from skyflock.experiments import weights

    fig = weights.plot(pd.read_csv(DATA / "weights_evaluations.csv"),
                       pd.read_csv(DATA / "weights_fresh.csv"))  # fmt: skip
    assert labelled(fig)
    check_image(save(fig, tmp_path, "weights"), "weights")


def test_faults_image(tmp_path):
    from skyflock.experiments import fault_estimation as faults

    fig = faults.plot(pd.read_csv(DATA / "faults_series.csv"))
    assert labelled(fig)
    check_image(save(fig, tmp_path, "faults"), "faults")


def test_fig4_image(tmp_path):
    from skyflock.experiments import fig4

    runs = {name: simulate("paper", [*fig4.COMMON, *extra, "swarm.count=16", "swarm.extent=80",
                                     "run.duration=60", "run.seed=4"], metrics=False)
            for name, extra in fig4.schemes({"10 %": 0.2, "all": 0.5}).items()}  # fmt: skip
    fig = fig4.plot(runs, pd.read_csv(DATA / "fig4_runs.csv"))
    assert labelled(fig)
    check_image(save(fig, tmp_path, "fig4"), "fig4")


def test_delay_margin_image(tmp_path):
    from skyflock.experiments import REGISTRY

    result = REGISTRY["delay_margin"].run(tmp_path, quick=True)
    png = next(p for p in result.figures if p.suffix == ".png")
    check_image(png, "delay_margin")


def test_friction_margin_image(tmp_path):
    from skyflock.experiments import REGISTRY

    result = REGISTRY["friction_margin"].run(tmp_path, quick=True)
    png = next(p for p in result.figures if p.suffix == ".png")
    check_image(png, "friction_margin")


@pytest.mark.skipif(REGEN, reason="nothing to compare while regenerating")
def test_the_comparison_catches_a_changed_figure(tiny_target, tmp_path):
    """A different run (another seed) drawn the same way must not pass as the baseline."""
    from skyflock.viz.overview import overview

    target = ['mission.kind="target"', "mission.target=[60.0, 40.0]", "mission.radius=15",
              "mission.slowdown=30"]  # fmt: skip
    other = simulate("tiny", [*target, "run.seed=1"])
    drawn = save(overview(other), tmp_path, "overview")
    assert compare_images(str(BASELINE / "overview.png"), str(drawn), TOLERANCE) is not None
    assert np.asarray(plt.imread(BASELINE / "overview.png")).shape[0] > 100  # a real image


def test_drawing_leaves_the_callers_rcparams_alone():
    """skyflock's font sizes apply to its own figures only (viz/style.py), so an image does
    not depend on which figure was drawn before it, and a notebook keeps its settings."""
    from skyflock.experiments import fault_estimation as faults

    with matplotlib.rc_context({"font.size": 7.0, "legend.fontsize": 6.0}):
        fig = faults.plot(pd.read_csv(DATA / "faults_series.csv"))
        assert plt.rcParams["font.size"] == 7.0 and plt.rcParams["legend.fontsize"] == 6.0
    ax = fig.axes[0]
    assert ax.title.get_fontsize() == 12.0
    assert ax.xaxis.get_ticklabels()[0].get_fontsize() == 11.0
    plt.close(fig)
