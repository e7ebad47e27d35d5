"""Figures of a Monte Carlo study: histograms of the per-run metrics, scatter plots.

Each function takes the :class:`~tetherdeploy.montecarlo.MonteCarloResult`, draws every
loop of the study on the same axes (the same samples, so the loops compare run for
run), and returns the figure; :func:`save_figures` writes the standard set as PNG.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tetherdeploy.flight import ERROR_KEYS, FLIGHT_SUMMARY_UNITS

__all__ = ["HISTOGRAMS", "SCATTERS", "histograms", "save_figures", "scatter"]

#: Metrics of the histogram figure: (key, label, scale, unit shown).
HISTOGRAMS = (
    ("final_length_error", "final length error", 1e3, "mm"),
    ("final_length_amplitude", "residual axial oscillation", 1e3, "mm"),
    ("pitch_error_at_end", "final alignment error", 1.0, "rad"),
    ("spin_rate_mean", "final spin rate", 1.0, "rad/s"),
    ("min_tension", "minimum tension", 1.0, "N"),
    ("max_tension", "maximum tension", 1.0, "N"),
    ("slack_events", "slack events", 1.0, ""),
    ("min_clearance", "closest approach", 1.0, "m"),
    ("reel_tracking_error", "reel tracking error", 1e3, "mm"),
)

#: Scatter plots: (sampled error, metric).
SCATTERS = (
    ("spin_rate", "pitch_error_at_end"),
    ("stiffness", "final_length_amplitude"),
    ("reel_lag", "final_length_error"),
    ("roll_rate", "max_roll"),
)


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        try:
            matplotlib.use("Agg")
        except Exception:  # noqa: BLE001 - a backend already in use is fine
            pass
    import matplotlib.pyplot as plt

    return plt


def histograms(result, keys=HISTOGRAMS):
    """Return a figure with one histogram per metric, the loops overlaid."""
    plt = _pyplot()
    n = len(keys)
    cols = 3
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.0 * cols, 2.8 * rows), squeeze=False)
    for ax, (key, label, scale, unit) in zip(axes.flat, keys, strict=False):
        data = {m: result.loop(m)[key][result.ok(m)] * scale for m in result.modes}
        finite = np.concatenate([d[np.isfinite(d)] for d in data.values()])
        if finite.size and np.ptp(finite) > 0:
            bins = np.linspace(finite.min(), finite.max(), 31)
        else:
            bins = 10
        for mode, d in data.items():
            ax.hist(d[np.isfinite(d)], bins=bins, histtype="step", label=f"{mode} loop")
        ax.set_xlabel(f"{label} [{unit}]" if unit else label)
        ax.set_ylabel("runs")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize="small")
    fig.suptitle(f"Monte Carlo, {result.runs} runs (seed {result.seed})")
    fig.tight_layout()
    return fig


def scatter(result, error: str, metric: str, ax=None):
    """Return a scatter plot of ``metric`` against the sampled ``error``, one colour a loop."""
    plt = _pyplot()
    fig = ax.figure if ax is not None else plt.subplots(figsize=(5.0, 3.6))[0]
    ax = ax if ax is not None else fig.axes[0]
    x = result.errors[error]
    for mode in result.modes:
        ok = result.ok(mode)
        ax.plot(x[ok], result.loop(mode)[metric][ok], ".", ms=3, label=f"{mode} loop")
    ax.set_xlabel(f"{error} error [{ERROR_KEYS[error]}]")
    ax.set_ylabel(f"{metric} [{FLIGHT_SUMMARY_UNITS[metric]}]")
    ax.legend(fontsize="small")
    return fig


def save_figures(result, directory: str | Path) -> list[Path]:
    """Write the histogram figure and the :data:`SCATTERS` as PNG; return the paths."""
    plt = _pyplot()
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    fig = histograms(result)
    path = directory / "montecarlo_histograms.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path)
    fig, axes = plt.subplots(2, 2, figsize=(10.0, 7.0))
    for ax, (error, metric) in zip(axes.flat, SCATTERS, strict=True):
        scatter(result, error, metric, ax=ax)
    fig.tight_layout()
    path = directory / "montecarlo_scatter.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path)
    return written
