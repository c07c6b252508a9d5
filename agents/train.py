"""SB3 training from rl-zoo3-style YAML hyperparameters, with resumable run directories.

Hyperparameters: ``agents/hyperparams/{ppo,sac,td3}.yml``, keyed by env id (a ``default``
key is the fallback), in rl-baselines3-zoo's format: ``n_timesteps``, ``n_envs``,
``normalize`` (bool, or a string/dict of VecNormalize kwargs), ``policy``,
``policy_kwargs`` (a Python expression string), ``env_kwargs``, ``lin_<x>`` schedules,
``noise_type``/``noise_std`` for TD3/SAC; the same files work with
``python -m rl_zoo3.train --conf-file``.

A run directory holds::

    config.yml            algo, env id, seed, n_timesteps, n_envs, normalize, hyperparams
    command.txt           the exact command line(s) (one line per start/resume)
    versions.json         toe_env, SB3, torch, gymnasium, numpy versions; git commit
    checkpoints/          model_<N>_steps.zip + vecnormalize_<N>_steps.pkl
                          (+ replay_buffer_<N>_steps.pkl for SAC/TD3)
    tb/                   TensorBoard logs
    model.zip, vecnormalize.pkl   the final model and normalisation statistics
    state.json            num_timesteps reached, whether the run is complete

Checkpoints are taken at the start of a rollout (after the previous update), so a resumed
run (``--resume RUN_DIR``: latest checkpoint, ``reset_num_timesteps=False``, remaining =
total - done) collects exactly the rollouts the uninterrupted run would have, and ends at
the same ``num_timesteps``.
"""

from __future__ import annotations

import importlib.metadata
import json
import platform
import re
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from .conditions import check_env_id, check_training_seed

ALGO_NAMES = ("ppo", "sac", "td3")


def check_algo(algo: str) -> None:
    """The one check of an algo name: a ValueError naming the known ones."""
    if algo not in ALGO_NAMES:
        raise ValueError(f"unknown algo {algo!r}; known: {', '.join(ALGO_NAMES)}")


class _Algos(dict):
    def __missing__(self, key):
        from stable_baselines3 import PPO, SAC, TD3

        check_algo(key)
        table = {"ppo": PPO, "sac": SAC, "td3": TD3}
        self[key] = table[key]
        return table[key]


ALGOS = _Algos()
OFF_POLICY = ("sac", "td3")


class RunDirError(ValueError):
    """A run directory that is missing or incomplete; the message names what."""


# --------------------------------------------------------------------------------------
# Hyperparameters.

def hyperparams_path(algo: str) -> Path:
    check_algo(algo)
    return Path(str(resources.files("agents.hyperparams") / f"{algo}.yml"))


def load_hyperparams(algo: str, env_id: str, conf_file: str | Path | None = None) -> dict:
    """The raw hyperparameter dict for ``env_id`` (falls back to a ``default`` key)."""
    path = Path(conf_file) if conf_file else hyperparams_path(algo)
    if not path.exists():
        raise FileNotFoundError(f"hyperparameter file {path} does not exist")
    with open(path) as f:
        table = yaml.safe_load(f) or {}
    if env_id in table:
        return dict(table[env_id])
    if "default" in table:
        return dict(table["default"])
    raise KeyError(f"no hyperparameters for {algo} on {env_id} in {path} "
                   f"(keys: {', '.join(map(str, table))})")


def _linear(initial: float):
    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    return schedule


def _eval_expr(text: str) -> Any:
    """Evaluate an rl-zoo3 style expression (``dict(net_arch=[64, 64])``) with only dict,
    list, tuple and torch.nn in scope."""
    import torch.nn as nn

    return eval(text, {"__builtins__": {}}, {"dict": dict, "list": list, "tuple": tuple,
                                             "nn": nn, "True": True, "False": False,
                                             "None": None})


@dataclass
class Prepared:
    policy: str
    n_envs: int
    n_timesteps: int
    normalize: dict | None
    env_kwargs: dict
    model_kwargs: dict


