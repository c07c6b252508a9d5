"""toe_env/executor.py, the agents' executor: the same jobs give the same results, in job
order, on every executor."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from toe_env.executor import (
    ExecutorError,
    LocalExecutor,
    SerialExecutor,
    make_executor,
)


def _train_tiny_net(seed: int) -> tuple[int, int, list[float]]:
    """A small seeded torch training run: its weights depend on the seed, on the job
    running alone and on float summation order, so a job run differently shows."""
    import torch

    torch.manual_seed(seed)
    net = torch.nn.Sequential(torch.nn.Linear(8, 32), torch.nn.Tanh(), torch.nn.Linear(32, 1))
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    x = torch.randn(256, 8)
    y = torch.sin(x.sum(dim=1, keepdim=True))
    for _ in range(20):
        opt.zero_grad()
        loss = ((net(x) - y) ** 2).mean()
        loss.backward()
        opt.step()
    weights = torch.cat([p.detach().flatten() for p in net.parameters()]).numpy()
    return seed, torch.get_num_threads(), weights.astype(float).tolist()


def _fail_on_three(i: int) -> int:
    if i == 3:
        raise ValueError("three is bad")
    return i


JOBS = [5, 1, 4, 2, 3, 0]


@pytest.fixture(scope="module")
def serial_results():
    return SerialExecutor().map(_train_tiny_net, JOBS, progress=False)


def test_serial_results_are_in_job_order_and_seed_dependent(serial_results):
    assert [r[0] for r in serial_results] == JOBS
    assert all(r[1] == 1 for r in serial_results)  # one torch thread inside every job
    w = [np.array(r[2]) for r in serial_results]
    assert not np.array_equal(w[0], w[1])


def test_serial_executor_restores_the_callers_thread_count():
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        SerialExecutor().map(_train_tiny_net, [0], progress=False)
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def test_local_executor_matches_serial(serial_results):
    with LocalExecutor(workers=2) as ex:
        results = ex.map(_train_tiny_net, JOBS, progress=False)
        assert ex.map(_train_tiny_net, [], progress=False) == []
    assert results == serial_results


def test_ray_executor_matches_serial(serial_results):
    ray = pytest.importorskip("ray")
    from ray import cloudpickle

    from toe_env.executor import RayExecutor

    # This test module is not importable in Ray's workers: send its functions by value.
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    try:
        with RayExecutor("local", workers=2) as ex:
            results = ex.map(_train_tiny_net, JOBS, progress=False)
            with pytest.raises(ValueError, match="three is bad") as err:
                ex.map(_fail_on_three, [0, 1, 2, 3], progress=False)
            assert "in job 3 of the executor's map: 3" in "".join(err.value.__notes__)
        assert not ray.is_initialized()
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert results == serial_results


@pytest.mark.parametrize("ex", [SerialExecutor, lambda: LocalExecutor(workers=2)])
def test_a_failing_job_raises_its_own_exception_noted_with_the_job(ex):
    with ex() as e, pytest.raises(ValueError, match="three is bad") as err:
        e.map(_fail_on_three, [0, 1, 2, 3, 4], progress=False)
    assert "in job 3 of the executor's map: 3" in "".join(err.value.__notes__)


def _note_pid_and_sleep(marker: str) -> None:
    """A long job that first writes its worker's pid to ``marker``."""
    Path(marker).write_text(str(os.getpid()))
    time.sleep(300)


# A parent that runs _note_pid_and_sleep in one local worker (argv: tests folder, marker,
# start method).
_PARENT = r"""
import sys
sys.path.insert(0, sys.argv[1])
from test_executor import _note_pid_and_sleep
from toe_env.executor import LocalExecutor
with LocalExecutor(1, start_method=sys.argv[3]) as ex:
    ex.map(_note_pid_and_sleep, [sys.argv[2]], progress=False)
"""


