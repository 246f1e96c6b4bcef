"""Fixtures every part of the suite shares."""

from __future__ import annotations

from collections.abc import Iterator

import pytest


@pytest.fixture
def dask_scheduler() -> Iterator[str]:
    """The address of a loopback Dask cluster (one in-process worker, two threads, tcp), the
    stand-in for a real cluster in the tests that a Dask run gives the local numbers."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=2,
        processes=False,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        yield cluster.scheduler_address
