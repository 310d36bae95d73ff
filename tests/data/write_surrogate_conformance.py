"""Write ``tests/data/surrogate-conformance.json``: inputs and the reference evaluator's outputs,
for implementations of ``docs/surrogate-format.md`` in other languages.

    python tests/data/write_surrogate_conformance.py [--surfaces | --flattening | --depth | --noise]

The file embeds two small model files written by the package (``surrogate_v2.json``: format 2
with the regime GP's smooth-sphere limit, ``surrogate_v1.json``: format 1), a format-4 model with
the fourth input ``delta_max`` (fitted here, deterministically, to 32 points of an analytic toy:
:func:`delta_max_model`), a format-4 model with the physics prior and its attenuation
(:func:`prior_model`) a format-4 model without the W_d GP (a study under load control: its W_d answers are null;
:func:`load_control_model`) and, per model, queries
inside the training box, on and just beyond its faces (the box test's tolerance), far outside in
each input, on the smooth-sphere plane xi2 = 0, at training points, and refused inputs (a
log-mapped xi1 <= 0) with the start of the error.  Outputs are every key ``ripple query`` prints
(``study.surrogate.eval.OUTPUT_KEYS``), computed by :func:`study.surrogate.eval.predict`.
Units: as in the format page (inputs dimensionless, F_c in 3 pi R w, W_d in 3 pi w c_r^2).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from study.surrogate import eval as ev

HERE = Path(__file__).resolve().parent
OUT = HERE / "surrogate-conformance.json"
#: What the file is, in its own words (its first key).
ABOUT = (
    "Conformance cases for docs/surrogate-format.md: for each embedded model file, every "
    "case is one query (xi1, xi2, mu, and delta_max for a model with that fourth input) "
    "with the outputs ripple query prints, written by "
    "study/surrogate/eval.py (tests/data/write_surrogate_conformance.py). An "
    "implementation agrees when every number is within atol + rtol |expected|, the "
    "booleans and the 'outside' lists are equal, and each 'refused' input is refused; "
    "'surface' is the surface the model describes (format 5; concentric and centred "
    "for a file without one) and each 'surface_refused' query (surface, offset) is "
    "refused with a message that starts with its 'error'."
)
#: Agreement asked of an implementation, per number: |got - expected| <= ATOL + RTOL |expected|.
RTOL = ATOL = 1e-9


def delta_max_model() -> dict:
    """A format-4 model with a ``delta_max`` input: the package's fit (2 restarts, seed 0) to 32
    Sobol points of a smooth toy in (xi1, xi2, mu, delta_max) (its numbers mean nothing; the
    file pins how such a model is evaluated)."""
    from scipy.stats import qmc

    from study.surrogate import fit_arrays

    u = qmc.Sobol(d=4, scramble=True, seed=3).random_base2(5)
    X = np.column_stack(
        [2.0 * 6.0 ** u[:, 0], -0.3 + 0.6 * u[:, 1], 0.8 + 1.2 * u[:, 2], 0.5 + 1.5 * u[:, 3]]
    )
    s = X[:, 1] * np.sin(np.log(X[:, 0]) * 2.0) * (1.0 + 0.2 * X[:, 3]) / X[:, 2]
    fs = 0.55 + 0.01 * np.log(np.array([0.8, 2.0]))
    fc = np.exp(np.log(0.55 + 0.01 * np.log(X[:, 2])) + s)
    wd = 0.01 + 0.02 * np.abs(X[:, 1]) * X[:, 3]
    model = fit_arrays(X, fc, wd, {"mu": [0.8, 2.0], "pull_off_force": fs}, n_restarts=2,
                       cv_folds=0)  # fmt: skip
    return json.loads(json.dumps(model.to_json(), allow_nan=False))


def prior_model() -> dict:
    """A format-4 model with the physics prior (Guduru's table on 9 x 7 nodes and its
    attenuation): the package's fit (2 restarts, seed 0) to 24 Sobol points of a toy whose s is
    the zero-range s at a smaller amplitude, the shape the prior is built for (the numbers mean
    nothing; the file pins how the prior is evaluated, clamping outside the table included)."""
    from scipy.stats import qmc

    from solver.reference import analytic_cycle
    from study.surrogate import fit_arrays

    u = qmc.Sobol(d=3, scramble=True, seed=5).random_base2(5)[:24]
    X = np.column_stack([2.0 * 6.0 ** u[:, 0], -0.3 + 0.6 * u[:, 1], 0.8 + 1.2 * u[:, 2]])
    g = np.exp(-0.1 * X[:, 0] / X[:, 2] ** 1.5)
    s = np.array([np.log(analytic_cycle(a, gi * b, 1.0).pull_off_force / 0.5)
                  for (a, b, _), gi in zip(X, g, strict=True)])  # fmt: skip
    fs = 0.55 + 0.01 * np.log(np.array([0.8, 2.0]))
    fc = np.exp(np.log(0.55 + 0.01 * np.log(X[:, 2])) + s)
    wd = 0.01 + 0.02 * np.abs(X[:, 1])
    model = fit_arrays(X, fc, wd, {"mu": [0.8, 2.0], "pull_off_force": fs}, n_restarts=2,
                       cv_folds=0, prior="guduru", prior_nodes=(9, 7))  # fmt: skip
    return json.loads(json.dumps(model.to_json(), allow_nan=False))


def load_control_model() -> dict:
    """A format-4 model without the W_d GP, as a study under load control (W_d null) gets: the
    package's fit (2 restarts, seed 0) to the first three columns of the toy of
    :func:`delta_max_model` with W_d NaN at every point."""
    from study.surrogate import fit_arrays

    full = delta_max_model()
    X = np.asarray(full["X_train_raw"])[:, :3]
    fc = np.exp(np.asarray(full["targets"]["log_pull_off_force"]["y_train"]))  # (ln F_c itself)
    model = fit_arrays(X, fc, np.full(len(X), np.nan), full["smooth_table"], n_restarts=2,
                       cv_folds=0, delta_max=1.0)  # fmt: skip
    return json.loads(json.dumps(model.to_json(), allow_nan=False))


def _queries(model: dict) -> tuple[list[list[float]], list[dict]]:
    """(answered points, refused points) for ``model``; a model with a fourth input (delta_max)
    gets it at the box's middle, random inside it, on and beyond its faces."""
    if len(model["inputs"]) == 4:
        return _queries_delta_max(model)
    b = ev.bounds(model)
    (x1lo, x1hi), (x2lo, x2hi), (mlo, mhi) = b["xi1"], b["xi2"], b["mu"]
    mid = [np.sqrt(x1lo * x1hi), 0.5 * (x2lo + x2hi), 0.5 * (mlo + mhi)]
    rng = np.random.default_rng(2026)
    pts = []
    for _ in range(6):  # inside the box
        u = rng.uniform(0.05, 0.95, 3)
        pts.append(
            [x1lo * (x1hi / x1lo) ** u[0], x2lo + u[1] * (x2hi - x2lo), mlo + u[2] * (mhi - mlo)]
        )
    pts += [
        [mid[0], mid[1], mlo],  # on the faces: inside
        [mid[0], mid[1], mhi],
        [x1lo, x2lo, mlo],
        [x1hi, x2hi, mhi],
        [mid[0], mid[1], mhi * (1 + 1e-12)],  # beyond a face by less than the tolerance: inside
        [mid[0], mid[1], mhi + 1e-6 * (mhi - mlo)],  # beyond it by more: outside (mu)
        [x1hi * 1.5, mid[1], mid[2]],  # far outside, one input at a time
        [mid[0], x2hi + 0.5, mid[2]],
        [mid[0], x2lo - 0.5, mid[2]],
        [mid[0], mid[1], mhi * 3.0],
        [mid[0], mid[1], mlo / 2.0],
        [x1lo / 10, x2hi + 1.0, mhi * 2.0],  # outside in all three
        [mid[0], 0.0, mid[2]],  # the smooth-sphere plane
        [x1hi, 0.0, mlo],
        *(list(map(float, x)) for x in np.asarray(model["X_train_raw"])[:3]),  # training points
    ]
    refused = []
    if model["inputs"][0]["transform"] == "log10":
        refused = [
            {"input": [0.0, 0.0, mid[2]], "error": "xi1 must be > 0"},
            {"input": [-1.0, mid[1], mid[2]], "error": "xi1 must be > 0"},
        ]
    return [[float(v) for v in p] for p in pts], refused


