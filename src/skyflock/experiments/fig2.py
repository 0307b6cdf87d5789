"""``fig2``: time to reach the target against the time delay (the paper's Fig. 2), for several
outer-noise levels and swarm sizes, for both algorithms; and against the swarm size at a fixed
delay with the SINR link model.

The two algorithms fly the paper's setting (v0 = 2 m/s, m = 1 kg via the ``quad_1kg`` vehicle,
100 drones) from their presets to a static target 500 m away:
- ``vasarhelyi`` (algorithm 1) from the ``paper`` preset, collisions counted rather than fatal so
  that every run keeps 100 drones; the paper's weights alpha = beta = 0.5 have no counterpart;
- ``olfati_saber`` (algorithm 2) from the ``tracking`` preset, alpha = beta = 0.5 as the
  alignment and tracking weights, with c1 = 1, c2 = 0.5 so that the bounded gamma-term cruises
  at c1 / c2 = 2 m/s = v0.

"Time to reach the target" is the first record at which the flock's centroid (Eq. 6) is within
R + d = 34 m of the target (``metrics.mission.centroid_arrival``); runs that never get there
within the run are shown as not reached. Swarm sizes keep the initial density of N = 100
(the start square grows as sqrt(N)), so a larger swarm has more interferers, not closer ones.
The SINR links use log-distance path loss, Rayleigh fading and ALOHA with a transmit
probability of 0.1 per refresh: one slot per refresh, so at most 10 % of the in-range links
can work at any refresh, and fewer as interferers are added (docs/model.md section 14).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.experiments.base import (
    Result,
    experiment,
    figure,
    save_figure,
    save_table,
    sweep_table,
)
from skyflock.sweep import Sweep
from skyflock.sweep.spec import Axis
from skyflock.viz.style import styled

TARGET = ("mission.kind=target", "mission.target=[400.0, 300.0]", "mission.radius=30",
          "mission.slowdown=4", "vehicle.preset=quad_1kg", "run.record_interval=2")  # fmt: skip
ALGORITHMS = {  # name -> (preset, overrides, start extent of 100 drones in m)
    "vasarhelyi": ("paper", ("vehicle.collisions=count",), 200.0),
    "olfati_saber": ("tracking", ("controller.c1=1", "controller.c2=0.5"), 70.0),
}
SINR = ("comms.link=sinr", "comms.path_loss=log_distance", "comms.tx_probability=0.1")
FULL = {"delays": (0.0, 0.25, 0.5, 1.0, 1.5, 2.0), "noises": (0.0, 0.5, 1.0),
        "counts": (25, 50, 100, 200, 400), "thresholds": ("0 dB", "10 dB"),
        "replicates": 3, "duration": 600.0, "sinr_delay": 1.0}  # fmt: skip
QUICK = {"delays": (0.0, 1.0, 2.0), "noises": (0.0, 1.0), "counts": (25, 100),
         "thresholds": ("0 dB", "10 dB"), "replicates": 1, "duration": 600.0,
         "sinr_delay": 1.0}  # fmt: skip
STYLE = {"vasarhelyi": ("-", "o"), "olfati_saber": ("--", "s")}


def sizes(name: str, counts) -> tuple[Axis, Axis]:
    """Zipped axes: swarm.count and the start extent that keeps the density of N = 100."""
    extent = ALGORITHMS[name][2]
    extents = tuple(extent * math.sqrt(n / 100) for n in counts)
    return Axis("swarm.count", "list", tuple(counts)), Axis("swarm.extent", "list", extents)


def sweeps(name: str, s: dict) -> dict[str, Sweep]:
    """The three sweeps of one algorithm: delay x noise, delay x size, size x SINR threshold."""
    preset, extra, _ = ALGORITHMS[name]
    fixed = (*TARGET, *extra, f"run.duration={s['duration']}")
    delay = Axis("comms.delay", "grid", s["delays"])
    reps = s["replicates"]
    return {
        "noise": Sweep(preset, fixed, (delay, Axis("noise.outer", "grid", s["noises"])), reps, 2),
        "size": Sweep(preset, (*fixed, "noise.outer=1.0"), (delay, *sizes(name, s["counts"])),
                      reps, 2),
        "sinr": Sweep(preset, (*fixed, *SINR, "noise.outer=1.0", f"comms.delay={s['sinr_delay']}"),
                      (Axis("comms.sinr_threshold", "grid", s["thresholds"]),
                       *sizes(name, s["counts"])), reps, 2),
    }  # fmt: skip


def collect(out: Path, quick: bool, workers, scheduler) -> pd.DataFrame:
    """One row per run (600 s, below the quad_1kg endurance of about 700 s): algorithm,
    panel, delay, noise, N, threshold, arrival time (NaN if never), link success and
    collision events."""
    s = QUICK if quick else FULL
    keep = {"comms.delay": "delay_s", "noise.outer": "outer_noise", "swarm.count": "N",
            "comms.sinr_threshold": "sinr_threshold", "replicate": "replicate",
            "centroid_arrival_s": "arrival_s", "link_success": "link_success",
            "collision_events_total": "collision_events"}  # fmt: skip
    parts = []
    for name in ALGORITHMS:
        for panel, sweep in sweeps(name, s).items():
            rows = sweep_table(out, f"fig2_{name}_{panel}", sweep, quick, workers, scheduler)
            rows = rows.rename(columns=keep)
            rows = rows[[c for c in keep.values() if c in rows]]
            parts.append(rows.assign(algorithm=name, panel=panel))
    data = pd.concat(parts, ignore_index=True)
    defaults = {"delay_s": s["sinr_delay"], "outer_noise": 1.0, "N": 100, "sinr_threshold": "disk"}
    return data.fillna({k: v for k, v in defaults.items() if k in data})


def _curve(ax, part: pd.DataFrame, x: str, duration: float, label: str, style, color) -> None:
    """Mean arrival time over replicates against ``x``; runs that never arrive count as the
    run's duration and are marked with a cross."""
    times = part.assign(arrival_s=part.arrival_s.fillna(duration))
    mean = times.groupby(x)["arrival_s"].mean()
    ax.plot(mean.index, mean.values, linestyle=style[0], marker=style[1], color=color,
            label=label)  # fmt: skip
    missed = part[part.arrival_s.isna()][x].unique()
    ax.plot(missed, np.full(len(missed), duration), "x", color=color, markersize=10, mew=2)


