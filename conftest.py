"""Pytest's root configuration: one thread per math library before anything imports numpy or numba.

The default run collects ``tests/`` and the doctests of ``solver/``; numba reads
``NUMBA_NUM_THREADS`` when it is imported and again when it compiles.  Pinned here, before either,
its value never changes within the test process: set later (by the first module that pins the
environment) a doctest compiling a kernel afterwards saw 2 at import and 1 at launch, and numba
refused ("Cannot set NUMBA_NUM_THREADS to a different value once the threads have been launched").
"""

from solver.threads import pin_environment

pin_environment()
