"""A stage spring between the stage and the sphere (solver.path.loading): load control, finite
stiffness, the stability of every state with the spring, and the energy of its jumps."""

import itertools
import math

import numpy as np
import pytest

from solver.params import Scene, seed_case
from solver.path.loading import Scratch, StageFollower
from solver.run import run_point
from solver.settings import Settings
from solver.status import NO_LOOP
from solver.surface import Scene2D
from solver.units import stiffness_to_bem

_cache: dict = {}


def run(scene, k, **kw):
    key = (repr(scene), k, tuple(sorted(kw.items())))
    if key not in _cache:
        _cache[key] = run_point(scene, Settings(stiffness=k, **kw))
    return _cache[key]


def sampling_bound(r) -> float:
    """How far the retraction's smallest sampled force may lie above the branch's true minimum:
    a grid minimum of a smooth F(Delta) misses it by at most F'' h^2 / 8 (h the sample spacing
    there, F'' from the second differences beside it), with a factor 2 for F'' varying."""
    f, x = r.retraction.force, r.retraction.delta
    i = int(np.argmin(f))
    i = min(max(i, 1), len(f) - 2)
    h = max(abs(x[i + 1] - x[i]), abs(x[i] - x[i - 1]))
    f2 = abs((f[i + 1] - f[i]) / (x[i + 1] - x[i]) - (f[i] - f[i - 1]) / (x[i] - x[i - 1]))
    f2 /= 0.5 * abs(x[i + 1] - x[i - 1])
    return 2.0 * f2 * h**2 / 8.0 + 1e-7


def test_settings_stiffness_field_and_records():
    with pytest.raises(ValueError, match="stiffness"):
        Settings(stiffness=-1.0)
    with pytest.raises(ValueError, match="branches"):
        Settings(branches="some")
    # displacement control leaves no trace in stored settings (old stores resume unchanged)
    assert "stiffness" not in Settings().to_dict()
    assert Settings(stiffness=2.0).to_dict()["stiffness"] == 2.0
    assert Settings.from_dict(Settings(stiffness=0.0).to_dict()).stiffness == 0.0
    # the BEM's spring: F = K (S - Delta) in Guduru units is ENERGY_PER_FD F = K' (S - D)
    assert stiffness_to_bem(1.0, 2.0) == pytest.approx(
        (9 * math.pi / 8) * (4 / (9 * math.pi)) ** (2 / 3) / 2.0, rel=1e-15
    )
    with pytest.raises(ValueError, match="radial mesh"):
        run_point(Scene2D(Scene(3.0, 0.05, 1.0), "waviness"), Settings(stiffness=1.0))


def test_smooth_sphere_load_control_same_pull_off_detaches_earlier():
    sc = Scene(0.0, 0.0, 1.0)
    dc, lc = run(sc, math.inf), run(sc, 0.0)
    assert dc.converged and lc.converged
    # The largest tension is the force minimum of one branch, where k_D = 0: held under both
    # controls.  Load control locates it by bisection, displacement control samples it on the
    # schedule, which can only miss it upwards, by the sampling bound.
    tol = sampling_bound(dc)
    assert dc.pull_off_force - 1e-7 <= lc.pull_off_force <= dc.pull_off_force + tol
    # Detached at the force minimum (the fold of F), not at the fold in Delta where
    # displacement control lets go: earlier on the way out, by most of the tensile branch.
    dc_detach = dc.jumps[-1].d_before
    lc_detach = lc.retraction.d[-1]
    assert lc_detach > dc_detach + 0.5
    d_min_force = dc.retraction.d[int(np.argmin(dc.retraction.force))]
    assert abs(lc_detach - d_min_force) <= dc.resolution["d_d"]
    # No loop under load control: W_d null with its reason
    assert math.isnan(lc.dissipated_energy) and NO_LOOP in lc.warning_codes
    assert lc.summary()["dissipated_energy"] is None and lc.summary()["stiffness"] == 0.0
    # The detachment is recorded at the load it happened under: the last held state's, plus at
    # most half a smallest step's rise of F by the quadratic model at the fold of F, where
    # dF/dD = 0 (a rise ~F'' dD_min^2 ~1e-7 here); 1e-6 covers it.
    assert lc.jumps[-1].force_after == pytest.approx(-lc.pull_off_force, abs=1e-6)


@pytest.mark.parametrize("case", ["A2", pytest.param("A3", marks=pytest.mark.slow), "A4"])
def test_rippled_load_control_pull_off_at_most_displacement_control(case):
    sc = seed_case(case)
    dc, lc = run(sc, math.inf), run(sc, 0.0)
    assert dc.converged and lc.converged
    # Under load control a state must also hold dF/dD > 0: a subset of the states displacement
    # control can hold, so its largest tension is no larger (up to the schedule's sampling).
    assert lc.pull_off_force <= dc.pull_off_force + sampling_bound(dc)


