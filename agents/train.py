"""SB3 training from rl-zoo3-style YAML hyperparameters, with resumable run directories.

Algorithms: the registry ``ALGO_SPECS`` (PPO, SAC, TD3 from Stable-Baselines3; TQC, CrossQ,
ARS from sb3-contrib). Hyperparameters: ``agents/hyperparams/<algo>.yml``, one file per
algorithm, keyed by env id (a ``default`` key is the fallback), in rl-baselines3-zoo's
format: ``n_timesteps``, ``n_envs``, ``normalize`` (bool, or a string/dict of VecNormalize
kwargs), ``policy``, ``policy_kwargs`` (an expression string, parsed by
:func:`parse_expr`, never evaluated), ``env_kwargs``, ``lin_<x>`` schedules,
``noise_type``/``noise_std`` for the off-policy algos; the same
files work with ``python -m rl_zoo3.train --conf-file``.

Runs go into run directories, whose format (files, algorithm table, config, checkpoints,
provenance) is :mod:`agents.rundir`.

Checkpoints are taken at the start of a rollout (after the previous update), so a resumed
run (``--resume RUN_DIR``: latest checkpoint, ``reset_num_timesteps=False``, remaining =
total - done) collects exactly the rollouts the uninterrupted run would have, and ends at
the same ``num_timesteps``.

Faults lose nothing that was written: every file is written atomically (temporary file,
fsync, rename; toe_env/fileio.py), a checkpoint's model file last, so a kill leaves whole
files only. A resume starts from the newest checkpoint whose files all load, naming each
newer one that does not. A run directory is locked while a process trains in it (a
second ``train``/``--resume``/``compare`` on it is refused with the holder named), and
its folder is checked for writing before training starts. ``--resume`` with another
``--n-timesteps`` is refused unless ``--extend`` asks to train the run on to it.
"""

from __future__ import annotations

import ast
import inspect
import json
import shutil
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, cast, get_args

import gymnasium as gym
import yaml

import toe_env  # noqa: F401  (registers the ids)
from toe_env.fileio import (
    atomic_write,
    remove_stale_temporaries,
    write_failure,
    write_text_atomic,
)

from .conditions import check_env_id, check_training_seed
from .curriculum import DisturbanceCurriculum, DisturbanceScale, curriculum_callback
from .fileio import RunLock, check_writable_dir
from .policies.fixed import heights_file_spec
from .policies.residual import DEFAULT_SCALE
from .residual import ResidualEnv
from .rundir import (
    ALGOS,
    BASE_FILE,
    OFF_POLICY,
    UNREADABLE,
    RunDirError,
    append_command,
    check_algo,
    checkpoint_paths,
    checkpoints,
    completed_timesteps,
    model_file_problem,
    next_run_dir,
    read_run_config,
    training_seconds,
    versions,
    write_run_config,
    write_state,
)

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
    try:
        with open(path) as f:
            table = yaml.safe_load(f) or {}
    except yaml.YAMLError as exc:
        raise ValueError(f"hyperparameter file {path} is not valid YAML "
                         f"({' '.join(str(exc).split())})") from None
    if not isinstance(table, dict):
        raise ValueError(f"hyperparameter file {path} holds a {type(table).__name__}, not a "
                         "mapping of env ids to hyperparameters")
    for key in (env_id, "default"):
        if key in table:
            if not isinstance(table[key], dict):
                raise ValueError(f"hyperparameter file {path}: the entry {key} is a "
                                 f"{type(table[key]).__name__}, not a mapping of "
                                 "hyperparameters")
            return dict(table[key])
    raise KeyError(f"no hyperparameters for {algo} on {env_id} in {path} "
                   f"(keys: {', '.join(map(str, table))})")


def _linear(initial: float):
    def schedule(progress_remaining: float) -> float:
        return progress_remaining * initial

    return schedule


_EXPR_ALLOWED = ("numbers, strings, True/False/None, lists, tuples, {...} dicts, "
                 "dict(key=value, ...) and torch.nn classes (nn.ReLU)")