def prepare(hp: dict, algo: str, n_actions: int) -> Prepared:
    """Turn a raw hyperparameter dict into SB3 constructor kwargs (rl-zoo3's rules)."""
    hp = dict(hp)
    for key in ("n_timesteps", "policy"):
        if key not in hp:
            raise KeyError(f"hyperparameters lack {key!r}")
    n_timesteps = int(float(hp.pop("n_timesteps")))
    n_envs = int(hp.pop("n_envs", 1))
    policy = hp.pop("policy")
    normalize = hp.pop("normalize", False)
    norm_kwargs: dict | None
    if isinstance(normalize, str):
        norm_kwargs = dict(_eval_expr(normalize))
    elif isinstance(normalize, dict):
        norm_kwargs = dict(normalize)
    elif normalize:
        norm_kwargs = {}
    else:
        norm_kwargs = None
    if norm_kwargs is not None and "gamma" in hp:
        norm_kwargs["gamma"] = float(hp["gamma"])
    env_kwargs = hp.pop("env_kwargs", {}) or {}
    if isinstance(env_kwargs, str):
        env_kwargs = _eval_expr(env_kwargs)
    if "policy_kwargs" in hp and isinstance(hp["policy_kwargs"], str):
        hp["policy_kwargs"] = _eval_expr(hp["policy_kwargs"])
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if isinstance(hp.get(key), str):
            kind, _, value = hp[key].partition("_")
            if kind != "lin":
                raise ValueError(f"{key}: only lin_<value> schedules are supported, got {hp[key]!r}")
            hp[key] = _linear(float(value))
    if isinstance(hp.get("train_freq"), list):
        hp["train_freq"] = tuple(hp["train_freq"])
    noise_type = hp.pop("noise_type", None)
    noise_std = float(hp.pop("noise_std", 0.1))
    if noise_type:
        import numpy as np
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        cls = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}
        if noise_type.strip() not in cls:
            raise ValueError(f"unknown noise_type {noise_type!r}")
        hp["action_noise"] = cls[noise_type.strip()](mean=np.zeros(n_actions),
                                                    sigma=noise_std * np.ones(n_actions))
    for key in ("frame_stack", "env_wrapper", "callback", "vec_env_wrapper", "monitor_kwargs"):
        if key in hp:
            raise ValueError(f"hyperparameter {key!r} is not supported by toe-walker train "
                             "(use rl_zoo3.train for it)")
    return Prepared(policy, n_envs, n_timesteps, norm_kwargs, dict(env_kwargs), hp)


# --------------------------------------------------------------------------------------
# Run directories.

def next_run_dir(log_dir: str | Path, algo: str, env_id: str) -> Path:
    """``log_dir/algo/env_id_<k>`` with the next free k (rl-zoo3's naming)."""
    base = Path(log_dir) / algo
    base.mkdir(parents=True, exist_ok=True)
    ids = [int(m.group(1)) for p in base.iterdir()
           if (m := re.fullmatch(re.escape(env_id) + r"_(\d+)", p.name))]
    return base / f"{env_id}_{max(ids, default=0) + 1}"


def read_run_config(run_dir: str | Path) -> dict:
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunDirError(f"run dir {run_dir} does not exist")
    cfg = run_dir / "config.yml"
    if not cfg.exists():
        raise RunDirError(f"run dir {run_dir} has no config.yml (not a toe-walker run dir)")
    with open(cfg) as f:
        data = yaml.safe_load(f)
    for key in ("algo", "env_id", "n_timesteps"):
        if key not in data:
            raise RunDirError(f"{cfg} lacks {key!r}")
    return data


def latest_checkpoint(run_dir: str | Path) -> dict | None:
    ck = Path(run_dir) / "checkpoints"
    if not ck.is_dir():
        return None
    found = []
    for p in ck.glob("model_*_steps.zip"):
        m = re.fullmatch(r"model_(\d+)_steps\.zip", p.name)
        if m:
            found.append((int(m.group(1)), p))
    if not found:
        return None
    n, p = max(found)
    return {"num_timesteps": n, "model": p,
            "vecnormalize": ck / f"vecnormalize_{n}_steps.pkl",
            "replay_buffer": ck / f"replay_buffer_{n}_steps.pkl"}


def versions() -> dict:
    import gymnasium
    import numpy
    import stable_baselines3
    import torch

    import toe_env

    out = {"toe_env": toe_env.__version__, "stable_baselines3": stable_baselines3.__version__,
           "torch": torch.__version__, "gymnasium": gymnasium.__version__,
           "numpy": numpy.__version__, "python": platform.python_version()}
    # The compiled physics: another numba/LLVM can round the last bits differently, and
    # training runs amplify that (docs/agents.md).
    for name in ("numba", "llvmlite", "scipy"):
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    here = Path(toe_env.__file__).parent

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=here, capture_output=True, text=True,
                              timeout=5).stdout.strip()

    try:
        out["git_commit"] = git("rev-parse", "HEAD") or None
        # uncommitted changes to the code (not to the reports a run writes)
        out["git_dirty"] = bool(git("status", "--porcelain", "--", ":/toe_env", ":/agents",
                                    ":/urdf")) if out["git_commit"] else None
    except (OSError, subprocess.SubprocessError):
        out["git_commit"] = out["git_dirty"] = None
    return out


