"""Training faults lose nothing: kills while saving, damaged run-dir files, concurrent runs
on one run dir, unwritable outputs, hyperparameter expressions (planar env, tiny runs).

Test hook: the subprocess runs below replace SB3's ``BaseAlgorithm.save`` (``_HOOK``) with
one that, when it writes a file whose name holds a given string, optionally cuts that file
to half its size (a write cut off by the kill), then touches a marker file and blocks
until a release file appears. The test sees the marker, so a SIGKILL lands exactly while
that checkpoint is being written; or it leaves the process holding its run dir while a
second run tries to use it."""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from agents.train import prepare, resume, train
from toe_env.cli import main

ENV = "ToeWalkerPlanar-v1"
REPO = Path(__file__).resolve().parents[2]
# 2 envs x 256 steps: a rollout is 512 timesteps; checkpoints at 512, 1024, 1536, 2048.
RUN: dict[str, Any] = {"n_timesteps": 2048, "n_envs": 2, "checkpoint_freq": 512}

_HOOK = r"""
import os, sys, time
from pathlib import Path
from stable_baselines3.common.base_class import BaseAlgorithm

target, truncate, marker, release = sys.argv[1:5]
original_save = BaseAlgorithm.save

def blocking_save(self, path, *args, **kwargs):
    original_save(self, path, *args, **kwargs)
    if target in Path(path).name:
        if truncate == "1":
            os.truncate(path, os.path.getsize(path) // 2)
        Path(marker).touch()
        while not Path(release).exists():
            time.sleep(0.05)

BaseAlgorithm.save = blocking_save
from toe_env.cli import main
sys.exit(main(sys.argv[5:]))
"""


def _start_blocked(tmp: Path, target: str, truncate: bool, argv: list[str]):
    """Start ``toe-walker ARGV`` with the hook (module docstring); return the process once
    it blocks in the save of ``target``."""
    marker, release = tmp / "hook-reached", tmp / "hook-release"
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-c", _HOOK, target, "1" if truncate else "0",
                             str(marker), str(release), *argv], cwd=tmp, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while not marker.exists():
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"the hooked run ended (rc {proc.returncode}) before saving {target}:"
                        f"\n{out}\n{err}")
        if time.time() > deadline:
            proc.kill()
            pytest.fail(f"the hooked run never saved {target}")
        time.sleep(0.1)
    return proc, release


def _train_args(rd: Path, n: int = RUN["n_timesteps"]) -> list[str]:
    return ["train", "--env", ENV, "--run-dir", str(rd), "--n-timesteps", str(n),
            "--n-envs", str(RUN["n_envs"]), "--checkpoint-freq", str(RUN["checkpoint_freq"]),
            "--no-progress"]


def _state(rd: Path) -> dict:
    return json.loads((rd / "state.json").read_text())


