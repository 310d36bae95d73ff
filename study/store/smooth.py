"""The store's smooth-sphere columns: F_c,smooth and W_d,smooth at each point's mu, and the ratio.

Units contract: ``mu`` dimensionless (Tabor); forces in 3 pi R w, energies in 3 pi w c_r^2, as the
table stores them; the strengthening ratio ``F_c / F_c,smooth`` is dimensionless.

The writer (:meth:`study.store.writer.StoreWriter.update_derived`) and the readers
(:func:`study.store.reader.open_store`) compute the derived columns here, by the same steps, so a
store read mid-run and a store at rest agree.
"""

from __future__ import annotations

import numpy as np

from study.store.schema import DONE


def smooth_interpolate(
    table_mu: np.ndarray, values: np.ndarray, status: np.ndarray | None, mu
) -> np.ndarray:
    """Smooth-sphere reference at ``mu`` from a table: exact entries where mu matches, else a cubic
    spline in log mu through the done entries (no extrapolation: NaN outside the table).

    Parameters
    ----------
    table_mu, values : ndarray
        The table (``smooth_mu`` and e.g. ``smooth_pull_off_force``).
    status : ndarray or None
        ``smooth_status``; only entries with code 1 (done) are used.  None: all finite entries.
    mu : float or array_like
        Where to evaluate.

    Returns
    -------
    ndarray of float, the shape of ``mu``.
    """
    mu = np.asarray(mu, dtype=float)
    tm = np.asarray(table_mu, dtype=float)
    tv = np.asarray(values, dtype=float)
    use = np.isfinite(tm) & np.isfinite(tv) & (tm > 0)
    if status is not None:
        use &= np.asarray(status) == DONE
    tm, tv = tm[use], tv[use]
    out = np.full(mu.shape, np.nan)
    if tm.size == 0:
        return out
    tm, first = np.unique(tm, return_index=True)
    tv = tv[first]
    flat_mu, flat = mu.ravel(), out.ravel()
    # exact entries first: a grid's own mu values never go through the spline
    j = np.searchsorted(tm, flat_mu).clip(0, tm.size - 1)
    for cand in (j, (j - 1).clip(0)):
        hit = np.isclose(tm[cand], flat_mu, rtol=1e-12, atol=0.0) & np.isnan(flat)
        flat[hit] = tv[cand[hit]]
    if tm.size >= 2:
        inside = np.isnan(flat) & (flat_mu >= tm[0]) & (flat_mu <= tm[-1])
        if inside.any():
            # imported here: a grid's exact entries need no spline, and the import costs ~0.4 s
            from scipy.interpolate import CubicSpline

            spline = CubicSpline(np.log(tm), tv)
            flat[inside] = spline(np.log(flat_mu[inside]))
    return flat.reshape(mu.shape)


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
    """
    fs = smooth_interpolate(table["mu"], table["pull_off_force"], table["status"], mu)
    ws = smooth_interpolate(table["mu"], table["dissipated_energy"], table["status"], mu)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(done, np.asarray(pull_off_force, float) / fs, np.nan)
    return {"pull_off_smooth": fs, "dissipated_energy_smooth": ws, "strengthening_ratio": ratio}
