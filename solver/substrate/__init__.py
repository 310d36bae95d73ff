"""The elastic half-space: its surface compliance on the radial mesh (:mod:`~solver.substrate.axisym`,
ring kernel) and on the 2D grid (:mod:`~solver.substrate.fft2d`, Love's formula by FFT).
Units: gap-equation units (:mod:`solver.units`)."""
