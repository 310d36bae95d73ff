"""Helpers the real-process cluster tests share (test_cluster.py, test_cluster_faults.py):
``dask scheduler`` / ``dask worker`` processes on 127.0.0.1, and test certificates for TLS."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DASK = shutil.which(
    "dask", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
)
OPENSSL = shutil.which("openssl")
START_TIMEOUT_S = 90


def stop(proc: subprocess.Popen, sig: int = signal.SIGTERM) -> None:
    """``sig`` to the process group this test started (the CLI and its nannies), then SIGKILL."""
    if proc.poll() is not None:
        return
    pgid = os.getpgid(proc.pid)
    os.killpg(pgid, sig)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(pgid, signal.SIGKILL)
        proc.wait(timeout=10)


def wait_for(what: str, ready, procs: list[subprocess.Popen], logs: list[Path]):
    """Poll ``ready()`` until it is truthy; fail if a process exits or it takes too long."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < START_TIMEOUT_S:
        for p, log in zip(procs, logs, strict=True):
            if p.poll() is not None:
                pytest.fail(
                    f"{what}: a dask process exited ({p.returncode}):\n{log.read_text()[-3000:]}"
                )
        value = ready()
        if value:
            return value
        time.sleep(0.2)
    pytest.fail(f"{what}: not ready after {START_TIMEOUT_S} s")


class Processes:
    """Processes started in new sessions, each with a log file, stopped in reverse order."""

    def __init__(self, tmp: Path, env: dict):
        self.tmp, self.env = tmp, env
        self.procs: list[subprocess.Popen] = []
        self.logs: list[Path] = []

    def start(self, args: list[str], name: str) -> subprocess.Popen:
        log = self.tmp / f"{name}.log"
        self.logs.append(log)
        with log.open("w") as fh:  # the child keeps its own descriptor
            p = subprocess.Popen(
                args, env=self.env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True
            )
        self.procs.append(p)
        return p

    def scheduler(self, sched_file: Path, *extra: str) -> str:
        """Start ``dask scheduler`` (writing ``sched_file``) and return its address."""
        sched_file.unlink(missing_ok=True)
        self.start([DASK, "scheduler", "--no-dashboard", "--scheduler-file", str(sched_file),
                    *extra], f"scheduler-{len(self.procs)}")  # fmt: skip

        def address():
            try:
                return json.loads(sched_file.read_text())["address"]
            except (OSError, ValueError, KeyError):
                return None

        return self.wait("scheduler", address)

    def wait(self, what: str, ready):
        live = [(p, log) for p, log in zip(self.procs, self.logs, strict=True) if p.poll() is None]
        return wait_for(what, ready, [p for p, _ in live], [log for _, log in live])

    def stop_all(self) -> None:
        for p in reversed(self.procs):
            stop(p)


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (for a scheduler that must come back at the same one)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def make_certificates(tmp: Path) -> dict[str, Path]:
    """A test CA, a certificate for the cluster's processes and one for a client (both signed by
    the CA), and a rogue CA with a client certificate of its own (EC P-256 keys, 2 days valid).

    Returns paths: ``ca``, ``node_cert``, ``node_key``, ``client_cert``, ``client_key``,
    ``rogue_cert``, ``rogue_key``.
    """

    def ssl(*args):
        subprocess.run([OPENSSL, *args], cwd=tmp, check=True, capture_output=True, timeout=60)

    key = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    for ca in ("ca", "rogue-ca"):
        ssl("req", "-x509", *key, "-keyout", f"{ca}.key", "-out", f"{ca}.pem", "-days", "2",
            "-subj", f"/CN=ripple test {ca}")  # fmt: skip
    for name, ca in (("node", "ca"), ("client", "ca"), ("rogue", "rogue-ca")):
        ssl("req", *key, "-keyout", f"{name}.key", "-out", f"{name}.csr", "-subj", "/CN=127.0.0.1")
        ssl("x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.pem", "-CAkey", f"{ca}.key",
            "-CAcreateserial", "-out", f"{name}.pem", "-days", "2")  # fmt: skip
    out = {"ca": tmp / "ca.pem"}
    for name in ("node", "client", "rogue"):
        out[f"{name}_cert"] = tmp / f"{name}.pem"
        out[f"{name}_key"] = tmp / f"{name}.key"
    return out
