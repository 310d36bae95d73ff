"""Shared fixtures."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def dask_client():
    """A real LocalCluster of 2 single-threaded worker processes (threads pinned as in a sweep)."""
    from study.sweep import close_client, start_client

    client, cluster = start_client(workers=2)
    yield client
    close_client(client, cluster)
