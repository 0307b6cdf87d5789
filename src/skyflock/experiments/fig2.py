"""``fig2``: time to reach the target against the time delay (the paper's Fig. 2), for several
outer-noise levels and swarm sizes; and against the swarm size with SINR links, with and
without shared radio slots.

Two tracking algorithms fly the same conditions, those of the ``paper`` preset (1 kg
quadcopters, t_s = 0.2 s, GPS error, 100 m range, the same start and a static target 500 m
away), collisions counted rather than fatal so that every run keeps its N drones:

- ``viragh_ctt``, the proposed scheme (Virágh et al. 2014 collective target tracking, the
  paper's algorithm 2): the ``paper`` preset as it is, alpha = beta = 0.5, beta v0 = 2 m/s;
- ``olfati_saber``, the second, theory-backed tracking algorithm (Olfati-Saber 2006): its
  alpha-lattice at the spacing of the proposed scheme (d = 25 m, r = 1.2 d), the bounded
  gamma-term with c1 = 1, c2 = 0.5 (it cruises at c1 / c2 = 2 m/s = v0), alpha = beta = 0.5.

"Time to reach the target" is the first record at which the flock's centroid (Eq. 6) is within
R + d = 34 m of the target (``metrics.mission.centroid_arrival``). A run that never gets there
is censored at its duration: arrival is reported as the share of runs that arrived and the
Kaplan-Meier median, never as an average with the cap (``analysis.stats``). Every run gets a
status (``metrics.quality``): only runs that kept a flock (``ok``, ``collisions``) enter the
curves and the effects; the others are drawn as grey crosses and counted in the finding.

Swarm sizes keep the initial density of N = 100 (the start square grows as sqrt(N)), so a
larger swarm has more interferers, not closer ones. The SINR links use log-distance path loss
and Rayleigh fading under TDMA (``comms.mac``) in two settings: 400 slots, a slot per drone up
to N = 400, so nobody shares a slot and there is no interference (the SINR is the SNR); and 50
slots, so from N = 100 on 2-4 drones share each slot and interfere, at thresholds 0 and 10 dB,
for N up to 200 (the quick form: 25 slots, shared at N = 100). Sharing slots breaks the flock:
drones that share a slot never hear each other, and they collide when they meet (a pilot at N =
75 with 50-70 TDMA slots, 2 seeds each: 6 of 10 runs had 43-80 collision events, and they
arrived at 328-340 s against 336-338 s with a slot per drone). So a third setting (panel
``csma``) looks for interference that only slows the flock: carrier sense (CSMA) at N = 100
with 25, 50 and 200 slots per frame (200: almost no contention), at 0 dB (chosen from a 2-seed pilot
in which 50 slots arrived at 374-376 s against 356-364 s with 200), on 10 seeds from a root seed
other than the pilot's. The paper's claims are about the proposed scheme, so only it
flies every panel; ``olfati_saber`` flies the delay x noise panel (6 seeds; the quick form also
the size panel), for comparison under the same conditions. (The full design with both
algorithms on every panel, 450 runs of up to 400 drones with SINR links,
did not fit the shared 2-core machine of 2026-12-20.)

Each effect is a difference of arrival times between two points of a curve (the first and the
last point that has at least ``MIN_FLOCK_RUNS`` flock runs: the range shown), with a 95 %
interval over the seeds; the noise x delay interaction is a difference of differences.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.analysis.stats import Estimate, censored_contrast, km_median, verdict
from skyflock.experiments.framework import (
    Result,
    experiment,
    figure,
    read_tables,
    reporter,
    save_figure,
    sweep_table,
    write_table,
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
EXTENT = 200.0  # m, the paper preset's start square of 100 drones
SINR = ("comms.link=sinr", "comms.path_loss=log_distance", 'comms.mac="tdma"')
MIN_FLOCK_RUNS = 2  # a point of a curve is shown (enters an effect) with this many flock runs
CSMA_SEEDS = 10  # seeds per slot count of the csma panel
CSMA_ROOT = 12  # its root seed, not the pilot's 2: the runs that chose the condition are left out
FULL = {"delays": (0.0, 0.25, 0.5, 1.0, 1.5, 2.0), "noises": (0.0, 0.5, 1.0),
        "counts": (25, 50, 100, 200, 400), "thresholds": ("0 dB", "10 dB"),
        # the panels each algorithm flies, with the seeds per point
        "replicates": {"viragh_ctt": {"noise": 5, "size": 3, "sinr": 3, "shared": 3,
                                      "csma": CSMA_SEEDS},
                       "olfati_saber": {"noise": 6}},
        "slots": {"sinr": 400, "shared": 50},  # TDMA slots: one per drone up to N = 400; shared
        "shared_counts": (25, 50, 100, 200), "duration": 600.0, "sinr_delay": 1.0,
        "csma": (100, (25, 50, 200))}  # fmt: skip
QUICK = {"delays": (0.0, 2.0), "noises": (0.0, 1.0), "counts": (25, 100),
         "thresholds": ("0 dB", "10 dB"),
         "replicates": {"viragh_ctt": {"noise": 2, "size": 1, "sinr": 1, "shared": 1,
                                       "csma": 2},
                        "olfati_saber": {"noise": 2, "size": 1}},
         "slots": {"sinr": 400, "shared": 25}, "shared_counts": (25, 100), "duration": 500.0,
         "sinr_delay": 1.0, "csma": (25, (8, 50))}  # fmt: skip
STYLE = {"viragh_ctt": ("-", "o"), "olfati_saber": ("--", "s")}
CSMA_COLORS = ("C4", "C5", "C9")  # the csma panel's slot counts, fewest first


def sizes(counts) -> tuple[Axis, Axis]:
    """Zipped axes: swarm.count and the start extent that keeps the density of N = 100."""
    extents = tuple(EXTENT * math.sqrt(n / 100) for n in counts)
    return Axis("swarm.count", "list", tuple(counts)), Axis("swarm.extent", "list", extents)


def sweeps(name: str, s: dict) -> dict[str, Sweep]:
    """The sweeps of one algorithm, those of its panels in ``s["replicates"]``: delay x noise
    (N = 100), delay x size (noise 1), size under TDMA with a slot per drone (0 dB), size x
    threshold under TDMA with shared slots, and CSMA slots per frame at one size (0 dB,
    ``s["csma"]``: N and the slot counts)."""
    fixed = (*TARGET, *ALGORITHMS[name], f"run.duration={s['duration']}")
    delay = Axis("comms.delay", "grid", s["delays"])
    reps = s["replicates"][name]
    radio = (*fixed, *SINR, "noise.outer=1.0", f"comms.delay={s['sinr_delay']}")
    low = min(s["thresholds"], key=lambda t: float(t.split()[0]))
    every = {
        "noise": lambda: Sweep("paper", fixed, (delay, Axis("noise.outer", "grid", s["noises"])),
                               reps["noise"], 2),
        "size": lambda: Sweep("paper", (*fixed, "noise.outer=1.0"), (delay, *sizes(s["counts"])),
                              reps["size"], 2),
        "sinr": lambda: Sweep("paper", (*radio, f"comms.slots={s['slots']['sinr']}",
                                        f"comms.sinr_threshold='{low}'"), sizes(s["counts"]),
                              reps["sinr"], 2),
        "shared": lambda: Sweep("paper", (*radio, f"comms.slots={s['slots']['shared']}"),
                                (Axis("comms.sinr_threshold", "grid", s["thresholds"]),
                                 *sizes(s["shared_counts"])), reps["shared"], 2),
        "csma": lambda: Sweep("paper", (*radio, f"comms.sinr_threshold='{low}'",
                                        'comms.mac="csma"'),
                              (*sizes((s["csma"][0],)), Axis("comms.slots", "grid", s["csma"][1])),
                              reps["csma"], CSMA_ROOT),
    }  # fmt: skip
    return {panel: make() for panel, make in every.items() if panel in reps}


KEEP = {"comms.delay": "delay_s", "noise.outer": "outer_noise", "swarm.count": "N",
        "comms.sinr_threshold": "sinr_threshold", "replicate": "replicate",
        "centroid_arrival_s": "arrival_s", "link_success": "link_success",
        "link_age_mean_s": "link_age_s", "collision_events_total": "collision_events",
        "n_clusters": "n_clusters", "min_distance_run": "min_distance_m",
        "comms.slots": "slots"}  # fmt: skip


def collect(out: Path, quick: bool, workers, scheduler) -> pd.DataFrame:
    """One row per run: algorithm, panel, MAC and slots, delay, noise, N, threshold, duration,
    arrival time (NaN if never) and whether it arrived, link success and data age, collision
    events, clusters, closest approach and the run's status."""
    s = QUICK if quick else FULL
    parts = []
    for name in ALGORITHMS:
        for panel, sweep in sweeps(name, s).items():
            rows = sweep_table(out, f"fig2_{name}_{panel}", sweep, quick, workers, scheduler)
            rows = rows.rename(columns=KEEP)
            rows = rows[[c for c in KEEP.values() if c in rows]]
            radio = panel in RADIO
            if "slots" not in rows:  # the csma panel's slots are an axis
                rows = rows.assign(slots=s["slots"][panel] if radio else np.nan)
            mac = "csma" if panel == "csma" else "tdma" if radio else "disk"
            parts.append(rows.assign(algorithm=name, panel=panel, mac=mac))
    data = pd.concat(parts, ignore_index=True)
    low = min(s["thresholds"], key=lambda t: float(t.split()[0]))
    data.loc[data.panel.isin(["sinr", "csma"]), "sinr_threshold"] = low
    defaults = {"delay_s": s["sinr_delay"], "outer_noise": 1.0, "N": 100}
    data = data.fillna({k: v for k, v in defaults.items() if k in data})
    data["sinr_threshold"] = data["sinr_threshold"].fillna("disk")
    data["duration_s"] = s["duration"]
    data["arrived"] = data.arrival_s.notna()
    columns = ["algorithm", "panel", "mac", "slots", "delay_s", "outer_noise", "N",
               "sinr_threshold", "replicate", "duration_s", "arrival_s", "arrived",
               "link_success", "link_age_s", "collision_events", "n_clusters",
               "min_distance_m"]  # fmt: skip
    return add_status(data[columns], data["N"].astype(int))