def command_line() -> str:
    argv = getattr(sys, "orig_argv", None) or [sys.executable] + sys.argv
    return " ".join(shlex.quote(a) for a in argv)


# --------------------------------------------------------------------------------------

def _checkpoint_callback(run_dir: Path, every: int, off_policy: bool):
    from stable_baselines3.common.callbacks import BaseCallback

    class RolloutCheckpoint(BaseCallback):
        """Save model + VecNormalize (+ replay buffer) at the start of a rollout once
        ``every`` timesteps have passed since the last save."""

        def __init__(self):
            super().__init__()
            self.dir = run_dir / "checkpoints"
            self.last = None

        def _on_training_start(self) -> None:
            self.dir.mkdir(parents=True, exist_ok=True)
            self.last = self.num_timesteps

        def _on_rollout_start(self) -> None:
            n = self.num_timesteps
            if n - self.last >= every:
                save_checkpoint(self.model, self.dir, n, off_policy)
                self.last = n

        def _on_step(self) -> bool:
            return True

    return RolloutCheckpoint()


def save_checkpoint(model, ck_dir: Path, n: int, off_policy: bool) -> None:
    ck_dir.mkdir(parents=True, exist_ok=True)
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(ck_dir / f"vecnormalize_{n}_steps.pkl"))
    if off_policy:
        model.save_replay_buffer(str(ck_dir / f"replay_buffer_{n}_steps.pkl"))
    # The model last: its presence marks a complete checkpoint.
    model.save(str(ck_dir / f"model_{n}_steps.zip"))


def _make_venv(env_id: str, n_envs: int, seed: int, env_kwargs: dict, vec_env: str):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    import toe_env  # noqa: F401

    if vec_env not in ("dummy", "subproc"):
        raise ValueError(f"unknown vec env {vec_env!r}; use dummy or subproc")
    cls = SubprocVecEnv if vec_env == "subproc" else DummyVecEnv
    return make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, vec_env_cls=cls)


@dataclass
class TrainResult:
    run_dir: Path
    num_timesteps: int
    seconds: float


def train(env_id: str, algo: str, *, run_dir: str | Path | None = None,
          log_dir: str | Path = "runs", n_timesteps: int | None = None, seed: int = 0,
          n_envs: int | None = None, conf_file: str | Path | None = None,
          checkpoint_freq: int | None = None, progress: bool = True, vec_env: str = "dummy",
          verbose: int = 0, extra_env_kwargs: dict | None = None) -> TrainResult:
    """Train a new run. Returns the run dir and timesteps reached."""
    check_algo(algo)
    check_env_id(env_id)
    check_training_seed(seed)
    raw = load_hyperparams(algo, env_id, conf_file)
    if n_timesteps is not None:
        if n_timesteps <= 0:
            raise ValueError(f"n_timesteps must be positive, got {n_timesteps}")
        raw["n_timesteps"] = int(n_timesteps)
    if n_envs is not None:
        if n_envs <= 0:
            raise ValueError(f"n_envs must be positive, got {n_envs}")
        raw["n_envs"] = int(n_envs)
    if extra_env_kwargs:
        raw["env_kwargs"] = {**(raw.get("env_kwargs") or {}), **extra_env_kwargs}
    run_dir = Path(run_dir) if run_dir else next_run_dir(log_dir, algo, env_id)
    if (run_dir / "config.yml").exists():
        raise RunDirError(f"run dir {run_dir} already holds a run; use --resume {run_dir} "
                          "or another --run-dir")
    run_dir.mkdir(parents=True, exist_ok=True)
    cfg = {"algo": algo, "env_id": env_id, "seed": int(seed),
           "n_timesteps": int(float(raw["n_timesteps"])), "n_envs": int(raw.get("n_envs", 1)),
           "normalize": raw.get("normalize", False), "vec_env": vec_env,
           "checkpoint_freq": checkpoint_freq,
           "conf_file": str(conf_file) if conf_file else str(hyperparams_path(algo)),
           "hyperparams": raw}
    with open(run_dir / "config.yml", "w") as f:
        yaml.safe_dump(cfg, f, sort_keys=False)
    (run_dir / "versions.json").write_text(json.dumps(versions(), indent=2) + "\n")
    with open(run_dir / "command.txt", "a") as f:
        f.write(command_line() + "\n")
    return _learn(run_dir, cfg, resume=False, progress=progress, verbose=verbose)


