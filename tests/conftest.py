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


@pytest.fixture(autouse=True, scope="session")
def _sb3_logs_in_pytest_tmp(tmp_path_factory):
    """Models built without a log folder (``tensorboard_log=None``, rl-zoo3's trials) make
    Stable-Baselines3 create an ``SB3-<date>`` folder in the system's temporary directory
    on every ``learn()``; point it at pytest's own temporary tree instead, so a test run
    leaves nothing behind."""
    mp = pytest.MonkeyPatch()
    mp.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3_logs")))
    yield
    mp.undo()
