"""The store's smooth-sphere columns: F_c,smooth and W_d,smooth at each point's mu, and the ratio.

Units contract: ``mu`` dimensionless (Tabor); forces in 3 pi R w, energies in 3 pi w c_r^2, as the
table stores them; the strengthening ratio ``F_c / F_c,smooth`` is dimensionless.

The writer (:meth:`study.store.writer.StoreWriter.update_derived`) and the readers
(:func:`study.store.reader.open_store`) compute the derived columns here, by the same steps, so a
store read mid-run and a store at rest agree; between the table's nodes by the rule the surrogate's
fit and evaluator also use (:mod:`study.smooth_reference`).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from study import smooth_reference
from study.store.schema import DONE

Quantity = Literal["pull_off_force", "dissipated_energy"]
_RULES = {
    "pull_off_force": smooth_reference.pull_off_force,
    "dissipated_energy": smooth_reference.dissipated_energy,
}


def smooth_interpolate(
    table_mu: np.ndarray,
    values: np.ndarray,
    status: np.ndarray | None,
    mu,
    quantity: Quantity = "pull_off_force",
) -> np.ndarray:
    """Smooth-sphere reference at ``mu`` from a store's table, by the one rule of
    :mod:`study.smooth_reference`: the node's value at a node, between nodes linear in
    ``(ln mu, ln F)`` (pull-off force) or ``(ln mu, W_d)`` (dissipated energy), and NaN outside
    the table (a derived column never claims a reference that was not run).

    Parameters
    ----------
    table_mu, values : ndarray
        The table (``smooth_mu`` and ``smooth_pull_off_force`` or ``smooth_dissipated_energy``).
    status : ndarray or None
        ``smooth_status``; only entries with code 1 (done) are used.  None: all finite entries.
    mu : float or array_like
        Where to evaluate.
    quantity : {"pull_off_force", "dissipated_energy"}
        What ``values`` are (it picks the rule's form).

    Returns
    -------
    ndarray of float, the shape of ``mu``.

    Examples
    --------
    A node that did not finish (status not done) is no reference; outside the table: NaN.

    >>> from study.store.schema import FAILED
    >>> smooth_interpolate(np.array([1.0, 4.0]), np.array([0.5, 0.8]), np.array([DONE, FAILED]), [1.0, 4.0, 9.0]).tolist()
    [0.5, nan, nan]
    """
    rule = _RULES.get(quantity)
    if rule is None:
        raise ValueError(f"quantity = {quantity!r}; allowed: {sorted(_RULES)}")
    tm = np.asarray(table_mu, dtype=float)
    tv = np.asarray(values, dtype=float)
    if status is not None:  # a failed or pending entry is no node: its neighbours are bridged
        tv = np.where(np.asarray(status) == DONE, tv, np.nan)
    return rule(tm, tv, mu, outside="nan")


def derived_columns(
    table: dict[str, np.ndarray], mu, pull_off_force, done
) -> dict[str, np.ndarray]:
    """The derived per-point columns from a smooth table.

    Parameters
    ----------
    table : dict
        ``mu``, ``status``, ``pull_off_force``, ``dissipated_energy`` of the smooth table.
    mu, pull_off_force : ndarray
        Each point's mu and F_c.
    done : ndarray of bool
        Which points are done: the others get no ratio (NaN).

    Returns
    -------
    dict
        ``pull_off_smooth``, ``dissipated_energy_smooth`` and ``strengthening_ratio``.

    Examples
    --------
    ``strengthening_ratio = F_c / F_c,smooth``; a point not done gets NaN:

    >>> table = {"mu": np.array([1.0]), "status": np.array([DONE]), "pull_off_force": np.array([0.5]), "dissipated_energy": np.array([0.02])}
    >>> cols = derived_columns(table, np.array([1.0, 1.0]), np.array([0.6, 0.7]), np.array([True, False]))
    >>> cols["strengthening_ratio"].round(12).tolist()
    [1.2, nan]
    """
    fs = smooth_interpolate(table["mu"], table["pull_off_force"], table["status"], mu)
    ws = smooth_interpolate(
        table["mu"], table["dissipated_energy"], table["status"], mu, "dissipated_energy"
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(done, np.asarray(pull_off_force, float) / fs, np.nan)
    return {"pull_off_smooth": fs, "dissipated_energy_smooth": ws, "strengthening_ratio": ratio}
