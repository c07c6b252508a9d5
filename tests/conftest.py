"""Fixtures shared by every test folder."""

from __future__ import annotations

import errno
import os
from pathlib import Path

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


def _no_space(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.fixture
def full_disk(monkeypatch):
    """``full_disk(stage)``: from then on the atomic writer (toe_env/fileio.py) meets a full
    disk, ``OSError(ENOSPC)``, at ``stage``: ``"write"`` (its temporary file takes part of
    the data, then the error: text through ``Path.write_text``, figures through matplotlib's
    ``savefig``), ``"fsync"`` (the flush of the temporary file, where a file system that
    allocates late reports it) or ``"replace"`` (the rename over the target)."""
    def fill(stage: str) -> None:
        if stage == "write":
            from matplotlib.figure import Figure

            def write_text(self, data, *args, **kwargs):
                with open(self, "w") as f:
                    f.write(data[:len(data) // 2])
                _no_space()

            def savefig(self, fname, *args, **kwargs):
                Path(fname).write_bytes(b"\x89PNG\r\n\x1a\n")  # a PNG's first bytes
                _no_space()

            monkeypatch.setattr(Path, "write_text", write_text)
            monkeypatch.setattr(Figure, "savefig", savefig)
        elif stage in ("fsync", "replace"):
            monkeypatch.setattr(os, stage, _no_space)
        else:
            raise ValueError(f"no stage {stage!r}")
    return fill