def _queries_delta_max(model: dict) -> tuple[list[list[float]], list[dict]]:
    b = ev.bounds(model)
    model3 = {**model, "inputs": model["inputs"][:3]}  # the first three inputs' cases, reused
    pts3, _ = _queries({**model3, "X_train_raw": [r[:3] for r in model["X_train_raw"]]})
    dlo, dhi = b["delta_max"]
    dmid = 0.5 * (dlo + dhi)
    rng = np.random.default_rng(7)
    pts = [[*p, float(rng.uniform(dlo, dhi))] for p in pts3[:6]]  # inside
    pts += [[*p, dmid] for p in pts3[6:-3]]
    pts += [list(map(float, x)) for x in np.asarray(model["X_train_raw"])[:3]]  # training points
    mid = [*pts3[6][:2], 0.5 * sum(b["mu"])]
    pts += [
        [*mid, dlo],  # on the delta_max faces: inside
        [*mid, dhi],
        [*mid, dhi * (1 + 1e-12)],  # beyond by less than the tolerance: inside
        [*mid, dhi * 1.5],  # outside in delta_max only
        [*mid, dlo / 2.0],
    ]
    refused = [
        {"input": mid, "error": "delta_max is an input of this model"},
        {"input": [*mid, 0.0], "error": "must be > 0"},
        {"input": [*mid, -1.0], "error": "must be > 0"},
    ]
    return [[float(v) for v in p] for p in pts], refused