def resume(run_dir: str | Path, *, progress: bool = True, verbose: int = 0,
           n_timesteps: int | None = None) -> TrainResult:
    """Continue a cut-off run from its latest checkpoint to its total ``n_timesteps``."""
    run_dir = Path(run_dir)
    cfg = read_run_config(run_dir)
    if n_timesteps is not None:
        cfg["n_timesteps"] = int(n_timesteps)
        cfg["hyperparams"]["n_timesteps"] = int(n_timesteps)
        with open(run_dir / "config.yml", "w") as f:
            yaml.safe_dump(cfg, f, sort_keys=False)
    with open(run_dir / "command.txt", "a") as f:
        f.write(command_line() + "\n")
    return _learn(run_dir, cfg, resume=True, progress=progress, verbose=verbose)


def _learn(run_dir: Path, cfg: dict, resume: bool, progress: bool, verbose: int) -> TrainResult:
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    # Small MLPs: one torch thread is several times faster than two on this 2-core machine
    # (measured: 0.6 ms vs 3.7 ms per 64x64 Adam step), and leaves a core to the envs.
    torch.set_num_threads(int(cfg.get("torch_threads", 1)))

    algo, env_id, seed = cfg["algo"], cfg["env_id"], int(cfg["seed"])
    import gymnasium as gym

    import toe_env  # noqa: F401

    probe = gym.make(env_id)
    n_actions = int(probe.action_space.shape[0])
    probe.close()
    prep = prepare(cfg["hyperparams"], algo, n_actions)
    total = int(cfg["n_timesteps"])
    every = cfg.get("checkpoint_freq") or max(total // 10, 1)
    off_policy = algo in OFF_POLICY
    cls = ALGOS[algo]
    t0 = time.time()
    ck = latest_checkpoint(run_dir) if resume else None
    if resume:
        state = _read_state(run_dir)
        if state.get("complete") and state.get("num_timesteps", 0) >= total:
            print(f"run {run_dir} is already complete ({state['num_timesteps']} timesteps)")
            return TrainResult(run_dir, int(state["num_timesteps"]), 0.0)
    venv = _make_venv(env_id, prep.n_envs, seed + (ck["num_timesteps"] if ck else 0),
                      prep.env_kwargs, cfg.get("vec_env", "dummy"))
    if ck is not None:
        if prep.normalize is not None:
            if not ck["vecnormalize"].exists():
                raise RunDirError(f"checkpoint {ck['model']} has no matching {ck['vecnormalize']}")
            venv = VecNormalize.load(str(ck["vecnormalize"]), venv)
            venv.training = True
        model = cls.load(str(ck["model"]), env=venv, device="cpu",
                         tensorboard_log=str(run_dir / "tb"))
        if off_policy and ck["replay_buffer"].exists():
            model.load_replay_buffer(str(ck["replay_buffer"]))
        done = int(model.num_timesteps)
        print(f"resuming {run_dir} from {ck['model'].name} at {done} / {total} timesteps")
    else:
        if resume:
            print(f"no checkpoint in {run_dir}; starting it from scratch")
        if prep.normalize is not None:
            venv = VecNormalize(venv, **prep.normalize)
        model = cls(prep.policy, venv, seed=seed, verbose=verbose, device="cpu",
                    tensorboard_log=str(run_dir / "tb"), **prep.model_kwargs)
        done = 0
    remaining = total - done
    if remaining > 0:
        cb = _checkpoint_callback(run_dir, every, off_policy)
        try:
            model.learn(remaining, callback=cb, progress_bar=progress,
                        reset_num_timesteps=not resume or ck is None, tb_log_name=algo)
        except KeyboardInterrupt:
            _write_state(run_dir, int(model.num_timesteps), complete=False)
            print(f"interrupted at {model.num_timesteps} timesteps; continue with "
                  f"`toe-walker train --resume {run_dir}` (from the last checkpoint)",
                  file=sys.stderr)
            raise
    model.save(str(run_dir / "model.zip"))
    vn = model.get_vec_normalize_env()
    if vn is not None:
        vn.save(str(run_dir / "vecnormalize.pkl"))
    _write_state(run_dir, int(model.num_timesteps), complete=True)
    venv.close()
    return TrainResult(run_dir, int(model.num_timesteps), time.time() - t0)


def _read_state(run_dir: Path) -> dict:
    p = run_dir / "state.json"
    return json.loads(p.read_text()) if p.exists() else {}


def _write_state(run_dir: Path, n: int, complete: bool) -> None:
    (run_dir / "state.json").write_text(json.dumps(
        {"num_timesteps": n, "complete": complete}, indent=2) + "\n")
