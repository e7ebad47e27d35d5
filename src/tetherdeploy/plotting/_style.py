"""What the figures share: the scenario caption, axis labels, new axes, symlog ticks."""

from __future__ import annotations

import io
import math

import numpy as np

#: Short names of the scenario keys most often on an axis.
KEY_NAMES = {
    "deployment.turns": "turns n",
    "deployment.duration": "duration T_F",
    "deployment.initial_length": "initial length L0",
    "deployment.initial_spin_rate": "initial spin rate w0",
    "deployment.final_spin_rate": "final spin rate wF",
}


def caption(scenario) -> str:
    """Return the one-line description of ``scenario`` printed on the figures."""
    d = scenario.deployment
    return (
        f"L0 = {d.initial_length:g} m, w0 = {d.initial_spin_rate:g} rad/s, "
        f"wF = {d.final_spin_rate:g} rad/s, n = {d.turns:g}, T_F = {d.duration:g} s, "
        f"m = {scenario.tether.end_mass:g} kg, EF = {scenario.tether.axial_stiffness:g} N"
    )


def key_label(key: str) -> str:
    """Return the axis label of a scenario key, with its unit."""
    from tetherdeploy.scenario import key_unit

    name = KEY_NAMES.get(key, key)
    unit = key_unit(key)
    return f"{name} [{unit}]" if unit != "1" else name


def new_axes(ax=None, *, size=(8, 5), projection: str | None = None):
    """Return ``(fig, ax, created)``: the axes given, or a new figure with one axes."""
    from tetherdeploy.plotting import plt

    if ax is not None:
        return ax.figure, ax, False
    fig = plt.figure(figsize=size, layout="constrained")
    return fig, fig.add_subplot(projection=projection), True


def png_bytes(fig, dpi: int = 110) -> bytes:
    """Return ``fig`` as PNG bytes and close it."""
    from tetherdeploy.plotting import plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    return buf.getvalue()


def symlog_ticks(lim: float, linthresh: float, per_side: int = 4) -> list[float]:
    """Return ticks for a symmetric-log scale over ``[-lim, lim]``: 0 and decades.

    Only decades at or beyond ``linthresh`` are kept (one inside the linear part sits on
    top of the 0), at most ``per_side`` on each side, the largest always among them.
    """
    if not (np.isfinite(lim) and lim > 0 and linthresh > 0):
        return [0.0]
    top = math.floor(math.log10(lim) + 1e-12)
    low = math.ceil(math.log10(linthresh) - 1e-12)
    decades = list(range(top, low - 1, -1))
    step = max(1, math.ceil(len(decades) / per_side))
    chosen = sorted(decades[::step])
    pos = [10.0**k for k in chosen]
    return [-v for v in reversed(pos)] + [0.0] + pos


def symlog_label(value: float, _pos=None) -> str:
    """Format a symlog tick: ``0``, ``10^k`` or ``-10^k`` in mathtext."""
    if value == 0:
        return "0"
    k = round(math.log10(abs(value)))
    sign = "-" if value < 0 else ""
    return f"${sign}10^{{{k}}}$"


def set_symlog_ticks(axis, lim: float, linthresh: float, per_side: int = 4) -> None:
    """Put :func:`symlog_ticks` with :func:`symlog_label` on a Matplotlib axis."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    axis.set_major_locator(FixedLocator(symlog_ticks(lim, linthresh, per_side)))
    axis.set_major_formatter(FuncFormatter(symlog_label))
    axis.set_minor_locator(NullLocator())