def test_stiffness_ladder_between_load_and_displacement_control():
    # A2: K from load control to displacement control.  F_c: at a branch's force minimum
    # k_D = 0, so any K > 0 holds it: F_c(K > 0) is displacement control's wherever the walk
    # reaches that branch (here at every K), load control's is the branch's fold itself.  W_d
    # grows as the spring softens: every jump is taken at a stage fold, earlier and farther.
    sc = seed_case("A2")
    ks = [0.0, 0.1, 1.0, 10.0, math.inf]
    rs = [run(sc, k) for k in ks]
    assert all(r.converged for r in rs)
    fc = [r.pull_off_force for r in rs]
    tol = sampling_bound(rs[-1])
    assert all(fc[0] - tol <= f <= fc[-1] + tol for f in fc[1:])
    wd = [r.dissipated_energy for r in rs[1:]]
    assert all(a > b for a, b in itertools.pairwise(wd))
    for r, k in zip(rs[1:-1], ks[1:-1], strict=True):
        # the stage positions: S = Delta + F / K, and the cycle closes on its start
        # (S is computed from Delta and F: agreement to round-off, allclose's default 1e-7 rel)
        np.testing.assert_allclose(r.approach.stage, r.approach.delta + r.approach.force / k)
        # the retraction ends at the start's control, found by a root in D to ROOT_G = 1e-9 of
        # the control (relative): the stage agrees to ~1e-9; 1e-8 leaves a factor 10
        assert r.retraction.stage[-1] == pytest.approx(r.approach.stage[0], abs=1e-8)
        assert "stage" in r.to_dict()["approach"] and "stage" in r.to_dict()["jumps"][0]
    assert "stage" not in rs[-1].to_dict()["approach"]


@pytest.mark.parametrize("case,k", [("A2", 1.0), ("A4", 0.3), (None, 3.0)])
def test_energy_released_by_the_jumps_is_the_loop_area(case, k):
    # The stage's work over a closed cycle, the loop of F dS (equal to that of F dDelta: F dF
    # telescopes), is the combined energy the jumps released.  The loop is a trapezoid sum
    # (error O(h^2) on each branch) and a jump is taken at a control bounded within half a
    # smallest step's rise of its fold: 0.5% covers both (measured 0.006%-0.2%).
    sc = seed_case(case) if case else Scene(0.0, 0.0, 1.0)
    r = run(sc, k)
    assert r.converged and r.n_jumps >= 2
    released = sum(j.dissipated_energy for j in r.jumps)
    assert all(j.dissipated_energy > 0 for j in r.jumps)
    assert released == pytest.approx(r.dissipated_energy, rel=5e-3)


def test_every_state_is_stable_with_the_spring(monkeypatch):
    # An independent certificate: the dense Hessian of the combined energy in (u, D),
    # [[S + diag(A P'), A P'], [(A P')^T, sum(A P') + K']], is positive definite at every
    # recorded state (but the load-controlled start, which no load holds).
    seen: list[float] = []
    orig = StageFollower._record

    def record(self, track, st, direction):
        if isinstance(track, Scratch):  # a descent's passage, not a recorded state
            return orig(self, track, st, direction)
        w = self.sys.area * st.dp
        n = w.size
        m = np.empty((n + 1, n + 1))
        m[:n, :n] = self.sys.hessian(st.dp)
        m[:n, n] = m[n, :n] = w
        m[n, n] = w.sum() + self.k
        seen.append(float(np.linalg.eigvalsh(m)[0]))
        return orig(self, track, st, direction)

    monkeypatch.setattr(StageFollower, "_record", record)
    r = run_point(seed_case("A2"), Settings(stiffness=0.5))
    assert r.converged and len(seen) == len(r.approach) + len(r.retraction)
    assert min(seen) > 0.0
    seen.clear()
    r = run_point(Scene(0.0, 0.0, 1.0), Settings(stiffness=0.0))
    assert r.converged and seen[0] < 0.0 and min(seen[1:]) > 0.0


