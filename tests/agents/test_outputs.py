"""Outputs of tune-heights, evaluate and compare: checked before any work, locked for a
whole compare, written so that a failure at the end keeps what was computed; and the one
integrity check of a saved model used by SB3Policy and compare's reuse check (planar env,
tiny runs).

"Before any work" is made visible by replacing the first piece of work of each command
(the tuning rollouts, the evaluation rollouts, compare's tune stage) with a function that
fails the test if it is called.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

from agents import evaluate as evaluate_mod
from agents import hand_tuning
from agents.compare import pipeline as compare_mod
from agents.fileio import OutputPathError, write_json
from agents.policies.sb3 import SB3Policy
from agents.rundir import checkpoints
from agents.train import train
from toe_env.cli import main

ENV = "ToeWalkerPlanar-v1"
REPO = Path(__file__).resolve().parents[2]
#: A folder no process can create anything in, root included (sysfs refuses mkdir).
UNWRITABLE = Path("/sys/toe-walker-test/out")


def _no_work(*args, **kwargs):
    raise AssertionError("the work started before the output path was checked")


def _bad_outputs(tmp_path: Path) -> dict[str, Path]:
    """Output folders that cannot be written, by kind."""
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    cases = {"a file": a_file, "under a file": a_file / "sub" / "out",
             "a name too long": tmp_path / ("d" * 300)}
    try:
        UNWRITABLE.mkdir(parents=True)
    except OSError:
        cases["unwritable"] = UNWRITABLE
    else:
        UNWRITABLE.rmdir()
    return cases


def _one_error_line(err: str, flag: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert flag in lines[0] and "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize("kind", ["a file", "under a file", "unwritable", "a name too long"])
@pytest.mark.parametrize("command", ["tune-heights", "evaluate", "compare"])
def test_unwritable_out_is_named_before_any_work(command, kind, tmp_path, monkeypatch, capsys):
    cases = _bad_outputs(tmp_path)
    if kind not in cases:
        pytest.skip("no unwritable folder on this machine")
    out = cases[kind]
    if command == "tune-heights" and kind == "a file":
        out = tmp_path / "folder"       # tune-heights writes a file: a folder is the wrong kind
        out.mkdir()
    elif command == "tune-heights":
        out = out / "heights.json"
    monkeypatch.setattr(hand_tuning, "rollout", _no_work)
    monkeypatch.setattr(evaluate_mod, "run_policy", _no_work)
    monkeypatch.setattr(compare_mod, "tune", _no_work)
    argv = [command, "--env", ENV, "--out", str(out), "--no-progress",
            "--runs-root", str(tmp_path / "runs")]
    if command == "evaluate":
        argv += ["--policy", "paper"]
    if command == "compare":
        argv += ["--budget", "tiny"]
    assert main(argv) == 2
    _one_error_line(capsys.readouterr().err, "--out")


@pytest.mark.parametrize("command", ["tune-heights", "evaluate", "compare"])
def test_unwritable_runs_root_is_named_before_any_work(command, tmp_path, monkeypatch, capsys):
    runs = tmp_path / "a_file"
    runs.write_text("x")
    monkeypatch.setattr(hand_tuning, "rollout", _no_work)
    monkeypatch.setattr(evaluate_mod, "run_policy", _no_work)
    monkeypatch.setattr(compare_mod, "tune", _no_work)
    argv = [command, "--env", ENV, "--runs-root", str(runs), "--no-progress"]
    if command == "evaluate":
        argv += ["--policy", "paper"]
    if command == "compare":
        argv += ["--budget", "tiny"]
    assert main(argv) == 2
    _one_error_line(capsys.readouterr().err, "--runs-root")


def test_compare_with_out_writable_but_its_training_folder_not(tmp_path, monkeypatch, capsys):
    runs = tmp_path / "runs"
    runs.mkdir()
    (runs / "compare").write_text("x")     # the training runs go to RUNS/compare/ENV-tiny
    monkeypatch.setattr(compare_mod, "tune", _no_work)
    assert main(["compare", "--env", ENV, "--budget", "tiny", "--out", str(tmp_path / "rep"),
                 "--runs-root", str(runs), "--no-progress"]) == 2
    _one_error_line(capsys.readouterr().err, "--runs-root")


def test_second_compare_on_the_same_out_is_refused_before_any_work(tmp_path, monkeypatch,
                                                                    capsys):
    """A compare holding --out (another process) makes a second one stop at once, with
    the holder named, leaving the first one's files as they are."""
    out = tmp_path / "report"
    out.mkdir()
    tuned = out / compare_mod.TUNED_FILE
    tuned.write_text('{"first": true}\n')
    holder = subprocess.Popen(
        [sys.executable, "-c",
         ("import sys, time; from agents.fileio import RunLock; "
          "RunLock(sys.argv[1]).acquire(); print('held', flush=True); time.sleep(60)"),
         str(out)], stdout=subprocess.PIPE, text=True, cwd=REPO,
        env={**os.environ, "PYTHONPATH": str(REPO)})
    try:
        assert holder.stdout.readline().strip() == "held"
        monkeypatch.setattr(compare_mod, "tune", _no_work)
        assert main(["compare", "--env", ENV, "--budget", "tiny", "--out", str(out),
                     "--runs-root", str(tmp_path / "runs"), "--no-progress"]) == 2
        line = _one_error_line(capsys.readouterr().err, str(out))
        assert f"pid {holder.pid}" in line
        assert tuned.read_text() == '{"first": true}\n'
    finally:
        holder.kill()
        holder.wait()