def waviness_model() -> dict:
    """A format-5 model that names its surface: ``surrogate_v2.json``'s numbers as a model of
    straight ripples with the sphere offset by (0.5, 0) (the surface block changes no number,
    only which queries are answered)."""
    model = json.loads((HERE / "surrogate_v2.json").read_text())
    model["schema"]["version"] = 5
    model["surface"] = {"kind": "waviness", "offset": [0.5, 0.0]}
    return model


def _surface_refused(model: dict) -> list[dict]:
    """Queries about another surface than the model's, each with the start of its refusal."""
    from study.surrogate.surface import check_query, read_surface

    have = read_surface(model)
    other = "concentric" if have["kind"] == "waviness" else "waviness"
    asks = [(other, have["offset"]), (have["kind"], [have["offset"][0] + 1.0, 0.0])]
    out = []
    for kind, off in asks:
        try:
            check_query(model, kind, off)
        except ValueError as exc:
            out.append({"surface": kind, "offset": off, "error": str(exc).split(",")[0]})
    return out


def build() -> dict:
    models = []
    for name in ("surrogate_v2.json", "surrogate_v1.json", "delta_max (format 4)",
                 "physics prior (format 4)", "load control, no W_d GP (format 4)",
                 "straight ripples, offset sphere (format 5)"):  # fmt: skip
        if name.endswith(".json"):
            model = json.loads((HERE / name).read_text())
        elif name.startswith("straight ripples"):
            model = waviness_model()
        elif name.startswith("delta_max"):
            model = delta_max_model()
        elif name.startswith("load control"):
            model = load_control_model()
        else:
            model = prior_model()
        pts, refused = _queries(model)
        P = np.array(pts).T
        checked = ev.check(json.loads(json.dumps(model)))
        dm = P[3] if len(P) == 4 else None
        # (W_d null where the model has no W_d GP)
        cases = [ev.json_ready(r) for r in ev.records(ev.predict(checked, *P[:3], delta_max=dm))]
        from study.surrogate.surface import read_surface

        models.append({"name": name, "model": model, "cases": cases, "refused": refused,
                       "surface": read_surface(model),
                       "surface_refused": _surface_refused(model)})  # fmt: skip
    return {
        "about": ABOUT,
        "rtol": RTOL,
        "atol": ATOL,
        "z95": ev.Z95,
        "box_tolerance": ev.BOX_TOL,
        "output_keys": list(ev.OUTPUT_KEYS),
        "models": models,
    }


def add_surfaces(conf: dict) -> dict:
    """The format-5 additions to an existing file, its numbers kept: each entry's ``surface`` and
    ``surface_refused``, and the straight-ripple model's entry (issue 26; ``--surfaces``): the
    numbers of ``surrogate_v2.json``'s, whose model it is with a surface block, so the file
    also pins that the block changes no number."""
    from study.surrogate.surface import read_surface

    models = [m for m in conf["models"] if not m["name"].startswith("straight ripples")]
    # the same numbers as surrogate_v2.json's entry, cases and refusals (no number changes)
    v2 = next(m for m in models if m["name"] == "surrogate_v2.json")
    models.append({"name": "straight ripples, offset sphere (format 5)",
                   "model": waviness_model(), "cases": v2["cases"],
                   "refused": v2["refused"]})  # fmt: skip
    for m in models:
        m["surface"] = read_surface(m["model"])
        m["surface_refused"] = _surface_refused(m["model"])
    return {**conf, "about": ABOUT, "models": models}


