"""Figures of a Monte Carlo study: histograms of the per-run metrics, scatter plots.

Each function takes the study's data, a :class:`~tetherdeploy.montecarlo.MonteCarloResult`
or its dataset (``MonteCarloResult.to_xarray()``, or a study file opened with xarray),
draws every loop of the study on the same axes (the same samples, so the loops compare
run for run) and returns the figure; :func:`save_figures` writes the standard set as
PNG. Histograms and scatter plots show a quantity in the same unit, from
:data:`METRICS` and :data:`ERRORS` (they cover every sampled error and every metric the
standard figures draw; any other key is shown by name, with the unit its dataset
records). The histograms draw, as dashed vertical lines with their name, the limit or
tolerance of each metric that has one (``MonteCarloResult.limit_lines()``, recorded in a
study file as the ``limit_values`` and ``limit_labels`` attributes of each metric). The
module imports nothing of the simulation: it reads the study's arrays.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["ERRORS", "HISTOGRAMS", "METRICS", "SCATTERS", "histograms", "save_figures",
           "scatter"]

#: How per-run metrics are shown: key -> (label, scale, unit shown) (value x scale).
METRICS = {
    "final_length_error": ("final length error", 1e3, "mm"),
    "final_length_amplitude": ("residual axial oscillation", 1e3, "mm"),
    "pitch_error_at_end": ("final alignment error", 1.0, "rad"),
    "spin_rate_mean": ("final spin rate", 1.0, "rad/s"),
    "min_tension": ("minimum tension", 1.0, "N"),
    "max_tension": ("maximum tension", 1.0, "N"),
    "slack_events": ("slack events", 1.0, "count"),
    "min_clearance": ("closest approach", 1.0, "m"),
    "reel_tracking_error": ("reel tracking error", 1e3, "mm"),
    "max_roll": ("largest roll angle", 1.0, "rad"),
    "max_length_deviation": ("largest length deviation", 1e3, "mm"),
}

#: How sampled errors are shown: key -> (label, scale, unit shown).
ERRORS = {
    "spin_rate": ("initial spin-rate error", 100.0, "%"),
    "pitch": ("initial pitch error", 1.0, "rad"),
    "roll": ("initial roll error", 1.0, "rad"),
    "roll_rate": ("initial roll-rate error", 1.0, "rad/s"),
    "length_rate": ("initial length-rate error", 1.0, "m/s"),
    "separation_speed": ("separation-speed error", 100.0, "%"),
    "separation_direction": ("separation-direction tilt", 1.0, "rad"),
    "stiffness": ("stiffness (EF) error", 100.0, "%"),
    "mass_mismatch": ("end-mass mismatch", 100.0, "%"),
    "reel_lag": ("reel lag", 1e3, "ms"),
}

#: Metrics of the histogram figure.
HISTOGRAMS = ("final_length_error", "final_length_amplitude", "pitch_error_at_end",
              "spin_rate_mean", "min_tension", "max_tension", "slack_events",
              "min_clearance", "reel_tracking_error")

#: Scatter plots: (sampled error, metric).
SCATTERS = (
    ("spin_rate", "pitch_error_at_end"),
    ("stiffness", "final_length_amplitude"),
    ("reel_lag", "final_length_error"),
    ("roll_rate", "max_roll"),
)


def _shown(table: dict, units: dict, key: str) -> tuple[str, float, str]:
    if key in table:
        return table[key]
    unit = units.get(key, "")
    return key.replace("_", " "), 1.0, "count" if unit == "1" else unit


def _axis_label(label: str, unit: str) -> str:
    return f"{label} [{unit}]" if unit else label


@dataclass(frozen=True)
class _Study:
    """The arrays the figures need, whichever form the study came in."""

    runs: int
    seed: int
    modes: tuple
    errors: dict
    metrics: dict   # mode -> key -> ndarray (runs,)
    ok: dict        # mode -> bool ndarray (runs,)
    units: dict     # key (metric or error) -> unit recorded with the data, where known
    limits: dict    # metric -> [(x in SI units, label)]: the lines its histogram draws


def _study(data) -> _Study:
    if hasattr(data, "loop") and hasattr(data, "modes"):  # MonteCarloResult
        return _Study(runs=int(data.runs), seed=int(data.seed), modes=tuple(data.modes),
                      errors=dict(data.errors),
                      metrics={m: data.loop(m) for m in data.modes},
                      ok={m: data.ok(m) for m in data.modes}, units={},
                      limits=data.limit_lines())
    modes = tuple(str(m) for m in data["loop"].values)
    metrics, ok = {}, {}
    for j, m in enumerate(modes):
        metrics[m] = {k: data[k].values[j] for k in data.data_vars
                      if data[k].dims == ("loop", "run")}
        ok[m] = metrics[m]["loop_status"] == 0
    errors = {k[len("error_"):]: data[k].values for k in data.data_vars
              if k.startswith("error_")}
    units = {k.removeprefix("error_"): str(data[k].attrs["units"]) for k in data.data_vars
             if "units" in data[k].attrs}
    limits = {}
    for k in data.data_vars:
        attrs = data[k].attrs
        if "limit_values" in attrs:
            values = np.atleast_1d(np.asarray(attrs["limit_values"], dtype=float))
            labels = str(attrs.get("limit_labels", "")).split("|")
            labels += [""] * (values.size - len(labels))
            limits[k] = list(zip(values.tolist(), labels, strict=False))
    return _Study(runs=int(data.attrs.get("runs", data.sizes["run"])),
                  seed=int(data.attrs.get("seed", -1)), modes=modes, errors=errors,
                  metrics=metrics, ok=ok, units=units, limits=limits)


def _draw_limits(ax, lines, scale: float) -> None:
    """Draw each limit as a dashed vertical line, its name written along it.

    The names stand outside the band the lines enclose (left of the lowest line, right
    of the highest), so that a narrow tolerance band never runs its two names together.
    """
    shown = sorted((x, label) for x, label in lines if np.isfinite(x))
    for i, (x, label) in enumerate(shown):
        ax.axvline(x * scale, color="0.25", ls="--", lw=0.9)
        right = len(shown) > 1 and i == len(shown) - 1
        ax.annotate(label, xy=(x * scale, 1.0), xycoords=("data", "axes fraction"),
                    xytext=(2 if right else -2, -3), textcoords="offset points",
                    rotation=90, ha="left" if right else "right", va="top",
                    fontsize="x-small", color="0.25")


def _few_ticks(axis) -> None:
    """At most 4 ticks, a common offset written once: labels that never run together."""
    from matplotlib.ticker import MaxNLocator, ScalarFormatter

    axis.set_major_locator(MaxNLocator(nbins=4, steps=[1, 2, 2.5, 5, 10]))
    formatter = ScalarFormatter(useOffset=True)
    formatter.set_powerlimits((-3, 4))
    axis.set_major_formatter(formatter)


def histograms(data, keys=HISTOGRAMS, fig=None):
    """Return a figure with one histogram per metric, the loops overlaid.

    Parameters
    ----------
    data : MonteCarloResult or xarray.Dataset
    keys : sequence of str
        Per-run metrics (shown as in :data:`METRICS`).
    fig : matplotlib.figure.Figure, optional
    """
    from tetherdeploy.plotting import plt

    st = _study(data)
    n = len(keys)
    cols = 3
    rows = (n + cols - 1) // cols
    fig = fig or plt.figure(figsize=(4.0 * cols, 2.8 * rows + 0.4), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax, key in zip(axes.flat, keys, strict=False):
        label, scale, unit = _shown(METRICS, st.units, key)
        values = {m: st.metrics[m][key][st.ok[m]] * scale for m in st.modes}
        finite = np.concatenate([d[np.isfinite(d)] for d in values.values()])
        if finite.size and np.ptp(finite) > 0:
            bins = np.linspace(finite.min(), finite.max(), 31)
        else:
            bins = 10
        for mode, d in values.items():
            ax.hist(d[np.isfinite(d)], bins=bins, histtype="step", label=f"{mode} loop")
        _draw_limits(ax, st.limits.get(key, ()), scale)
        _few_ticks(ax.xaxis)
        ax.set_xlabel(_axis_label(label, unit))
        ax.set_ylabel("runs")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize="small")
    fig.suptitle(f"Monte Carlo, {st.runs} runs (seed {st.seed})")
    return fig


def scatter(data, error: str, metric: str, ax=None):
    """Return a scatter plot of ``metric`` against the sampled ``error``, one colour a loop.

    Both axes show their quantity as the histograms do (:data:`ERRORS`, :data:`METRICS`).
    """
    from tetherdeploy.plotting._style import new_axes

    st = _study(data)
    fig, ax, _ = new_axes(ax, size=(5.0, 3.6))
    xlabel, xscale, xunit = _shown(ERRORS, st.units, error)
    ylabel, yscale, yunit = _shown(METRICS, st.units, metric)
    x = st.errors[error] * xscale
    for mode in st.modes:
        ok = st.ok[mode]
        ax.plot(x[ok], st.metrics[mode][metric][ok] * yscale, ".", ms=3,
                label=f"{mode} loop")
    ax.set_xlabel(_axis_label(xlabel, xunit))
    ax.set_ylabel(_axis_label(ylabel, yunit))
    ax.legend(fontsize="small")
    return fig


def save_figures(data, directory: str | Path) -> list[Path]:
    """Write the histogram figure and the :data:`SCATTERS` as PNG; return the paths."""
    from tetherdeploy.output_files import save_figure
    from tetherdeploy.plotting import plt

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    fig = histograms(data)
    path = directory / "montecarlo_histograms.png"
    save_figure(fig, path, dpi=120)
    plt.close(fig)
    written.append(path)
    fig = plt.figure(figsize=(10.0, 7.0), layout="constrained")
    axes = fig.subplots(2, 2)
    for ax, (error, metric) in zip(axes.flat, SCATTERS, strict=True):
        scatter(data, error, metric, ax=ax)
    st = _study(data)
    fig.suptitle(f"Monte Carlo, {st.runs} runs (seed {st.seed}): metrics against the "
                 "sampled errors")
    path = directory / "montecarlo_scatter.png"
    save_figure(fig, path, dpi=120)
    plt.close(fig)
    written.append(path)
    return written