@styled
def plot(data: pd.DataFrame, duration: float):
    fig, axes = figure(12.0, 9.0, 2, 2)
    colors = {v: f"C{k}" for k, v in enumerate(sorted(set(data.outer_noise) | set(data.N)))}
    panels = [("noise", "outer_noise", "σ_out = {:g} m²/s³"), ("size", "N", "N = {:g}")]
    for ax, (panel, key, fmt) in zip(axes[0], panels, strict=True):
        for (name, value), part in data[data.panel == panel].groupby(["algorithm", key]):
            _curve(ax, part, "delay_s", duration, f"{name}, {fmt.format(value)}",
                   STYLE[name], colors[value])  # fmt: skip
        ax.set_xlabel("time delay t_del (s)")
        ax.set_title("N = 100" if panel == "noise" else "σ_out = 1 m²/s³, constant density")
    sinr = data[data.panel == "sinr"]
    thresholds = sorted(sinr.sinr_threshold.unique())
    for (name, thr), part in sinr.groupby(["algorithm", "sinr_threshold"]):
        color = f"C{thresholds.index(thr) + 6}"
        _curve(axes[1][0], part, "N", duration, f"{name}, θ = {thr}", STYLE[name], color)
        share = part.groupby("N")["link_success"].mean()
        line, marker = STYLE[name]
        axes[1][1].semilogy(share.index, share.values, linestyle=line, marker=marker,
                            color=color, label=f"{name}, θ = {thr}")  # fmt: skip
    delay = sinr.delay_s.iloc[0]
    disk = data[(data.panel == "size") & (data.delay_s == delay)]
    for name, part in disk.groupby("algorithm"):
        _curve(axes[1][0], part, "N", duration, f"{name}, disk links", STYLE[name], "k")
    axes[1][0].set_title(f"SINR links, t_del = {delay:g} s, σ_out = 1 m²/s³")
    axes[1][1].set_title("SINR links: share of in-range links that work")
    axes[1][1].set_ylabel("link success (in range)")
    for ax in axes[1]:
        ax.set_xlabel("swarm size N")
        ax.set_xscale("log")
        ax.set_xticks(sorted(sinr.N.unique()), [f"{n:g}" for n in sorted(sinr.N.unique())])
        ax.minorticks_off()
    for ax in (*axes[0], axes[1][0]):
        ax.set_ylabel("time to reach the target (s)")
    for ax in axes.flat:
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=2)
    fig.suptitle(f"Time to reach a target 500 m away (v0 = 2 m/s, 1 kg); × = not reached in "
                 f"{duration:g} s")  # fmt: skip
    fig.tight_layout()
    return fig


