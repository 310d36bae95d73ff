"""Which white noise the physics-informed W_d GP keeps: one level, or one growing with the ripple.

Units contract: unit-cube inputs ``U`` (dimensionless); ``y`` the W_d GP's target,
``asinh(W_d / scale)`` (dimensionless); RMSEs in that target's units.

Why a choice: the dissipated energy is the loop's area, and the loop jumps each time a ring
snaps in or out, so ``W_d`` is rough where the ripple is strong and smooth on the smooth sphere.
A GP with one noise level for the whole box interpolates the jumps and is confident between
them (on the jkr box's Sobol designs, held-out W_d worst |z| 8.8 and 7.4 at 100 and 150 runs).
:class:`~study.surrogate.kernels.AmplitudeWhite` lets the level grow with the amplitude
``|xi2|``; on a design crowded into one corner (``ripple refine``'s) it may explain that corner's
jumps as noise, stretch the length scales and be overconfident elsewhere.  The design's own
k-fold RMSE decides (:func:`choose_wd_noise`); what each choice did on held-out scenes is in
docs/benchmarks.md ("The W_d GP's noise", benchmarks/bench_prior.py).
"""

from __future__ import annotations

import numpy as np

from study.surrogate.kernels import dissipation_kernel

__all__ = ["WD_NOISE_GAIN", "choose_wd_noise"]

#: The growing noise is kept where its k-fold RMSE is at least this fraction below the single
#: level's: the simpler model wins a tie.  On 100 points of a smooth trend plus noise of one
#: level (four seeds) the growing kernel's 5-fold RMSE came out 0.01-9% lower by chance alone
#: (1 of 4 above this margin; a growing noise the data do not need fits a gain near 1, the
#: single level); on the jkr box's designs the gains were 1-2% (grid, refine: kept single) and
#: 6-17% (Sobol: growing).
WD_NOISE_GAIN = 0.05


def choose_wd_noise(
    U: np.ndarray,
    y: np.ndarray,
    basis: tuple[np.ndarray, np.ndarray] | None,
    zero: float,
    *,
    folds: int,
    n_restarts: int,
    seed: int,
    single: np.ndarray | None = None,
) -> dict:
    """The W_d GP's noise by its k-fold RMSE: ``{"growing": bool, "rmse_single": ..,
    "rmse_growing": .., "rule": str}``.

    ``basis = (o, H)``: the W_d prior's offset and basis at every run where the model keeps that
    prior (each fold fits the residual GP and the coefficients to its own training part), else
    None; ``zero``: the unit-cube xi2 of the smooth sphere.  Both kernels are
    :func:`~study.surrogate.kernels.dissipation_kernel`'s, on the same folds (``seed``) as the
    model's own CV; ``single``: the one level's held-out means on those folds where they are
    known (:func:`~study.surrogate.prior_fit.choose_wd_prior`'s ``means_out``), not fitted again.

    Examples
    --------
    A target whose scatter grows with the amplitude (a smooth trend in xi1 plus noise of std
    0.3 u_xi2, none at xi2 = 0, the unit coordinate 0), 100 runs:

    >>> rng = np.random.default_rng(0)
    >>> U = rng.random((100, 3))
    >>> y = np.sin(3 * U[:, 0]) + 0.3 * U[:, 1] * rng.standard_normal(100)
    >>> choose_wd_noise(U, y, None, 0.0, folds=5, n_restarts=1, seed=0)["growing"]
    True
    """
    from study.surrogate.validation import kfold_means

    setups = [(dissipation_kernel(U.shape[1], zero), basis)]
    if single is None:  # (else the W_d prior's choice ran the one-level folds already)
        setups.append((dissipation_kernel(U.shape[1]), basis))
    means = kfold_means(U, y, setups, folds=folds, n_restarts=n_restarts, seed=seed)
    pred = {True: means[0], False: means[1] if single is None else single}
    rmse = {g: float(np.sqrt(np.mean((p - y) ** 2))) for g, p in pred.items()}
    return {
        "growing": rmse[True] <= (1.0 - WD_NOISE_GAIN) * rmse[False],
        "rmse_single": rmse[False],
        "rmse_growing": rmse[True],
        "rule": f"a noise level growing with the ripple's amplitude (AmplitudeWhite) where its "
        f"{folds}-fold RMSE of asinh(W_d / scale) is at least {WD_NOISE_GAIN:.0%} below one "
        "level's",
    }