#: The format-6 entry's flattening factor: edge q_c = 0.5 in mu / (xi1 |xi2|), steepness 4,
#: inside the physics-prior entry's box (q from 0.22 to infinity there), so cases fall on both
#: sides of it.
FLATTENING = (4.0 * np.log(0.5), 4.0)


#: The format-6 entry's W_d prior coefficients (c0, c1): arbitrary, inside what fits give.
WD_PRIOR = (0.9, 0.2)


def flattening_model(prior_entry: dict) -> dict:
    """A format-6 model: the physics-prior entry's file with the six-coefficient attenuation
    (its four coefficients, then :data:`FLATTENING`), Guduru's s kept at every node, and a W_d
    prior (Guduru's loop area at the table's nodes, coefficients :data:`WD_PRIOR`).  The
    numbers mean nothing; the file pins how the flattening factor (including xi2 = 0, where it
    is 1) and the ``asinh_wd_guduru`` feature are evaluated."""
    from solver.reference import analytic_cycle
    from study.surrogate.prior import unit_to_raw

    model = json.loads(json.dumps(prior_entry["model"]))
    model["schema"]["version"] = 6
    P = model["prior"]
    att = P["attenuation"]
    att["kind"] = "amplitude-loglog-flattening"
    att["coefficients"] = [*att["coefficients"][:4], *FLATTENING]
    P["invalid_nodes"] = "kept"
    u = np.array([[a, b, 0.0] for a in P["u1"] for b in P["u2"]])
    xi1, xi2 = unit_to_raw(model["inputs"], u, 0), unit_to_raw(model["inputs"], u, 1)
    wd = [
        analytic_cycle(a, b, P["delta_max"]).dissipated_energy
        for a, b in zip(xi1, xi2, strict=True)
    ]
    P["tables"]["wd_guduru"] = np.reshape(wd, (len(P["u1"]), len(P["u2"]))).tolist()
    model["targets"]["asinh_dissipated_energy"]["prior"] = {
        "offset": "none",
        "feature": "asinh_wd_guduru",
        "coefficients": list(WD_PRIOR),
    }
    return model


def _add_entry(conf: dict, name: str, base: str, make) -> dict:
    """The entry ``name``, ``make(entry base)``'s model with its cases, added to an existing file,
    every number already there kept."""
    from study.surrogate.surface import read_surface

    models = [m for m in conf["models"] if m["name"] != name]
    model = make(next(m for m in models if m["name"] == base))
    pts, refused = _queries(model)
    P = np.array(pts).T
    checked = ev.check(json.loads(json.dumps(model)))
    cases = [ev.json_ready(r) for r in ev.records(ev.predict(checked, *P[:3]))]
    models.append({"name": name, "model": model, "cases": cases, "refused": refused,
                   "surface": read_surface(model), "surface_refused": _surface_refused(model)})  # fmt: skip
    return {**conf, "models": models}


def add_flattening(conf: dict) -> dict:
    """The format-6 entry added to an existing file, every number already there kept."""
    return _add_entry(conf, "physics prior with flattening (format 6)",
                      "physics prior (format 4)", flattening_model)  # fmt: skip


#: The format-7 entry's depth shift and its mu nodes (unit coordinates).
DEPTH_KAPPA, DEPTH_U3 = 1.0, (0.0, 0.25, 0.5, 0.75, 1.0)


def depth_model(flat_entry: dict) -> dict:
    """A format-7 model: the format-6 entry's file with the s table given a mu axis (Guduru's s
    at ``delta_max + kappa / mu`` on :data:`DEPTH_U3`, kappa :data:`DEPTH_KAPPA`; the depth
    shift), each layer scaled by ``1 + 0.2 u3`` so that the read between layers shows (this box's
    ripples are weak: the deeper approach alone changes s by 1e-12).  The numbers mean nothing;
    the file pins the trilinear read, clamping in u3 included (its queries reach beyond the box)."""
    from solver.reference import analytic_cycle
    from solver.reference.cycle import pull_off_at_depths
    from study.surrogate.prior import unit_to_raw

    model = json.loads(json.dumps(flat_entry["model"]))
    model["schema"]["version"] = 7
    P = model["prior"]
    n1, n2 = len(P["u1"]), len(P["u2"])
    u = np.array([[a, b, 0.0] for a in P["u1"] for b in P["u2"]])
    xi1, xi2 = unit_to_raw(model["inputs"], u, 0), unit_to_raw(model["inputs"], u, 1)
    u3 = np.array([[0.0, 0.0, c] for c in DEPTH_U3])
    mu = unit_to_raw(model["inputs"], u3, 2)
    ref = analytic_cycle(1.0, 0.0, P["delta_max"]).pull_off_force
    depths = np.minimum(P["delta_max"] + DEPTH_KAPPA / mu, 5.0)
    layers = [
        np.log(pull_off_at_depths(a, b, depths) / ref) * (1.0 + 0.2 * np.array(DEPTH_U3))
        if b != 0.0
        else np.zeros(len(mu))
        for a, b in zip(xi1, xi2, strict=True)
    ]
    P["tables"]["s_guduru"] = np.reshape(layers, (n1, n2, len(mu))).tolist()
    P["u3"] = list(DEPTH_U3)
    P["depth"] = {"kind": "tabor-inverse", "kappa": DEPTH_KAPPA}
    return model


