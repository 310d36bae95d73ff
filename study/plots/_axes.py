"""What the figures share: the file backend, plain-number ticks on short log axes, cell edges.

No units: these helpers take and draw whatever the axes show.
"""

from __future__ import annotations

import matplotlib

# Every figure of the package is written to a file (PNG), as each plotting module chose before
# they were gathered here; selecting Agg here keeps that true however the package is reached.
matplotlib.use("Agg")

import matplotlib.pyplot as plt
import matplotlib.ticker as mticker
import numpy as np

__all__ = ["NICE_TICKS", "cell_edges", "plain_log_ticks", "plt"]

#: Tick values of a short log axis: 1-2-3-5 steps, labelled as plain numbers.
NICE_TICKS = (0.5, 1, 2, 3, 5, 10, 20, 30, 50, 100, 200)


def plain_log_ticks(ax, which: str = "xy") -> None:
    """Plain-number ticks at :data:`NICE_TICKS` on the log axes of ``ax`` named in ``which``.

    The default minor labels of an axis spanning less than a decade or two overlap; the nice
    values inside the current limits, labelled ``f"{t:g}"``, do not.  Call after the limits are
    set.
    """
    axes = {"x": (ax.xaxis, ax.get_xlim()), "y": (ax.yaxis, ax.get_ylim())}
    for name in which:
        axis, (lo, hi) = axes[name]
        axis.set_minor_formatter(mticker.NullFormatter())
        axis.set_ticks([t for t in NICE_TICKS if lo <= t <= hi])
        axis.set_major_formatter(mticker.FuncFormatter(lambda t, _pos: f"{t:g}"))


def cell_edges(v: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges around grid values (geometric midpoints on a log axis), for ``pcolormesh``."""
    t = np.log(v) if log else np.asarray(v, dtype=float)
    mid = 0.5 * (t[1:] + t[:-1])
    e = np.concatenate([[t[0] - (mid[0] - t[0])], mid, [t[-1] + (t[-1] - mid[-1])]])
    return np.exp(e) if log else e