def parse_expr(text: str, what: str) -> Any:
    """The value of an rl-zoo3 hyperparameter expression such as
    ``dict(net_arch=dict(pi=[64, 64]), activation_fn=nn.ReLU)``, parsed, never evaluated:
    only the forms in ``_EXPR_ALLOWED`` (``nn.X``, ``th.nn.X`` and ``torch.nn.X`` name a
    ``torch.nn.Module`` subclass). Anything else (another call, a name, an operator) is a
    ValueError naming ``what`` (the hyperparameter) and the refused part."""
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"{what}: {text!r} is not an expression ({exc.msg})") from None
    return _expr_value(tree.body, text.strip(), what)


def _expr_value(node: ast.AST, text: str, what: str) -> Any:
    def value(n: ast.AST) -> Any:
        return _expr_value(n, text, what)

    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, str, type(None))):
        return node.value
    if (isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd))
            and isinstance(node.operand, ast.Constant)
            and type(node.operand.value) in (int, float)):
        number = cast(float, node.operand.value)
        return -number if isinstance(node.op, ast.USub) else number
    if isinstance(node, ast.List):
        return [value(e) for e in node.elts]
    if isinstance(node, ast.Tuple):
        return tuple(value(e) for e in node.elts)
    if isinstance(node, ast.Dict) and None not in node.keys:
        return {value(k): value(v) for k, v in zip(node.keys, node.values, strict=True) if k is not None}
    if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict"
            and not node.args and all(k.arg is not None for k in node.keywords)):
        return {k.arg: value(k.value) for k in node.keywords}
    if isinstance(node, ast.Attribute):
        dotted = ast.unparse(node)
        prefix, _, name = dotted.rpartition(".")
        if prefix in ("nn", "th.nn", "torch.nn"):
            from torch import nn

            cls = getattr(nn, name, None)
            if isinstance(cls, type) and issubclass(cls, nn.Module):
                return cls
    part = ast.get_source_segment(text, node) or ast.unparse(node)
    raise ValueError(f"{what}: {part!r} in {text!r} is not allowed; hyperparameter "
                     f"expressions may hold only {_EXPR_ALLOWED}")


@dataclass
class Prepared:
    policy: str
    n_envs: int
    n_timesteps: int
    normalize: dict | None
    env_kwargs: dict
    model_kwargs: dict


def _normalize_kwargs(normalize, gamma) -> dict | None:
    """VecNormalize kwargs from the ``normalize`` hyperparameter (a bool, a dict or its
    text), with the algorithm's ``gamma`` when there is one; None for no normalisation."""
    norm_kwargs: dict | None
    if isinstance(normalize, str):
        norm_kwargs = dict(parse_expr(normalize, "hyperparameter normalize"))
    elif isinstance(normalize, dict):
        norm_kwargs = dict(normalize)
    elif normalize:
        norm_kwargs = {}
    else:
        norm_kwargs = None
    if norm_kwargs is not None and gamma is not None:
        norm_kwargs["gamma"] = float(gamma)
    return norm_kwargs


def _action_noise(noise_type: str, noise_std: float, n_actions: int):
    """The SB3 action noise named by ``noise_type`` ("normal" or "ornstein-uhlenbeck"),
    zero-mean with ``noise_std`` per action dimension."""
    import numpy as np
    from stable_baselines3.common.noise import (
        NormalActionNoise,
        OrnsteinUhlenbeckActionNoise,
    )

    cls = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}
    if noise_type.strip() not in cls:
        raise ValueError(f"unknown noise_type {noise_type!r}")
    return cls[noise_type.strip()](mean=np.zeros(n_actions), sigma=noise_std * np.ones(n_actions))