def _cut(path: Path) -> None:
    """Cut ``path`` to half its size, as a write killed half-way leaves it."""
    os.truncate(path, path.stat().st_size // 2)


@pytest.fixture(scope="module")
def complete_run(tmp_path_factory) -> Path:
    rd = tmp_path_factory.mktemp("faults") / "complete"
    train(ENV, "ppo", run_dir=rd, progress=False, **RUN)
    return rd


# --------------------------------------------------------------------------------------
# Kills while writing.

@pytest.mark.slow
def test_sigkill_during_a_checkpoint_write_then_resume_from_the_newest_intact(tmp_path,
                                                                             capsys):
    rd = tmp_path / "run"
    proc, _ = _start_blocked(tmp_path, "model_1024_steps", truncate=True,
                             argv=_train_args(rd))
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    ck = rd / "checkpoints"
    # the cut-off write is not under a checkpoint's name: 512 is the newest checkpoint
    assert not (ck / "model_1024_steps.zip").exists()
    assert (ck / "model_512_steps.zip").exists()
    leftovers = [p for p in ck.iterdir() if p.name.startswith(".model_1024_steps.")]
    assert leftovers, sorted(p.name for p in ck.iterdir())
    # the killed owner's lock is gone with it: the resume goes ahead
    assert main(["train", "--resume", str(rd), "--no-progress"]) == 0
    out, err = capsys.readouterr()
    assert "from model_512_steps.zip at 512 / 2048" in out
    assert "cut off" in err and not any(p.exists() for p in leftovers)
    # (the killed start recorded no time of its own: the run's is not known)
    assert _state(rd) == {"num_timesteps": 2048, "complete": True, "train_seconds": None}
    assert (ck / "model_1024_steps.zip").exists() and (ck / "model_2048_steps.zip").exists()


def test_resume_falls_back_past_damaged_checkpoints(run_copy, capsys):
    ck = run_copy / "checkpoints"
    for n in (1536, 2048):
        _cut(ck / f"model_{n}_steps.zip")
    _cut(ck / "vecnormalize_1024_steps.pkl")
    for name in ("model.zip", "vecnormalize.pkl", "state.json"):
        (run_copy / name).unlink()
    assert main(["train", "--resume", str(run_copy), "--no-progress"]) == 0
    out, err = capsys.readouterr()
    for name in ("model_2048_steps.zip", "model_1536_steps.zip", "vecnormalize_1024_steps.pkl"):
        assert name in err, err
    assert "falling back" in err
    assert "from model_512_steps.zip at 512 / 2048" in out
    assert _state(run_copy) == {"num_timesteps": 2048, "complete": True, "train_seconds": None}


def test_a_run_whose_checkpoints_all_fail_is_an_error_not_a_restart(run_copy, capsys):
    for p in (run_copy / "checkpoints").glob("model_*_steps.zip"):
        _cut(p)
    (run_copy / "state.json").unlink()
    assert main(["train", "--resume", str(run_copy), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "no checkpoint of" in err and "model_512_steps.zip" in err
    assert not (run_copy / "state.json").exists()


def test_damaged_state_json_is_named_and_the_run_continues(run_copy, capsys):
    _cut(run_copy / "state.json")
    assert main(["train", "--resume", str(run_copy), "--no-progress"]) == 0
    out, err = capsys.readouterr()
    assert "state.json is unreadable" in err and "newest intact checkpoint" in err
    # nothing retrained: the checkpoint of the end rewrites the final files
    assert "from model_2048_steps.zip at 2048 / 2048" in out
    assert _state(run_copy) == {"num_timesteps": 2048, "complete": True, "train_seconds": None}


def test_damaged_final_vecnormalize_is_written_again(run_copy, capsys):
    _cut(run_copy / "vecnormalize.pkl")
    assert main(["train", "--resume", str(run_copy), "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "marked complete but vecnormalize.pkl" in err
    with open(run_copy / "vecnormalize.pkl", "rb") as f:
        assert pickle.load(f).obs_rms.count > 0


def test_damaged_config_yml_is_named(run_copy, capsys):
    cfg = run_copy / "config.yml"
    text = cfg.read_text()
    cfg.write_text(text[:text.index("hyperparams:")] + "hyperparams: {policy: 'Mlp")
    assert main(["train", "--resume", str(run_copy), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert f"{cfg} is unreadable" in err and "cannot be resumed" in err


# --------------------------------------------------------------------------------------
# One process per run dir.

@pytest.mark.slow
def test_a_second_run_on_a_training_run_dir_is_refused_and_deletes_nothing(tmp_path, capsys):
    root = tmp_path / "runs"
    rd = root / "compare" / f"{ENV}-tiny" / "ppo_seed0"   # where `compare --runs-root root` trains PPO
    # (compare waits for a run dir another process holds instead: test_outputs.py)
    proc, release = _start_blocked(tmp_path, "model_1024_steps", truncate=False,
                                   argv=_train_args(rd, n=3072))
    try:
        assert main(["train", "--resume", str(rd), "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert f"in use by pid {proc.pid}" in err and "train --env" in err
        assert (rd / "config.yml").exists() and (rd / "checkpoints" / "model_512_steps.zip").exists()
        assert yaml.safe_load((rd / "config.yml").read_text())["n_timesteps"] == 3072
    finally:
        release.touch()
        _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    state = _state(rd)
    assert state.pop("train_seconds") > 0   # (one start, which recorded its time)
    assert state == {"num_timesteps": 3072, "complete": True}
    assert sorted(int(p.stem.split("_")[1]) for p in (rd / "checkpoints").glob("model_*")) \
        == [512, 1024, 1536, 2048, 2560, 3072]


def test_lock_is_reentrant_and_names_its_holder(tmp_path):
    from agents.fileio import RunLock

    rd = tmp_path / "rd"
    with RunLock(rd), RunLock(rd):     # compare's lock around train's
        info = json.loads((tmp_path / "rd.lock").read_text())
        assert info["pid"] == os.getpid()
        child = subprocess.run(
            [sys.executable, "-c",
             f"from agents.fileio import RunLock; RunLock({str(rd)!r}).acquire()"],
            cwd=REPO, capture_output=True, text=True,
            env={**os.environ, "PYTHONPATH": str(REPO)}, check=False)
        assert child.returncode != 0
        assert f"in use by pid {os.getpid()}" in child.stderr
    with RunLock(rd):                  # released, and takeable again
        assert json.loads((tmp_path / "rd.lock").read_text())["pid"] == os.getpid()
    assert (tmp_path / "rd.lock").read_text() == ""


# --------------------------------------------------------------------------------------
# Outputs that cannot be written, and the end of a run.

def test_unwritable_run_dir_and_log_dir_are_named_before_training(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert main(_train_args(blocker / "run")) == 2
    err = capsys.readouterr().err
    assert "--run-dir" in err and "a-file" in err and "not a folder" in err
    assert main(["train", "--env", ENV, "--runs-root", str(blocker), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "--runs-root" in err and "is a file" in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_run_dir_is_named(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main(_train_args(ro / "run")) == 2
        assert "cannot write" in capsys.readouterr().err
    finally:
        ro.chmod(0o700)


def test_run_dir_whose_parent_is_read_only_is_named(tmp_path, monkeypatch, capsys):
    """The lock file goes beside the run folder: a parent that refuses it (faked here, as
    root ignores modes) is a one-line error naming --run-dir and the lock file."""
    from agents import fileio

    rd = tmp_path / "run"
    rd.mkdir()    # an existing, writable folder
    open_file = fileio.os.open

    def refuse_lock_files(path, *args, **kwargs):
        if str(path).endswith(".lock"):
            raise PermissionError(13, "Permission denied", str(path))
        return open_file(path, *args, **kwargs)

    monkeypatch.setattr(fileio.os, "open", refuse_lock_files)
    assert main(_train_args(rd)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "--run-dir" in err and "run.lock" in err and "Permission denied" in err
    assert not (rd / "config.yml").exists()


def test_check_writable_dir(tmp_path):
    from agents.fileio import OutputPathError, check_writable_dir

    assert check_writable_dir(tmp_path / "a" / "b", "--out").is_dir()   # parents made
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputPathError, match=r"--out .*f/x: lies under the file"):
        check_writable_dir(tmp_path / "f" / "x", "--out")
    with pytest.raises(OutputPathError, match="--out .* is a file"):
        check_writable_dir(tmp_path / "f", "--out")
    assert not [p for p in (tmp_path / "a" / "b").iterdir()]   # the probe is gone


def test_a_failed_final_write_keeps_the_training(tmp_path, capsys):
    rd = tmp_path / "run"
    (rd / "model.zip").mkdir(parents=True)       # the final model cannot be written
    assert main(_train_args(rd, n=1024)) == 2
    err = capsys.readouterr().err
    assert "could not write" in err and "model.zip" in err and "model_1024_steps.zip" in err
    (rd / "model.zip").rmdir()
    assert main(["train", "--resume", str(rd), "--no-progress"]) == 0
    assert "from model_1024_steps.zip at 1024 / 1024" in capsys.readouterr().out
    # (the start whose final write failed recorded no time: the run's is not known)
    assert _state(rd) == {"num_timesteps": 1024, "complete": True, "train_seconds": None}


class _Saver:
    """Stands for an SB3 model (and its VecNormalize) in the final and checkpoint writes:
    ``save`` writes a few bytes."""

    def __init__(self, vec_normalize: bool = False):
        self.vn = _Saver() if vec_normalize else None

    def get_vec_normalize_env(self):
        return self.vn

    def save(self, path: str) -> None:
        Path(path).write_bytes(b"saved")


@pytest.mark.parametrize("stage", ["fsync", "replace"])
def test_a_checkpoint_on_a_full_disk_names_the_file_that_failed(stage, tmp_path, full_disk):
    """Issue 27: the checkpoint file that could not be written (here the first, the
    VecNormalize), not the model file nor a temporary file, and why; no temporary file."""
    from agents.rundir import RunDirError, checkpoint_paths
    from agents.train import save_checkpoint

    ck_dir = tmp_path / "run" / "checkpoints"
    full_disk(stage)
    with pytest.raises(RunDirError) as err:
        save_checkpoint(_Saver(vec_normalize=True), ck_dir, 512, off_policy=False)
    assert str(err.value).startswith(
        f"could not write checkpoint {checkpoint_paths(ck_dir, 512)['vecnormalize']} "
        "(the disk is full); `toe-walker train --resume")
    assert list(ck_dir.iterdir()) == []


@pytest.mark.parametrize("stage", ["fsync", "replace"])
def test_a_final_file_on_a_full_disk_names_it_and_why(stage, tmp_path, full_disk):
    """Issue 27: model.zip that could not be written is named with why (the disk is full),
    not as the system's words about its temporary file; no temporary file is left."""
    from agents.rundir import RunDirError
    from agents.train import _save_final

    rd = tmp_path / "run"
    rd.mkdir()
    full_disk(stage)
    with pytest.raises(RunDirError) as err:
        _save_final(_Saver(), rd, 1024, 1.0)
    assert str(err.value).startswith(f"could not write {rd / 'model.zip'} (the disk is "
                                     "full); the trained model is kept in checkpoint "
                                     "model_1024_steps.zip")
    assert list(rd.iterdir()) == []


# --------------------------------------------------------------------------------------
# Resuming with another length.

def test_resume_of_a_complete_run_with_other_timesteps_needs_extend(run_copy, capsys):
    cfg = run_copy / "config.yml"
    before = cfg.read_bytes()
    assert main(["train", "--resume", str(run_copy), "--n-timesteps", "2560",
                 "--no-progress"]) == 2
    assert "--extend" in capsys.readouterr().err
    assert cfg.read_bytes() == before
    assert main(["train", "--resume", str(run_copy), "--n-timesteps", "1024", "--extend",
                 "--no-progress"]) == 2
    assert cfg.read_bytes() == before
    assert main(["train", "--resume", str(run_copy), "--n-timesteps", "2560", "--extend",
                 "--no-progress"]) == 0
    assert "from model_2048_steps.zip at 2048 / 2560" in capsys.readouterr().out
    new = yaml.safe_load(cfg.read_text())
    assert new["n_timesteps"] == new["hyperparams"]["n_timesteps"] == 2560
    assert new["extended_from"] == [2048]
    state = _state(run_copy)
    assert state.pop("train_seconds") > 0   # (the start's time and the extension's)
    assert state == {"num_timesteps": 2560, "complete": True}


# --------------------------------------------------------------------------------------
# Hyperparameter expressions.

def test_hyperparameter_expressions_are_parsed_not_evaluated(tmp_path):
    from torch import nn

    base = {"n_timesteps": 10, "policy": "MlpPolicy"}
    prep = prepare({**base, "policy_kwargs": "dict(net_arch=dict(pi=[64, 64], vf=[64]), "
                                              "activation_fn=nn.ReLU, log_std_init=-2.0, "
                                              "ortho_init=False, squash=None)",
                    "normalize": "dict(norm_obs=True, norm_reward=False)",
                    "env_kwargs": "{'push_std': 0.02, 'tags': ('a', 'b')}"}, "ppo", 1)
    assert prep.model_kwargs["policy_kwargs"] == {
        "net_arch": {"pi": [64, 64], "vf": [64]}, "activation_fn": nn.ReLU,
        "log_std_init": -2.0, "ortho_init": False, "squash": None}
    assert prep.normalize == {"norm_obs": True, "norm_reward": False}
    assert prep.env_kwargs == {"push_std": 0.02, "tags": ("a", "b")}
    marker = tmp_path / "evaluated"
    for text, part in [
            ("().__class__.__base__.__subclasses__()", "__subclasses__()"),
            ("dict(net_arch=[64] * 2)", "[64] * 2"),
            (f"dict(x=open({str(marker)!r}, 'w'))", "open("),
            ("dict(activation_fn=nn.functional.relu)", "nn.functional.relu"),
            ("dict(net_arch=[64, 64]", "not an expression")]:
        with pytest.raises(ValueError, match="policy_kwargs") as info:
            prepare({**base, "policy_kwargs": text}, "ppo", 1)
        assert part in str(info.value)
    assert not marker.exists()


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_shipped_hyperparameters_parse(algo):
    from agents.rundir import ALGOS
    from agents.train import check_model_kwargs, hyperparams_path

    table = yaml.safe_load(hyperparams_path(algo).read_text())
    for key, hp in table.items():
        prep = prepare(hp, algo, 2)
        check_model_kwargs(ALGOS[algo], prep.policy, prep.model_kwargs, key)


def test_resume_still_refuses_a_missing_run_dir(tmp_path):
    from agents.rundir import RunDirError

    with pytest.raises(RunDirError, match="does not exist"):
        resume(tmp_path / "nowhere")


def test_two_trainings_started_together_get_two_run_dirs(tmp_path):
    from agents.rundir import next_run_dir

    first, second = (next_run_dir(tmp_path, "ppo", ENV) for _ in range(2))
    assert first != second and first.is_dir() and second.is_dir()
    assert [first.name, second.name] == [f"{ENV}_1", f"{ENV}_2"]


# --------------------------------------------------------------------------------------
# A train that fails before its first checkpoint, and bad hyperparameter files.

def _conf(tmp: Path, **hp) -> Path:
    path = tmp / "conf.yml"
    path.write_text(yaml.safe_dump({ENV: {"n_timesteps": 1024, "n_envs": 2,
                                          "policy": "MlpPolicy", "n_steps": 256, **hp}}))
    return path


def _last_line(err: str) -> str:
    return err.strip().splitlines()[-1]


@pytest.mark.parametrize("bad, named", [({"n_steps": "abc"}, "hyperparameter n_steps is 'abc'"),
                                        ({"policy": "NoSuchPolicy"}, "policy is 'NoSuchPolicy'"),
                                        ({"no_such_arg": 1}, "no hyperparameter 'no_such_arg'")])
def test_a_bad_hyperparameter_is_named_and_leaves_no_run_dir(tmp_path, capsys, bad, named):
    conf, rd = _conf(tmp_path, **bad), tmp_path / "run"
    argv = ["train", "--env", ENV, "--conf-file", str(conf), "--run-dir", str(rd),
            "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert _last_line(err).startswith("toe-walker train: error: ") and named in err
    assert str(conf) in _last_line(err)
    assert not rd.exists()          # nothing for the retry to trip over ("already holds a run")
    assert main(argv) == 2 and "already holds" not in capsys.readouterr().err


def test_a_train_that_fails_in_its_first_rollout_leaves_no_run_dir(tmp_path, capsys):
    """Slopes where the 3D walker has no gait pass the up-front env check (made, not reset)
    and fail in the first rollout, after config.yml was written (issue 27)."""
    rd = tmp_path / "run"
    argv = ["train", "--env", "ToeWalker-v1", "--env-kwargs", "slope_range=[0.3, 0.35]",
            "--n-timesteps", "512", "--n-envs", "1", "--run-dir", str(rd), "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert _last_line(err).startswith("toe-walker train: error: ") and "no gait" in err
    assert f"removed the run dir {rd}" in err and not rd.exists()


def test_a_failed_train_keeps_what_was_in_its_run_dir_before(tmp_path, capsys):
    rd = tmp_path / "run"
    rd.mkdir()
    (rd / "notes.txt").write_text("mine")
    assert main(["train", "--env", ENV, "--conf-file", str(_conf(tmp_path, n_steps="abc")),
                 "--run-dir", str(rd), "--no-progress"]) == 2
    assert "the files the run wrote in" in capsys.readouterr().err
    assert sorted(p.name for p in rd.iterdir()) == ["notes.txt"]


@pytest.mark.parametrize("text, named", [("default: {n_steps: [256", "is not valid YAML"),
                                         ("- 1\n- 2\n", "holds a list"),
                                         ("default: [1, 2]\n", "the entry default is a list")])
def test_a_damaged_conf_file_is_one_line_naming_it(tmp_path, capsys, text, named):
    conf = tmp_path / "conf.yml"
    conf.write_text(text)
    assert main(["train", "--env", ENV, "--conf-file", str(conf), "--run-dir",
                 str(tmp_path / "run"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(conf) in err and named in err, err
    assert not (tmp_path / "run").exists()


# --------------------------------------------------------------------------------------
# A run dir's config.yml: unexpected entries, damage (its checksum).

def _rewrite_config(rd: Path, change) -> Path:
    """Change ``rd``'s config with ``change(cfg)`` and write it back as train does (its
    checksum too): a config.yml that is whole but unexpected."""
    from agents.rundir import read_run_config, write_run_config

    cfg = read_run_config(rd)
    change(cfg)
    write_run_config(rd, cfg)
    return rd / "config.yml"


@pytest.mark.parametrize("change, named", [
    (lambda c: c.update(hyperparams=[1, 2]), "entry hyperparams is [1, 2], not a mapping"),
    (lambda c: c.update(env_id="NoSuchWalker-v0"), "entry env_id is 'NoSuchWalker-v0'"),
    (lambda c: c.update(algo="sac"), "entry algo is 'sac', but"),
    (lambda c: c.update(residual="lqr"), "entry residual is 'lqr', not null or a mapping"),
    (lambda c: c["hyperparams"].update(env_kwargs={"observe_slope": False}),
     "gives observations of shape (5,), but"),
], ids=["hyperparams-list", "unknown-env-id", "sac-beside-ppo", "residual-string",
        "observation-shape"])
def test_evaluate_names_the_unexpected_entry_of_a_run_config(run_copy, tmp_path, capsys,
                                                              change, named):
    cfg = _rewrite_config(run_copy, change)
    assert main(["evaluate", "--env", ENV, "--policy", str(run_copy), "--n-per-bin", "1",
                 "--out", str(tmp_path / "eval"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"toe-walker evaluate: error: {cfg}: "), err
    assert named in err, err


def test_a_config_cut_before_its_last_line_is_refused_not_resumed(run_copy, tmp_path, capsys):
    """The run dir detects damage of its own config (issue 27: a config.yml cut before its
    last line resumed another task, rc 0): its checksum no longer matches."""
    cfg = run_copy / "config.yml"
    lines = cfg.read_text().splitlines(keepends=True)
    cfg.write_text("".join(lines[:-1]))
    assert {"algo", "env_id", "n_timesteps"} <= set(yaml.safe_load(cfg.read_text()))
    for argv in (["train", "--resume", str(run_copy)],
                 ["evaluate", "--env", ENV, "--policy", str(run_copy), "--n-per-bin", "1",
                  "--out", str(tmp_path / "eval")]):
        assert main([*argv, "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1, err
        assert f"{cfg} does not match its checksum {run_copy / 'config.yml.sha256'}" in err
    # a run dir made before the checksum was written (none beside config.yml) reads as it is
    (run_copy / "config.yml.sha256").unlink()
    assert main(["train", "--resume", str(run_copy), "--no-progress"]) == 0
    assert "already complete" in capsys.readouterr().out


def test_the_config_checksum_is_sha256sums(complete_run):
    check = subprocess.run(["sha256sum", "-c", "config.yml.sha256"], cwd=complete_run,
                           capture_output=True, text=True, check=False)
    assert check.returncode == 0 and "config.yml: OK" in check.stdout, check
