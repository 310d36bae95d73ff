"""Shared set-up of the benchmarks: one thread per process, machine description."""

from __future__ import annotations

import os
import platform

from solver.threads import pin_environment

# one thread per math library, before a benchmark imports numpy (the first import of every script)
pin_environment()


def machine() -> str:
    """CPU model, core count and Python version, for quoting timings."""
    model = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}"