def prepare(hp: dict, algo: str, n_actions: int) -> Prepared:
    """Turn a raw hyperparameter dict into SB3 constructor kwargs (rl-zoo3's rules)."""
    hp = dict(hp)
    for key in ("n_timesteps", "policy"):
        if key not in hp:
            raise KeyError(f"hyperparameters lack {key!r}")
    n_timesteps = int(float(hp.pop("n_timesteps")))
    n_envs = int(hp.pop("n_envs", 1))
    policy = hp.pop("policy")
    norm_kwargs = _normalize_kwargs(hp.pop("normalize", False), hp.get("gamma"))
    env_kwargs = hp.pop("env_kwargs", {}) or {}
    if isinstance(env_kwargs, str):
        env_kwargs = parse_expr(env_kwargs, "hyperparameter env_kwargs")
    if "policy_kwargs" in hp and isinstance(hp["policy_kwargs"], str):
        hp["policy_kwargs"] = parse_expr(hp["policy_kwargs"], "hyperparameter policy_kwargs")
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
        hp["action_noise"] = _action_noise(noise_type, noise_std, n_actions)
    for key in ("frame_stack", "env_wrapper", "callback", "vec_env_wrapper", "monitor_kwargs"):
        if key in hp:
            raise ValueError(f"hyperparameter {key!r} is not supported by toe-walker train "
                             "(use rl_zoo3.train for it)")
    return Prepared(policy, n_envs, n_timesteps, norm_kwargs, dict(env_kwargs), hp)


#: The constructor annotations :func:`check_model_kwargs` checks values against, and how
#: its message says them.
_SCALAR_KINDS = {int: "an integer", float: "a number", bool: "true or false",
                 type(None): "null"}


def _is_kind(value, kind: type) -> bool:
    if kind is bool or isinstance(value, bool):
        return kind is bool and isinstance(value, bool)
    if kind is float:
        return isinstance(value, (int, float))
    return isinstance(value, kind)


def check_model_kwargs(cls, policy, model_kwargs: dict, where: str) -> None:
    """Refuse, with a ValueError naming the hyperparameter and ``where`` (the file they came
    from), what the algorithm class ``cls`` would fail on with an obscure error from inside
    SB3: a ``policy`` name it does not know, a hyperparameter its constructor does not take,
    and a value of the wrong type where the constructor takes a plain int, float or bool
    (``n_steps: abc``)."""
    aliases = getattr(cls, "policy_aliases", {})
    if isinstance(policy, str) and policy not in aliases:
        raise ValueError(f"{where}: hyperparameter policy is {policy!r}; {cls.__name__} "
                         f"knows {', '.join(aliases)}")
    params = inspect.signature(cls.__init__).parameters
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    for key, value in model_kwargs.items():
        if key not in params:
            if takes_any:
                continue
            raise ValueError(f"{where}: {cls.__name__} takes no hyperparameter {key!r}")
        kinds = get_args(params[key].annotation) or (params[key].annotation,)
        if (all(k in _SCALAR_KINDS for k in kinds)
                and not any(_is_kind(value, k) for k in kinds)):
            wanted = " or ".join(_SCALAR_KINDS[k] for k in kinds)
            raise ValueError(f"{where}: hyperparameter {key} is {value!r}, not {wanted}")


# --------------------------------------------------------------------------------------

def _checkpoint_callback(run_dir: Path, every: int, off_policy: bool):
    from stable_baselines3.common.callbacks import BaseCallback

    class RolloutCheckpoint(BaseCallback):
        """Save a checkpoint at the start of a rollout once ``every`` timesteps have passed
        since the last one; ``last`` is the timestep of the last one (at the start of
        training: the timestep training started from)."""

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
    """Write checkpoint ``n``: VecNormalize, replay buffer (off-policy algos), then the model, each
    file atomically (agents/fileio.py). The model file goes last, so a model file under its
    final name means the whole checkpoint is there; a kill mid-way leaves at most a
    temporary file and companions without a model, which nothing reads."""
    ck = checkpoint_paths(ck_dir, n)
    path = ck_dir          # what is being written, for the error
    try:
        ck_dir.mkdir(parents=True, exist_ok=True)
        vn = model.get_vec_normalize_env()
        if vn is not None:
            path = ck["vecnormalize"]
            with atomic_write(path) as tmp:
                vn.save(str(tmp))
        if off_policy:
            path = ck["replay_buffer"]
            with atomic_write(path) as tmp:
                model.save_replay_buffer(str(tmp))
        path = ck["model"]
        with atomic_write(path) as tmp:
            model.save(str(tmp))
    except OSError as exc:
        raise RunDirError(f"could not write checkpoint {path} ({write_failure(exc)}); "
                          f"`toe-walker train --resume {ck_dir.parent}` continues from the "
                          "newest whole checkpoint") \
            from None