def test_cli_stiffness_curves_and_branches(capsys, tmp_path):
    # `ripple case A2 --stiffness K --branches all --curves --json` prints what the API computes,
    # the stage arrays and the equilibrium object; --plot draws it; a negative K is one line.
    import json

    from study.cli import main

    png = tmp_path / "a2.png"
    rc = main(["case", "A2", "--stiffness", "1", "--branches", "all", "--curves", "--json",
               "--plot", str(png)])  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    r = run_point(seed_case("A2"), Settings(stiffness=1.0, branches="all",
                                            pressure_at=(-2.0, -1.0, 1.0, 2.0)))  # fmt: skip
    assert rc == 0 and out["stiffness"] == 1.0
    assert out["pull_off_force"] == pytest.approx(r.pull_off_force, rel=1e-12)
    assert out["dissipated_energy"] == pytest.approx(r.dissipated_energy, rel=1e-12)
    for key in ("approach", "retraction"):
        assert {"delta", "force", "contact_radius", "stage"} <= set(out[key])
    eq = out["equilibrium"]
    assert {"delta", "force", "contact_radius", "stable"} <= set(eq)
    assert len(eq["delta"]) == len(r.equilibrium) and png.stat().st_size > 10_000
    rc = main(["case", "A2", "--stiffness", "inf", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and "stiffness" not in out and "approach" not in out
    with pytest.raises(SystemExit):
        main(["case", "A2", "--stiffness", "-1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "stiffness" in err[0]


@pytest.mark.slow
def test_stage_spring_on_the_moving_mesh():
    # mu = 5 (the JKR side's moving mesh): the walk and the jumps' descents rebuild the mesh as
    # the path does; load control holds the smooth sphere's force minimum (F_c as displacement
    # control's within its sampling) and with a spring the jumps release the loop area (0.5%, as
    # above; measured 0.09%).
    sc = Scene(0.0, 0.0, 5.0)
    dc, lc, k1 = run(sc, math.inf), run(sc, 0.0), run(sc, 1.0)
    assert dc.converged and lc.converged and k1.converged and k1.resolution["n_remesh"] > 0
    assert dc.pull_off_force - 1e-7 <= lc.pull_off_force <= dc.pull_off_force + sampling_bound(dc)
    released = sum(j.dissipated_energy for j in k1.jumps)
    assert released == pytest.approx(k1.dissipated_energy, rel=5e-3)
    assert k1.dissipated_energy > dc.dissipated_energy


def test_sweep_spec_run_stiffness():
    # [run] stiffness reaches every point's Settings (and so the store's settings record);
    # displacement control leaves the canonical form of earlier studies as it was.
    from study.spec import SweepSpec

    axes = {"xi1": [3.0], "xi2": [0.0, 0.05], "mu": [1.0]}
    spec = SweepSpec.from_dict({"axes": axes, "run": {"delta_max": 1.0, "stiffness": 0.5}})
    assert spec.settings().stiffness == 0.5 and spec.settings().to_dict()["stiffness"] == 0.5
    assert spec.to_dict()["run"] == {"delta_max": 1.0, "stiffness": 0.5}
    assert SweepSpec.from_json(spec.canonical_json()).stiffness == 0.5
    plain = SweepSpec.from_dict({"axes": axes})
    assert "stiffness" not in plain.canonical_json() and math.isinf(plain.settings().stiffness)
    with pytest.raises(ValueError, match=r"run\.stiffness"):
        SweepSpec.from_dict({"axes": axes, "run": {"stiffness": -1.0}})
    with pytest.raises(ValueError, match="once"):
        SweepSpec.from_dict({"axes": axes, "run": {"stiffness": 1.0}, "solver": {"stiffness": 2.0}})


def test_spring_instability_threshold_where_displacement_control_is_reversible():
    # mu = 0.5: no fold under displacement control (no jumps, no loop), but a spring softer than
    # the steepest tensile stiffness of the force curve, K' < max(-k_D) with k_D = (9 pi/8) dF/dD,
    # is unstable there (the AFM snap-in): the stability criterion K' + k_D > 0 decides.
    # The criterion from the path's own F(D) by differences on the schedule, which sample the
    # peak of -k_D and can only miss it low (measured: jumps still at 1.03x the estimate, none
    # at 1.1x): 0.8x of it must jump in and out, 1.25x must not.
    from solver.units import ENERGY_PER_FD

    sc = Scene(0.0, 0.0, 0.5)
    dc = run(sc, math.inf)
    assert dc.converged and dc.n_jumps == 0
    br = dc.retraction
    k_d = ENERGY_PER_FD * np.gradient(br.force, br.d)
    k_crit = float(np.max(-k_d))  # BEM units; K in Guduru units by the inverse conversion
    k_guduru = k_crit / stiffness_to_bem(1.0, sc.mu)
    soft, stiff = run(sc, 0.8 * k_guduru), run(sc, 1.25 * k_guduru)
    assert soft.converged and stiff.converged
    assert soft.n_jumps == 2 and soft.dissipated_energy > 1e-4
    assert stiff.n_jumps == 0 and abs(stiff.dissipated_energy) < 1e-4