def _hold(folder: Path, seconds: float) -> subprocess.Popen:
    """Another process that holds ``folder``'s RunLock for ``seconds``, then ends; returned
    once it holds it."""
    holder = subprocess.Popen(
        [sys.executable, "-c",
         ("import sys, time; from agents.fileio import RunLock; "
          "RunLock(sys.argv[1]).acquire(); print('held', flush=True); "
          "time.sleep(float(sys.argv[2]))"),
         str(folder), str(seconds)], stdout=subprocess.PIPE, text=True, cwd=REPO,
        env={**os.environ, "PYTHONPATH": str(REPO)})
    assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
    return holder


def _waited_for(out: str, run_dir: Path, holder: subprocess.Popen) -> None:
    """``out`` says, once, which run dir it waited for and who held it, and then that it
    was still waiting."""
    first = [ln for ln in out.splitlines() if ln.startswith("[compare] waiting for")]
    assert len(first) == 1, out
    assert str(run_dir) in first[0] and f"pid {holder.pid}" in first[0]
    assert "RunLock(sys.argv[1]).acquire()" in first[0]        # the holder's command line
    assert f"[compare] still waiting for {run_dir}" in out


def test_a_training_job_waits_for_a_run_dir_another_compare_holds(tmp_path, monkeypatch,
                                                                  capsys):
    """Two compares on one --runs-root share run dirs: a job whose run dir another live
    process holds waits for it, then decides (reuse, resume, train) on what it finds."""
    from agents import fileio
    from agents.train import TrainResult

    monkeypatch.setattr(fileio, "WAIT_NOTE_EVERY", 0.3)
    rd = tmp_path / "ppo_seed0"
    decided = []

    def train_or_reuse(env_id, algo, run_dir, n, *args):
        decided.append((time.monotonic(), holder.poll()))
        return TrainResult(run_dir, n, 0.0), True

    monkeypatch.setattr(compare_mod, "_train_or_reuse", train_or_reuse)
    holder = _hold(rd, 1.0)
    try:
        start = time.monotonic()
        run = compare_mod.train_one(compare_mod.TrainJob(ENV, "ppo", 0, rd, 512, False, False))
    finally:
        holder.kill()
        holder.wait()
    assert run.reused and run.run_dir == rd
    # (decided after the holder let go: it had ended by then)
    assert len(decided) == 1 and decided[0][0] - start >= 0.9 and decided[0][1] is not None
    _waited_for(capsys.readouterr().err, rd, holder)   # (a job's messages go to stderr)


def test_compare_waits_for_a_run_dir_another_process_holds_before_evaluating(
        tmp_path, monkeypatch, capsys):
    """The run dirs compare locks around its evaluation: one another live process holds is
    waited for, not an error halfway."""
    from agents import fileio
    from agents.fileio import RunLock, _held

    monkeypatch.setattr(fileio, "WAIT_NOTE_EVERY", 0.3)
    rd = tmp_path / "runs" / "ppo_seed0"
    trained = compare_mod.TrainedRun("ppo", 0, rd, 512, 0.0, reused=True)
    evaluated = []

    def evaluate_all(*args, **kwargs):
        evaluated.append(RunLock(rd)._key() in _held)
        return {"summary": [], "policies": []}

    monkeypatch.setattr(compare_mod, "tune", lambda *args: None)
    monkeypatch.setattr(compare_mod, "residual_base", lambda out: "paper")
    monkeypatch.setattr(compare_mod, "train_agents", lambda *args: {"ppo_seed0": trained})
    monkeypatch.setattr(compare_mod, "evaluate_all", evaluate_all)
    monkeypatch.setattr(compare_mod, "report", lambda *args, **kwargs: SimpleNamespace(
        aggregate=None, verdict=None, table="", aggregate_table=""))
    monkeypatch.setattr(compare_mod, "best_policies", lambda *args: (None, None))
    holder = _hold(rd, 1.0)
    try:
        res = compare_mod.compare(ENV, "tiny", out=tmp_path / "report",
                                  runs_root=tmp_path / "runs", progress=False)
    finally:
        holder.kill()
        holder.wait()
    assert res["out"] == str(tmp_path / "report") and evaluated == [True]
    _waited_for(capsys.readouterr().out, rd, holder)


