"""A run dir's ``command.txt`` records the command the user typed: a ``train`` run its own
command line, a run that ``compare`` trains (or resumes) compare's, also where the run
trains in a worker process, whose own command line is the worker's (issue 27).

No training: ``agents.train._learn`` is replaced by one that only reports the timesteps;
the worker process is stood for by an executor that runs each job in this process with
``sys.orig_argv`` set to a spawned worker's command line.
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

import pytest

from agents import train as train_mod
from agents.compare.pipeline import train_agents
from agents.train import TrainResult, train
from toe_env.executor import SerialExecutor

ENV = "ToeWalkerPlanar-v1"
USER = ["/venv/bin/python", "/venv/bin/toe-walker", "compare", "--env", ENV, "--budget",
        "tiny", "--out", "the report's folder"]
WORKER = ["/venv/bin/python", "-c", "from multiprocessing.spawn import spawn_main; "
          "spawn_main(tracker_fd=5, pipe_handle=7)", "--multiprocessing-fork"]


@pytest.fixture
def no_learning(monkeypatch):
    """Training writes a run's files and learns nothing (its total timesteps reached)."""
    def learn(run_dir, cfg, resume, progress, verbose):
        return TrainResult(run_dir, int(cfg["n_timesteps"]), 0.0)

    monkeypatch.setattr(train_mod, "_learn", learn)


class WorkerProcesses(SerialExecutor):
    """Each job as in a spawned worker process: with the worker's command line."""

    workers = 2

    def map(self, fn, jobs, *, desc=None, progress=True):
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(sys, "orig_argv", WORKER)
            return super().map(fn, jobs, desc=desc, progress=progress)


def _commands(run_dir: Path) -> list[str]:
    return (run_dir / "command.txt").read_text().splitlines()


def test_a_train_run_records_its_own_command(tmp_path, monkeypatch, no_learning):
    argv = ["/venv/bin/python", "/venv/bin/toe-walker", "train", "--env", ENV]
    monkeypatch.setattr(sys, "orig_argv", argv)
    rd = tmp_path / "run"
    train(ENV, "ppo", run_dir=rd, n_timesteps=64, progress=False)
    assert _commands(rd) == [shlex.join(argv)]


def test_a_run_compare_trains_in_a_worker_records_the_users_command(tmp_path, monkeypatch,
                                                                    no_learning):
    """The comparison's command line, not the worker's, when compare trains the run and
    again when a second compare resumes it (the run is cut off: no learning, no final
    files)."""
    monkeypatch.setattr(sys, "orig_argv", USER)
    for _ in range(2):
        runs = train_agents(ENV, "tiny", runs_root=tmp_path, n_seeds=1,
                            executor=WorkerProcesses(), progress=False)
    (run,) = runs.values()
    assert not run.reused
    assert _commands(run.run_dir) == [shlex.join(USER)] * 2
