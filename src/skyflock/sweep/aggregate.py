"""Sweep results: means with confidence intervals over replicates, as a table or a plot."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from skyflock.errors import ConfigError
from skyflock.sweep import store

Z95 = 1.959964  # normal quantile of a 95 % two-sided interval


def axis_columns(directory: Path) -> list[str]:
    sweep, _ = store.load(directory)
    return [a.path for a in sweep.axes]


def summarise(directory: Path, metrics: list[str] | None = None) -> pd.DataFrame:
    """Per point of the axes: n, mean and 95 % CI half-width (normal approximation) of each
    metric over its replicates."""
    rows = store.table(directory)
    if rows.empty:
        return rows
    axes = axis_columns(directory)
    numeric = [c for c in rows.columns if c not in ("task_id", "replicate", "seed", "wall_s", *axes)
               and pd.api.types.is_numeric_dtype(rows[c])]  # fmt: skip
    metrics = metrics or numeric
    for m in metrics:
        if m not in rows.columns:
            raise ConfigError("--y", m, f"one of the metrics: {', '.join(numeric)}")
    grouped = rows.groupby(axes, dropna=False) if axes else rows.assign(_all=0).groupby("_all")
    mean = grouped[metrics].mean()
    sem = grouped[metrics].std(ddof=1) / np.sqrt(grouped[metrics].count())
    out = mean.add_suffix("_mean").join((Z95 * sem).add_suffix("_ci95"))
    out.insert(0, "n", grouped.size())
    return out.reset_index()


def plot(directory: Path, x: str, y: str, out: Path | None = None) -> Path:
    """Mean of ``y`` against axis ``x`` with 95 % CI bars, one line per other-axis point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = axis_columns(directory)
    if x not in axes:
        raise ConfigError("--x", x, f"one of the sweep's axes: {', '.join(axes)}")
    table = summarise(directory, [y])
    others = [a for a in axes if a != x]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    groups = table.groupby(others) if others else [((), table)]
    for key, part in groups:
        part = part.sort_values(x)
        label = ", ".join(f"{a} = {v}" for a, v in zip(others, np.atleast_1d(key), strict=True))
        ax.errorbar(part[x], part[f"{y}_mean"], yerr=part[f"{y}_ci95"], marker="o", capsize=3,
                    label=label or None)  # fmt: skip
    ax.set_xlabel(x)
    ax.set_ylabel(f"{y} (mean, 95 % CI)")
    ax.grid(alpha=0.3)
    if others:
        ax.legend(fontsize=9)
    fig.tight_layout()
    out = out or Path(directory) / f"{y}_vs_{x}.png"
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
