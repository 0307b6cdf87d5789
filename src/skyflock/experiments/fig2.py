"""``fig2``: time to reach the target against the time delay (the paper's Fig. 2), for several
outer-noise levels and swarm sizes; and against the swarm size with SINR links.

Two tracking algorithms fly the same conditions, those of the ``paper`` preset (1 kg
quadcopters, t_s = 0.2 s, GPS error, 100 m range, the same start and a static target 500 m
away), collisions counted rather than fatal so that every run keeps its N drones:

- ``viragh_ctt``, the proposed scheme (Virágh et al. 2014 collective target tracking, the
  paper's algorithm 2): the ``paper`` preset as it is, alpha = beta = 0.5, beta v0 = 2 m/s;
- ``olfati_saber``, the second, theory-backed tracking algorithm (Olfati-Saber 2006): its
  alpha-lattice at the spacing of the proposed scheme (d = 25 m, r = 1.2 d), the bounded
  gamma-term with c1 = 1, c2 = 0.5 (it cruises at c1 / c2 = 2 m/s = v0), alpha = beta = 0.5.

"Time to reach the target" is the first record at which the flock's centroid (Eq. 6) is within
R + d = 34 m of the target (``metrics.mission.centroid_arrival``). Every run gets a status
(``metrics.quality``): only runs that kept a flock (``ok``, ``collisions``) enter the curves and
the verdicts; collapsed, fragmented or deaf runs are drawn as grey crosses and counted in the
finding. Swarm sizes keep the initial density of N = 100 (the start square grows as sqrt(N)),
so a larger swarm has more interferers, not closer ones. The SINR links use log-distance path
loss and Rayleigh fading under the default medium access (``comms.mac``, TDMA), and, for
contrast, slotted ALOHA with a transmit probability of 0.1 (one shared slot per refresh).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    save_figure,
    save_table,
    sweep_table,
)
from skyflock.metrics.quality import add_status, is_flock, tally
from skyflock.sweep import Sweep
from skyflock.sweep.spec import Axis
from skyflock.viz.style import styled

TARGET = ("mission.target=[400.0, 300.0]", "mission.radius=30", "mission.slowdown=4",
          "vehicle.collisions=count", "run.record_interval=2")  # fmt: skip
OLFATI = ('controller={name = "olfati_saber", gamma = "bounded", c1 = 1.0, c2 = 0.5, '
          "alignment_weight = 0.5, tracking_weight = 0.5, d = 25.0, r = 30.0}")  # fmt: skip
ALGORITHMS = {"viragh_ctt": (), "olfati_saber": (OLFATI,)}  # name -> overrides of ``paper``
LABELS = {"viragh_ctt": "viragh_ctt (proposed)", "olfati_saber": "olfati_saber (2nd tracking)"}
EXTENT = 200.0  # m, the paper preset's start square of 100 drones
SINR = ("comms.link=sinr", "comms.path_loss=log_distance")
ALOHA = ("comms.mac=aloha", "comms.tx_probability=0.1", "comms.sinr_threshold='0 dB'")
FULL = {"delays": (0.0, 0.25, 0.5, 1.0, 1.5, 2.0), "noises": (0.0, 0.5, 1.0),
        "counts": (25, 50, 100, 200, 400), "thresholds": ("0 dB", "10 dB"),
        "replicates": 3, "duration": 600.0, "sinr_delay": 1.0}  # fmt: skip
QUICK = {"delays": (0.0, 2.0), "noises": (0.0, 1.0), "counts": (25, 100),
         "thresholds": ("0 dB", "10 dB"), "replicates": 1, "duration": 500.0,
         "sinr_delay": 1.0}  # fmt: skip
STYLE = {"viragh_ctt": ("-", "o"), "olfati_saber": ("--", "s")}


def sizes(counts) -> tuple[Axis, Axis]:
    """Zipped axes: swarm.count and the start extent that keeps the density of N = 100."""
    extents = tuple(EXTENT * math.sqrt(n / 100) for n in counts)
    return Axis("swarm.count", "list", tuple(counts)), Axis("swarm.extent", "list", extents)


def nearest_delay(s: dict) -> float:
    """The delay of the size sweep closest to the SINR runs' (their disk-link comparison)."""
    return min(s["delays"], key=lambda d: abs(d - s["sinr_delay"]))


