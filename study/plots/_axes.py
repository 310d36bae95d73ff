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

__all__ = [
    "NICE_TICKS",
    "cell_edges",
    "drawn",
    "figure_legend_entries",
    "plain_log_ticks",
    "plt",
]

#: Tick values of a short log axis: 1-2-3-5 steps, labelled as plain numbers.
NICE_TICKS = (0.5, 1, 2, 3, 5, 10, 20, 30, 50, 100, 200)


def plain_log_ticks(ax, which: str = "xy") -> None:
    """Plain-number ticks at :data:`NICE_TICKS` on the log axes of ``ax`` named in ``which``.

    The default minor labels of an axis spanning less than a decade or two overlap; the nice
    values inside the current limits, labelled ``f"{t:g}"``, do not.  Call after the limits are
    set.

    Examples
    --------
    >>> from study.plots._axes import plain_log_ticks, plt
    >>> fig, ax = plt.subplots()
    >>> ax.set_xscale("log"); _ = ax.set_xlim(0.7, 40)
    >>> plain_log_ticks(ax, "x")
    >>> ax.get_xticks().tolist(), [t.get_text() for t in ax.get_xticklabels()][:3]
    ([1, 2, 3, 5, 10, 20, 30], ['1', '2', '3'])
    >>> plt.close(fig)
    """
    axes = {"x": (ax.xaxis, ax.get_xlim()), "y": (ax.yaxis, ax.get_ylim())}
    for name in which:
        axis, (lo, hi) = axes[name]
        axis.set_minor_formatter(mticker.NullFormatter())
        # a limit that is a nice value up to rounding (50 as 49.999999 from a unit-cube grid)
        # keeps its label
        tol = 1e-6 * (hi - lo)
        axis.set_ticks([t for t in NICE_TICKS if lo - tol <= t <= hi + tol])
        axis.set_major_formatter(mticker.FuncFormatter(lambda t, _pos: f"{t:g}"))


def cell_edges(v: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges around grid values (geometric midpoints on a log axis), for ``pcolormesh``.

    Examples
    --------
    >>> from study.plots._axes import cell_edges
    >>> cell_edges(np.array([1.0, 2.0, 3.0]), log=False).tolist()
    [0.5, 1.5, 2.5, 3.5]
    >>> cell_edges(np.array([1.0, 4.0]), log=True).round(12).tolist()  # around 1 and 4: x 1/2, 2
    [0.5, 2.0, 8.0]
    >>> cell_edges(np.array([2.0]), log=False).tolist()  # one value: a cell of width 1 around it
    [1.5, 2.5]
    >>> cell_edges(np.array([2.0]), log=True).round(6).tolist()  # on a log axis x 1/sqrt(e), sqrt(e)
    [1.213061, 3.297443]
    """
    t = np.log(v) if log else np.asarray(v, dtype=float)
    if t.size == 1:  # no neighbour to halve the distance to: a unit cell (in t) around the value
        e = np.array([t[0] - 0.5, t[0] + 0.5])
        return np.exp(e) if log else e
    mid = 0.5 * (t[1:] + t[:-1])
    e = np.concatenate([[t[0] - (mid[0] - t[0])], mid, [t[-1] + (t[-1] - mid[-1])]])
    return np.exp(e) if log else e


def drawn(artist) -> bool:
    """Whether ``artist`` puts anything on its axes: a line with a finite point inside the view,
    a collection with a point or a non-empty path (a contour level that was never reached has
    none), a patch.

    Examples
    --------
    >>> from study.plots._axes import drawn, plt
    >>> fig, ax = plt.subplots()
    >>> (inside,) = ax.plot([1, 2], [0, 1]); (outside,) = ax.plot([100, 200], [0, 1])
    >>> _ = ax.set_xlim(0, 3), ax.set_ylim(0, 1)
    >>> drawn(inside), drawn(outside)
    (True, False)
    >>> plt.close(fig)
    """
    from matplotlib.collections import Collection
    from matplotlib.lines import Line2D

    if isinstance(artist, Line2D):
        x, y = (np.asarray(v, dtype=float) for v in artist.get_data())
        ax = artist.axes
        if x.size == 0 or ax is None:
            return bool(x.size)
        (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
        return bool(np.any((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)))
    if isinstance(artist, Collection):
        if len(artist.get_offsets()) and not hasattr(artist, "levels"):
            return True
        return any(len(p.vertices) for p in artist.get_paths())
    return True


def figure_legend_entries(fig, proxies: dict | None = None) -> tuple[list, list[str]]:
    """Handles and labels of every labelled artist that :func:`drawn` finds in ``fig``'s axes.

    Each label once (the first artist carrying it), so one legend serves all panels; an artist
    that drew nothing (a limit outside the view, a contour level never reached) is left out, so
    the legend lists what is drawn and nothing else.  ``proxies`` maps a label to the handle to
    show for it (contour sets have no legend handle of their own).

    Examples
    --------
    A label on two panels is listed once; a line outside its view and an unlabelled one not at all:

    >>> from study.plots._axes import figure_legend_entries, plt
    >>> fig, (a, b) = plt.subplots(1, 2)
    >>> _ = a.plot([1, 2], [0, 1], label="BEM"), b.plot([1, 2], [0, 1], label="BEM")
    >>> _ = b.plot([100, 200], [0, 1], label="far away"), b.plot([1, 2], [1, 0])
    >>> _ = b.set_xlim(0, 3)
    >>> figure_legend_entries(fig)[1]
    ['BEM']
    >>> plt.close(fig)
    """
    proxies = proxies or {}
    handles, labels = [], []
    for ax in fig.axes:
        for artist in (*ax.lines, *ax.collections, *ax.patches):
            lab = artist.get_label()
            if not lab or lab.startswith("_") or lab in labels or not drawn(artist):
                continue
            handles.append(proxies.get(lab, artist))
            labels.append(lab)
    return handles, labels