def _make_venv(env_id: str, n_envs: int, seed: int, env_kwargs: dict, vec_env: str,
               residual: dict | None = None, disturbance_scale: float | None = None):
    """The training vector env. With ``disturbance_scale`` (a curriculum's scale now) each
    env is wrapped in :class:`agents.curriculum.DisturbanceScale` at that scale; with
    ``residual`` ({"base": name, "scale": s}) then in :class:`agents.residual.ResidualEnv`."""
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if vec_env not in ("dummy", "subproc"):
        raise ValueError(f"unknown vec env {vec_env!r}; use dummy or subproc")
    cls = SubprocVecEnv if vec_env == "subproc" else DummyVecEnv
    wrapper_kwargs = {"residual": dict(residual) if residual else None,
                      "disturbance_scale": disturbance_scale}
    return make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, vec_env_cls=cls,
                        wrapper_class=_wrap_training_env, wrapper_kwargs=wrapper_kwargs)


def _scale_at(curriculum: DisturbanceCurriculum | None, done: int, total: int) -> float | None:
    """The curriculum's disturbance scale after ``done`` of ``total`` timesteps (None
    without a curriculum): what the training envs are made with, before the first reset."""
    return None if curriculum is None else curriculum.scale(done / max(total, 1))


def _wrap_training_env(env: gym.Env, residual: dict | None = None,
                       disturbance_scale: float | None = None) -> gym.Env:
    """One training env (inside SB3's Monitor) with the wrappers of :func:`_make_venv`."""
    if disturbance_scale is not None:

        env = DisturbanceScale(env, disturbance_scale)
    if residual:
        env = ResidualEnv(env, **residual)
    return env


def parse_env_kwargs(items: list[str] | None) -> dict:
    """``["decision=mid_stance", "push_std:0.05"]`` (``--env-kwargs``) as a dict: each item
    ``KEY=VALUE`` or rl_zoo3's ``KEY:VALUE`` (split at whichever comes first), each value
    read as YAML (numbers, true/false, null, [lists], strings)."""
    out: dict = {}
    for item in items or ():
        cut = min((i for i in (item.find("="), item.find(":")) if i >= 0), default=-1)
        key, text = (item[:cut], item[cut + 1:]) if cut >= 0 else (item, "")
        if cut < 0 or not key.isidentifier():
            raise ValueError(f"--env-kwargs: {item!r} is not KEY=VALUE (or KEY:VALUE)")
        try:
            out[key] = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ValueError(f"--env-kwargs: the value of {key} ({text!r}) does not "
                             "read as YAML") from None
    return out


def check_env_config(env_id: str, env_kwargs: dict, residual: dict | None = None,
                     curriculum: DisturbanceCurriculum | None = None) -> None:
    """Build the env as training will (kwargs, curriculum and residual wrappers) and close
    it, so that an env argument it does not take, or an env without the disturbances a
    ``curriculum`` scales, is a ValueError naming it, before a run dir is made.
    With ``residual`` the env is also reset once, so a base policy that cannot act on it
    (the LQR without a gait, agents/policies/lqr.py) is refused here too."""

    try:
        env = gym.make(env_id, **env_kwargs)
    except TypeError as exc:
        raise ValueError(f"env kwargs {env_kwargs} do not fit {env_id}: {exc}") from None
    try:
        wrapped = _wrap_training_env(env, residual,
                                     None if curriculum is None else curriculum.start)
        if residual:
            wrapped.reset(seed=0)
    finally:
        env.close()