def sweeps(name: str, s: dict) -> dict[str, Sweep]:
    """The four sweeps of one algorithm: delay x noise, delay x size, size x SINR threshold
    under the default MAC, and size under ALOHA."""
    fixed = (*TARGET, *ALGORITHMS[name], f"run.duration={s['duration']}")
    delay = Axis("comms.delay", "grid", s["delays"])
    reps = s["replicates"]
    radio = (*fixed, *SINR, "noise.outer=1.0", f"comms.delay={s['sinr_delay']}")
    return {
        "noise": Sweep("paper", fixed, (delay, Axis("noise.outer", "grid", s["noises"])), reps, 2),
        "size": Sweep("paper", (*fixed, "noise.outer=1.0"), (delay, *sizes(s["counts"])), reps, 2),
        "sinr": Sweep("paper", radio, (Axis("comms.sinr_threshold", "grid", s["thresholds"]),
                                       *sizes(s["counts"])), reps, 2),
        "aloha": Sweep("paper", (*radio, *ALOHA), sizes(s["counts"]), reps, 2),
    }  # fmt: skip


KEEP = {"comms.delay": "delay_s", "noise.outer": "outer_noise", "swarm.count": "N",
        "comms.sinr_threshold": "sinr_threshold", "replicate": "replicate",
        "centroid_arrival_s": "arrival_s", "link_success": "link_success",
        "link_age_mean_s": "link_age_s", "collision_events_total": "collision_events",
        "n_clusters": "n_clusters", "min_distance_run": "min_distance_m"}  # fmt: skip


def collect(out: Path, quick: bool, workers, scheduler) -> pd.DataFrame:
    """One row per run: algorithm, panel, MAC, delay, noise, N, threshold, arrival time (NaN
    if never), link success and data age, collision events, clusters, closest approach and
    the run's status."""
    s = QUICK if quick else FULL
    parts = []
    for name in ALGORITHMS:
        for panel, sweep in sweeps(name, s).items():
            rows = sweep_table(out, f"fig2_{name}_{panel}", sweep, quick, workers, scheduler)
            rows = rows.rename(columns=KEEP)
            rows = rows[[c for c in KEEP.values() if c in rows]]
            mac = "aloha" if panel == "aloha" else "tdma" if panel == "sinr" else "disk"
            parts.append(rows.assign(algorithm=name, panel=panel, mac=mac))
    data = pd.concat(parts, ignore_index=True)
    defaults = {"delay_s": s["sinr_delay"], "outer_noise": 1.0, "N": 100}
    data = data.fillna({k: v for k, v in defaults.items() if k in data})
    data.loc[data.panel == "aloha", "sinr_threshold"] = "0 dB"
    data["sinr_threshold"] = data["sinr_threshold"].fillna("disk")
    return add_status(data, data["N"].astype(int))