def test_a_waiting_lock_refuses_a_lock_its_recorded_holder_no_longer_holds(tmp_path):
    """A lock held after the pid in its file ended (a child inherited it): nothing would
    end the wait, so it is refused, naming that pid."""
    from agents.fileio import RunLock, RunLockedError

    rd = tmp_path / "rd"
    parent = subprocess.Popen(
        [sys.executable, "-c",
         ("import os, sys, time; from agents.fileio import RunLock; "
          "RunLock(sys.argv[1]).acquire()\n"
          "if os.fork() == 0:\n"
          "    print(os.getpid(), flush=True); time.sleep(30)"),
         str(rd)], stdout=subprocess.PIPE, text=True, cwd=REPO,
        env={**os.environ, "PYTHONPATH": str(REPO)})
    assert parent.stdout is not None
    child = int(parent.stdout.readline())
    try:
        parent.wait(timeout=10)        # the recorded holder ended; its child holds the lock
        notes: list[str] = []
        with pytest.raises(RunLockedError, match=f"(?s)its holder, pid {parent.pid} .*, has "
                                                 "ended, yet its lock .* is still held"):
            RunLock(rd, wait=notes.append).acquire()
        assert notes == []
    finally:
        os.kill(child, signal.SIGKILL)


def test_compare_holds_the_report_lock_through_all_stages(tmp_path, monkeypatch):
    """The lock is taken before the first stage and released after the last."""
    from agents.fileio import RunLock, _held

    out = tmp_path / "report"
    seen = []

    def stage(*args, **kwargs):
        seen.append(RunLock(out)._key() in _held)
        raise RuntimeError("stop")

    monkeypatch.setattr(compare_mod, "tune", stage)
    with pytest.raises(RuntimeError, match="stop"):
        compare_mod.compare(ENV, "tiny", out=out, runs_root=tmp_path / "runs",
                            progress=False)
    assert seen == [True]
    assert RunLock(out)._key() not in _held


def test_a_failed_final_write_keeps_what_was_computed(tmp_path):
    doc = {"steps": [1, 2, float("nan")]}
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    with pytest.raises(OutputPathError, match="kept in") as err:
        write_json(a_file / "summary.json", doc)
    kept = Path(str(err.value).rsplit("kept in ", 1)[1])
    try:
        assert json.loads(kept.read_text()) == {"steps": [1, 2, None]}
    finally:
        kept.unlink()