@dataclass
class TrainResult:
    run_dir: Path
    num_timesteps: int
    seconds: float


def train(env_id: str, algo: str, *, run_dir: str | Path | None = None,
          log_dir: str | Path = "runs", n_timesteps: int | None = None, seed: int = 0,
          n_envs: int | None = None, conf_file: str | Path | None = None,
          checkpoint_freq: int | None = None, progress: bool = True, vec_env: str = "dummy",
          verbose: int = 0, extra_env_kwargs: dict | None = None,
          residual: str | None = None, residual_scale: float | None = None,
          curriculum: DisturbanceCurriculum | None = None,
          command: str | None = None) -> TrainResult:
    """Train a new run. Returns the run dir and timesteps reached. The run dir is checked
    for writing before anything starts and locked while the run trains (agents/fileio.py).

    ``extra_env_kwargs`` (``--env-kwargs``) override the YAML's ``env_kwargs``, e.g.
    ``{"decision": "mid_stance"}``. ``residual`` (``--residual``) names a base policy of
    :data:`agents.policies.NAMED_POLICIES` (``"lqr"``) or a tune-heights file
    ``FILE.json[:per-slope]`` (copied into the run dir): the agent then learns a correction
    of at most ``residual_scale`` action units (default
    :data:`agents.residual.DEFAULT_SCALE`) added to its action (agents/residual.py); it
    is kept in config.yml as ``residual``, with the runs root (``log_dir``, ``--runs-root``)
    its base reads its files from (``RUNS/tune/ENV/heights.json`` for the hand-tuned bases).
    ``curriculum`` (``--curriculum``) grows the
    training envs' disturbance sizes to the held-out ones over the run
    (agents/curriculum.py); config.yml keeps it as ``curriculum``. ``command``: the
    command line command.txt records (default this process's,
    :func:`agents.rundir.command_line`; compare passes the user's, which a worker process
    running the training does not have)."""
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
    res_cfg = None
    if residual is not None:
        # (runs_root: where a base such as the hand-tuned heights finds its file)
        res_cfg = {"base": residual,
                   "scale": float(DEFAULT_SCALE if residual_scale is None else residual_scale),
                   "runs_root": str(log_dir)}
    elif residual_scale is not None:
        raise ValueError("--residual-scale needs --residual")
    env_kwargs = raw.get("env_kwargs") or {}
    if isinstance(env_kwargs, str):
        env_kwargs = parse_expr(env_kwargs, "hyperparameter env_kwargs")
    check_env_config(env_id, env_kwargs, res_cfg, curriculum)
    flag = "--run-dir" if run_dir else "--runs-root"
    if run_dir:
        run_dir = check_writable_dir(run_dir, flag)
    else:
        run_dir = next_run_dir(check_writable_dir(Path(log_dir), flag), algo, env_id)
    with RunLock(run_dir, flag):
        if (run_dir / "config.yml").exists():
            raise RunDirError(f"run dir {run_dir} already holds a run; use --resume {run_dir} "
                              "or another --run-dir")
        with _removed_unless_checkpointed(run_dir):
            return _start_run(run_dir, algo, env_id, seed, raw, vec_env, checkpoint_freq,
                              res_cfg, curriculum, conf_file, progress, verbose, command)


@contextmanager
def _removed_unless_checkpointed(run_dir: Path) -> Iterator[None]:
    """On an error in the block (not Ctrl-C, which a ``--resume`` continues) while
    ``run_dir`` has no checkpoint yet, remove what the block made in it (everything that
    was not there before; the folder itself when it was empty), so that the failed run
    blocks neither a retry nor another run dir; the error is then re-raised."""
    before = set(run_dir.iterdir())
    try:
        yield
    except Exception:
        if not checkpoints(run_dir):
            for p in set(run_dir.iterdir()) - before:
                if p.is_dir() and not p.is_symlink():
                    shutil.rmtree(p, ignore_errors=True)
                else:
                    p.unlink(missing_ok=True)
            if not before:
                with suppress(OSError):
                    run_dir.rmdir()
            what = "the run dir" if not before else "the files the run wrote in"
            print(f"removed {what} {run_dir}: the run failed before its first checkpoint",
                  file=sys.stderr)
        raise


