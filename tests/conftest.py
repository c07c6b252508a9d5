"""Fixtures shared by every test folder."""

from __future__ import annotations

import pytest


@pytest.fixture(params=["local", "ray"])
def parallel_executor(request):
    """Each parallel executor of ``toe_env.executor`` in turn, with 2 workers: local worker
    processes, then a local Ray instance (skipped without Ray). Tests that use it compare
    its results with a serial run's."""
    from toe_env.executor import LocalExecutor, RayExecutor

    if request.param == "ray":
        pytest.importorskip("ray")
        ex = RayExecutor("local", workers=2)
    else:
        ex = LocalExecutor(workers=2)
    with ex:
        yield ex