def _means(data: pd.DataFrame, panel: str, x: str, duration: float,
           **where) -> dict[str, pd.Series]:  # fmt: skip
    """Per algorithm: mean arrival time (s; never arrived counts as ``duration``) against x."""
    part = data[data.panel == panel]
    for key, value in where.items():
        part = part[part[key] == value]
    part = part.assign(arrival_s=part.arrival_s.fillna(duration))
    return {name: rows.groupby(x)["arrival_s"].mean() for name, rows in part.groupby("algorithm")}


def _verdict(curves: dict[str, pd.Series], claim: str, holds) -> str:
    yes = [name for name, c in sorted(curves.items()) if holds(c)]
    no = [name for name in sorted(curves) if name not in yes]
    if not no:
        return f"{claim}: reproduced for both algorithms"
    if not yes:
        return f"{claim}: not reproduced"
    return f"{claim}: reproduced for {', '.join(yes)}, not for {', '.join(no)}"


def finding(data: pd.DataFrame, s: dict) -> str:
    dur, d0, d1 = s["duration"], s["delays"][0], s["delays"][-1]
    slack = 2.0  # s: the record interval, the resolution of the arrival time
    delay = _means(data, "noise", "delay_s", dur, outer_noise=0.0)
    noisy = {d: _means(data, "noise", "outer_noise", dur, delay_s=d) for d in (d0, d1)}
    low = min(s["thresholds"], key=lambda t: float(t.split()[0]))
    sinr = _means(data, "sinr", "N", dur, sinr_threshold=low)
    disk = _means(data, "size", "N", dur, delay_s=s["sinr_delay"])
    missed = int(data.arrival_s.isna().sum())

    def change(curves: dict[str, pd.Series]) -> str:
        return ", ".join(f"{k} {c.iloc[-1] - c.iloc[0]:+.0f} s" for k, c in sorted(curves.items()))

    def peak(curves: dict[str, pd.Series]) -> str:
        return ", ".join(f"{k} {c.max() - c.iloc[0]:+.0f} s at {c.idxmax():g} s"
                         for k, c in sorted(curves.items()))  # fmt: skip

    more = [k for k in sorted(sinr) if (disk[k].iloc[-1] - disk[k].iloc[0])
            >= (sinr[k].iloc[-1] - sinr[k].iloc[0])]  # fmt: skip

    def rises(c: pd.Series) -> bool:
        return bool(c.iloc[-1] > c.iloc[0] + slack)

    def steady(c: pd.Series) -> bool:
        return rises(c) and bool((c.diff().dropna() >= -slack).all())

    claims = [
        _verdict(delay, "the time rises steadily with the delay", steady),
        _verdict(noisy[d1], "noise adds to it under delay", rises),
        _verdict(sinr, f"the time rises steadily with N at θ = {low}", steady),
    ]
    noise_change = {d: change(c) for d, c in noisy.items()}
    interference = (f", so for {' and '.join(more)} the growth with N is not an interference "
                    "effect" if more else "")  # fmt: skip
    return (
        f"From t_del = {d0:g} to {d1:g} s (no outer noise) the arrival time changes by "
        f"{change(delay)} (largest rise over t_del = {d0:g}: {peak(delay)}); raising σ_out "
        f"from {s['noises'][0]:g} to {s['noises'][-1]:g} changes it by {noise_change[d0]} at "
        f"t_del = {d0:g} s and by {noise_change[d1]} at {d1:g} s; with SINR links at "
        f"θ = {low} (t_del = {s['sinr_delay']:g} s), N = {s['counts'][0]} to "
        f"{s['counts'][-1]} changes it by {change(sinr)}, and with disk links (no "
        f"interference) by {change(disk)}{interference}. {missed} of {len(data)} runs never "
        "reached the target. Against the paper's claims: " + "; ".join(claims) + "."
    )


@experiment("fig2", "Time to reach the target against delay, noise and swarm size (Fig. 2)")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    s = QUICK if quick else FULL
    result = Result("fig2")
    data = collect(out, quick, workers, scheduler)
    save_table(result, out, "runs", data)
    save_figure(result, out, plot(data, s["duration"]))
    result.finding = finding(data, s)
    return result