def _start_run(run_dir: Path, algo: str, env_id: str, seed: int, raw: dict, vec_env: str,
               checkpoint_freq: int | None, res_cfg: dict | None,
               curriculum: DisturbanceCurriculum | None, conf_file: str | Path | None,
               progress: bool, verbose: int, command: str | None) -> TrainResult:
    """Write a new run's files into ``run_dir`` (held by :func:`train`) and train it."""
    if res_cfg is not None:
        res_cfg = _keep_base_file(res_cfg, run_dir)
    cfg = {"algo": algo, "env_id": env_id, "seed": int(seed),
           "n_timesteps": int(float(raw["n_timesteps"])),
           "n_envs": int(raw.get("n_envs", 1)), "normalize": raw.get("normalize", False),
           "vec_env": vec_env, "checkpoint_freq": checkpoint_freq, "residual": res_cfg,
           "curriculum": curriculum.as_dict() if curriculum is not None else None,
           "conf_file": str(conf_file) if conf_file else str(hyperparams_path(algo)),
           "hyperparams": raw}
    write_text_atomic(run_dir / "versions.json", json.dumps(versions(), indent=2) + "\n")
    append_command(run_dir, command)
    write_run_config(run_dir, cfg)  # last: its presence marks a run dir
    return _learn(run_dir, cfg, resume=False, progress=progress, verbose=verbose)


def _keep_base_file(res_cfg: dict, run_dir: Path) -> dict:
    """A residual base given as a heights file is copied into the run dir
    (:data:`agents.residual.BASE_FILE`), and the config then reads it from there: the run
    keeps the heights it was trained on whatever becomes of the file later."""
    spec = heights_file_spec(res_cfg["base"])
    if spec is None:
        return res_cfg
    file, per_slope = spec
    text = (Path(res_cfg["runs_root"]) / file).read_text()
    write_text_atomic(run_dir / BASE_FILE, text)
    return {**res_cfg, "base": BASE_FILE + (":per-slope" if per_slope else ""),
            "runs_root": str(run_dir)}


