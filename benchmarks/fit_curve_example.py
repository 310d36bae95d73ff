"""The README's fit-curve example: writes ``examples/fit_curve_a2.csv`` from the solver, fits it
with ``ripple fit-curve`` and draws ``docs/figures/fit_curve_example.png``.

Run: ``python benchmarks/fit_curve_example.py`` (about 10 s).

The sample: a glass sphere (R = 2 mm) on a PDMS film (E* = 1 MPa, w = 0.05 J/m^2) moulded with
concentric ripples that give the seed's case A2's ripple (xi1 = 3.267, xi2 = -0.2178: a central
trough 0.58 um deep, wavelength 216 um). Its Tabor parameter (~4000 for eps = 0.4 nm) is far on
the zero-range side, so the record is Guduru's zero-range cycle
(:func:`solver.reference.analytic_cycle`), 200 rows each way, with the load noise of a load cell
(1% of the largest load) and a microscope's contact radius (1 um noise), a load offset of
20 uN and the stage's zero 3 um from where the sphere touches.
"""

from __future__ import annotations

from pathlib import Path

from _common import machine

from solver.params import seed_case
from study.cli import main
from study.fit_curve.synthetic import closed_form_record, ripple_geometry

ROOT = Path(__file__).resolve().parents[1]
CSV = ROOT / "examples" / "fit_curve_a2.csv"
PNG = ROOT / "docs" / "figures" / "fit_curve_example.png"
#: The sample and the truth the fit should find.
R, W, E = 2e-3, 0.05, 1e6
Z0, F0 = 3e-6, 2e-5

HEADER = """\
# A synthetic indentation record made by the solver (benchmarks/fit_curve_example.py), not a
# measurement: glass sphere R = 2 mm on rippled PDMS, E* = 1 MPa, w = 0.05 J/m^2, concentric
# ripple A = {a:.4g} m, wavelength {lam:.4g} m (the seed's case A2's xi1 = 3.267,
# xi2 = -0.2178); Guduru's zero-range cycle (solver.reference.analytic_cycle) with 1% load
# noise, 1 um contact-radius noise, load offset 20 uN, stage zero at 3 um.
# Stage displacement positive towards the sample; load compressive positive.
"""


def write_example() -> tuple[float, float]:
    """Write the CSV; its ``(amplitude, wavelength)`` in metres."""
    s = seed_case("A2")
    geom = ripple_geometry(s.xi1, s.xi2, R, W, E)
    m = closed_form_record(
        geom, w=W, e=E, z0=Z0, f0=F0, n=200, depth=1.5, noise=0.01, seed=27,
        contact_radius=True, c_noise_m=1e-6,
    )  # fmt: skip
    rows = [
        f"{z * 1e6:.5f},{f * 1e3:.6f},{c * 1e6:.3f}" for z, f, c in zip(m.z, m.f, m.c, strict=True)
    ]
    text = HEADER.format(a=geom.amplitude_m, lam=geom.wavelength_m)
    CSV.write_text(text + "displacement_um,load_mN,contact_radius_um\n" + "\n".join(rows) + "\n")
    return geom.amplitude_m, geom.wavelength_m


def main_() -> int:
    print(machine())
    a, lam = write_example()
    print(f"wrote {CSV.relative_to(ROOT)}: amplitude {a:.4g} m, wavelength {lam:.4g} m")
    args = ["fit-curve", str(CSV.relative_to(ROOT)), "--radius", f"{R:g}", "--amplitude",
            f"{a:.4g}", "--wavelength", f"{lam:.4g}", "--plot", str(PNG.relative_to(ROOT))]  # fmt: skip
    print("ripple " + " ".join(args[:1] + args[1:]))
    return main(args)


if __name__ == "__main__":
    raise SystemExit(main_())