RADIO = ("sinr", "shared", "csma")  # the panels with SINR links


def condition(row) -> str:
    """The radio condition of a SINR run, as a label."""
    if row.panel == "csma":
        return f"CSMA at N = {int(row.N)}, {int(row.slots)} slots, θ = {row.sinr_threshold}"
    shared = "shared from N > slots" if row.panel == "shared" else "a slot per drone"
    return f"TDMA, {int(row.slots)} slots ({shared}), θ = {row.sinr_threshold}"


# ---------------------------------------------------------------- arrival statistics


def arrival(part: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(times, arrived) of the runs of ``part``: a run that never arrived is censored at its
    duration."""
    return (part.arrival_s.fillna(part.duration_s).to_numpy(float),
            part.arrived.to_numpy(bool))  # fmt: skip


def point(part: pd.DataFrame) -> dict:
    """One point of a curve: flock runs, how many arrived, and the Kaplan-Meier median
    arrival (NaN if more than half never arrived)."""
    flock = part[is_flock(part.status)]
    times, arrived = arrival(flock)
    return {"flock": len(flock), "arrived": int(arrived.sum()), "runs": len(part),
            "median_s": km_median(times, arrived) if len(flock) else math.nan}  # fmt: skip


def curve(part: pd.DataFrame, x: str) -> pd.DataFrame:
    """``point`` for every value of ``x`` (sorted)."""
    rows = [{x: value, **point(group)} for value, group in part.groupby(x)]
    return pd.DataFrame(rows).set_index(x) if rows else pd.DataFrame()


def shown(part: pd.DataFrame, x: str) -> list:
    """The values of ``x`` from the first on, up to the last before the first value without
    ``MIN_FLOCK_RUNS`` flock runs: the range a curve shows and its effects are computed over."""
    values = []
    for value, group in part.groupby(x):
        if is_flock(group.status).sum() < MIN_FLOCK_RUNS:
            break
        values.append(value)
    return values


def effect(cells: list[pd.DataFrame], weights: list[float]) -> Estimate:
    """The contrast sum w_k T_k of the arrival times of the flock runs of ``cells``."""
    return censored_contrast([arrival(c[is_flock(c.status)]) for c in cells], weights)


def rise(part: pd.DataFrame, x: str) -> tuple[Estimate, tuple, list[str]]:
    """The change of the arrival time from the first to the last shown value of ``x``, that
    range, and the steps between shown neighbours whose interval lies below 0 (falls)."""
    values = shown(part, x)
    if len(values) < 2:
        return Estimate(math.nan, math.nan, math.nan, 0, "none"), tuple(values), []
    at = {v: part[part[x] == v] for v in values}
    falls = []
    for a, b in itertools.pairwise(values):
        step = effect([at[a], at[b]], [-1.0, 1.0])
        if step.hi < 0:
            falls.append(f"{a:g} to {b:g} ({step.text()} s)")
    return effect([at[values[0]], at[values[-1]]], [-1.0, 1.0]), (values[0], values[-1]), falls


# ---------------------------------------------------------------- figure


def _draw(ax, part: pd.DataFrame, x: str, duration: float, label: str, style, color) -> None:
    """Kaplan-Meier median arrival of the flock runs against ``x``; a point where more than
    half never arrived as an open marker at the duration; runs without a flock as grey
    crosses (at their arrival time, or at the duration)."""
    c = curve(part, x)
    c = c[c.flock > 0] if len(c) else c
    if len(c):  # a curve without any flock run is not drawn, nor named in the legend
        ax.plot(c.index, c.median_s, linestyle=style[0], marker=style[1], color=color,
                label=label)  # fmt: skip
        over = c[c.median_s.isna()]
        ax.plot(over.index, np.full(len(over), duration), style[1], color=color, mfc="none",
                ms=9, linestyle="none")  # fmt: skip
    broken = part[~is_flock(part.status)]
    ax.plot(broken[x], broken.arrival_s.fillna(duration), "X", color="0.55", markersize=7,
            linestyle="none")  # fmt: skip


def _legend(ax, data: pd.DataFrame) -> None:
    """Only the entries that are drawn, below the axes (never over the data)."""
    from matplotlib.lines import Line2D

    handles, labels = ax.get_legend_handles_labels()
    if (~is_flock(data.status)).any():
        handles.append(Line2D([], [], color="0.55", marker="X", linestyle="none"))
        labels.append("run without a flock (not in the curves)")
    lines = [ln for ln in ax.lines if ln.get_mfc() == "none" and len(ln.get_xdata())]
    if lines:
        handles.append(Line2D([], [], color="k", marker="o", mfc="none", linestyle="none"))
        labels.append("more than half never arrived (median beyond the run)")
    ax.legend(handles, labels, fontsize=6.5, ncol=2, loc="upper center",
              bbox_to_anchor=(0.5, -0.16), frameon=False)  # fmt: skip


@styled
def plot(data: pd.DataFrame):
    duration = float(data.duration_s.iloc[0])
    fig, axes = figure(13.0, 12.5, 2, 2)
    values = sorted(set(data.outer_noise) | set(data.N))
    colors = {v: f"C{k}" for k, v in enumerate(values)}
    panels = [("noise", "outer_noise", "σ_out = {:g} m²/s³"), ("size", "N", "N = {:g}")]
    for ax, (panel, key, fmt) in zip(axes[0], panels, strict=True):
        part = data[data.panel == panel]
        for (name, value), group in part.groupby(["algorithm", key]):
            _draw(ax, group, "delay_s", duration, f"{name}, {fmt.format(value)}", STYLE[name],
                  colors[value])  # fmt: skip
        ax.set_xlabel("time delay t_del (s)")
        ax.set_title("N = 100" if panel == "noise" else "σ_out = 1 m²/s³, constant density")
        _legend(ax, part)
    radio = data[data.panel.isin(RADIO)]
    radio = radio.assign(condition=[condition(r) for r in radio.itertuples()])
    tdma = sorted(radio[radio.panel != "csma"].condition.unique())
    csma = radio[radio.panel == "csma"].sort_values("slots").condition.unique().tolist()
    for (name, kind), part in radio.groupby(["algorithm", "condition"]):
        label, style = f"{name}, {kind}", STYLE[name]
        if kind in csma:  # single points at one N: diamonds, spread a little along x
            j = csma.index(kind)
            color, style = CSMA_COLORS[j % len(CSMA_COLORS)], (":", "D")
            part = part.assign(N=part.N * (1 + 0.07 * (j - (len(csma) - 1) / 2)))
            label += " (spread in x)"
        else:
            color = f"C{tdma.index(kind) + 6}"
        _draw(axes[1][0], part, "N", duration, label, style, color)
        share = part.groupby("N")["link_success"].mean()
        axes[1][1].semilogy(share.index, share.values, linestyle=style[0], marker=style[1],
                            color=color, label=label)  # fmt: skip
    delay = float(radio.delay_s.iloc[0]) if len(radio) else 1.0
    sized = data[data.panel == "size"]
    near = min(sized.delay_s.unique(), key=lambda d: abs(d - delay))
    disk = sized[sized.delay_s == near]
    for name, part in disk.groupby("algorithm"):
        _draw(axes[1][0], part, "N", duration, f"{name}, disk links (t_del = {near:g} s)",
              STYLE[name], "k")  # fmt: skip
    axes[1][0].set_title(f"SINR links, t_del = {delay:g} s, σ_out = 1 m²/s³")
    _legend(axes[1][0], pd.concat([radio, disk]))
    axes[1][1].set_title("SINR links: share of in-range links that deliver")
    axes[1][1].set_ylabel("link success (in range)")
    axes[1][1].legend(fontsize=6.5, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.16),
                      frameon=False)  # fmt: skip
    for ax in axes[1]:
        ax.set_xlabel("swarm size N")
        ax.set_xscale("log")
        ticks = sorted(data.N.unique())
        ax.set_xticks(ticks, [f"{n:g}" for n in ticks])
        ax.minorticks_off()
    for ax in (*axes[0], axes[1][0]):
        ax.set_ylabel("time to reach the target, KM median (s)")
        ax.axhline(duration, color="0.8", lw=1, zorder=0)
    for ax in axes.flat:
        ax.grid(alpha=0.3, which="both")
    fig.suptitle(f"Time to reach a target 500 m away (viragh_ctt proposed, olfati_saber 2nd "
                 f"tracking; v0 = 2 m/s, 1 kg); runs last {duration:g} s (grey line)")  # fmt: skip
    fig.tight_layout()
    return fig


@experiment("fig2", "Time to reach the target against delay, noise and swarm size (Fig. 2)")
def run(out: Path, quick: bool = False, workers=None, scheduler=None) -> Result:
    path = write_table(out, "fig2", "runs", collect(out, quick, workers, scheduler))
    save_figure(Result("fig2"), out, plot(pd.read_csv(path)))
    return report(out, quick)


# ---------------------------------------------------------------- finding


def _where(part: pd.DataFrame, **values) -> pd.DataFrame:
    for key, value in values.items():
        part = part[part[key] == value]
    return part


def _claim(text: str, est: Estimate, sign: float | None = 1.0) -> str:
    """'text +113 (95 % CI +90 to +136) s: reproduced' against a claimed sign, or with
    ``sign`` None a plain reading (slower / faster / no difference shown)."""
    if sign is None:
        plain = {"reproduced": "slower", "refuted": "faster", "not shown": "no difference shown"}
        word = plain.get(verdict(est, 1.0), verdict(est, 1.0))
    else:
        word = verdict(est, sign)
    return f"{text} {est.text()} s: {word}"


def _delay_claims(data: pd.DataFrame, name: str) -> list[str]:
    """Delay (no noise), noise at the two ends of the delay range, their interaction."""
    part = _where(data, panel="noise", algorithm=name)
    quiet = part[part.outer_noise == part.outer_noise.min()]
    est, span, falls = rise(quiet, "delay_s")
    if len(span) < 2:
        return [f"delay: not testable (flock runs at {len(span)} delays without noise)"]
    claims = [
        _claim(f"delay (no outer noise) from {span[0]:g} to {span[1]:g} s:", est)
        + (f", though it falls from {'; '.join(falls)}" if falls else "")
    ]
    loud = part[part.outer_noise == part.outer_noise.max()]
    both = [d for d in shown(quiet, "delay_s") if d in shown(loud, "delay_s")]
    s0, s1 = part.outer_noise.min(), part.outer_noise.max()
    if len(both) < 2:
        claims.append(f"noise x delay: not testable (both noise levels keep a flock at "
                      f"{len(both)} delays)")  # fmt: skip
        return claims
    d0, d1 = both[0], both[-1]
    cell = {(d, s): _where(part, delay_s=d, outer_noise=s) for d in (d0, d1) for s in (s0, s1)}
    for d in (d0, d1):
        claims.append(_claim(f"noise σ_out {s0:g} → {s1:g} m²/s³ at t_del = {d:g} s:",
                             effect([cell[d, s0], cell[d, s1]], [-1.0, 1.0])))  # fmt: skip
    inter = effect([cell[d0, s0], cell[d0, s1], cell[d1, s0], cell[d1, s1]], [1, -1, -1, 1])
    claims.append(_claim(f"noise x delay interaction (the noise effect at {d1:g} s minus at "
                         f"{d0:g} s; the paper: noise increases the delay's effect, > 0):",
                         inter))  # fmt: skip
    return claims


def _size_claims(data: pd.DataFrame, name: str) -> list[str]:
    """N with disk links at the smallest and largest delay where both ends keep a flock, and
    the N x delay interaction."""
    part = _where(data, panel="size", algorithm=name)
    if not len(part):  # not flown
        return []
    claims = []
    delays = sorted(part.delay_s.unique())
    spans = {d: rise(part[part.delay_s == d], "N") for d in delays}
    good = [d for d in delays if len(spans[d][1]) == 2]
    if not good:
        return ["N (disk links): not testable (no delay keeps a flock at two sizes)"]
    for d in (good[0], good[-1]) if len(good) > 1 else (good[0],):
        est, span, _ = spans[d]
        claims.append(_claim(f"N = {span[0]:g} → {span[1]:g} with disk links at t_del = "
                             f"{d:g} s:", est))  # fmt: skip
    if len(good) > 1:
        d0, d1 = good[0], good[-1]
        n0 = max(spans[d0][1][0], spans[d1][1][0])
        n1 = min(spans[d0][1][1], spans[d1][1][1])
        if n1 > n0:
            cells = [_where(part, delay_s=d, N=n) for d in (d0, d1) for n in (n0, n1)]
            inter = effect(cells, [1, -1, -1, 1])
            claims.append(_claim(f"N x delay interaction (the N = {n0:g} → {n1:g} effect at "
                                 f"{d1:g} s minus at {d0:g} s; the paper: larger with delay):",
                                 inter))  # fmt: skip
    return claims


def _radio_claims(data: pd.DataFrame, name: str) -> list[str]:
    """N under each radio condition with the link success of each, and the interference and
    the threshold where slots are shared (``_interference_claims``)."""
    radio = _where(data[data.panel.isin(RADIO)], algorithm=name)
    radio = radio.assign(condition=[condition(r) for r in radio.itertuples()])
    claims = []
    curves = radio[radio.panel != "csma"]
    for kind, part in curves.groupby("condition", sort=False):
        est, span, _ = rise(part, "N")
        inside = part[part.N.between(*span)] if len(span) == 2 else part  # the effect's rows
        links = (f"links delivered {100 * inside.link_success.min():.1f}-"
                 f"{100 * inside.link_success.max():.1f} %")  # fmt: skip
        if len(span) < 2:
            claims.append(f"N under {kind} ({links}): not testable")
        else:
            claims.append(_claim(f"N = {span[0]:g} → {span[1]:g} under {kind} ({links}):", est))
    free = radio[radio.panel == "sinr"]
    shared = radio[radio.panel == "shared"]
    if len(free) and len(shared):
        claims += _interference_claims(free, shared)
    csma = radio[radio.panel == "csma"]
    if len(csma):
        claims += _csma_claims(csma)
    return claims


def _csma_claims(part: pd.DataFrame) -> list[str]:
    """The csma panel: every column of each slot count (statuses, links delivered, collision
    events, clusters), then the arrival time of each smaller count minus the largest (the
    least contention) among the flock runs, where both keep ``MIN_FLOCK_RUNS``."""
    counts = sorted(part.slots.unique())
    at = {k: part[part.slots == k] for k in counts}

    def columns(rows: pd.DataFrame) -> str:
        return (f"{rows.condition.iloc[0]} ({rows.replicate.nunique()} seeds): "
                f"{tally(rows.status)}, links delivered {100 * rows.link_success.min():.1f}-"
                f"{100 * rows.link_success.max():.1f} %, {int(rows.collision_events.min())}-"
                f"{int(rows.collision_events.max())} collision events, "
                f"{rows.n_clusters.max():.2f} clusters at most")  # fmt: skip

    claims = ["interference without shared slots: " + "; ".join(columns(at[k]) for k in counts)]
    ref = at[counts[-1]]
    for k in counts[:-1]:
        text = f"CSMA {k:g} slots minus {counts[-1]:g} slots:"
        if min(is_flock(at[k].status).sum(), is_flock(ref.status).sum()) < MIN_FLOCK_RUNS:
            claims.append(f"{text} not testable (too few flock runs)")
        else:
            claims.append(_claim(text, effect([ref, at[k]], [-1.0, 1.0]), None))
    return claims


def _interference_claims(free: pd.DataFrame, shared: pd.DataFrame) -> list[str]:
    """Only sizes above the slot count share slots: there, the arrival time of shared slots
    minus a slot per drone (threshold as in ``free``) and of the higher threshold minus the
    lower, at the largest such size both shown; where no shared-slot size keeps a flock, what
    became of the runs and their links instead."""
    slots = int(shared.slots.iloc[0])
    low = free.sinr_threshold.iloc[0]
    crowded = shared[slots < shared.N]
    thresholds = sorted(shared.sinr_threshold.unique(), key=lambda t: float(t.split()[0]))
    claims = []
    same = [n for n in shown(shared[shared.sinr_threshold == low], "N")
            if n in shown(free, "N") and n > slots]  # fmt: skip
    if same:
        n = same[-1]
        est = effect([_where(free, N=n), _where(shared, N=n, sinr_threshold=low)], [-1, 1])
        claims.append(_claim(f"interference at N = {n:g}, θ = {low} (shared slots minus a slot "
                             "per drone):", est, None))  # fmt: skip
    t0, t1 = thresholds[0], thresholds[-1]
    both = [n for n in shown(shared[shared.sinr_threshold == t0], "N")
            if n in shown(shared[shared.sinr_threshold == t1], "N") and n > slots]  # fmt: skip
    if len(thresholds) > 1 and both:
        n = both[-1]
        est = effect([_where(shared, N=n, sinr_threshold=t0),
                      _where(shared, N=n, sinr_threshold=t1)], [-1, 1])  # fmt: skip
        claims.append(_claim(f"threshold {t0} → {t1} with shared slots at N = {n:g}:", est,
                             None))  # fmt: skip
    if not same and len(crowded):
        counts = ", ".join(f"{n:g}" for n in sorted(crowded.N.unique()))
        fates = "; ".join(
            f"θ = {t}: {tally(rows.status)}, links delivered {100 * rows.link_success.min():.1f}-"
            f"{100 * rows.link_success.max():.1f} %"
            for t, rows in crowded.groupby("sinr_threshold", sort=False)
        )
        mates = free[free.N.isin(crowded.N)]
        claims.append(
            f"interference (N = {counts}, more drones than the {slots} slots): not testable as "
            f"an arrival time, because sharing the slots breaks the flock ({fates}; with a slot "
            f"per drone at the same sizes: {tally(mates.status)}, links delivered "
            f"{100 * mates.link_success.min():.1f}-{100 * mates.link_success.max():.1f} %)"
        )
    return claims


def _status_text(data: pd.DataFrame) -> str:
    texts = []
    for name, part in data.groupby("algorithm"):
        panels = "; ".join(f"{panel}: {tally(rows.status)}"
                           for panel, rows in part.groupby("panel", sort=False))  # fmt: skip
        flock = part[is_flock(part.status)]
        events = flock.collision_events
        texts.append(f"{name} ({panels}; the flock runs had {int(events.min())}-"
                     f"{int(events.max())} collision events, {flock.n_clusters.max():.2f} "
                     f"clusters at most, and {int((~flock.arrived).sum())} of them never "
                     f"arrived)" if len(flock) else f"{name} ({panels}; no flock run)")  # fmt: skip
    return "; ".join(texts)


def finding(data: pd.DataFrame) -> str:
    duration = float(data.duration_s.iloc[0])
    reps = data.groupby(["algorithm", "panel"], sort=False).replicate.max() + 1
    seeds = "; ".join(f"{name}: " + ", ".join(f"{panel} {int(n)}" for (_, panel), n in part.items())
                      for name, part in reps.groupby(level=0, sort=False))  # fmt: skip
    text = (
        f"Seeds per point: {seeds}. Runs by status: {_status_text(data)}. Only flock runs "
        f"enter the effects; arrival is censored at {duration:g} s (Kaplan-Meier median where "
        "a run never arrived, the mean otherwise), and each effect (change of the arrival "
        "time, s) is stated over the range of the curve that has at least "
        f"{MIN_FLOCK_RUNS} flock runs per point, with its 95 % interval over the seeds; "
        "reproduced / refuted means the interval lies on the paper's / the other side of 0, "
        "not shown that it includes 0."
    )
    for name in ALGORITHMS:
        claims = _delay_claims(data, name) + _size_claims(data, name) + _radio_claims(data, name)
        text += f" {name}: " + "; ".join(claims) + "."
    return text


@reporter("fig2")
def report(out: Path, quick: bool = False) -> Result:
    result, tables = read_tables(out, "fig2", ("runs",))
    result.finding = finding(tables["runs"])
    return result