def resume(run_dir: str | Path, *, progress: bool = True, verbose: int = 0,
           n_timesteps: int | None = None, extend: bool = False,
           command: str | None = None) -> TrainResult:
    """Continue a cut-off run from its newest intact checkpoint to its total
    ``n_timesteps``. A different ``n_timesteps`` needs ``extend=True`` (``--extend``) and
    must be larger: the run then trains on to it, and config.yml keeps the old totals in
    ``extended_from``. Refused (RunLockedError) while another process holds the run.
    ``command``: the line command.txt gets, as for :func:`train`."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise RunDirError(f"run dir {run_dir} does not exist")
    check_writable_dir(run_dir, "--resume")
    with RunLock(run_dir, "--resume"):
        cfg = read_run_config(run_dir)
        total = int(cfg["n_timesteps"])
        if n_timesteps is not None and int(n_timesteps) != total:
            if not extend:
                raise RunDirError(f"run {run_dir} is set to {total} timesteps; --n-timesteps "
                                  f"{n_timesteps} would rewrite its config.yml: add --extend "
                                  f"to train it on to {n_timesteps}, or leave --n-timesteps "
                                  "out to finish it")
            if int(n_timesteps) < total:
                raise RunDirError(f"--extend lengthens a run: {run_dir} is set to {total} "
                                  f"timesteps, more than --n-timesteps {n_timesteps}")
            cfg["extended_from"] = [*cfg.get("extended_from", []), total]
            cfg["n_timesteps"] = cfg["hyperparams"]["n_timesteps"] = int(n_timesteps)
            write_run_config(run_dir, cfg)
        elif extend:
            raise RunDirError(f"--extend needs an --n-timesteps larger than the {total} "
                              f"timesteps run {run_dir} is set to")
        # temporaries of killed writes (no live writer: the lock is ours)
        for folder in (run_dir, run_dir / "checkpoints"):
            for p in remove_stale_temporaries(folder):
                print(f"removed {p}, left by a write that was cut off", file=sys.stderr)
        append_command(run_dir, command)
        return _learn(run_dir, cfg, resume=True, progress=progress, verbose=verbose)



def _learn(run_dir: Path, cfg: dict, resume: bool, progress: bool, verbose: int) -> TrainResult:
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    # Small MLPs: one torch thread is faster than two and leaves a core to the envs (the
    # measurement: docs/agents.md, "one torch thread").
    torch.set_num_threads(int(cfg.get("torch_threads", 1)))

    algo, env_id, seed = cfg["algo"], cfg["env_id"], int(cfg["seed"])

    probe = gym.make(env_id)
    shape = probe.action_space.shape
    probe.close()
    if not shape:
        raise ValueError(f"{env_id}: the action space has no shape (a Box is needed)")
    n_actions = int(shape[0])
    prep = prepare(cfg["hyperparams"], algo, n_actions)
    total = int(cfg["n_timesteps"])
    every = cfg.get("checkpoint_freq") or max(total // 10, 1)
    off_policy = algo in OFF_POLICY
    cls = ALGOS[algo]
    # (a resume reads them from config.yml, a new run from its hyperparameter file)
    check_model_kwargs(cls, prep.policy, prep.model_kwargs,
                       str(run_dir / "config.yml" if resume else cfg["conf_file"]))

    curriculum = DisturbanceCurriculum.from_config(cfg.get("curriculum"))
    t0 = time.time()
    if resume:
        complete_at = completed_timesteps(run_dir, total, prep.normalize is not None)
        if complete_at is not None:
            print(f"run {run_dir} is already complete ({complete_at} timesteps)")
            return TrainResult(run_dir, complete_at, 0.0)
    # the training time of the run's earlier starts and resumes (None: not known)
    before = training_seconds(run_dir) if resume else 0.0
    loaded = _load_newest_checkpoint(run_dir, cls, prep, cfg, curriculum) if resume else None
    if loaded is not None:
        model, ck = loaded
        done = int(model.num_timesteps)
        print(f"resuming {run_dir} from {ck['model'].name} at {done} / {total} timesteps")
    else:
        if resume:
            print(f"no checkpoint in {run_dir}; starting it from scratch")
        venv = _make_venv(env_id, prep.n_envs, seed, prep.env_kwargs, cfg.get("vec_env", "dummy"),
                          cfg.get("residual"), _scale_at(curriculum, 0, total))
        if prep.normalize is not None:
            venv = VecNormalize(venv, **prep.normalize)
        model = cls(prep.policy, venv, seed=seed, verbose=verbose, device="cpu",
                    tensorboard_log=str(run_dir / "tb"), **prep.model_kwargs)
        done = 0
    last_checkpoint = done if loaded is not None else None

    def spent() -> float | None:
        """The run's training time [s] up to now, this start or resume included."""
        return None if before is None else before + time.time() - t0

    # Until this start or resume records its own time (at its end or on Ctrl-C), the
    # run's time is not known: a kill in between leaves it so for every later resume.
    write_state(run_dir, done, complete=False, train_seconds=None)
    if total - done > 0:
        cb = _checkpoint_callback(run_dir, every, off_policy)
        callbacks = [cb] if curriculum is None else [cb, curriculum_callback(curriculum, total)]
        try:
            model.learn(total - done, callback=callbacks, progress_bar=progress,
                        reset_num_timesteps=loaded is None, tb_log_name=algo)
        except KeyboardInterrupt:
            write_state(run_dir, int(model.num_timesteps), complete=False,
                        train_seconds=spent())
            print(f"interrupted at {model.num_timesteps} timesteps; continue with "
                  f"`toe-walker train --resume {run_dir}` (from the last checkpoint)",
                  file=sys.stderr)
            raise
        last_checkpoint = cb.last
    n = int(model.num_timesteps)
    # A checkpoint of the end first: if the final files below cannot be written, or the run
    # is extended later, a resume starts from here and loses no training.
    if last_checkpoint != n:
        save_checkpoint(model, run_dir / "checkpoints", n, off_policy)
    _save_final(model, run_dir, n, spent())
    model.get_env().close()
    return TrainResult(run_dir, n, time.time() - t0)