def _curve(ax, part: pd.DataFrame, x: str, duration: float, label: str, style, color) -> None:
    """Mean arrival time over the flock runs against ``x`` (runs that never arrive count as
    the run's duration, marked with a cross); runs without a flock as grey crosses."""
    flock = part[is_flock(part.status)]
    times = flock.assign(arrival_s=flock.arrival_s.fillna(duration))
    mean = times.groupby(x)["arrival_s"].mean()
    ax.plot(mean.index, mean.values, linestyle=style[0], marker=style[1], color=color,
            label=label)  # fmt: skip
    missed = flock[flock.arrival_s.isna()][x].unique()
    ax.plot(missed, np.full(len(missed), duration), "x", color=color, markersize=10, mew=2)
    broken = part[~is_flock(part.status)]
    ax.plot(broken[x], broken.arrival_s.fillna(duration), "X", color="0.55", markersize=7,
            linestyle="none")  # fmt: skip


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
    radio = data[data.panel.isin(["sinr", "aloha"])]
    kinds = sorted(radio.groupby(["mac", "sinr_threshold"]).groups)
    for (name, mac, thr), part in radio.groupby(["algorithm", "mac", "sinr_threshold"]):
        color = f"C{kinds.index((mac, thr)) + 6}"
        label = f"{name}, {mac.upper()}, θ = {thr}"
        _curve(axes[1][0], part, "N", duration, label, STYLE[name], color)
        share = part.groupby("N")["link_success"].mean()
        line, marker = STYLE[name]
        axes[1][1].semilogy(share.index, share.values, linestyle=line, marker=marker,
                            color=color, label=label)  # fmt: skip
    delay = radio.delay_s.iloc[0]
    sizes_panel = data[data.panel == "size"]
    near = min(sizes_panel.delay_s.unique(), key=lambda d: abs(d - delay))
    for name, part in sizes_panel[sizes_panel.delay_s == near].groupby("algorithm"):
        _curve(axes[1][0], part, "N", duration, f"{name}, disk links (t_del = {near:g} s)",
               STYLE[name], "k")  # fmt: skip
    axes[1][0].set_title(f"SINR links, t_del = {delay:g} s, σ_out = 1 m²/s³")
    axes[1][1].set_title("SINR links: share of in-range links that deliver")
    axes[1][1].set_ylabel("link success (in range)")
    for ax in axes[1]:
        ax.set_xlabel("swarm size N")
        ax.set_xscale("log")
        ax.set_xticks(sorted(radio.N.unique()), [f"{n:g}" for n in sorted(radio.N.unique())])
        ax.minorticks_off()
    for ax in (*axes[0], axes[1][0]):
        ax.set_ylabel("time to reach the target (s)")
        ax.plot([], [], "X", color="0.55", label="run without a flock (not in the means)")
    for ax in axes.flat:
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=2)
    fig.suptitle(f"Time to reach a target 500 m away (viragh_ctt proposed, olfati_saber 2nd "
                 f"tracking; v0 = 2 m/s, 1 kg); × = not reached in {duration:g} s")  # fmt: skip
    fig.tight_layout()
    return fig


def _means(data: pd.DataFrame, panel: str, x: str, duration: float,
           **where) -> dict[str, pd.Series]:  # fmt: skip
    """Per algorithm: mean arrival time (s; never arrived counts as ``duration``) over the
    flock runs against x; x values without a flock run are missing from the series."""
    part = data[(data.panel == panel) & is_flock(data.status)]
    for key, value in where.items():
        part = part[part[key] == value]
    part = part.assign(arrival_s=part.arrival_s.fillna(duration))
    return {name: rows.groupby(x)["arrival_s"].mean() for name, rows in part.groupby("algorithm")}


def _verdict(curves: dict[str, pd.Series], full: tuple, claim: str, holds) -> str:
    """'claim: reproduced for A; not for B; not judged for C (no flock at x = ...)'."""
    parts = []
    for name in ALGORITHMS:
        c = curves.get(name, pd.Series(dtype=float))
        lost = [x for x in full if x not in c.index]
        if lost:
            parts.append(f"not judged for {name} (no flock at {', '.join(f'{x:g}' for x in lost)})")
        else:
            parts.append(f"{'reproduced' if holds(c) else 'not reproduced'} for {name}")
    return f"{claim}: " + "; ".join(parts)


def _change(curves: dict[str, pd.Series]) -> str:
    return ", ".join(f"{k} {c.iloc[-1] - c.iloc[0]:+.0f} s" for k, c in sorted(curves.items())
                     if len(c) > 1) or "no flock runs to compare"  # fmt: skip