def add_depth(conf: dict) -> dict:
    """The format-7 entry added to an existing file, every number already there kept."""
    return _add_entry(conf, "physics prior with depth shift (format 7)",
                      "physics prior with flattening (format 6)", depth_model)  # fmt: skip


#: The format-8 entry's growing noise: its level, gain and plane (xi2's unit coordinate 0.5, near
#: where this box puts xi2 = 0, 0.499; the numbers mean nothing).
NOISE_LEVEL, NOISE_GAIN, NOISE_ZERO = 0.05, 300.0, 0.5


def _white_to_amplitude(node: dict) -> dict:
    """The kernel tree with its WhiteKernel node replaced by an AmplitudeWhite one."""
    if node["class"] == "WhiteKernel":
        return {"class": "AmplitudeWhite", "noise_level": NOISE_LEVEL,
                "noise_level_bounds": [1e-10, 0.1], "gain": NOISE_GAIN,
                "gain_bounds": [1e-2, 1e5], "dim": 1, "zero": NOISE_ZERO}  # fmt: skip
    if node["class"] in ("Sum", "Product"):
        return {**node, "k1": _white_to_amplitude(node["k1"]),
                "k2": _white_to_amplitude(node["k2"])}  # fmt: skip
    return node


def noise_model(depth_entry: dict) -> dict:
    """A format-8 model: the format-7 entry's file with its W_d GP's white noise a
    ``AmplitudeWhite`` (:data:`NOISE_LEVEL`, :data:`NOISE_GAIN`, :data:`NOISE_ZERO`) and that GP's weights ``alpha_``
    solved again for it (the normalisation is the data's, unchanged).  The numbers mean nothing;
    the file pins how the growing noise enters the training covariance and a query's variance."""
    from study.surrogate.eval_kernels import kernel_auto

    model = json.loads(json.dumps(depth_entry["model"]))
    model["schema"]["version"] = 8
    gp = model["targets"]["asinh_dissipated_energy"]
    gp["kernel"] = _white_to_amplitude(gp["kernel"])
    U = np.asarray(model["X_train"], dtype=float)
    K = kernel_auto(gp["kernel"], U)
    K[np.diag_indices_from(K)] += float(gp.get("nugget", 1e-10))
    y = (np.asarray(gp["y_train"], dtype=float) - gp["y_mean"]) / gp["y_std"]
    gp["alpha_"] = np.linalg.solve(K, y).tolist()
    gp.pop("log_marginal_likelihood", None)  # (informative; no longer this kernel's)
    return model


def add_noise(conf: dict) -> dict:
    """The format-8 entry added to an existing file, every number already there kept."""
    return _add_entry(conf, "growing W_d noise (format 8)",
                      "physics prior with depth shift (format 7)", noise_model)  # fmt: skip


if __name__ == "__main__":
    import sys

    if "--surfaces" in sys.argv:  # add the format-5 fields, keeping every number already there
        conf = add_surfaces(json.loads(OUT.read_text()))
    elif "--flattening" in sys.argv:  # add the format-6 entry, keeping every number already there
        conf = add_flattening(json.loads(OUT.read_text()))
    elif "--depth" in sys.argv:  # add the format-7 entry, keeping every number already there
        conf = add_depth(json.loads(OUT.read_text()))
    elif "--noise" in sys.argv:  # add the format-8 entry, keeping every number already there
        conf = add_noise(json.loads(OUT.read_text()))
    else:
        conf = build()
    OUT.write_text(json.dumps(conf, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    print(f"wrote {OUT}")