def test_a_long_name_that_fits_is_written_and_one_too_long_is_named(tmp_path):
    """A temporary file no longer than its target's name allows (issue 27: a valid
    245-character --out failed with 'File name too long', the temporary file's name being
    longer); a name longer than allowed is one error naming it, its text kept elsewhere."""
    fits = tmp_path / ("h" * 245 + ".json")
    write_json(fits, {"a": 1})
    assert json.loads(fits.read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == [fits.name]
    with pytest.raises(OutputPathError, match="is 305 bytes long, more than the 255") as err:
        write_json(tmp_path / ("h" * 300 + ".json"), {"a": 1})
    assert "\n" not in str(err.value)
    Path(str(err.value).rsplit("kept in ", 1)[1]).unlink()


def test_results_are_written_atomically(tmp_path, monkeypatch):
    """A write cut off half-way leaves the old summary.json whole (nothing is written in
    place)."""
    from agents import fileio

    path = tmp_path / "summary.json"
    write_json(path, {"old": 1})

    def cut_replace(src, dst):
        raise KeyboardInterrupt  # the process ends between writing and renaming

    monkeypatch.setattr(fileio.os, "replace", cut_replace)
    with pytest.raises(KeyboardInterrupt):
        write_json(path, {"new": 2})
    assert json.loads(path.read_text()) == {"old": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


@pytest.mark.parametrize("stage", ["write", "fsync", "replace"])
def test_a_full_disk_keeps_the_old_result_and_says_so(stage, tmp_path, monkeypatch,
                                                      full_disk):
    """Issue 27, full disk: a result write failing with ENOSPC leaves the previous file
    whole and no temporary file, and its error names the file and the full disk (the new
    text kept elsewhere, as for any failed write)."""
    out, system_tmp = tmp_path / "out", tmp_path / "system_tmp"
    system_tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(system_tmp))
    path = out / "summary.json"
    write_json(path, {"old": 1})
    full_disk(stage)
    with pytest.raises(OutputPathError) as err:
        write_json(path, {"new": 2})
    msg = str(err.value)
    assert msg.startswith(f"could not write {path} (the disk is full); "), msg
    kept = Path(msg.rsplit("kept in ", 1)[1])
    assert kept.parent == system_tmp and json.loads(kept.read_text()) == {"new": 2}
    assert json.loads(path.read_text()) == {"old": 1}
    assert [p.name for p in out.iterdir()] == ["summary.json"]


def test_tune_heights_prints_its_result_when_neither_file_can_be_written(tmp_path, monkeypatch,
                                                                         full_disk, capsys):
    """Issue 27, full disk: when the result file cannot be written and its copy in the
    system's temporary folder cannot either, the tuned heights are printed on stdout (the
    JSON document the file would have held) and one line on stderr says neither file was
    written; the previous file stays whole and no half-written file is left (it was a
    traceback from the copy's write, and the result was lost)."""
    out = tmp_path / "heights.json"
    out.write_text('{"old": 1}\n')
    system_tmp = tmp_path / "system_tmp"
    system_tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(system_tmp))
    monkeypatch.setattr(hand_tuning, "rollout", lambda env, policy, c: SimpleNamespace(steps=3))
    full_disk("fsync")
    fdopen = os.fdopen

    def full_copy(fd, *args, **kwargs):  # the copy's write meets the full disk half-way
        f = fdopen(fd, *args, **kwargs)

        def write(text):
            type(f).write(f, text[:len(text) // 2])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        f.write = write
        return f

    monkeypatch.setattr(os, "fdopen", full_copy)
    assert main(["tune-heights", "--env", ENV, "--out", str(out), "--no-progress",
                 "--n-coarse", "1", "--n-fine", "1", "--n-per-bin", "1", "--workers", "1"]) == 2
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert doc["kind"] == "hand_tuned_heights" and doc["env_id"] == ENV
    line = _one_error_line(captured.err, str(out))
    assert "(the disk is full)" in line and "neither file could be written" in line
    assert "printed on stdout" in line
    assert out.read_text() == '{"old": 1}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["heights.json", "system_tmp"]
    assert list(system_tmp.iterdir()) == []


# --------------------------------------------------------------------------------------
# The integrity of saved models.

RUN: dict[str, Any] = {"n_timesteps": 1024, "n_envs": 2, "checkpoint_freq": 512}


@pytest.fixture(scope="module")
def complete_run(tmp_path_factory) -> Path:
    rd = tmp_path_factory.mktemp("outputs") / "complete"
    train(ENV, "ppo", run_dir=rd, progress=False, **RUN)
    return rd


def _cut(path: Path) -> None:
    os.truncate(path, path.stat().st_size // 2)


def test_sb3_policy_passes_over_a_damaged_model_zip(run_copy, capsys):
    _cut(run_copy / "model.zip")
    pol = SB3Policy(run_copy)
    newest = checkpoints(run_copy)[0]["model"]
    assert pol.model_path == newest
    assert "model.zip" in capsys.readouterr().err


def test_sb3_policy_passes_over_damaged_checkpoints_to_the_newest_intact(run_copy, capsys):
    (run_copy / "model.zip").unlink()      # cut off before its final files
    newest, older = (c["model"] for c in checkpoints(run_copy)[:2])
    _cut(newest)
    pol = SB3Policy(run_copy)
    assert pol.model_path == older
    assert newest.name in capsys.readouterr().err


def test_sb3_policy_refuses_when_no_model_reads_whole(run_copy):
    from agents.policies.base import PolicyError

    _cut(run_copy / "model.zip")
    for ck in checkpoints(run_copy):
        _cut(ck["model"])
    with pytest.raises(PolicyError, match="reads whole"):
        SB3Policy(run_copy)
    with pytest.raises(PolicyError, match="model_512_steps.zip"):
        SB3Policy(run_copy, checkpoint=run_copy / "checkpoints" / "model_512_steps.zip")


def test_compare_does_not_reuse_a_run_with_a_damaged_model_zip(tmp_path, capsys):
    from agents.compare import BUDGETS
    from agents.compare.pipeline import _train_or_reuse
    from agents.rundir import model_file_problem

    rd = tmp_path / "ppo_seed0"
    n = BUDGETS["tiny"]["timesteps"]["ppo"]
    _train_or_reuse(ENV, "ppo", rd, n, 0, False, fresh=False)
    _cut(rd / "model.zip")
    t = time.time()
    res, reused = _train_or_reuse(ENV, "ppo", rd, n, 0, False, fresh=False)
    assert not reused
    assert "model.zip" in capsys.readouterr().err
    assert model_file_problem(rd / "model.zip") is None   # written again ...
    assert res.num_timesteps == n and time.time() - t < 60  # ... from the last checkpoint