def _status_text(data: pd.DataFrame) -> str:
    texts = []
    for name, part in data.groupby("algorithm"):
        bad = part[~is_flock(part.status)]
        where = ""
        if len(bad):
            delays = sorted(bad[bad.panel.isin(["noise", "size"])].delay_s.unique())
            radio = bad[bad.panel.isin(["sinr", "aloha"])]
            where = f" (delays {', '.join(f'{d:g}' for d in delays)} s" if delays else " ("
            where += f"{'; ' if delays else ''}{len(radio)} SINR runs" if len(radio) else ""
            where += ")"
        events = part[is_flock(part.status)].collision_events
        texts.append(f"{name}: {tally(part.status)}{where}; the flock runs had "
                     f"{int(events.min()) if len(events) else 0}-"
                     f"{int(events.max()) if len(events) else 0} collision events")  # fmt: skip
    return "; ".join(texts)


def _links_text(data: pd.DataFrame) -> str:
    radio = data[data.panel.isin(["sinr", "aloha"])]
    texts = []
    for (mac, name), part in radio.groupby(["mac", "algorithm"]):
        age = part.link_age_s if "link_age_s" in part else pd.Series(dtype=float)
        age_text = f", data {age.mean():.2f} s old on average" if age.notna().any() else ""
        texts.append(f"{mac.upper()} {name}: {100 * part.link_success.min():.1f}-"
                     f"{100 * part.link_success.max():.1f} % of in-range links delivered"
                     f"{age_text} ({tally(part.status)})")  # fmt: skip
    return "; ".join(texts)


def finding(data: pd.DataFrame, s: dict) -> str:
    dur, d0, d1 = s["duration"], s["delays"][0], s["delays"][-1]
    slack = 2.0  # s: the record interval, the resolution of the arrival time
    delay = _means(data, "noise", "delay_s", dur, outer_noise=0.0)
    noisy = {d: _means(data, "noise", "outer_noise", dur, delay_s=d) for d in (d0, d1)}
    low = min(s["thresholds"], key=lambda t: float(t.split()[0]))
    sinr = _means(data, "sinr", "N", dur, sinr_threshold=low)
    near = nearest_delay(s)
    disk = _means(data, "size", "N", dur, delay_s=near)

    def rises(c: pd.Series) -> bool:
        return bool(c.iloc[-1] > c.iloc[0] + slack)

    def steady(c: pd.Series) -> bool:
        return rises(c) and bool((c.diff().dropna() >= -slack).all())

    claims = [
        _verdict(delay, s["delays"], "the time rises steadily with the delay", steady),
        _verdict(noisy[d1], s["noises"], "noise adds to it under delay", rises),
        _verdict(sinr, s["counts"], f"the time rises steadily with N at θ = {low}", steady),
    ]
    noise_change = {d: _change(c) for d, c in noisy.items()}

    def rise(c: pd.Series) -> float:
        return float(c.iloc[-1] - c.iloc[0]) if len(c) > 1 else float("nan")

    same = [k for k in sorted(sinr) if k in disk and rise(disk[k]) >= 0.5 * rise(sinr[k])]
    interference = (f" (for {' and '.join(same)} at least half of that rise is there without "
                    "interference, so N slows the flock mostly through its size)"
                    if same else "")  # fmt: skip
    return (
        f"Runs by status: {_status_text(data)}. Only flock runs are counted below. From "
        f"t_del = {d0:g} to {d1:g} s (no outer noise) the arrival time changes by "
        f"{_change(delay)}; raising σ_out from {s['noises'][0]:g} to {s['noises'][-1]:g} "
        f"changes it by {noise_change[d0]} at t_del = {d0:g} s and by {noise_change[d1]} at "
        f"{d1:g} s. With SINR links (t_del = {s['sinr_delay']:g} s): {_links_text(data)}; "
        f"under TDMA at θ = {low}, N = {s['counts'][0]} to {s['counts'][-1]} changes the "
        f"arrival time by {_change(sinr)}, with disk links (t_del = {near:g} s) by "
        f"{_change(disk)}{interference}. "
        f"{int(data[is_flock(data.status)].arrival_s.isna().sum())} flock runs never reached "
        "the target. Against the paper's claims: " + "; ".join(claims) + "."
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