def _running(pid: int) -> bool:
    """``pid`` exists and is not a zombie (an orphan whose new parent never reaps it)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False
    except OSError:  # no /proc
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True


@pytest.mark.parametrize("start_method", ["spawn", "forkserver"])
def test_workers_end_when_their_parent_is_killed(tmp_path, start_method):
    """kill -9 of the process running the executor (compare's) ends its workers too, within
    seconds, instead of leaving them training on with the run lock (issue 27)."""
    marker = tmp_path / "worker.pid"
    parent = subprocess.Popen([sys.executable, "-c", _PARENT, str(Path(__file__).parent),
                               str(marker), start_method],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    worker = None
    try:
        deadline = time.time() + 120
        while not (marker.exists() and marker.read_text()):
            assert parent.poll() is None, parent.communicate()
            assert time.time() < deadline, "the worker never started its job"
            time.sleep(0.1)
        worker = int(marker.read_text())
        assert _running(worker)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.time() + 5
        while _running(worker) and time.time() < deadline:
            time.sleep(0.1)
        assert not _running(worker), f"worker {worker} outlived its parent by 5 s"
    finally:
        parent.kill()
        if worker is not None and _running(worker):
            os.kill(worker, signal.SIGKILL)


def test_make_executor_picks_by_flags():
    assert isinstance(make_executor(None, 1), SerialExecutor)
    ex = make_executor(None, 3)
    assert isinstance(ex, LocalExecutor) and ex.workers == 3
    for bad in (0, -2, 1.5, True, "2"):
        with pytest.raises(ExecutorError, match="--workers must be a positive integer"):
            make_executor(None, bad)
    with pytest.raises(ExecutorError, match="start_method"):
        LocalExecutor(2, start_method="fork")


def test_missing_ray_names_the_install_command(monkeypatch):
    from toe_env.executor import RayExecutor

    monkeypatch.setitem(sys.modules, "ray", None)  # makes `import ray` raise ImportError
    with pytest.raises(ImportError, match=r'pip install "\.\[ray\]"'):
        RayExecutor("local")


def _figures(out) -> dict:
    """What a comparison reports: the per-policy, per-bin summary, the statistics across
    seeds and every episode."""
    import json

    return {"summary": json.loads((out / "summary.json").read_text())["summary"],
            "aggregate": json.loads((out / "aggregate.json").read_text()),
            "episodes": (out / "episodes.csv").read_text()}


@pytest.mark.slow
def test_compare_gives_the_same_figures_in_this_process_and_on_ray(tmp_path):
    """`compare --budget tiny --seeds 2`: serial (--workers 1) and on a local Ray instance,
    from scratch each, write the same summary, statistics across seeds and episodes."""
    pytest.importorskip("ray")
    from toe_env.cli import main

    args = ["compare", "--env", "ToeWalkerPlanar-v1", "--budget", "tiny", "--seeds", "2",
            "--no-progress"]
    serial, on_ray = tmp_path / "serial", tmp_path / "ray"
    assert main([*args, "--workers", "1", "--runs-root", str(serial / "runs"),
                 "--out", str(serial / "report")]) == 0
    assert main([*args, "--ray", "local", "--workers", "2", "--runs-root",
                 str(on_ray / "runs"), "--out", str(on_ray / "report")]) == 0
    a, b = _figures(serial / "report"), _figures(on_ray / "report")
    assert {r["policy"] for r in a["summary"]} >= {"PPO seed 0 (2048 steps)",
                                                    "PPO seed 1 (2048 steps)"}
    groups = [r["policy"] for r in a["aggregate"]["rows"]][-2:]  # (the residual rung last)
    assert groups[0] == "PPO (2 seeds)" and groups[1].startswith("PPO residual on ")
    assert groups[1].endswith(" (2 seeds)")
    assert a == b


def test_compare_flags_for_the_executor_are_checked(monkeypatch, capsys, tmp_path):
    from toe_env.cli import main

    base = ["compare", "--budget", "tiny", "--no-progress", "--runs-root", str(tmp_path)]
    for bad in (["--workers", "0"], ["--seeds", "0"], ["--seeds", "x"]):
        with pytest.raises(SystemExit) as exit_:
            main([*base, *bad])
        assert exit_.value.code == 2
        assert bad[0] in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "ray", None)  # Ray not installed
    assert main([*base, "--ray", "local"]) == 2
    assert 'pip install ".[ray]"' in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # refused before anything ran


@pytest.mark.slow
def test_compare_json_from_worker_processes_is_one_document(tmp_path):
    """With --json, stdout holds the JSON document alone, also when the jobs run in worker
    processes (whose stdout is the terminal's, not the parent's redirected one)."""
    import json
    import os
    import subprocess

    repo = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(repo), *filter(None, [os.environ.get("PYTHONPATH")])])}
    proc = subprocess.run(
        [sys.executable, "-m", "toe_env.cli", "compare", "--env", "ToeWalkerPlanar-v1",
         "--budget", "tiny", "--workers", "2", "--no-progress", "--json",
         "--runs-root", str(tmp_path / "runs"), "--out", str(tmp_path / "report")],
        capture_output=True, text=True, env=env, timeout=900, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads(proc.stdout)
    assert doc["aggregate"][-2]["policy"] == "PPO (1 seed)"  # (the residual rung last)
    assert doc["aggregate"][-1]["policy"].startswith("PPO residual on ")
    assert "[compare] training PPO seed 0" in proc.stderr


# --------------------------------------------------------------------------------------
# The hand-tuning grid goes through the same executor.

TUNE: dict[str, Any] = dict(env_id="ToeWalkerPlanar-v1", n_coarse=3, n_fine=2, n_per_bin=1, progress=False)


def _tuned(doc: dict) -> dict:
    """A tune-heights document without its wall time."""
    return {k: v for k, v in doc.items() if k != "seconds"}


@pytest.fixture(scope="module")
def tuned_serially() -> dict:
    from agents.hand_tuning import tune_heights

    return _tuned(tune_heights(**TUNE, executor=SerialExecutor()))


def test_tuning_tries_every_height_as_one_job_of_the_executor(tuned_serially):
    from agents.hand_tuning import tune_heights

    class Counting(SerialExecutor):
        jobs: list = []

        def map(self, fn, jobs, **kw):
            jobs = list(jobs)
            self.jobs += jobs
            return super().map(fn, jobs, **kw)

    ex = Counting()
    assert _tuned(tune_heights(**TUNE, executor=ex)) == tuned_serially
    # the search's jobs on the fitting episodes, then one per distinct height found
    # (global, per slope) on the validation episodes
    n = tuned_serially["n_heights_tried"]
    search, validation = ex.jobs[:n], ex.jobs[n:]
    assert len({(j.toe, j.arch) for j in search}) == len(search)  # each height once
    assert all(len(j.conditions) == tuned_serially["tuning_set"]["n_conditions"]
               for j in search)
    found = {(h["toe"], h["arch"]) for h in [tuned_serially["global"],
                                             *tuned_serially["per_slope"]]}
    assert sorted(((j.toe, j.arch) for j in validation), key=str) == sorted(found, key=str)
    assert all([c.seed for c in j.conditions] == tuned_serially["validation"]["seeds"]
               for j in validation)


@pytest.mark.slow
def test_tuning_gives_the_same_heights_in_parallel(tuned_serially, parallel_executor):
    from agents.hand_tuning import tune_heights

    assert _tuned(tune_heights(**TUNE, executor=parallel_executor)) == tuned_serially


@pytest.mark.slow
def test_tune_heights_command_takes_the_executor_flags(tmp_path, capsys):
    import json

    from toe_env.cli import main

    base = ["tune-heights", "--env", "ToeWalkerPlanar-v1", "--n-coarse", "3", "--n-fine", "2",
            "--n-per-bin", "1", "--no-progress"]
    docs = []
    for workers in ("1", "2"):
        out = tmp_path / f"w{workers}.json"
        assert main([*base, "--workers", workers, "--out", str(out)]) == 0
        docs.append(_tuned(json.loads(out.read_text())))
    assert docs[0] == docs[1]
    with pytest.raises(SystemExit) as exit_:
        main([*base, "--workers", "0", "--out", str(tmp_path / "x.json")])
    assert exit_.value.code == 2 and "--workers" in capsys.readouterr().err