def _save_final(model, run_dir: Path, n: int, train_seconds: float | None) -> None:
    """model.zip and vecnormalize.pkl, then state.json marking the run complete with its
    training time ``train_seconds`` [s], each written atomically."""
    path = run_dir / "model.zip"
    try:
        with atomic_write(path) as tmp:
            model.save(str(tmp))
        vn = model.get_vec_normalize_env()
        if vn is not None:
            path = run_dir / "vecnormalize.pkl"
            with atomic_write(path) as tmp:
                vn.save(str(tmp))
        path = run_dir / "state.json"
        write_state(run_dir, n, complete=True, train_seconds=train_seconds)
    except OSError as exc:
        raise RunDirError(f"could not write {path} ({write_failure(exc)}); the trained "
                          "model is kept in "
                          f"checkpoint model_{n}_steps.zip: `toe-walker train --resume "
                          f"{run_dir}` writes the final files from it") from None


class _CheckpointError(Exception):
    """A checkpoint file that does not load; the message names it and why."""




def _load_newest_checkpoint(run_dir: Path, cls, prep: Prepared, cfg: dict,
                            curriculum: DisturbanceCurriculum | None):
    """(model, checkpoint) from the newest checkpoint of ``run_dir`` whose files all load,
    each newer one that does not named on stderr with why; None when there is no
    checkpoint. Checkpoints that exist but of which none loads are an error, not a
    silent restart from scratch."""
    problems = []
    for ck in checkpoints(run_dir):
        try:
            return _load_checkpoint(ck, cls, prep, cfg, run_dir, curriculum), ck
        except _CheckpointError as exc:
            problems.append(str(exc))
            print(f"checkpoint {ck['model'].name} of {run_dir} is unusable ({exc}); "
                  "falling back to the one before it", file=sys.stderr)
    if problems:
        raise RunDirError(f"no checkpoint of {run_dir} loads: {'; '.join(problems)}")
    return None


def _load_checkpoint(ck: dict, cls, prep: Prepared, cfg: dict, run_dir: Path,
                     curriculum: DisturbanceCurriculum | None):
    from stable_baselines3.common.vec_env import VecNormalize

    problem = model_file_problem(ck["model"])
    if problem:
        raise _CheckpointError(problem)
    # seeded with seed + done, so that the resumed run does not replay its first episodes
    venv = _make_venv(cfg["env_id"], prep.n_envs, int(cfg["seed"]) + ck["num_timesteps"],
                      prep.env_kwargs, cfg.get("vec_env", "dummy"), cfg.get("residual"),
                      _scale_at(curriculum, ck["num_timesteps"], int(cfg["n_timesteps"])))
    path = ck["vecnormalize"]
    try:
        if prep.normalize is not None:
            venv = VecNormalize.load(str(path), venv)
            venv.training = True
        path = ck["model"]
        model = cls.load(str(path), env=venv, device="cpu", tensorboard_log=str(run_dir / "tb"))
        path = ck["replay_buffer"]
        if cfg["algo"] in OFF_POLICY and path.exists():
            model.load_replay_buffer(str(path))
    except UNREADABLE as exc:
        venv.close()
        raise _CheckpointError(f"{path.name}: {exc}") from None
    return model


